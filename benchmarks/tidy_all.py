"""Tidy the whole home: every portable class left out in turn, through the full KB path (a benchmark).

For each of the home's object classes, its first instance (``cup_1``, ``book_1``, ...) is left before the last
patrol on a surface its class is never kept on (by the household's habits, which only this evaluation
reads), then: ingest, learn placements, find the misplaced objects, resolve, plan from the KB, execute
the state machine in MuJoCo physics and check the result in the physics state. The first 40 days are
simulated and ingested once (they do not depend on what is left out on the last day); each case records
its own 41 days and ingests its own last day into a copy of that store.

Then multi-object episodes (five objects of different shapes at once: the three fixed ones of ``MULTI``,
and ``--random-multi N`` more drawn at random, a class of each of ``SHAPES`` on surfaces their classes are
never kept on) and failure-injection episodes (missed grasps, stuck doors, a target found full) over the
classes' own KB-built plans.

    .venv/bin/python benchmarks/tidy_all.py [--days 41] [--seed 0] [--classes cup book ...]
        [--failure-episodes 100] [--multi 3] [--random-multi 0] [--json out.json] [--markdown out.md]
        [--work DIR] [--results]

A row per class: flagged (and p), planned, the goal region and its rank among the class's learned places
(1 = most probable), executed, the physical checks, and the reason when not tidied. Totals; the goal is
at least 27 of 29 classes tidied, in at least 90 % of them into one of the class's two most probable
places, and at least 95 % success under injected failures.
"""
from __future__ import annotations

import argparse
import json
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import yaml  # noqa: E402

from sim.household import NoRoom  # noqa: E402
from sim.world import SCENES, load_home  # noqa: E402

#: Surfaces an object is left on, tried in this order (from an offset per class) until one is not among
#: the class's habits: open surfaces a person leaves things on.
SURFACES = ("sofa_seat", "coffee_table_top", "desk_top", "dining_table_top", "counter_top", "tv_stand_top",
            "entrance_shelf_top")
#: The multi-object episodes: five objects of different shapes each.
MULTI = ([("cup_1", "sofa_seat"), ("book_1", "counter_top"), ("remote_1", "dining_table_top"),
          ("banana_1", "sofa_seat"), ("bowl_1", "desk_top")],
         [("wine_glass_1", "desk_top"), ("scissors_1", "sofa_seat"), ("apple_1", "coffee_table_top"),
          ("mouse_1", "dining_table_top"), ("teddy_bear_1", "counter_top")],
         [("bottle_1", "coffee_table_top"), ("knife_1", "sofa_seat"), ("donut_1", "desk_top"),
          ("clock_1", "dining_table_top"), ("sports_ball_1", "counter_top")])
GOAL_CLASSES, GOAL_TOP2, GOAL_RECOVERY = 27, 0.9, 0.95
#: The shapes a random multi-object episode takes one class of each of (by the grasp the geometry calls for).
SHAPES = ("upright cylinder", "ball", "long and flat", "box", "wide")


def shape_of(kind) -> str:
    """Which of ``SHAPES`` an object kind is, by the grasp its geometry calls for."""
    from reasoner.execution import grasps

    grasp = grasps.choose_grasp(kind.shape, kind.size, 0.0).kind.value
    if grasp == "wide":
        return "wide"
    if kind.shape == "sphere":
        return "ball"
    if grasp == "side":
        return "upright cylinder" if kind.shape == "cylinder" else "box"
    flat_and_long = kind.size[0] >= 3 * kind.size[1] and kind.size[2] <= 0.05
    return "long and flat" if flat_and_long else "box"


def random_episodes(n: int, seed: int) -> list[list[tuple[str, list[str]]]]:
    """``n`` multi-object episodes drawn at random (seeded): a class of each of ``SHAPES`` (its first
    instance, a class too long for the tray left out), each with the surfaces its class is never kept on
    in a random order (the next is taken when one is full)."""
    home = load_home()
    kept = habit_regions()
    by_shape: dict[str, list] = {}
    for kind in sorted({o.kind for o in home.objects if o.kind.portable}, key=lambda k: k.name):
        if max(kind.size) > 0.5:  # the umbrella: known not portable for this robot, never attempted
            continue
        by_shape.setdefault(shape_of(kind), []).append(kind)
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        episode = []
        for shape in SHAPES:
            kind = rng.choice(by_shape[shape])
            obj = next(o for o in home.objects if o.kind.name == kind.name)
            surfaces = [x for x in SURFACES if x not in kept.get(kind.coco, set())]
            rng.shuffle(surfaces)
            episode.append((obj.id, surfaces))
        out.append(episode)
    return out


def habit_regions() -> dict[str, set[str]]:
    """COCO label -> every region any rule of its habits puts it in."""
    habits = yaml.safe_load((SCENES / "habits.yaml").read_text())["classes"]
    return {cls: {r for rule in rules for r in rule["regions"]} for cls, rules in habits.items()}


def cases(classes: list[str] | None = None) -> list[tuple[str, str, list[str]]]:
    """(kind, object id, surfaces) per class: its first instance, and the surfaces its class is never kept
    on, in the order to try them (from an offset per class; the next is taken when one is full)."""
    home = load_home()
    kept = habit_regions()
    out = []
    for i, kind in enumerate(sorted({o.kind.name for o in home.objects})):
        if classes and kind not in classes:
            continue
        obj = next(o for o in home.objects if o.kind.name == kind)
        usual = kept.get(obj.kind.coco, set())
        order = [SURFACES[(i + k) % len(SURFACES)] for k in range(len(SURFACES))]
        out.append((kind, obj.id, [s for s in order if s not in usual]))
    return out


def base_store(work: Path, days: int, seed: int) -> Path:
    """The store of the first ``days - 1`` days, with the ontology and the semantic map."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest
    from kb.store import open_store
    from reasoner.semantic.map import export_semantic_map
    from sim.record import record_days

    path = work / "base-store"
    summary = record_days(work / "base-logs", days=days, seed=seed, mode="fast")
    store = open_store(str(path))
    try:
        ensure_ontology(store)
        for f in summary.files[:-1]:
            ingest(store, f)
        export_semantic_map(store)
    finally:
        store.close()
    return path


def _place_ranks(store, cls_iri: str) -> list[str]:
    """The class's learned places as region ids, most probable first (a region once)."""
    from reasoner.placement.places import stored_places

    model = stored_places(store, cls_iri).get(cls_iri)
    ranked: list[str] = []
    for p in model.places if model else ():
        rid = _region_id(p.region)
        if rid and rid not in ranked:
            ranked.append(rid)
    return ranked


def _region_id(iri: str | None) -> str | None:
    if not iri:
        return None
    tail = iri.rsplit("/", 1)[-1]
    if "/spot/" in iri:
        return tail.rsplit("-", 1)[0]
    return tail if "/region/" in iri else None


def tidy_case(work: Path, base: Path, misplacements: list[tuple[str, str]], days: int, seed: int, *,
              execute: bool = True, **executor_options) -> dict:
    """One case through the whole KB path; a result row per object left out."""
    from kb.ingest import ingest
    from kb.store import open_store
    from reasoner.demo import execute as run_in_physics
    from reasoner.demo import plan_tidy
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.misplaced import misplaced
    from reasoner.planning.task_builder import name_items
    from sim.record import record_days

    name = "+".join(o for o, _ in misplacements)
    case = work / name
    t0 = time.perf_counter()
    summary = record_days(case / "logs", days=days, seed=seed, mode="fast", final_misplacements=misplacements)
    truth = json.loads(Path(summary.truth).read_text())
    shutil.copytree(base, case / "store")
    store = open_store(str(case / "store"))
    rows = {o: {"object": o, "surface": s, "flagged": False, "p": None, "planned": False, "goal": None,
                "rank": None, "executed": False, "checks": "", "reason": ""} for o, s in misplacements}
    result: dict = {"rows": rows, "seconds": 0.0, "plan": None}
    try:
        ingest(store, summary.files[-1])
        learn_placements(store, seed=seed)
        found = misplaced(store)
        names = name_items(found, truth)
        for n, m in zip(names, found):
            if n in rows:
                rows[n]["flagged"], rows[n]["p"] = True, round(m.probability, 4)
                rows[n]["cls"] = m.cls
        wanted = [o for o in rows if rows[o]["flagged"]]
        for o in rows:
            if not rows[o]["flagged"]:
                rows[o]["reason"] = "not flagged as misplaced"
        if not wanted:
            return result
        try:
            run = plan_tidy(store, case / "plan", objects=wanted, truth=truth, name=name.replace("+", "-"))
        except Exception as err:  # noqa: BLE001 - a benchmark row, not a crash
            for o in wanted:
                rows[o]["reason"] = f"task: {err}"
            return result
        planned_at = {a.args[1]: a.args[2] for a in run.output.result.actions if a.name == "place"}
        skipped = " ".join(run.built.skipped)
        for o in wanted:
            rows[o]["planned"] = o in planned_at
            if not run.solved:
                rows[o]["reason"] = f"no plan: {run.output.result.explanation or run.output.result.status.value}"
            elif o not in planned_at:
                rows[o]["reason"] = f"not in the plan {skipped}".strip()
            else:
                rows[o]["goal"] = planned_at[o]
                ranks = _place_ranks(store, rows[o]["cls"])
                rows[o]["rank"] = ranks.index(planned_at[o]) + 1 if planned_at[o] in ranks else None
        result["plan"] = run
        result["truth"] = truth
        if run.solved and execute:
            try:
                ex = run_in_physics(run, truth, case / "plan", **executor_options)
            except Exception as err:  # noqa: BLE001 - a benchmark row, not a crash
                for o in wanted:
                    rows[o]["reason"] = f"execution: {type(err).__name__}: {err}"[:300]
                return result
            result["execution"] = ex
            own = _last_failures(ex.action_log) if len(rows) > 1 else {}
            for o in wanted:
                if not rows[o]["planned"]:
                    continue
                mine = {k: v for k, v in ex.checks.items() if k.startswith(o + " ")}
                rows[o]["executed"] = True
                rows[o]["checks"] = "ok" if mine and all(mine.values()) else ", ".join(k for k, v in mine.items() if not v)
                doors = {k: v for k, v in ex.checks.items() if not any(k.startswith(i + " ") for i in rows)}
                # Judged from the physics state: this object at rest in its goal, every door shut again
                # (in a multi-object run, another object given up on does not undo this one).
                rows[o]["tidied"] = bool(mine) and all(mine.values()) and all(doors.values())
                if not rows[o]["tidied"]:
                    rows[o]["reason"] = own.get(o) or ex.reason or rows[o]["checks"] or ex.terminal
        return result
    finally:
        store.close()
        result["seconds"] = round(time.perf_counter() - t0, 1)


def _last_failures(action_log: Path | None) -> dict[str, str]:
    """Object id -> its last failed action in the robot's action log ("pick: vase_1 not on the tray ..."),
    so a multi-object row says what went wrong with that object, not with the last one tried."""
    from mcap_ros2.reader import read_ros2_messages

    out: dict[str, str] = {}
    if action_log is None or not Path(action_log).exists():
        return out
    for m in read_ros2_messages(str(action_log), topics=["/tidy/actions"]):
        d = json.loads(m.ros_msg.data)
        if d.get("event") == "action_end" and d.get("outcome") != "succeeded" and len(d.get("args", ())) > 1:
            out[d["args"][1]] = f"{d['action']}: {d.get('note') or d['outcome']}"
    return out


def failure_episodes(plans: list[tuple[str, object, dict, Path]], episodes: int, seed: int) -> dict:
    """Execute the classes' KB-built plans again with failures injected: missed grasps and stuck doors
    (rate 0.3 each, seeded), and on every fourth episode the goal region found full."""
    from reasoner.demo import execute as run_in_physics

    rng = random.Random(seed)
    results = []
    for i in range(episodes):
        name, run, truth, out = plans[i % len(plans)]
        goal = next((a.args[2] for a in run.output.result.actions if a.name == "place"), None)  # type: ignore[attr-defined]
        occupy = [goal] if goal and i % 4 == 3 else []
        ex = run_in_physics(run, truth, out / f"failure{i:03d}", occupy=occupy, grasp_failure_rate=0.3,
                            door_stuck_rate=0.3, seed=rng.randrange(1 << 30))
        results.append({"episode": i, "case": name, "succeeded": ex.succeeded, "injected": ex.injected
                        + (["target full"] if occupy else []), "reason": "" if ex.succeeded else ex.reason})
    ok = sum(r["succeeded"] for r in results)
    return {"episodes": episodes, "succeeded": ok, "rate": ok / episodes if episodes else 0.0,
            "injected": sum(len(r["injected"]) for r in results), "failures": [r for r in results if not r["succeeded"]],
            "classes": len({r["case"] for r in results})}


def _random_case(work: Path, base: Path, episode: list[tuple[str, list[str]]], days: int, seed: int, progress):
    """One random episode through the KB path: each object on the first of its surfaces with room for it
    (the surfaces tried in turn together, as `run` does for one class); None when no combination fits."""
    for attempt in range(max(len(s) for _, s in episode)):
        chosen = [(o, s[min(attempt, len(s) - 1)]) for o, s in episode]
        try:
            return tidy_case(work, base, chosen, days, seed)
        except NoRoom as err:  # a surface had no free spot for one of them: the next surfaces
            progress(f"random: {err}")
            shutil.rmtree(work / "+".join(o for o, _ in chosen), ignore_errors=True)
    return None


def _episode_row(case: dict, with_surface: bool) -> dict:
    """A multi-object episode's result row: its objects (with the surface each was left on), those
    tidied, the time and each other object's reason."""
    rows = case["rows"]
    return {"objects": [f"{o}={row['surface']}" if with_surface else o for o, row in rows.items()],
            "tidied": [o for o, row in rows.items() if row.get("tidied")], "seconds": case["seconds"],
            "reasons": {o: row["reason"] for o, row in rows.items() if row["reason"]}}


def _episode_line(kind: str, row: dict) -> str:
    return f"{kind} {' '.join(row['objects'])}: {len(row['tidied'])}/{len(row['objects'])} tidied ({row['seconds']} s)"


def _episode_table(title: str, rows: list[dict]) -> list[str]:
    lines = [f"| {title} | tidied | seconds | reasons |", "| --- | --- | --- | --- |"]
    for m in rows:
        lines.append(f"| {', '.join(m['objects'])} | {len(m['tidied'])}/{len(m['objects'])} | {m['seconds']} | "
                     f"{'; '.join(f'{k}: {v}' for k, v in m['reasons'].items())[:200]} |")
    return lines


def run(days: int = 41, seed: int = 0, classes: list[str] | None = None, failure_count: int = 100,
        multi: int = len(MULTI), work: Path | None = None, progress=print, random_multi: int = 0) -> dict:
    own = work is None
    work = Path(tempfile.mkdtemp(prefix="tidy-all-")) if work is None else work
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        base = base_store(work, days, seed)
        rows, plans = [], []
        for kind, obj, surfaces in cases(classes):
            for surface in surfaces:
                try:
                    r = tidy_case(work, base, [(obj, surface)], days, seed)
                    break
                except NoRoom as err:  # the household found no free spot there: the next surface
                    progress(f"{kind}: {err}")
                    shutil.rmtree(work / obj, ignore_errors=True)
            row = {"class": kind, **r["rows"][obj], "seconds": r["seconds"]}
            rows.append(row)
            if r["plan"] is not None and r["plan"].solved:
                plans.append((obj, r["plan"], r["truth"], work / obj / "plan"))
            progress(f"{kind:15s} {row['surface']:20s} tidied={row.get('tidied', False)} goal={row['goal']} "
                     f"rank={row['rank']} {row['reason']} ({row['seconds']} s)")
        multi_rows = []
        for episode in MULTI[:multi]:
            multi_rows.append(_episode_row(tidy_case(work, base, list(episode), days, seed), with_surface=False))
            progress(_episode_line("multi", multi_rows[-1]))
        random_rows = []
        for episode in random_episodes(random_multi, seed):
            r = _random_case(work, base, episode, days, seed, progress)
            if r is not None:
                random_rows.append(_episode_row(r, with_surface=True))
                progress(_episode_line("random", random_rows[-1]))
        failures = failure_episodes(plans, failure_count, seed) if plans and failure_count else None
        if failures:
            progress(f"failure injection: {failures['succeeded']}/{failures['episodes']}")
        return {"rows": rows, "multi": multi_rows, "random_multi": random_rows, "failures": failures,
                "seconds": round(time.perf_counter() - t0, 1),
                "days": days, "seed": seed}
    finally:
        if own:
            shutil.rmtree(work, ignore_errors=True)


def totals(result: dict) -> dict:
    rows = result["rows"]
    tidied = [r for r in rows if r.get("tidied")]
    top2 = [r for r in tidied if r["rank"] is not None and r["rank"] <= 2]
    return {"classes": len(rows), "flagged": sum(r["flagged"] for r in rows), "planned": sum(r["planned"] for r in rows),
            "tidied": len(tidied), "top2": len(top2), "top2_share": len(top2) / len(tidied) if tidied else 0.0}


def markdown(result: dict) -> str:
    t = totals(result)
    lines = [f"### Tidy the whole home ({result['days']} days, seed {result['seed']}, {result['seconds']} s)", "",
             "| class | object | left on | flagged (p) | planned | goal region | rank | executed | checks | tidied | reason |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in result["rows"]:
        flagged = f"yes ({r['p']:.3f})" if r["flagged"] else "no"
        lines.append(f"| {r['class']} | {r['object']} | {r['surface']} | {flagged} | {'yes' if r['planned'] else 'no'} | "
                     f"{r['goal'] or ''} | {r['rank'] or ''} | {'yes' if r['executed'] else 'no'} | {r['checks']} | "
                     f"{'yes' if r.get('tidied') else 'no'} | {r['reason'].replace('|', '/')[:160]} |")
    lines += ["", f"Totals: {t['tidied']} of {t['classes']} classes tidied end to end (goal {GOAL_CLASSES}); "
              f"flagged {t['flagged']}, planned {t['planned']}; goal region among the class's two most probable "
              f"places in {t['top2']} of {t['tidied']} ({100 * t['top2_share']:.0f} %, goal {100 * GOAL_TOP2:.0f} %)."]
    if result["multi"]:
        lines += ["", *_episode_table("multi-object episode", result["multi"])]
    if result.get("random_multi"):
        rm = result["random_multi"]
        objects = sum(len(m["objects"]) for m in rm)
        tidied = sum(len(m["tidied"]) for m in rm)
        lines += ["", f"Random multi-object episodes (a class of each shape: {', '.join(SHAPES)}; each on a surface "
                  f"its class is never kept on): all five tidied in {sum(len(m['tidied']) == len(m['objects']) for m in rm)} "
                  f"of {len(rm)}; {tidied} of {objects} objects tidied ({100 * tidied / objects:.0f} %).", "",
                  *_episode_table("random episode", rm)]
    f = result["failures"]
    if f:
        lines += ["", f"Failure injection (missed grasps and stuck doors at 0.3 each, every fourth episode the goal "
                  f"region full): {f['succeeded']}/{f['episodes']} tidied ({100 * f['rate']:.1f} %, goal "
                  f"{100 * GOAL_RECOVERY:.0f} %) over {f['classes']} classes, {f['injected']} failures injected."]
        for fail in f["failures"][:10]:
            lines.append(f"- episode {fail['episode']} ({fail['case']}, injected {', '.join(fail['injected']) or 'none'}): "
                         f"{fail['reason'][:160]}")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=41)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--classes", nargs="*", help="kind names (e.g. cup wine_glass); default all")
    parser.add_argument("--failure-episodes", type=int, default=100)
    parser.add_argument("--multi", type=int, default=len(MULTI), help="multi-object episodes (at most 3)")
    parser.add_argument("--random-multi", type=int, default=0, metavar="N",
                        help="also N multi-object episodes drawn at random (seeded by --seed): a class of each shape")
    parser.add_argument("--work", type=Path, help="keep the logs, stores and plans here")
    parser.add_argument("--json", type=Path, help="write the result as JSON")
    parser.add_argument("--markdown", type=Path, help="write the table as Markdown")
    parser.add_argument("--results", action="store_true",
                        help="also write the table as the tidy_all section of benchmarks/results/latest.md")
    args = parser.parse_args()
    result = run(args.days, args.seed, args.classes, args.failure_episodes, args.multi, args.work,
                 progress=lambda line: print(line, file=sys.stderr, flush=True), random_multi=args.random_multi)
    text = markdown(result)
    print(text)
    if args.markdown:
        args.markdown.write_text(text)
    if args.results:
        from benchmarks.common import write_section

        write_section("tidy_all", f"`benchmarks/tidy_all.py {' '.join(sys.argv[1:])}`\n\n{text}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1, default=str))
    t = totals(result)
    f = result["failures"]
    ok = t["tidied"] >= min(GOAL_CLASSES, t["classes"]) and t["top2_share"] >= GOAL_TOP2 and (
        f is None or f["rate"] >= GOAL_RECOVERY)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
