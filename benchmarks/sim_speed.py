"""Speed of the simulated home's recorder (a benchmark, not a test).

Fast mode: 41 days at the defaults (target: at most 20 s on a 2-core machine, ~13,848 detections,
29 classes). Render mode: one patrol rendered (RGB + depth + segmentation per view, JPEG-encoded and
logged), reported as frames per second.

    .venv/bin/python benchmarks/sim_speed.py [--days 41] [--render-patrols 1] [--seed 0]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.record import record_days  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=41)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--render-patrols", type=int, default=1, help="patrols rendered for the fps figure (0: skip)")
    args = parser.parse_args()
    result: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        fast = record_days(Path(tmp) / "fast", days=args.days, seed=args.seed, mode="fast")
        seconds = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in fast.files)
        result["fast"] = {"days": args.days, "seconds": round(seconds, 2), "detections": fast.detections,
                          "classes": len(fast.classes), "patrols": fast.patrols, "views": fast.views,
                          "mcap_bytes": size, "target_seconds": 20.0, "target_detections": 13848}
        if args.render_patrols:
            t0 = time.perf_counter()
            render = record_days(Path(tmp) / "render", days=1, seed=args.seed, mode="render",
                                 patrols_per_day=args.render_patrols)
            seconds = time.perf_counter() - t0
            result["render"] = {"frames": render.views, "seconds": round(seconds, 2),
                                "fps": round(render.views / seconds, 2), "detections": render.detections,
                                "mcap_bytes": sum(p.stat().st_size for p in render.files)}
    json.dump(result, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
