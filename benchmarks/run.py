"""The benchmark harness: every stage, baseline and ours in the same run, as one table.

    .venv/bin/python benchmarks/run.py [--only STAGE ...] [--skip STAGE ...] [--quick]

Stages (in order): ingest, queries, learning, planning, sim, demo, recovery, server, scale (the 100x
memory, benchmarks/scale.py: ~6 GB of disk in a temp dir; ``--skip scale`` leaves it out). Each stage is a
module of benchmarks/ and its ``run()`` called here. Machines are shared and noisy, so each figure is either a ratio against a baseline measured in the same run or a median over repeated
runs shown with [min, max]. The table is printed and written, with the machine description and the
details of each stage, to ``benchmarks/results/latest.md`` (and ``latest.json``).

The data comes from the repo: the 41 fast-mode days are recorded by the sim (seed 0) into
benchmarks/data/fast41 on first use; the learning memory is ``reasoner.placement.synthetic``; the
planning tasks are ``reasoner.planning.examples``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

from benchmarks.common import DATA, ensure_logs, machine, machine_line, repeat  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


@dataclass
class Row:
    stage: str
    baseline: str = ""
    ours: str = ""
    ratio: str = ""
    note: str = ""


def _s(seconds: float) -> str:
    return f"{seconds:.2f} s" if seconds >= 0.1 else f"{seconds * 1e3:.1f} ms"


def _spread(median: float, lo: float, hi: float, fmt=_s) -> str:
    return f"{fmt(median)} [{fmt(lo)}, {fmt(hi)}]"


def _ms(ms: float) -> str:
    return f"{ms:.0f} ms" if ms >= 10 else f"{ms:.1f} ms"


# -- ingest -------------------------------------------------------------------------------------------------
def stage_ingest(ctx: dict) -> list[Row]:
    from benchmarks import ingest

    f = ingest.run(days=41, data=ctx["data"], repeat=ctx["repeat_ingest"])
    ctx["details"]["ingest"] = f
    runs = f.get("oxigraph_disk_runs_s") or [f["oxigraph_disk_s"]]
    note = (f"{f.get('detections', '?')} detections, {f.get('triples', '?')} triples; counts "
            f"{'equal' if f.get('counts_ok') else 'DIFFER'} in all stores; rdflib median of "
            f"{ctx['repeat_ingest']}")
    rows = [Row("ingest 41 days: embedded Oxigraph (disk) vs rdflib Dataset", _s(f["rdflib_s"]),
                _spread(f["oxigraph_disk_s"], min(runs), max(runs)), f"{f['rdflib_s'] / f['oxigraph_disk_s']:.1f}x",
                note)]
    if f.get("oxigraph_memory_s"):
        rows.append(Row("ingest 41 days: Oxigraph in memory vs rdflib", _s(f["rdflib_s"]), _s(f["oxigraph_memory_s"]),
                        f"{f['rdflib_s'] / f['oxigraph_memory_s']:.1f}x"))
    return rows


# -- memory queries -----------------------------------------------------------------------------------------
def stage_queries(ctx: dict) -> list[Row]:
    from benchmarks import memory_queries as mq

    ctx["store41"] = Path(ctx["tmp"]) / "store41"  # kept for the server stage
    mq.build_41(ctx["store41"], ctx["data"]).close()
    f = mq.run(ctx["store41"], ctx["repeat_queries"], rdflib_budget_s=ctx["rdflib_query_budget_s"])
    ctx["details"]["queries"] = f
    ours, base, triples = f["ours"], f["rdflib"], f["triples"]
    ctx["queries41"] = ours
    rows = []
    for o, b in zip(ours, base):
        same = b.get("rows") == o["rows"]
        rows.append(Row(f"query: {o['label']}", "-" if b.get("ms") is None else _ms(b["ms"]),
                        _spread(o["median_ms"], o["min_ms"], o["max_ms"], _ms),
                        "-" if b.get("ms") is None else f"{b['ms'] / o['median_ms']:.0f}x",
                        f"{o['rows']} rows" + ("" if same or b.get("rows") is None else f" (rdflib {b['rows']}!)")))
    rows[0].note += f"; 41-day store, {triples} triples; rdflib: same bound text, 1 run"
    return rows


# -- learning -------------------------------------------------------------------------------------------------
def stage_learning(ctx: dict) -> list[Row]:
    from benchmarks import learning

    f = learning.run(repeat=ctx["repeat_learning"], log=None)
    ctx["details"]["learning"] = f
    fast, sk, agree = f["fast_wall_s"], f["sklearn_wall_s"], f["agreement"]
    runs = f.get("fast_runs_s")
    ours = _spread(fast, min(runs), max(runs)) if runs else f"{_s(fast)} (median of {ctx['repeat_learning']})"
    return [Row("learning: placement sweep, fast engine vs naive scikit-learn", _s(sk), ours, f"{sk / fast:.1f}x",
                f"agreement {agree:.3f} of classes (same k, covariance, BIC within 0.1%); "
                f"{f.get('classes', '?')} classes, {f.get('detections', '?')} detections; sklearn 1 run")]


# -- planning -------------------------------------------------------------------------------------------------
def stage_planning(ctx: dict) -> list[Row]:
    from reasoner.planning import examples, solve

    work = Path(ctx["tmp"]) / "plan"
    budget = ctx["plan_budget_s"]

    def plan(task, engine, tag):
        out = solve.plan_task(task, work / tag, engine=engine, optimal_budget_s=budget, satisficing_budget_s=budget)
        return out.result

    bottle = examples.bottle_task()
    timing, r = repeat(lambda: plan(bottle, solve.OPTIMAL, f"b{time.perf_counter_ns()}"), ctx["repeat_plan"])
    details = {"bottle_optimal": {"cost": r.cost, "status": r.status.value, "wall": timing.as_dict()}}
    rows = [Row("planning: bottle into the fridge, optimal (A* + LM-cut)", "",
                _spread(timing.median, timing.min, timing.max),
                "", f"cost {r.cost}, {r.status.value}; {len(r.actions)} actions")]
    for n in ctx["plan_sizes"]:
        task = examples.multi_task(n)
        t_sat, sat = repeat(lambda: plan(task, solve.SATISFICING, f"s{n}{time.perf_counter_ns()}"), ctx["repeat_plan"])
        t0 = time.perf_counter()
        opt = plan(task, solve.OPTIMAL, f"o{n}")
        t_opt = time.perf_counter() - t0
        details[f"multi_{n}"] = {"satisficing": {"cost": sat.cost, "status": sat.status.value, "wall": t_sat.as_dict()},
                                 "optimal": {"cost": opt.cost, "status": opt.status.value, "wall_s": t_opt}}
        if opt.solved and sat.solved:
            ratio, base = f"{sat.cost / opt.cost:.3f} (cost)", f"cost {opt.cost} in {_s(t_opt)}"
        else:
            ratio, base = "-", f"{opt.status.value} after {_s(t_opt)}"
        rows.append(Row(f"planning: {n} misplaced objects, LAMA (satisficing) vs optimal", base,
                        f"cost {sat.cost} in {_spread(t_sat.median, t_sat.min, t_sat.max)}", ratio,
                        f"optimal budget {budget:.0f} s"))
    ctx["details"]["planning"] = details
    return rows


# -- sim ------------------------------------------------------------------------------------------------------
def stage_sim(ctx: dict) -> list[Row]:
    from sim.record import record_days

    days = ctx["sim_days"]
    fast_rates, frames = [], []
    for _ in range(ctx["repeat_sim"]):
        with tempfile.TemporaryDirectory(prefix="tidykb-sim-") as tmp:
            t0 = time.perf_counter()
            s = record_days(Path(tmp) / "fast", days=days, seed=0, mode="fast")
            fast_rates.append(days / (time.perf_counter() - t0))
    for _ in range(ctx["repeat_render"]):
        with tempfile.TemporaryDirectory(prefix="tidykb-sim-") as tmp:
            t0 = time.perf_counter()
            r = record_days(Path(tmp) / "render", days=1, seed=0, mode="render", patrols_per_day=1)
            frames.append((r.views, time.perf_counter() - t0))
    fps = [v / t for v, t in frames]
    import statistics
    ctx["details"]["sim"] = {"fast_days_per_s": fast_rates, "days_per_run": days, "render_frames_seconds": frames}
    return [Row(f"sim: fast mode, days simulated per second ({days} days a run, {len(fast_rates)} runs, seed 0)", "",
                _spread(statistics.median(fast_rates), min(fast_rates), max(fast_rates), lambda v: f"{v:.2f}/s"), "",
                f"target 41 days <= 20 s, i.e. >= 2.05 days/s; {s.detections} detections in the last run"),
            Row("sim: render mode, frames per second (one patrol: RGB + depth + segmentation, JPEG)", "",
                _spread(statistics.median(fps), min(fps), max(fps), lambda v: f"{v:.2f} fps"), "",
                f"{frames[-1][0]} frames a patrol; MUJOCO_GL={os.environ.get('MUJOCO_GL')}")]


# -- demo -----------------------------------------------------------------------------------------------------
def stage_demo(ctx: dict) -> list[Row]:
    from reasoner.demo import run_demo

    from kb.store import open_store

    out = Path(tempfile.mkdtemp(prefix="tidykb-demo-"))
    t0 = time.perf_counter()
    store = open_store(str(out / "store"))  # what run_demo opens itself; here, so that it is closed after
    try:
        report = run_demo(out, days=41, seed=0, store=store)
        total = time.perf_counter() - t0
    finally:
        store.close()
        shutil.rmtree(out, ignore_errors=True)
    execution = report.execution
    outcome = ("executed: " + ("succeeded" if execution.succeeded else f"failed ({execution.reason})")
               if execution is not None else "not executed")
    plan = report.plan
    cost = getattr(getattr(plan, "output", None), "result", None)
    ctx["details"]["demo"] = {"stages": report.stages, "total_s": total, "lines": report.lines,
                              "misplaced": report.misplaced, "outcome": outcome}
    rows = [Row("demo: whole pipeline, 41 days (tidykb demo)", "", _s(total), "",
                f"plan {'solved' if plan is not None and plan.solved else 'not solved'}"
                f"{f' (cost {cost.cost})' if cost is not None and cost.solved else ''}; {outcome}")]
    for name, seconds in report.stages:
        rows.append(Row(f"demo stage: {name}", "", _s(seconds), "", ""))
    return rows


# -- tidy recovery --------------------------------------------------------------------------------------------
def stage_recovery(ctx: dict) -> list[Row]:
    from benchmarks import tidy_recovery

    f = tidy_recovery.run(episodes=ctx["recovery_episodes"], seed=0)
    ctx["details"]["recovery"] = f
    return [Row(f"tidy recovery: success rate under injected failures ({f['episodes']} episodes, seed 0)", "",
                f"{f['succeeded']}/{f['episodes']} ({f['rate']:.2f})", "",
                f"goal {f.get('goal_rate', 0.95):.2f}; {f.get('injected', '?')} failures injected (grasp "
                f"{f.get('grasp_failure_rate', '?')}, door {f.get('door_stuck_rate', '?')}); "
                f"{f.get('seconds', '?')} s")]


# -- server ---------------------------------------------------------------------------------------------------
def stage_server(ctx: dict) -> list[Row]:
    from benchmarks import server

    store41 = ctx.get("store41")
    f = server.run(store41, ctx["data"], repeat_n=ctx["repeat_queries"], embedded=ctx.get("queries41"))
    ctx["details"]["server"] = f
    rows = []
    for name, s in f["servers"].items():
        if s.get("error"):
            rows.append(Row(f"server: {name}", "", "", "", f"not run: {s['error']}"))
            continue
        rows.append(Row(f"server: {name}, load the 41-day KB through the remote backend", "", _s(s["load_s"]), "",
                        f"{s['triples']} triples; {s.get('load_note', '')}".strip("; ")))
        emb = {q["label"]: q for q in f["embedded"]}
        for q in s["queries"]:
            e = emb.get(q["label"])
            if q.get("error"):
                rows.append(Row(f"server {name} query: {q['label']}", _ms(e["median_ms"]) if e else "", "fails", "",
                                q["error"][:120]))
                continue
            rows.append(Row(f"server {name} query: {q['label']}", _ms(e["median_ms"]) if e else "",
                            _spread(q["median_ms"], q["min_ms"], q["max_ms"], _ms),
                            f"{e['median_ms'] / q['median_ms']:.2f}x" if e else "",
                            f"{q['rows']} rows, " + ("same values as embedded" if q.get("same_rows_as_embedded")
                                                     else "VALUES DIFFER from embedded")))
        failed = {op: why for op, why in s.get("operations", {}).items() if why != "ok"}
        rows.append(Row(f"server {name}: Store operations (replace, add, quads, dump, load, ASK, CONSTRUCT, drop)",
                        "", "all ok" if not failed else f"{len(failed)} fail", "",
                        "; ".join(f"{op}: {why}" for op, why in failed.items())[:200]))
    rows[0].note = (rows[0].note + "; query baseline: the embedded store, same run; ratio = embedded / server"
                    ).strip("; ")
    return rows


# -- scale ----------------------------------------------------------------------------------------------------
def stage_scale(ctx: dict) -> list[Row]:
    from benchmarks import scale

    f = scale.run(ctx["scale_replicas"], ctx["data"], repeat=ctx["repeat_scale"],
                  query_timeout_s=ctx["scale_query_timeout_s"])
    ctx["details"]["scale"] = f
    n = f["detections"]
    rows = [Row(f"scale {f['replicas']}x: load {n} detections, {f['triples']} triples into the embedded store", "",
                _s(f["load_seconds"]), "",
                f"{f['triples_per_second']:.0f} triples/s, {f['detections_per_second']:.0f} detections/s; "
                f"disk {f['disk_bytes_per_detection']:.0f} B/detection ({f['disk_bytes'] / 2**30:.2f} GiB); "
                f"memory {f['query_rss_bytes_per_detection']:.0f} B/detection (RSS of a fresh process after the "
                f"queries)")]
    # The whole-memory questions against the 41-day ones: the last six weeks are the whole 41 days there.
    base = {q["label"].replace(", last 6 weeks", ", whole memory"): q for q in ctx.get("queries41") or []}
    base.update({q["label"]: q for q in ctx.get("queries41") or []})
    for q in f["queries"]:
        b = base.get(q["label"])
        if q.get("error"):
            rows.append(Row(f"scale query: {q['label']}", _ms(b["median_ms"]) if b else "", "timeout", "", q["error"]))
            continue
        whole = q["label"].endswith(", whole memory")
        target = ("whole memory: 100x the 41-day answer, no time target" if whole else
                  f"target < 100 ms: {'met' if q['median_ms'] < 100 else 'NOT met'}")
        rows.append(Row(f"scale query: {q['label']}", _ms(b["median_ms"]) if b else "",
                        _spread(q["median_ms"], q["min_ms"], q["max_ms"], _ms),
                        f"{q['median_ms'] / b['median_ms']:.1f}x slower" if b else "",
                        f"{q['rows']} rows; {target}"))
    rows[1].note += "; baseline: the same query on the 41-day store"
    return rows


STAGES = {"ingest": stage_ingest, "queries": stage_queries, "learning": stage_learning, "planning": stage_planning,
          "sim": stage_sim, "demo": stage_demo, "recovery": stage_recovery, "server": stage_server,
          "scale": stage_scale}


def table(rows: list[Row]) -> str:
    head = ["stage", "baseline", "ours", "ratio", "note"]
    cells = [head] + [[r.stage, r.baseline, r.ours, r.ratio, r.note] for r in rows]
    lines = ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in cells]
    lines.insert(1, "| " + " | ".join("---" for _ in head) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale-replicas", type=int, default=100)
    ap.add_argument("--only", nargs="+", choices=list(STAGES), help="run only these stages")
    ap.add_argument("--skip", nargs="+", choices=list(STAGES), default=[], help="leave these stages out")
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run, not for the README)")
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)

    stages = args.only or list(STAGES)
    stages = [s for s in stages if s not in args.skip]
    quick = args.quick
    started = time.perf_counter()
    info = machine()
    print(f"machine: {machine_line(info)}", file=sys.stderr)
    data = ensure_logs(args.data)
    tmp = tempfile.TemporaryDirectory(prefix="tidykb-bench-")
    ctx = {"data": data, "tmp": tmp.name, "details": {}, "repeat_ingest": 2 if quick else 3,
           "repeat_queries": 3 if quick else 5, "rdflib_query_budget_s": 60 if quick else 180,
           "repeat_learning": 2 if quick else 3, "repeat_plan": 2 if quick else 3, "plan_budget_s": 20 if quick else 60,
           "plan_sizes": [8, 10], "sim_days": 7 if quick else 14, "repeat_sim": 2 if quick else 3,
           "repeat_render": 1 if quick else 2, "recovery_episodes": 2 if quick else 5,
           "scale_replicas": args.scale_replicas, "repeat_scale": 3, "scale_query_timeout_s": 60}
    rows: list[Row] = []
    seconds: dict[str, float] = {}
    for name in stages:
        t0 = time.perf_counter()
        print(f"[{time.perf_counter() - started:6.0f} s] {name} ...", file=sys.stderr, flush=True)
        try:
            rows += STAGES[name](ctx)
        except Exception as err:  # noqa: BLE001 - one broken stage must not hide the others
            traceback.print_exc()
            first = str(err).splitlines()[0][:160] if str(err) else ""
            rows.append(Row(name, "", "error", "", f"{type(err).__name__}: {first}"))
        seconds[name] = time.perf_counter() - t0
    total = time.perf_counter() - started
    tmp.cleanup()

    text = table(rows)
    print(text)
    per_stage = ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items())
    print(f"\nharness wall time: {total / 60:.1f} min ({per_stage})")
    args.out.mkdir(parents=True, exist_ok=True)
    md = [f"# tidykb benchmarks ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})", "",
          f"Machine: {machine_line(info)}.", "",
          "Every figure is measured in this run: a ratio against the baseline next to it, or a median with "
          "[min, max] over repeated runs. `.venv/bin/python benchmarks/run.py"
          + "".join(f" --skip {s}" for s in args.skip) + "` produced this file.", "", text, "",
          f"Harness wall time: {total / 60:.1f} min (" + ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items()) + ").",
          "", "## Details", "", "```json", json.dumps(ctx["details"], indent=1, default=str), "```", ""]
    name = "latest.md" if not args.only else "latest-partial.md"
    (args.out / name).write_text("\n".join(md), encoding="utf-8")
    (args.out / name.replace(".md", ".json")).write_text(json.dumps(
        {"machine": info, "rows": [asdict(r) for r in rows], "seconds": seconds, "total_s": total,
         "details": ctx["details"]}, indent=1, default=str), encoding="utf-8")
    print(f"written: {args.out / name}", file=sys.stderr)
    return 0 if all(r.ours != "error" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
