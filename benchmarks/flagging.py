"""Flagging sweep: is an object left where its class is never kept found misplaced? (a benchmark, not a test)

For every portable class of ``sim/scenes/object_kinds.yaml``, its first instance (``<kind>_1``) is left on
``--per-class`` surfaces its class is never kept on (by ``sim/scenes/habits.yaml``: no rule of the class
uses the region; only regions the object fits in), then the demo's KB path runs as ``reasoner.demo``
does: 41 fast days recorded with the misplacements forced before the last patrol, every log ingested,
the semantic map exported, placements learned on all of it, ``misplaced`` on the latest patrol. Several
misplacements share a recording (objects of different classes on different regions of one final
patrol) and the recordings rotate over ``--seeds``; each recording's logs and ingested store are kept in
``--cache`` and reused by the next run (only learning and ``misplaced`` run again).

A trial is flagged when a reported object matches the left object (``evaluate.match_objects`` against
the final patrol's truth). When it is not, the reason is found by turning the semantic rules off one at
a time: not seen by the patrol, p above the threshold (the mixture's calibrated p of the sighting),
or the rule that hid it (confidence, look-alike, the class's usual region, the class seen there on
enough days).

    .venv/bin/python benchmarks/flagging.py [--per-class 3] [--seeds 0 1 2] [--per-recording 10]
                                           [--cache benchmarks/data/flagging] [--json out.json]
                                           [--skip sweep|normal]

It also measures precision and recall of ``misplaced`` on normal patrols (``--skip normal`` leaves it
out): per seed, 41 days with nothing forced, learned on days 0-30, the held-out patrols of days 31-40
scored against the residents' own unusual placements (as tests/reasoner/placement/test_placement_sim.py
does for seed 0). First run: about 6 minutes on 2 cores (13 recordings); then about 2.

The learner never reads the habits; this script does, to choose surfaces and to score.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from benchmarks.common import ROOT  # noqa: E402

CACHE = ROOT / "benchmarks" / "data" / "flagging"
DAYS = 41
UNSEEN = "not detected on the final patrol"


@dataclass
class Trial:
    obj: str
    cls: str          # COCO label
    region: str
    seed: int
    recording: str = ""
    flagged: bool = False
    p: float | None = None        # the calibrated p of the object's sighting under its class's model
    reason: str = ""              # why not flagged (empty when flagged)
    found_region: str | None = None


class RegionFull(Exception):
    """The sim found no free spot for an object in the region on the final patrol."""

    def __init__(self, obj: str, region: str) -> None:
        super().__init__(f"no free spot for {obj} in {region}")
        self.obj, self.region = obj, region


def never_kept(obj_id: str) -> list[str]:
    """The regions the object fits in where no habit of its class puts it."""
    from sim.household import Habits, _fits  # the sim's own "does it fit" (a private helper of the sim)
    from sim.world import load_home

    home, habits = load_home(), Habits.load()
    obj = home.object(obj_id)
    return [r.id for r in home.regions if r.id not in habits.support(obj.coco) and _fits(r, obj)]


def plan_trials(per_class: int, seeds: list[int], per_recording: int, sample_seed: int = 0) -> list[list[Trial]]:
    """Recordings, each a list of trials on distinct regions (one object per class in each)."""
    from sim.world import load_home

    home = load_home()
    rng = np.random.default_rng(sample_seed)
    trials: list[Trial] = []
    for kind in sorted(k for k, v in home.kinds.items() if v.portable):
        obj = home.object(f"{kind}_1")
        never = never_kept(obj.id)
        for region in rng.choice(never, size=min(per_class, len(never)), replace=False):
            trials.append(Trial(obj.id, obj.coco, str(region), seed=-1))
    # Pack greedily: a recording takes a trial when its object and region are not in it yet.
    recordings: list[list[Trial]] = []
    for t in sorted(trials, key=lambda t: (t.obj, t.region)):
        for rec in recordings:
            if len(rec) < per_recording and all(t.obj != u.obj and t.region != u.region for u in rec):
                rec.append(t)
                break
        else:
            recordings.append([t])
    for i, rec in enumerate(recordings):
        for t in rec:
            t.seed = seeds[i % len(seeds)]
    return recordings


def recording_store(trials: list[Trial], cache: Path, log=print, pairs: list[tuple[str, str]] | None = None
                    ) -> tuple[Path, dict]:
    """The ingested on-disk store and truth of a recording (41 days, seed, the trials' misplacements),
    recorded and ingested into ``cache`` unless it is there already."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest
    from kb.store import open_store
    from reasoner.semantic.map import export_semantic_map
    from sim.record import load_truth, record_days

    seed = trials[0].seed
    pairs = [(t.obj, t.region) for t in trials] if pairs is None else pairs
    key = hashlib.sha1(json.dumps([seed, DAYS, pairs]).encode()).hexdigest()[:12]
    folder = cache / f"seed{seed}-{key}"
    for t in trials:
        t.recording = folder.name
    done, full = folder / "ready", folder / "full"
    if full.exists():  # recorded before: the sim found the region full
        raise RegionFull(*json.loads(full.read_text()))
    if not done.exists():
        t0 = time.perf_counter()
        try:
            summary = record_days(folder / "logs", days=DAYS, seed=seed, mode="fast", final_misplacements=pairs)
        except RuntimeError as err:  # the region is full on that patrol: "no free spot for OBJ in REGION"
            found = re.search(r"no free spot for (\S+) in (\S+)", str(err))
            if not found:
                raise
            shutil.rmtree(folder / "logs", ignore_errors=True)
            full.write_text(json.dumps([found[1], found[2]]))
            raise RegionFull(found[1], found[2]) from err
        store = open_store(str(folder / "store"))
        try:
            ensure_ontology(store)
            for f in summary.files:
                ingest(store, f)
            export_semantic_map(store)
        finally:
            store.close()
        done.write_text(json.dumps({"seed": seed, "misplacements": pairs}))
        log(f"  recorded and ingested {folder.name} in {time.perf_counter() - t0:.1f} s")
    return folder / "store", load_truth(folder / "logs" / "truth.json")


def judge(trials: list[Trial], store_path: Path, truth: dict) -> None:
    """Learn as the demo does, find the misplaced objects of the last patrol, and fill in each trial."""
    from kb.store import open_store
    from reasoner.placement import evaluate
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.misplaced import MisplacedContext, misplaced

    final = truth["patrols"][-1]
    seen = evaluate.seen_objects(truth, final["id"])
    store = open_store(str(store_path))
    try:
        learn_placements(store, seed=0)
        ctx = MisplacedContext.load(store)
        runs = {
            "all rules": {},
            "no confidence rule": {"min_confidence": 0.0},
            "no look-alike rules": {"lookalikes": False},
            "no region rules": {"by_region": False},
            "geometric": {"min_confidence": 0.0, "by_region": False, "lookalikes": False},
        }
        found = {name: misplaced(store, patrol=final["id"], context=ctx, **kw) for name, kw in runs.items()}
        ctx = ctx.without(ctx.episode(final["id"]))  # the evidence the patrol was judged by
        hits = {name: {oid: m for m, (oid, _) in zip(f, evaluate.match_objects(f, final).values()) if oid}
                for name, f in found.items()}
        for t in trials:
            true = final["objects"].get(t.obj)
            if true is None or true["region"] != t.region:
                t.reason = f"not left there by the sim (truth: {true and true['region']})"
                continue
            m = hits["all rules"].get(t.obj)
            if m is not None:
                t.flagged, t.p, t.found_region = True, m.probability, m.region_label
                continue
            if t.obj not in seen:
                t.reason = UNSEEN
                continue
            geo = hits["geometric"].get(t.obj)
            cls = evaluate.class_iri(t.cls)
            model = ctx.models.get(cls)
            if geo is None:
                p = None if model is None else float(model.probability(np.asarray(true["position"]).reshape(1, 3))[0])
                t.p = p
                t.reason = ("no model of the class" if model is None else f"p at the object {p:.3f} >= threshold"
                            if p >= 0.05 else "its sightings match no flag (another class, or off its position)")
                continue
            t.p, t.found_region = geo.probability, geo.region_label
            hidden_by = [name for name in ("no confidence rule", "no look-alike rules", "no region rules")
                         if t.obj in hits[name]]
            detail = ""
            rests = ctx.locator.resting_region(geo.region, geo.position)
            if "no region rules" in hidden_by and rests:
                usual = rests in ctx.usual.get(cls, ())
                days = ctx.region_days(cls).get(rests, 0)
                detail = (f" ({ctx.locator.label.get(rests)}: {'a usual region, ' if usual else ''}"
                          f"the class seen there on {days} days)")
            t.reason = ("hidden by " + ", ".join(h.removeprefix("no ") for h in hidden_by) + detail if hidden_by
                        else "hidden by several rules together")
    finally:
        store.close()


def normal_patrols(seeds: list[int], cache: Path = CACHE, held_out_days: int = 10, log=print) -> list[dict]:
    """Precision and recall of ``misplaced`` on normal patrols (no forced misplacement; the residents'
    own unusual placements are the positives): per seed, learn on the first days and score the
    held-out patrols of the last ``held_out_days``, as tests/reasoner/placement/test_placement_sim.py."""
    from datetime import datetime, timezone

    from kb.store import open_store
    from reasoner.placement import evaluate
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.misplaced import MisplacedContext, misplaced

    out = []
    for seed in seeds:
        store_path, truth = recording_store([Trial("", "", "", seed)], cache, log, pairs=[])
        held = [p for p in truth["patrols"] if p["day"] >= DAYS - held_out_days]
        until = datetime.fromtimestamp(held[0]["start_ns"] / 1e9, tz=timezone.utc)
        store = open_store(str(store_path))
        try:
            learn_placements(store, until=until)
            ctx = MisplacedContext.load(store)
            scores = evaluate.Scores()
            for p in held:
                found = misplaced(store, patrol=p["id"], context=ctx)
                evaluate.score_patrol(found, p, evaluate.seen_objects(truth, p["id"]), set(ctx.models), scores)
        finally:
            store.close()
        out.append({"seed": seed, "tp": scores.tp, "fp": scores.fp, "fn": scores.fn,
                    "precision": scores.precision, "recall": scores.recall,
                    "false_positives": scores.false_positives, "misses": scores.misses})
    return out


def normal_table(rows: list[dict]) -> str:
    lines = ["| seed | flagged right | false flags | missed | precision | recall |", "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['seed']} | {r['tp']} | {r['fp']} | {r['fn']} | {r['precision']:.3f} | {r['recall']:.3f} |")
    tp, fp, fn = (sum(r[k] for r in rows) for k in ("tp", "fp", "fn"))
    lines.append(f"| all | {tp} | {fp} | {fn} | {tp / (tp + fp) if tp + fp else 1:.3f} | {tp / (tp + fn) if tp + fn else 1:.3f} |")
    for r in rows:
        for patrol, obj, region, p in r["false_positives"]:
            lines.append(f"- seed {r['seed']}: false flag {obj} on {region} ({patrol}, p {p:.3g})")
        for patrol, obj, region in r["misses"]:
            lines.append(f"- seed {r['seed']}: missed {obj} on {region} ({patrol})")
    return "\n".join(lines)


def table(trials: list[Trial]) -> str:
    lines = ["| class | object | surface | seed | flagged | p | reason |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in sorted(trials, key=lambda t: (t.cls, t.region)):
        p = "" if t.p is None else f"{t.p:.3g}"
        lines.append(f"| {t.cls} | {t.obj} | {t.region} | {t.seed} | {'yes' if t.flagged else 'no'} | {p} | {t.reason} |")
    by_class: dict[str, list[Trial]] = {}
    for t in trials:
        by_class.setdefault(t.cls, []).append(t)
    seen = [t for t in trials if t.reason != UNSEEN]
    every = [c for c, ts in by_class.items() if all(t.flagged for t in ts if t.reason != UNSEEN)]
    never = sorted(c for c, ts in by_class.items() if not any(t.flagged for t in ts))
    partly = sorted(c for c, ts in by_class.items() if c not in every and c not in never)
    lines += ["", f"**flagged: {sum(t.flagged for t in trials)} of {len(trials)} trials, {sum(t.flagged for t in seen)} "
                  f"of the {len(seen)} the final patrol saw; classes flagged on every surface where seen: "
                  f"{len(every)} of {len(by_class)}**",
              f"- never flagged: {', '.join(never) or 'none'}",
              f"- not flagged on some surfaces the patrol saw them on: {', '.join(partly) or 'none'}",
              f"- not seen by the final patrol: {len(trials) - len(seen)} "
              f"({', '.join(sorted({t.region for t in trials if t.reason == UNSEEN}))})"]
    return "\n".join(lines)


def run(per_class: int = 3, seeds: list[int] | None = None, per_recording: int = 10, cache: Path = CACHE,
        log=print) -> list[Trial]:
    recordings = plan_trials(per_class, seeds or [0, 1, 2], per_recording)
    log(f"{sum(map(len, recordings))} trials in {len(recordings)} recordings")
    out = []
    for i, trials in enumerate(recordings):
        while True:
            try:
                store, truth = recording_store(trials, cache, log)
                break
            except RegionFull as full:  # leave the object on another surface its class is never kept on
                t = next(t for t in trials if t.obj == full.obj)
                taken = {u.region for u in trials} | {u.region for r in recordings for u in r if u.obj == t.obj}
                spare = [r for r in never_kept(t.obj) if r not in taken]
                log(f"  {full}: trying {spare[0] if spare else 'nothing (dropped)'}")
                if not spare:
                    trials.remove(t)
                else:
                    t.region = spare[0]
        t0 = time.perf_counter()
        judge(trials, store, truth)
        log(f"  [{i + 1}/{len(recordings)}] {trials[0].recording}: {sum(t.flagged for t in trials)}/{len(trials)} "
            f"flagged ({time.perf_counter() - t0:.1f} s)")
        out += trials
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-class", type=int, default=3, help="surfaces per class (default 3)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="sim seeds, rotated over recordings")
    ap.add_argument("--per-recording", type=int, default=10, help="misplacements in one final patrol at most")
    ap.add_argument("--cache", type=Path, default=CACHE, help="recordings and stores, reused between runs")
    ap.add_argument("--json", type=Path, help="also write the trials (and the normal patrols' scores) as JSON here")
    ap.add_argument("--skip", choices=("sweep", "normal"), action="append", default=[],
                    help="leave out the sweep, or the precision and recall on normal patrols")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    trials = [] if "sweep" in args.skip else run(args.per_class, args.seeds, args.per_recording, args.cache, log=log)
    normal = [] if "normal" in args.skip else normal_patrols(args.seeds, args.cache, log=log)
    if trials:
        print("## Left on a surface its class is never kept on\n\n" + table(trials))
    if normal:
        print("\n## Normal patrols: learned on days 0-30, the held-out patrols of days 31-40\n\n" + normal_table(normal))
    print(f"\n{time.perf_counter() - started:.0f} s")
    if args.json:
        args.json.write_text(json.dumps({"trials": [asdict(t) for t in trials], "normal": normal}, indent=1))
    return 0 if all(t.flagged for t in trials) else 1


if __name__ == "__main__":
    raise SystemExit(main())
