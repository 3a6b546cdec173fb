"""Compare ingested detections with the simulator's ground truth (``truth.json`` of ``sim.record``).

Used by the sim acceptance tests and ``benchmarks/ingest.py``. The sim names each detection
(``Detection3D.id``) and its truth file says which object each came from and where every object was
during each patrol; the placed position of a detection is compared with its object's true position.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kb.ingest.ingest import IngestReport
from kb.ingest.reader import LogReader
from kb.store import Store

TIDY = "https://w3id.org/tidykb/ontology#"


@dataclass
class PositionErrors:
    errors: np.ndarray          # metres, one per detection of a real object
    false_positives: int        # detections the sim made of nothing

    def summary(self) -> str:
        if not len(self.errors):
            return "no detections to compare"
        q = np.percentile(self.errors, [50, 90, 95, 99])
        return (f"position error over {len(self.errors)} detections: median {q[0] * 100:.1f} cm, "
                f"p90 {q[1] * 100:.1f} cm, p95 {q[2] * 100:.1f} cm, p99 {q[3] * 100:.1f} cm, "
                f"max {self.errors.max() * 100:.1f} cm ({self.false_positives} false positives not compared)")


def detection_ids(path: str | Path) -> dict[tuple[str, int, int], str]:
    """(topic, message index on its channel, k) -> the detection's own id, read from the log."""
    reader = LogReader(path)
    out: dict[tuple[str, int, int], str] = {}
    for msg in reader:
        if msg.type.endswith(("Detection3DArray", "Detection2DArray")):
            for k, det in enumerate(reader.decode(msg).detections):
                out[(msg.topic, msg.channel_index, k)] = det.id
    return out


def position_errors(store: Store, sim_dir: str | Path, reports: list[IngestReport]) -> PositionErrors:
    truth = json.loads((Path(sim_dir) / "truth.json").read_text())
    where = {p["id"]: {o: np.array(v["position"]) for o, v in p["objects"].items()} for p in truth["patrols"]}
    errors, fp = [], 0
    for report in reports:
        ids = detection_ids(report.path)
        for row in store.query(
                f"SELECT ?d ?topic ?x ?y ?z WHERE {{ GRAPH <{report.graph}> {{ ?d a <{TIDY}Detection> ; "
                f"<{TIDY}x> ?x ; <{TIDY}y> ?y ; <{TIDY}z> ?z ; <http://www.w3.org/ns/prov#wasDerivedFrom> ?m . "
                f"?m <{TIDY}topic> ?topic }} }}"):
            index, k = (int(n) for n in row["d"].value.rsplit("/", 1)[1].split("-"))
            det_id = ids[(row["topic"].value, index, k)]
            obj = truth["detections"].get(det_id)
            if obj is None:
                fp += 1
                continue
            patrol = det_id.rsplit("/", 1)[0]
            p = np.array([float(row[v].value) for v in "xyz"])
            errors.append(float(np.linalg.norm(p - where[patrol][obj])))
    return PositionErrors(np.array(errors), fp)
