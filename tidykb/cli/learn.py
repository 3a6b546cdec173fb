"""``tidykb learn``: fit the probabilistic placement map (a Gaussian mixture per class) and store it as facts."""
from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone

from kb import bootstrap
from kb.errors import EXIT_FAILURE, EXIT_OK, UsageError
from tidykb.cli._common import note, store_from

HELP = "learn where each object class is kept (placement map) from episodic memory"


def parse_time(text: str) -> datetime:
    """An ISO date or date-time; no zone means UTC."""
    try:
        t = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an ISO date or date-time (e.g. 2026-02-01 or 2026-02-01T18:00:00Z)") from None
    return t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t


def register(subparsers: argparse._SubParsersAction) -> None:
    from reasoner.placement.facts import DEFAULT_K, MAX_COMPONENTS, MIN_WEIGHT

    parser = subparsers.add_parser(
        "learn", help=HELP,
        description="Fit one Gaussian mixture per object class to the map-frame positions of its detections "
                    "(1..N components and full/tied/diag/spherical covariances, lowest BIC wins) and replace "
                    "the placement graph with the models: per class a tidy:PlacementModel (type, components, "
                    "BIC, samples, time window, provenance) and per place a tidy:PlacementCluster (mean, "
                    "covariance, weight, probability, cost floor(k / p), region holding the mean).")
    parser.add_argument("--since", type=parse_time, metavar="T", help="only detections at or after T (ISO date/time)")
    parser.add_argument("--until", type=parse_time, metavar="T", help="only detections before T")
    parser.add_argument("--half-life", type=float, metavar="DAYS",
                        help="weight detections by 0.5 ** (age / DAYS), age from the newest one (fast engine)")
    parser.add_argument("--engine", choices=("fast", "sklearn"), default="fast",
                        help="fast: batched torch EM (GPU if present); sklearn: the reference (default fast)")
    parser.add_argument("--max-components", type=int, default=MAX_COMPONENTS, metavar="N",
                        help=f"at most N components per class (default {MAX_COMPONENTS})")
    parser.add_argument("-k", type=float, default=DEFAULT_K, help=f"cost scale: cost = floor(k / p) (default {DEFAULT_K})")
    parser.add_argument("--min-weight", type=float, default=MIN_WEIGHT, metavar="W",
                        help=f"components lighter than W are outliers, not places (default {MIN_WEIGHT})")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--format", choices=("table", "json"), default="table")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.places import stored_places

    if args.max_components < 1:
        raise UsageError("--max-components must be at least 1")
    with store_from(args) as store:
        bootstrap.ensure_ontology(store)
        summary = learn_placements(store, engine=args.engine, k=args.k, seed=args.seed, since=args.since,
                                   until=args.until, half_life=args.half_life, max_components=args.max_components,
                                   min_weight=args.min_weight)
        models = stored_places(store)
    if not summary.classes:  # nothing learned, nothing written: the models shown would be the old ones
        if summary.skipped:
            note(args, f"skipped (fewer than 2 detections): {', '.join(summary.skipped)}")
        print("tidykb: no detections in memory" + (" in that window" if args.since or args.until else "")
              + "; the placement models are unchanged", file=sys.stderr)
        return EXIT_FAILURE
    if args.format == "json":
        json.dump({"classes": summary.classes, "clusters": summary.clusters, "samples": summary.samples,
                   "dropped_clusters": summary.dropped_clusters, "skipped": list(summary.skipped),
                   "window": list(summary.window) if summary.window else None, "engine": summary.engine,
                   "half_life_days": summary.half_life, "seconds": summary.seconds,
                   "models": {c: {"model": m.model, "covariance_type": m.covariance_type,
                                  "components": m.n_components, "samples": m.sample_count,
                                  "places": [p.as_dict() for p in m.places]} for c, m in sorted(models.items())}},
                  sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(render(summary, models))
    if summary.skipped:
        note(args, f"skipped (fewer than 2 detections): {', '.join(summary.skipped)}")
    note(args, "took " + ", ".join(f"{k} {v:.2f} s" for k, v in summary.seconds.items()))
    return EXIT_OK


def render(summary, models) -> str:
    from reasoner.resolution import local_name

    lines = [f"{'class':<14} {'samples':>7} {'type':<9} {'k':>2} {'places':>6}  main place"]
    for cls, m in sorted(models.items(), key=lambda kv: local_name(kv[0])):
        top = m.places[0] if m.places else None
        where = f"{top.region_label or '-'} (p = {top.probability:.2f})" if top else "-"
        lines.append(f"{local_name(cls):<14} {m.sample_count:>7} {m.covariance_type:<9} {m.n_components:>2} "
                     f"{len(m.places):>6}  {where}")
    window = f", {summary.window[0]} .. {summary.window[1]}" if summary.window else ""
    weighting = f", half-life {summary.half_life:g} d" if summary.half_life else ""
    lines.append(f"learned {summary.classes} classes, {summary.clusters} places ({summary.dropped_clusters} "
                 f"outlier components left out) from {summary.samples} detections{window}; engine "
                 f"{summary.engine}{weighting}")
    return "\n".join(lines) + "\n"
