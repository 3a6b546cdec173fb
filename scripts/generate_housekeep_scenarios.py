#!/usr/bin/env python3
"""Generate TidyBot-style scenarios with known answers from the Housekeep judgements, for cross-validation.

Output: ``benchmarks/scenarios/housekeep.yml`` (a provenance header, then the scenarios in the
format of the TidyBot development split, each with a ``fold``).

A scenario is a home of 2 to 4 receptacles, each a (room, receptacle) pair of Housekeep named
"<room> <receptacle>" ("kitchen fridge", "bathroom top cabinet"). An object belongs to a receptacle of the
home when at least ``STRONG`` of the 10 annotators judged it correct there (the authors' threshold) and at
most ``WEAK`` judged it correct on each other receptacle of the home: the answer is known because clearly
more humans put it there than anywhere else in that home. Each receptacle gets ``SEEN`` objects as this
home's examples and up to ``UNSEEN`` as the questions.

Why not within one room, by the rankings: Housekeep's annotators judge most objects correct on the storage
of any room (shelves, cabinets), so within a room the best-ranked receptacle is rarely agreed on (about
one pair of receptacles in 500 has enough objects that 5 of 10 annotators rank best there and at most 2
elsewhere). The "correct" votes across rooms are what Housekeep's own evaluation counts (>= 6 of 10).
These homes are noisy (a crayon in the bathroom's bottom cabinet): the figure is for comparing designs,
not a score to reach.

Cross-validation: the 269 objects are dealt into ``FOLDS`` folds (seeded shuffle); a fold's scenarios
use only its objects, and the benchmark hides a fold's objects from the commonsense priors while it
answers that fold's scenarios (reasoner.lexicon.held_out), so no answer is looked up. Rooms with fewer
than ``MIN_RECEPTACLES`` receptacles are left out: tiny rooms (closet, garage) get "correct" votes for
almost anything.

Usage: scripts/generate_housekeep_scenarios.py [--shared ../shared] [--out FILE] [--seed 0]
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import random
import sys
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
VERSION = "1.0.0"
FOLDS = 5
STRONG = 6  # annotators (of 10) who call the answer correct
WEAK = 3  # at most this many call any other receptacle of the home correct
SEEN, UNSEEN = 2, 2
MIN_RECEPTACLES = 5
PER_FOLD = 40  # scenarios per fold
MAX_TRIES = 20000


def load_votes(path: Path) -> tuple[dict[tuple[str, str], dict[str, int]], dict[str, list[str]]]:
    """({(room, receptacle): {object: n_correct}}, {room: receptacles})."""
    votes: dict[tuple[str, str], dict[str, int]] = defaultdict(dict)
    rooms: dict[str, set[str]] = defaultdict(set)
    with path.open(encoding="utf-8") as f:
        for row in csv.DictReader(f):
            votes[(row["room"], row["receptacle"])][row["object"]] = int(row["n_correct"])
            rooms[row["room"]].add(row["receptacle"])
    return votes, {r: sorted(v) for r, v in rooms.items()}


def folds_of(objects: list[str], seed: int) -> dict[str, int]:
    order = sorted(objects)
    random.Random(seed).shuffle(order)
    return {o: i % FOLDS for i, o in enumerate(order)}


def _name(room: str, receptacle: str) -> str:
    return f"{room} {receptacle}".replace("_", " ")


def generate(votes: dict[tuple[str, str], dict[str, int]], rooms: dict[str, list[str]], seed: int) -> list[dict]:
    places = sorted(p for p in votes if len(rooms[p[0]]) >= MIN_RECEPTACLES)
    objects = sorted({o for v in votes.values() for o in v})
    fold = folds_of(objects, seed)
    rng = random.Random(seed)
    scenarios: list[dict] = []
    made: set[tuple] = set()
    for f in range(FOLDS):
        mine = [o for o in objects if fold[o] == f]
        count, tries = 0, 0
        while count < PER_FOLD and tries < MAX_TRIES:
            tries += 1
            chosen = rng.sample(places, rng.choice((2, 3, 3, 4)))
            groups = []
            for p in chosen:
                fits = [o for o in mine if votes[p].get(o, 0) >= STRONG
                        and all(votes[q].get(o, 0) <= WEAK for q in chosen if q != p)]
                if len(fits) < SEEN + 1:
                    break
                groups.append(rng.sample(fits, min(len(fits), SEEN + UNSEEN)))
            else:
                key = tuple(sorted(o for g in groups for o in g)) + tuple(sorted(chosen))  # type: ignore[operator]
                if key in made:
                    continue
                made.add(key)
                names = [_name(*p) for p in chosen]
                seen = [[o.replace("_", " "), n] for g, n in zip(groups, names) for o in g[:SEEN]]
                unseen = [[o.replace("_", " "), n] for g, n in zip(groups, names) for o in g[SEEN:]]
                rng.shuffle(seen)
                rng.shuffle(unseen)
                scenarios.append({
                    "fold": f, "room": "+".join(sorted({p[0].replace("_", " ") for p in chosen})),
                    "receptacles": names, "seen_placements": seen, "unseen_objects": [o for o, _ in unseen],
                    "unseen_placements": unseen, "tags": ["housekeep"],
                    "annotator_notes": f"generated: >= {STRONG} of 10 annotators judge the answer correct, <= {WEAK} "
                                       "any other receptacle of the home"})
                count += 1
    return scenarios


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/scenarios/housekeep.yml")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    source = args.shared / "data/housekeep/housekeep_votes.csv"
    if not source.is_file():
        print(f"error: {source}: no such file", file=sys.stderr)
        return 2
    votes, rooms = load_votes(source)
    objects = sorted({o for v in votes.values() for o in v})
    scenarios = generate(votes, rooms, args.seed)
    header = {
        "generator": "scripts/generate_housekeep_scenarios.py", "generator_version": VERSION,
        "source": "Housekeep (Kant et al., ECCV 2022), MIT licence: data/housekeep/housekeep_votes.csv",
        "inputs_sha256": {"data/housekeep/housekeep_votes.csv": sha256(source)},
        "parameters": {"seed": args.seed, "folds": FOLDS, "strong": STRONG, "weak": WEAK, "seen": SEEN,
                       "unseen": UNSEEN, "min_receptacles": MIN_RECEPTACLES, "per_fold": PER_FOLD},
        "objects_by_fold": {f: sorted(o.replace("_", " ") for o, g in folds_of(objects, args.seed).items()
                                      if g == f) for f in range(FOLDS)},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", encoding="utf-8") as f:
        f.write("# GENERATED by scripts/generate_housekeep_scenarios.py: do not edit; rerun the script.\n")
        yaml.safe_dump({"provenance": header, "scenarios": scenarios}, f, sort_keys=False, width=120)
    by_fold = defaultdict(int)
    for s in scenarios:
        by_fold[s["fold"]] += 1
    print(f"{args.out}: {len(scenarios)} scenarios ({dict(by_fold)} by fold)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
