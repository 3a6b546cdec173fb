"""Compare ingested detections with the simulator's ground truth (``truth.json`` of ``sim.record``).

Used by the sim acceptance tests and ``benchmarks/ingest.py``. The sim names each detection
(``Detection3D.id``) and its truth file says which object each came from and where every object was
during each patrol; the placed position of a detection is compared with its object's true position, and
with where the object is as seen from the robot's own (noisy) pose estimate.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kb.ingest.ingest import IngestReport
from kb.ingest.reader import LogReader
from kb.store import Store

TIDY = "https://w3id.org/tidykb/ontology#"
NS = 1_000_000_000


@dataclass
class PositionErrors:
    """Placed positions against the sim's truth, one entry per detection of a real object.

    ``errors``: distance to the object's true position. ``localized``: distance to where the object is
    when seen from the robot's own pose estimate at that stop (truth.json keeps the true and the estimated
    base pose of every stop): the error of the detector, depth and back-projection chain alone, without
    the localization error that the log's TF carries by design. ``occluded``: the detection's 2D box is
    covered by another detection's box of the same image by more than ``OVERLAP`` of its area (another
    object in front, or behind it, the box cannot tell); always False for 3D detections."""

    errors: np.ndarray          # metres
    false_positives: int        # detections the sim made of nothing
    localized: np.ndarray = field(default_factory=lambda: np.zeros(0))
    occluded: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def summary(self) -> str:
        if not len(self.errors):
            return "no detections to compare"
        line = f"position error over {len(self.errors)} detections: {_quantiles(self.errors)}"
        if len(self.localized):
            line += f"; from the robot's pose estimate: {_quantiles(self.localized)}"
        return line + f" ({self.false_positives} false positives not compared)"


OVERLAP = 0.1


def _quantiles(errors: np.ndarray) -> str:
    q = np.percentile(errors, [50, 90, 95, 99])
    return (f"median {q[0] * 100:.1f} cm, p90 {q[1] * 100:.1f} cm, p95 {q[2] * 100:.1f} cm, "
            f"p99 {q[3] * 100:.1f} cm, max {errors.max() * 100:.1f} cm")


def detection_ids(path: str | Path) -> dict[tuple[str, int, int], str]:
    """(topic, message index on its channel, k) -> the detection's own id, read from the log."""
    return {key: det_id for key, (det_id, _) in detections_in_log(path).items()}


def detections_in_log(path: str | Path) -> dict[tuple[str, int, int], tuple[str, bool]]:
    """(topic, message index on its channel, k) -> (the detection's own id, whether its 2D box overlaps
    another box of the same message by more than ``OVERLAP``)."""
    reader = LogReader(path)
    out: dict[tuple[str, int, int], tuple[str, bool]] = {}
    for msg in reader:
        if msg.type.endswith(("Detection3DArray", "Detection2DArray")):
            dets = reader.decode(msg).detections
            boxes = [_box(d) for d in dets] if msg.type.endswith("Detection2DArray") else [None] * len(dets)
            for k, det in enumerate(dets):
                covered = boxes[k] is not None and any(
                    _overlap(boxes[k], b) > OVERLAP for j, b in enumerate(boxes) if j != k)
                out[(msg.topic, msg.channel_index, k)] = (det.id, covered)
    return out


def _box(det) -> tuple[float, float, float, float]:
    c = det.bbox.center
    pos = getattr(c, "position", c)
    return (pos.x - det.bbox.size_x / 2, pos.y - det.bbox.size_y / 2, pos.x + det.bbox.size_x / 2,
            pos.y + det.bbox.size_y / 2)


def _overlap(a: tuple, b: tuple) -> float:
    """The share of box a covered by box b."""
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    area = max((a[2] - a[0]) * (a[3] - a[1]), 1e-9)
    return w * h / area


def _seen_from_estimate(position: np.ndarray, stop: dict) -> np.ndarray:
    """A true map position as the robot places it when it believes it is at its estimated pose."""
    tx, ty, tyaw = stop["true_pose"]
    ex, ey, eyaw = stop["estimate"]
    c, s = math.cos(eyaw - tyaw), math.sin(eyaw - tyaw)
    dx, dy = position[0] - tx, position[1] - ty
    return np.array([ex + c * dx - s * dy, ey + s * dx + c * dy, position[2]])


def position_errors(store: Store, sim_dir: str | Path, reports: list[IngestReport]) -> PositionErrors:
    truth = json.loads((Path(sim_dir) / "truth.json").read_text())
    patrols = {p["id"]: p for p in truth["patrols"]}
    where = {p["id"]: {o: np.array(v["position"]) for o, v in p["objects"].items()} for p in truth["patrols"]}
    errors, localized, occluded, fp = [], [], [], 0
    for report in reports:
        info = detections_in_log(report.path)
        for row in store.query(
                f"SELECT ?d ?topic ?x ?y ?z ?t WHERE {{ GRAPH <{report.graph}> {{ ?d a <{TIDY}Detection> ; "
                f"<{TIDY}x> ?x ; <{TIDY}y> ?y ; <{TIDY}z> ?z ; <http://www.w3.org/ns/sosa/resultTime> ?t ; "
                f"<http://www.w3.org/ns/prov#wasDerivedFrom> ?m . ?m <{TIDY}topic> ?topic }} }}"):
            index, k = (int(n) for n in row["d"].value.rsplit("/", 1)[1].split("-"))
            det_id, covered = info[(row["topic"].value, index, k)]
            obj = truth["detections"].get(det_id)
            if obj is None:
                fp += 1
                continue
            patrol = det_id.rsplit("/", 1)[0]
            p = np.array([float(row[v].value) for v in "xyz"])
            true = where[patrol][obj]
            errors.append(float(np.linalg.norm(p - true)))
            t_ns = int(np.datetime64(row["t"].value.rstrip("Z"), "ns").astype(np.int64))
            stops = [s for s in patrols[patrol].get("stops", ()) if s["t_ns"] <= t_ns + NS // 1000]
            localized.append(float(np.linalg.norm(p - _seen_from_estimate(true, stops[-1]))) if stops
                             else float("nan"))
            occluded.append(covered)
    return PositionErrors(np.array(errors), fp, np.array(localized), np.array(occluded, dtype=bool))
