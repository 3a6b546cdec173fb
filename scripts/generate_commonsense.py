#!/usr/bin/env python3
"""Generate tidykb's commonsense defaults from the Housekeep human judgements.

Reads (only here, never at run time) ``../shared/data/housekeep/housekeep_votes.csv`` and
``../shared/data/coco80_crosswalk.csv`` and writes two project files:

- ``ontologies/commonsense.ttl``: ``tidy:CommonsensePlacement`` rows for every COCO class with a
  Housekeep match (30 classes, the 29 sim classes among them), room-level rows and one aggregate per
  (class, receptacle class), with PROV-O provenance in the graph.
- ``reasoner/data/housekeep_priors.json``: the same aggregate for all 269 Housekeep objects (the
  lexical/commonsense table the TidyBot resolver needs for free-text object names), with provenance.

Aggregation over rooms (Housekeep asked about each room separately):

- A room-level row exists where at least ``CORRECT_THRESHOLD`` of the 10 annotators called the
  receptacle correct for the object in that room (the authors' criterion); its strength is the raw
  share of correct votes.
- Tiny rooms (closet, garage) get "correct" votes for almost anything, so each room gets a
  specificity weight ``w_room = min(1, (1 - b_room) / median_rooms(1 - b))`` where ``b_room`` is the
  room's share of correct votes over all objects and receptacles. A room as selective as the median
  room or more counts fully; the closet (b = 0.53) counts about 0.63.
- The aggregate for (object, receptacle class) is ``strength = max_room(w_room * share_room)`` over the
  rooms where it was judged correct: a home's fridge stands in one room, so the best room is the
  judgement that matters, and the weight keeps the catch-all rooms from dominating. ``bestRoom`` and
  ``meanRank`` (mean rank of the correct votes in that room, 1 = best) come from the arg-max room;
  ``votesCorrect``/``votesTotal`` are summed over every room that has that receptacle.

Output is sorted and carries no timestamps, so reruns are byte-identical.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import statistics
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

GENERATOR = "scripts/generate_commonsense.py"
GENERATOR_VERSION = "1.0.0"
CORRECT_THRESHOLD = 6  # of 10 annotators, as in Kant et al. (2022)
ANNOTATORS = 10
ROUND = 4  # decimals kept in strengths and ranks (keeps output stable across platforms)

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SHARED = ROOT.parent / "shared"

TIDY = "https://w3id.org/tidykb/ontology#"
CS = "https://w3id.org/tidykb/id/commonsense/"
ONTOLOGY_IRI = "https://w3id.org/tidykb/ontology/commonsense"

HOUSEKEEP_CITATION = (
    "Kant, Y., Ramachandran, A., Yenamandra, S., Gilitschenski, I., Batra, D., Szot, A., Agrawal, H. "
    "Housekeep: Tidying Virtual Households using Commonsense Reasoning. ECCV 2022. arXiv:2205.10712"
)

# Housekeep receptacle name -> tidy: furniture class (local name).
RECEPTACLE_CLASSES: dict[str, str] = {
    "basket": "Basket",
    "bathtub": "Bathtub",
    "bed": "Bed",
    "bottom_cabinet": "BottomCabinet",
    "carpet": "Carpet",
    "chair": "Chair",
    "chest": "Chest",
    "coffee_machine": "CoffeeMachine",
    "coffee_table": "CoffeeTable",
    "console_table": "ConsoleTable",
    "cooktop": "Cooktop",
    "counter": "Counter",
    "dishwasher": "Dishwasher",
    "dryer": "Dryer",
    "fridge": "Refrigerator",
    "loudspeaker": "Loudspeaker",
    "microwave": "Microwave",
    "office_chair": "OfficeChair",
    "oven": "Oven",
    "piano": "Piano",
    "shelf": "Shelf",
    "sink": "Sink",
    "sofa": "Sofa",
    "sofa_chair": "SofaChair",
    "speaker_system": "SpeakerSystem",
    "stool": "Stool",
    "stove": "Stove",
    "table": "Table",
    "toilet": "Toilet",
    "top_cabinet": "TopCabinet",
    "treadmill": "Treadmill",
    "washer": "Washer",
}


@dataclass(frozen=True)
class RoomVote:
    room: str
    correct: int
    mean_rank: float | None


@dataclass(frozen=True)
class Aggregate:
    strength: float
    best_room: str
    mean_rank: float | None
    votes_correct: int
    votes_total: int
    rooms: tuple[RoomVote, ...]  # the rooms where it was judged correct


def coco_class_name(label: str) -> str:
    """'wine glass' -> 'WineGlass' (the ontology's local names for COCO classes)."""
    return "".join(part[:1].upper() + part[1:] for part in label.split())


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_votes(path: Path) -> dict[str, dict[str, dict[str, RoomVote]]]:
    """object -> receptacle -> room -> votes."""
    votes: dict[str, dict[str, dict[str, RoomVote]]] = defaultdict(lambda: defaultdict(dict))
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            total = int(row["n_correct"]) + int(row["n_misplaced"]) + int(row["n_implausible"])
            if total != ANNOTATORS:
                raise ValueError(f"{path}: {row['object']}/{row['room']}/{row['receptacle']}: {total} votes")
            rank = row["mean_rank_correct"]
            votes[row["object"]][row["receptacle"]][row["room"]] = RoomVote(
                row["room"], int(row["n_correct"]), float(rank) if rank else None
            )
    return votes


def room_weights(votes: dict[str, dict[str, dict[str, RoomVote]]]) -> dict[str, float]:
    correct: dict[str, int] = defaultdict(int)
    cells: dict[str, int] = defaultdict(int)
    for by_recep in votes.values():
        for by_room in by_recep.values():
            for room, v in by_room.items():
                correct[room] += v.correct
                cells[room] += ANNOTATORS
    specificity = {room: 1.0 - correct[room] / cells[room] for room in cells}
    median = statistics.median(specificity.values())
    return {room: round(min(1.0, s / median), ROUND) for room, s in sorted(specificity.items())}


def aggregate(by_room: dict[str, RoomVote], weights: dict[str, float]) -> Aggregate | None:
    judged = sorted((v for v in by_room.values() if v.correct >= CORRECT_THRESHOLD), key=lambda v: v.room)
    if not judged:
        return None
    # Highest weighted share; ties go to the better (lower) mean rank, then the room name.
    best = min(
        judged,
        key=lambda v: (-weights[v.room] * v.correct, v.mean_rank if v.mean_rank is not None else 99.0, v.room),
    )
    return Aggregate(
        strength=round(weights[best.room] * best.correct / ANNOTATORS, ROUND),
        best_room=best.room,
        mean_rank=best.mean_rank,
        votes_correct=sum(v.correct for v in by_room.values()),
        votes_total=ANNOTATORS * len(by_room),
        rooms=tuple(judged),
    )


def read_crosswalk(path: Path) -> dict[str, tuple[str, str]]:
    """COCO label -> (Housekeep object, match kind) for the classes with a Housekeep match."""
    with path.open(newline="") as f:
        return {
            row["coco_class"]: (row["housekeep_object"], row["hk_match"])
            for row in csv.DictReader(f)
            if row["housekeep_object"]
        }


# ---------------------------------------------------------------- Turtle writer
# A hand-rolled writer (rather than rdflib's serializer) because we need byte-identical output:
# fixed prefix order, sorted subjects, no blank-node labels.


def _lit(value: object) -> str:
    if isinstance(value, bool):
        return f'"{str(value).lower()}"^^xsd:boolean'
    if isinstance(value, int):
        return f'"{value}"^^xsd:integer'
    if isinstance(value, float):
        return f'"{value:.{ROUND}f}"^^xsd:double'
    text = str(value).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{text}"'


def _block(subject: str, pairs: list[tuple[str, str]]) -> str:
    lines = [subject]
    for i, (p, o) in enumerate(pairs):
        end = " ." if i == len(pairs) - 1 else " ;"
        lines.append(f"    {p} {o}{end}")
    return "\n".join(lines) + "\n"


def _room_id(obj_class: str, recep_class: str, room: str) -> str:
    return f"cs:{obj_class}-{recep_class}-{room}"


def write_turtle(
    placements: dict[str, dict[str, Aggregate]],
    crosswalk: dict[str, tuple[str, str]],
    weights: dict[str, float],
    inputs: dict[str, str],
) -> str:
    out = [
        f"# Generated by {GENERATOR} {GENERATOR_VERSION} from the Housekeep annotations. Do not edit.\n",
        "@prefix cs: <" + CS + "> .\n",
        "@prefix dcterms: <http://purl.org/dc/terms/> .\n",
        "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n",
        "@prefix prov: <http://www.w3.org/ns/prov#> .\n",
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n",
        "@prefix schema: <https://schema.org/> .\n",
        "@prefix spdx: <http://spdx.org/rdf/terms#> .\n",
        "@prefix tidy: <" + TIDY + "> .\n",
        "@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .\n",
        "\n",
    ]
    params = {
        "aggregation": "strength = max over rooms judged correct of room_weight * share_correct",
        "annotators": ANNOTATORS,
        "correct_threshold": CORRECT_THRESHOLD,
        "room_weight": "min(1, (1 - room share of correct votes) / median over rooms)",
    }
    out.append(
        _block(
            f"<{ONTOLOGY_IRI}>",
            [
                ("a", "owl:Ontology, prov:Entity"),
                ("rdfs:label", _lit("tidykb commonsense placement defaults (from Housekeep)")),
                ("dcterms:license", "<https://spdx.org/licenses/MIT>"),
                ("prov:wasDerivedFrom", "cs:housekeep"),
                ("prov:wasGeneratedBy", "cs:generation"),
            ],
        )
    )
    out.append("\n")
    out.append(
        _block(
            "cs:housekeep",
            [
                ("a", "prov:Entity, schema:Dataset"),
                ("rdfs:label", _lit("Housekeep human placement annotations")),
                ("dcterms:bibliographicCitation", _lit(HOUSEKEEP_CITATION)),
                ("dcterms:license", "<https://spdx.org/licenses/MIT>"),
                ("dcterms:hasPart", ", ".join(f"cs:input-{i}" for i in range(len(inputs)))),
            ],
        )
    )
    for i, (rel, digest) in enumerate(sorted(inputs.items())):
        out.append("\n")
        out.append(
            _block(
                f"cs:input-{i}",
                [
                    ("a", "prov:Entity"),
                    ("rdfs:label", _lit(rel)),
                    ("spdx:checksum", f"cs:input-{i}-sha256"),
                ],
            )
        )
        out.append(
            _block(
                f"cs:input-{i}-sha256",
                [
                    ("a", "spdx:Checksum"),
                    ("spdx:algorithm", "spdx:checksumAlgorithm_sha256"),
                    ("spdx:checksumValue", _lit(digest)),
                ],
            )
        )
    out.append("\n")
    out.append(
        _block(
            "cs:generation",
            [
                ("a", "prov:Activity"),
                ("prov:used", ", ".join([f"cs:input-{i}" for i in range(len(inputs))] + [f"cs:param-{k}" for k in sorted(params)])),
                ("prov:wasAssociatedWith", "cs:generator"),
            ],
        )
    )
    out.append(
        _block(
            "cs:generator",
            [
                ("a", "prov:SoftwareAgent"),
                ("rdfs:label", _lit(GENERATOR)),
                ("schema:softwareVersion", _lit(GENERATOR_VERSION)),
            ],
        )
    )
    for k in sorted(params):
        out.append(_block(f"cs:param-{k}", [("a", "prov:Entity"), ("rdfs:label", _lit(k)), ("prov:value", _lit(params[k]))]))
    for room, w in sorted(weights.items()):
        out.append(
            _block(
                f"cs:room-weight-{room}",
                [("a", "prov:Entity"), ("rdfs:label", _lit(f"room_weight {room}")), ("prov:value", _lit(float(w))), ("prov:wasDerivedFrom", "cs:housekeep")],
            )
        )

    hk_of = {coco_class_name(c): hk for c, (hk, _) in crosswalk.items()}
    for obj_class in sorted(placements):
        for recep_class in sorted(placements[obj_class]):
            agg = placements[obj_class][recep_class]
            out.append("\n")
            pairs = [
                ("a", "tidy:CommonsensePlacement"),
                ("rdfs:label", _lit(f"{hk_of[obj_class]} -> {recep_class}")),
                ("tidy:forClass", f"tidy:{obj_class}"),
                ("tidy:receptacleClass", f"tidy:{recep_class}"),
                ("tidy:strength", _lit(agg.strength)),
                ("tidy:bestRoom", _lit(agg.best_room)),
            ]
            if agg.mean_rank is not None:
                pairs.append(("tidy:meanRank", _lit(agg.mean_rank)))
            pairs += [
                ("tidy:votesCorrect", _lit(agg.votes_correct)),
                ("tidy:votesTotal", _lit(agg.votes_total)),
                ("prov:wasDerivedFrom", ", ".join(_room_id(obj_class, recep_class, v.room) for v in agg.rooms)),
            ]
            out.append(_block(f"cs:{obj_class}-{recep_class}", pairs))
            for v in agg.rooms:
                pairs = [
                    ("a", "tidy:CommonsensePlacement"),
                    ("tidy:forClass", f"tidy:{obj_class}"),
                    ("tidy:receptacleClass", f"tidy:{recep_class}"),
                    ("tidy:room", _lit(v.room)),
                    ("tidy:strength", _lit(round(v.correct / ANNOTATORS, ROUND))),
                ]
                if v.mean_rank is not None:
                    pairs.append(("tidy:meanRank", _lit(v.mean_rank)))
                pairs += [
                    ("tidy:votesCorrect", _lit(v.correct)),
                    ("tidy:votesTotal", _lit(ANNOTATORS)),
                    ("prov:wasDerivedFrom", "cs:housekeep"),
                ]
                out.append(_block(_room_id(obj_class, recep_class, v.room), pairs))
    return "".join(out)


def build(shared: Path) -> tuple[str, str]:
    """Return (commonsense.ttl text, housekeep_priors.json text)."""
    votes_path = shared / "data/housekeep/housekeep_votes.csv"
    crosswalk_path = shared / "data/coco80_crosswalk.csv"
    licence_path = shared / "data/housekeep/LICENSE.txt"
    inputs = {
        str(p.relative_to(shared)): sha256(p) for p in (votes_path, crosswalk_path, licence_path)
    }
    votes = read_votes(votes_path)
    weights = room_weights(votes)
    crosswalk = read_crosswalk(crosswalk_path)

    unknown = sorted({r for by_recep in votes.values() for r in by_recep} - RECEPTACLE_CLASSES.keys())
    if unknown:
        raise ValueError(f"Housekeep receptacles without a furniture class: {unknown}")

    aggregates: dict[str, dict[str, Aggregate]] = {}
    for obj in sorted(votes):
        aggregates[obj] = {}
        for recep in sorted(votes[obj]):
            agg = aggregate(votes[obj][recep], weights)
            if agg is not None:
                aggregates[obj][RECEPTACLE_CLASSES[recep]] = agg

    missing = sorted(hk for hk, _ in crosswalk.values() if hk not in votes)
    if missing:
        raise ValueError(f"crosswalk names Housekeep objects that have no votes: {missing}")
    placements = {coco_class_name(c): aggregates[hk] for c, (hk, _) in crosswalk.items()}
    ttl = write_turtle(placements, crosswalk, weights, inputs)

    priors = {
        "provenance": {
            "generator": GENERATOR,
            "generator_version": GENERATOR_VERSION,
            "source": "Housekeep (" + HOUSEKEEP_CITATION + "), MIT licence",
            "inputs_sha256": inputs,
            "parameters": {"correct_threshold": CORRECT_THRESHOLD, "annotators": ANNOTATORS},
            "aggregation": "strength = max over rooms judged correct of room_weight * share_correct",
            "room_weights": weights,
        },
        "receptacle_classes": RECEPTACLE_CLASSES,
        "coco_to_housekeep": {c: {"object": hk, "match": m} for c, (hk, m) in sorted(crosswalk.items())},
        # object -> receptacle class -> [strength, best room]
        "placements": {
            obj: {rc: [a.strength, a.best_room] for rc, a in sorted(by_class.items())}
            for obj, by_class in sorted(aggregates.items())
        },
    }
    return ttl, json.dumps(priors, indent=1, sort_keys=True, ensure_ascii=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED, help="the shared/ folder (default ../shared)")
    parser.add_argument("--ttl", type=Path, default=ROOT / "ontologies/commonsense.ttl")
    parser.add_argument("--priors", type=Path, default=ROOT / "reasoner/data/housekeep_priors.json")
    args = parser.parse_args(argv)
    if not (args.shared / "data/housekeep/housekeep_votes.csv").is_file():
        print(f"error: no Housekeep data under {args.shared}", file=sys.stderr)
        return 2
    ttl, priors = build(args.shared)
    for path, text in ((args.ttl, ttl), (args.priors, priors)):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)  # atomic: a reader never sees half a file
        print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
