"""Acceptance on the simulator's render-mode logs: 2D detections + rendered depth images, back-projected
through CameraInfo and TF, land where the objects are.

The log's TF carries the robot's localization estimate, which is off by design (3 cm patrol bias + 1.2 cm
per stop + odometry drift; this patrol's bias is large). So the back-projection is judged against the
truth as seen from the robot's own pose estimate (the truth file keeps the true and estimated base pose
of every stop), which isolates depth + intrinsics + TF chain; and the error against the plain truth is
compared with the fast-mode log of the same patrol (same seed: same localization error), where positions
come straight from the sim with 1-2 cm noise. "Unoccluded": the detection's box is not covered by another
detection's box (see ``kb.ingest.evaluate``); the detector itself misses objects less than 25% visible.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pyoxigraph import RdfFormat

from kb import graphs
from kb.ingest import ingest
from kb.ingest.evaluate import position_errors
from kb.store import open_store

ROOT = Path(__file__).resolve().parents[3]

record = pytest.importorskip("sim.record")


@pytest.fixture(scope="module")
def patrol_errors(tmp_path_factory) -> dict:
    """One patrol recorded in both modes (~20 s, most of it rendering), each ingested into an on-disk store."""
    out = {}
    for mode in ("render", "fast"):
        root = tmp_path_factory.mktemp(mode)
        summary = record.record_days(root / "sim", days=1, seed=0, mode=mode, patrols_per_day=1)
        store = open_store(root / "store")
        try:
            store.load((ROOT / "ontologies" / "tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
            reports = [ingest(store, f) for f in summary.files]
            out[mode] = (summary, reports, position_errors(store, root / "sim", reports))
        finally:
            store.close()
    return out


def test_render_mode_detections_are_all_placed(patrol_errors) -> None:
    summary, reports, errors = patrol_errors["render"]
    assert sum(r.detections for r in reports) == summary.detections > 30
    assert sum(r.placed for r in reports) == summary.detections, [r.dropped for r in reports]
    assert len(errors.errors) + errors.false_positives == summary.detections


def test_render_mode_back_projection_within_5_cm_median(patrol_errors) -> None:
    _, _, errors = patrol_errors["render"]
    clear = errors.localized[~errors.occluded]
    assert len(clear) >= 0.6 * len(errors.localized)
    print(f"\nrender mode, unoccluded ({len(clear)}): median {np.median(clear) * 100:.1f} cm, "
          f"p95 {np.percentile(clear, 95) * 100:.1f} cm; all: {errors.summary()}")
    assert np.median(clear) < 0.05
    assert np.percentile(clear, 90) < 0.08
    assert np.median(errors.localized) < 0.05  # occluded ones included


def test_render_mode_is_as_good_as_fast_mode_against_the_plain_truth(patrol_errors) -> None:
    _, _, render = patrol_errors["render"]
    _, _, fast = patrol_errors["fast"]
    # Same patrol, same localization error: depth back-projection adds little to what the sim's 3D
    # detections (true centres + 1-2 cm noise) already show.
    assert np.median(render.errors[~render.occluded]) < np.median(fast.errors) + 0.02
    assert np.median(render.localized) < np.median(fast.localized) + 0.01
