#!/usr/bin/env python3
"""Context-aware placement against context-free (issue 16): misplaced precision and recall on held-out
patrols, over ordinary unusual placements and context violations, and tidy goals in context.

A month is recorded (seed 0, fast mode) with the sim's context-violation mode (before each patrol, with
probability ``--violation-rate``, a resident leaves an object of a time-dependent class where it belongs at
another time), ingested, mapped; placement is learned on the first weeks (``--train-days``) and every
patrol of the last days is judged twice by ``misplaced``: by the context models in force at the patrol's
time (context-aware) and by the pooled models (``contexts=False``, today's). The learner never reads the
truth; the scoring does (``truth.json``, through the recorder):

* (a) ordinary: objects the truth marks unusual in a region no habit of their class uses;
* (b) context violations: objects in a region their class is kept in at another time but not at the
  patrol's (``context_violation`` in the truth), split into those the violation mode or a timed
  misplacement put there (``forced``) and the ones the residents left over (``left over``: the household
  moves a thing off-habit only with probability 0.7 before a patrol, so these are part of its routine);
* precision over every flag (a flag on an object in neither (a) nor (b) is a false positive);
* goals in context: for the classes whose habits have a ``when``, at every held-out patrol's time, whether
  the most probable place (the tidy goal the resolver's local rule puts first) lies in a region of the
  habit in force then.

Learning time: ``learn_placements`` with and without contexts on the same memory, alternated, medians.

    .venv/bin/python benchmarks/context.py [--days 35] [--train-days 28] [--violation-rate 0.5]
                                           [--cache benchmarks/data/context] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CACHE = ROOT / "benchmarks" / "data" / "context"


def prepare(cache: Path, days: int, rate: float, seed: int) -> tuple[Path, dict]:
    """The recording and its ingested store (cached by days, rate and seed)."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest_many
    from kb.store import open_store
    from reasoner.semantic.map import export_semantic_map
    from sim.record import record_days

    root = cache / f"d{days}-r{rate}-s{seed}"
    store_dir, truth_path = root / "store", root / "logs" / "truth.json"
    if not (store_dir / ".done").exists():
        summary = record_days(root / "logs", days=days, seed=seed, mode="fast", context_violations=rate)
        store = open_store(str(store_dir))
        try:
            ensure_ontology(store)
            ingest_many(store, summary.files)
            export_semantic_map(store)
        finally:
            store.close()
        (store_dir / ".done").write_text("ok\n")
    return store_dir, json.loads(truth_path.read_text())


class Tally:
    def __init__(self) -> None:
        self.flags = self.false_flags = 0
        self.found: dict[str, int] = {"ordinary": 0, "forced": 0, "left over": 0}
        self.total: dict[str, int] = {"ordinary": 0, "forced": 0, "left over": 0}
        self.false_positives: list[tuple[str, str, str]] = []

    def precision(self) -> float:
        return (self.flags - self.false_flags) / self.flags if self.flags else 1.0

    def recall(self, *kinds: str) -> float:
        total = sum(self.total[k] for k in kinds)
        return sum(self.found[k] for k in kinds) / total if total else float("nan")

    def as_dict(self) -> dict:
        return {"flags": self.flags, "false_flags": self.false_flags, "precision": self.precision(),
                "found": dict(self.found), "total": dict(self.total),
                "recall_ordinary": self.recall("ordinary"), "recall_violations": self.recall("forced", "left over"),
                "recall_forced_violations": self.recall("forced"),
                "recall_left_over_violations": self.recall("left over")}


def kind_of(o: dict, support: set[str], forced: bool) -> str | None:
    """The benchmark's label of a true object on a patrol: ordinary, forced, left over or None."""
    if o.get("context_violation"):
        return "forced" if forced else "left over"
    if o["unusual"] and o["region"] not in support:
        return "ordinary"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--days", type=int, default=35)
    parser.add_argument("--train-days", type=int, default=28)
    parser.add_argument("--violation-rate", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", type=Path, default=CACHE)
    parser.add_argument("--timing-runs", type=int, default=3)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)

    from kb.store import open_store
    from reasoner.placement import evaluate
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.misplaced import MisplacedContext, misplaced
    from reasoner.placement.places import stored_places, stored_schemes
    from sim.household import Habits

    t0 = time.perf_counter()
    store_dir, truth = prepare(args.cache, args.days, args.violation_rate, args.seed)
    prepared = time.perf_counter() - t0
    habits = Habits(truth["habits"])
    test = [p for p in truth["patrols"] if p["day"] >= args.train_days]
    until = datetime.fromtimestamp(test[0]["start_ns"] / 1e9, tz=timezone.utc)
    forced = {(m["patrol"], m["object"]) for m in truth.get("context_misplacements", [])}
    timed_classes = {c for c, rules in habits.rules.items() if any(r.get("when") for r in rules)}

    store = open_store(str(store_dir))
    try:
        seconds: dict[str, list[float]] = {"pooled": [], "contexts": []}
        for _ in range(args.timing_runs):
            for mode in ("pooled", "contexts"):
                t = time.perf_counter()
                learn_placements(store, until=until, contexts=mode == "contexts")
                seconds[mode].append(time.perf_counter() - t)
        # The stored facts: the context-aware learn (last run).
        schemes = {c.rsplit("#", 1)[-1]: s.scheme for c, s in stored_schemes(store).items()}
        context = MisplacedContext.load(store)
        tallies = {"context-free": Tally(), "context-aware": Tally()}
        for p in test:
            seen = evaluate.seen_objects(truth, p["id"])
            labels = {}
            for oid, o in p["objects"].items():
                if oid in seen and evaluate.class_iri(o["class"]) in context.portable:
                    k = kind_of(o, habits.support(o["class"]), (p["id"], oid) in forced)
                    if k:
                        labels[oid] = k
            for name, use in (("context-free", False), ("context-aware", True)):
                tally = tallies[name]
                found = misplaced(store, patrol=p["id"], context=context, contexts=use)
                matched = evaluate.match_objects(found, p)
                hit = set()
                for i, m in enumerate(found):
                    oid, _ = matched[i]
                    tally.flags += 1
                    if oid in labels:
                        hit.add(oid)
                    else:
                        tally.false_flags += 1
                        o = p["objects"].get(oid) if oid else None
                        tally.false_positives.append((p["id"], oid or "?", o["region"] if o else "?"))
                for oid, k in labels.items():
                    tally.total[k] += 1
                    tally.found[k] += oid in hit
        # Goals in context: the most probable place of each time-dependent class at each test patrol's time.
        goals = {"context-free": [0, 0], "context-aware": [0, 0]}
        pooled = stored_places(store)
        for p in test:
            at = datetime.fromisoformat(p["start"].replace("Z", "+00:00"))
            aware = stored_places(store, at=at)
            for coco in sorted(timed_classes):
                cls = evaluate.class_iri(coco)
                if cls not in pooled or not pooled[cls].places:
                    continue
                wanted = {f"https://w3id.org/tidykb/id/region/{r}" for r in habits.regions_for(coco, at)}
                for name, model in (("context-free", pooled[cls]), ("context-aware", aware[cls])):
                    goals[name][0] += model.places[0].region in wanted
                    goals[name][1] += 1
    finally:
        store.close()

    result = {
        "recording": {"days": args.days, "train_days": args.train_days, "violation_rate": args.violation_rate,
                      "seed": args.seed, "test_patrols": len(test), "prepare_s": round(prepared, 1)},
        "schemes": schemes,
        "time_dependent_classes_in_habits": sorted(timed_classes),
        "learn_seconds": {k: round(statistics.median(v), 2) for k, v in seconds.items()},
        "learn_ratio": round(statistics.median(seconds["contexts"]) / statistics.median(seconds["pooled"]), 2),
        "misplaced": {k: t.as_dict() for k, t in tallies.items()},
        "goals_in_context": {k: {"matching": a, "goals": n, "share": a / n if n else float("nan")}
                             for k, (a, n) in goals.items()},
        "false_positives_context_aware": tallies["context-aware"].false_positives[:40],
    }
    print(report(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


def report(r: dict) -> str:
    lines = [f"# Context-aware placement (seed {r['recording']['seed']}, {r['recording']['days']} days, "
             f"trained on {r['recording']['train_days']}, {r['recording']['test_patrols']} held-out patrols, "
             f"violation rate {r['recording']['violation_rate']})", "",
             "Schemes chosen: " + ", ".join(f"{c} {s}" for c, s in sorted(r["schemes"].items()) if s != "pooled")
             + " (every other class pooled)",
             "Classes with a `when` in the habits: " + ", ".join(r["time_dependent_classes_in_habits"]), "",
             "| model | flags | precision | recall (a) ordinary | recall (b) violations | forced | left over |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, t in r["misplaced"].items():
        f, n = t["found"], t["total"]
        lines.append(f"| {name} | {t['flags']} | {t['precision']:.3f} | {t['recall_ordinary']:.3f} "
                     f"({f['ordinary']}/{n['ordinary']}) | {t['recall_violations']:.3f} "
                     f"({f['forced'] + f['left over']}/{n['forced'] + n['left over']}) | "
                     f"{t['recall_forced_violations']:.3f} ({f['forced']}/{n['forced']}) | "
                     f"{t['recall_left_over_violations']:.3f} ({f['left over']}/{n['left over']}) |")
    lines += ["", "Goals in context (most probable place in a region of the habit in force): "
              + ", ".join(f"{k} {g['share']:.3f} ({g['matching']}/{g['goals']})" for k, g in r["goals_in_context"].items()),
              "", f"Learn time (median of runs, same memory): pooled {r['learn_seconds']['pooled']} s, with contexts "
              f"{r['learn_seconds']['contexts']} s (x{r['learn_ratio']})"]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
