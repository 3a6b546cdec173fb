#!/usr/bin/env python3
"""Learning benchmark: the full placement sweep, fast engine beside the naive scikit-learn sweep.

On a synthetic memory shaped like the 41-day sim memory (29 classes, ~13.8k detections, k = 1..N,
4 covariance types) it times, in the same run:
  fast      the torch engine (batched EM over every candidate of every class, shared k-means init);
  sklearn   one GaussianMixture fit per candidate from the same shared init (the reference engine);
  default   optionally, one GaussianMixture per candidate with sklearn's own default k-means init.
It prints wall and CPU seconds, the ratio, and the share of classes where the engines pick the same
(k, covariance type) with BIC within 0.1%. The machine's load average is printed too: on a shared
2-core box the wall time of a multi-threaded run depends on it, CPU time much less.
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
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)  # for the sklearn side; the fast engine gets threads= below
    memory = make_memory(seed=args.seed)
    samples = {c: m.points for c, m in memory.items()}
    device = "cuda" if torch.cuda.is_available() else "cpu"
    print(f"memory: {len(samples)} classes, {sum(len(x) for x in samples.values())} detections; "
          f"N = {args.max_components}; device {device}, torch threads {torch.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.2f}")

    def fast():
        out = fit_placements(samples, engine="fast", max_components=args.max_components, seed=args.seed,
                             threads=args.threads)
        if device == "cuda":
            torch.cuda.synchronize()
        return out

    _, cold_wall, _ = timed(fast)
    runs = [timed(fast) for _ in range(args.repeat)]
    fast_out = runs[0][0]
    assert all(r[0][c].bic == fast_out[c].bic for r in runs for c in samples), "fast engine not deterministic"
    fast_wall = statistics.median(r[1] for r in runs)
    fast_cpu = statistics.median(r[2] for r in runs)
    ref_out, sk_wall, sk_cpu = timed(lambda: fit_placements(samples, engine="sklearn",
                                                            max_components=args.max_components, seed=args.seed))
    n_cand = sum(len(m.candidates) for m in ref_out.values())
    print(f"candidates fitted: {n_cand}")
    print(f"fast engine:    {fast_wall:7.3f} s wall (median of {args.repeat}; first run {cold_wall:.3f} s), "
          f"{fast_cpu:7.3f} s CPU")
    print(f"sklearn sweep:  {sk_wall:7.3f} s wall, {sk_cpu:7.3f} s CPU (shared init)")
    print(f"ratio:          {sk_wall / fast_wall:7.1f}x wall, {sk_cpu / fast_cpu:.1f}x CPU")
    print(f"agreement:      {agreement(fast_out, ref_out):.3f} of classes (same k and type, BIC within 0.1%)")
    if args.default_init:
        default_out, d_wall, d_cpu = timed(lambda: sklearn_default_sweep(samples, args.max_components, args.seed))
        print(f"sklearn default-init sweep: {d_wall:.3f} s wall, {d_cpu:.3f} s CPU; ratio "
              f"{d_wall / fast_wall:.1f}x wall; agreement with fast {agreement(fast_out, default_out):.3f}")
    print(f"fast: {fast_wall:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
