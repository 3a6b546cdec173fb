#!/usr/bin/env python3
"""Learning benchmark: the full placement sweep, fast engine beside the naive scikit-learn sweep.

On a synthetic memory shaped like the 41-day sim memory (29 classes, ~13.8k detections, k = 1..N,
4 covariance types) it times, in the same run:
  fast      the torch engine (batched EM over every candidate of every class, shared k-means init);
  sklearn   one GaussianMixture fit per candidate from the same shared init (the reference engine);
  default   optionally, one GaussianMixture per candidate with sklearn's own default k-means init;
  learn     optionally (--store), the demo's learn stage on a real store: samples, fit, regions, write.
It prints wall and CPU seconds, the ratio, and the share of classes where the engines pick the same
(k, covariance type) with BIC within 0.1%. The machine's load average is printed too: on a shared
2-core box the wall time of a multi-threaded run depends on it, CPU time much less.
``run()`` returns the same figures as a dict (for benchmarks/run.py); ``--json`` prints that dict.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

from reasoner.placement import fit_placements  # noqa: E402
from reasoner.placement.model import CandidateScore, candidate_grid, select_lowest_bic  # noqa: E402
from reasoner.placement.synthetic import make_memory  # noqa: E402


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def agreement(a: dict, b: dict) -> float:
    same = [(a[c].n_components, a[c].covariance_type) == (b[c].n_components, b[c].covariance_type)
            and abs(a[c].bic - b[c].bic) <= 1e-3 * abs(b[c].bic) for c in b]
    return float(np.mean(same))


def sklearn_default_sweep(samples: dict, max_components: int, seed: int) -> dict:
    """The textbook sweep: GaussianMixture with its own k-means init, one fit per candidate."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture
    out = {}
    for c, x in samples.items():
        scores = []
        for k, t in candidate_grid(len(np.unique(x, axis=0)), max_components):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gm = GaussianMixture(k, covariance_type=t, random_state=seed).fit(x)
            scores.append(CandidateScore(k, t, float(gm.bic(x)), 0.0, int(gm.n_iter_), bool(gm.converged_)))
        out[c] = select_lowest_bic(scores)
    return out


def learn_stage(store_location: str, repeat: int = 3, engine: str = "fast") -> dict:
    """The learn stage of the demo on a real store (``tidykb learn``: sample query, fit, region lookup,
    write of the facts): median wall seconds of ``repeat`` runs and the per-step split of the last."""
    from kb.store import open_store
    from reasoner.placement.facts import learn_placements

    store = open_store(store_location)
    try:
        runs = [timed(lambda: learn_placements(store, engine=engine)) for _ in range(repeat)]
    finally:
        store.close()
    summary = runs[-1][0]
    return {"learn_stage_s": statistics.median(r[1] for r in runs), "learn_stage_steps_s": summary.seconds,
            "learn_stage_classes": summary.classes, "learn_stage_detections": summary.samples}


def run(seed: int = 0, max_components: int = 8, threads: int = 1, repeat: int = 5, default_init: bool = False,
        log=print, store: str | None = None) -> dict:
    """The benchmark as data (for a harness): seconds, ratio, agreement; with ``store`` (a store holding
    ingested memory and the semantic map) also the learn stage on it. ``log`` gets the report lines
    (``None``: silent)."""
    say = log or (lambda *_: None)
    torch.set_num_threads(threads)  # for the sklearn side; the fast engine gets threads= below
    memory = make_memory(seed=seed)
    samples = {c: m.points for c, m in memory.items()}
    device = "cuda" if torch.cuda.is_available() else "cpu"
    say(f"memory: {len(samples)} classes, {sum(len(x) for x in samples.values())} detections; "
        f"N = {max_components}; device {device}, torch threads {torch.get_num_threads()}, "
        f"load average {os.getloadavg()[0]:.2f}")

    def fast():
        out = fit_placements(samples, engine="fast", max_components=max_components, seed=seed, threads=threads)
        if device == "cuda":
            torch.cuda.synchronize()
        return out

    _, cold_wall, _ = timed(fast)
    runs = [timed(fast) for _ in range(repeat)]
    fast_out = runs[0][0]
    deterministic = all(r[0][c].bic == fast_out[c].bic for r in runs for c in samples)
    fast_wall = statistics.median(r[1] for r in runs)
    fast_cpu = statistics.median(r[2] for r in runs)
    ref_out, sk_wall, sk_cpu = timed(lambda: fit_placements(samples, engine="sklearn",
                                                            max_components=max_components, seed=seed))
    n_cand = sum(len(m.candidates) for m in ref_out.values())
    agree = agreement(fast_out, ref_out)
    say(f"candidates fitted: {n_cand}")
    say(f"fast engine:    {fast_wall:7.3f} s wall (median of {repeat}; first run {cold_wall:.3f} s), "
        f"{fast_cpu:7.3f} s CPU")
    say(f"sklearn sweep:  {sk_wall:7.3f} s wall, {sk_cpu:7.3f} s CPU (shared init)")
    say(f"ratio:          {sk_wall / fast_wall:7.1f}x wall, {sk_cpu / fast_cpu:.1f}x CPU")
    say(f"agreement:      {agree:.3f} of classes (same k and type, BIC within 0.1%)")
    result = {"benchmark": "learning", "device": device, "classes": len(samples),
              "detections": int(sum(len(x) for x in samples.values())), "candidates": n_cand,
              "max_components": max_components, "threads": threads, "repeat": repeat,
              "fast_wall_s": fast_wall, "fast_cpu_s": fast_cpu, "fast_first_run_s": cold_wall,
              "sklearn_wall_s": sk_wall, "sklearn_cpu_s": sk_cpu, "ratio_wall": sk_wall / fast_wall,
              "ratio_cpu": sk_cpu / fast_cpu, "agreement": agree, "deterministic": deterministic,
              "target_fast_s": 1.0, "meets_target": fast_wall <= 1.0,
              "load_average": os.getloadavg()[0]}
    if default_init:
        default_out, d_wall, d_cpu = timed(lambda: sklearn_default_sweep(samples, max_components, seed))
        result.update({"sklearn_default_wall_s": d_wall, "sklearn_default_cpu_s": d_cpu,
                       "ratio_default_wall": d_wall / fast_wall,
                       "agreement_default": agreement(fast_out, default_out)})
        say(f"sklearn default-init sweep: {d_wall:.3f} s wall, {d_cpu:.3f} s CPU; ratio "
            f"{d_wall / fast_wall:.1f}x wall; agreement with fast {result['agreement_default']:.3f}")
    if store is not None:
        result.update(learn_stage(store))
        steps = ", ".join(f"{k} {v:.2f}" for k, v in result["learn_stage_steps_s"].items())
        say(f"learn stage:    {result['learn_stage_s']:7.3f} s on {store} ({result['learn_stage_classes']} classes, "
            f"{result['learn_stage_detections']} detections; {steps})")
    say(f"fast: {fast_wall:.3f} s")
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-components", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1,
                    help="torch CPU threads (default 1: on a 2-core box shared with other work, one "
                         "thread is faster than two contended ones)")
    ap.add_argument("--repeat", type=int, default=5, help="fast-engine runs; the median is reported")
    ap.add_argument("--default-init", action="store_true",
                    help="also time sklearn with its own k-means init and report agreement with it")
    ap.add_argument("--store", metavar="LOCATION",
                    help="also time the learn stage (tidykb learn) on this store (ingested memory + semantic map)")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object instead")
    args = ap.parse_args(argv)
    result = run(seed=args.seed, max_components=args.max_components, threads=args.threads, repeat=args.repeat,
                 default_init=args.default_init, log=None if args.json else print, store=args.store)
    if args.json:
        import json

        print(json.dumps(result, indent=1))
    assert result["deterministic"], "fast engine not deterministic"
    return 0


if __name__ == "__main__":
    sys.exit(main())
