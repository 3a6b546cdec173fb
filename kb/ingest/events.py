"""Detection events as RDF: N-Triples text with deterministic IRIs, parsed once into pyoxigraph triples.

IRIs come from the log's identity, the topic and each message's index on its channel, so the same log
always yields the same triples (re-ingest gives an isomorphic graph, with no blank nodes to match). Text
is generated and parsed in one call because building ~20 pyoxigraph objects per detection in Python
costs more than letting the Rust parser build them (see benchmarks/ingest.py).

Shape (``<log>`` is the log id, ``<topic>`` the topic without its leading slash)::

    tidyid:detection/<log>/<topic>/<i>-<k> a tidy:Detection ;
        tidy:detectedClass tidy:Bottle ; tidy:x 1.2340 ; tidy:y 0.5000 ; tidy:z 0.8000 ;
        tidy:confidence 0.910 ; sosa:resultTime "2024-03-01T08:00:01.250Z"^^xsd:dateTime ;
        tidy:robot tidyid:robot/<name> ; tidy:robotX .. ; tidy:robotY .. ; tidy:robotYaw .. ;
        tidy:inEpisode tidyid:episode/<log>/<n> ;
        prov:wasDerivedFrom tidyid:log/<log>/<topic>/<i> .
    tidyid:log/<log>/<topic>/<i> a tidy:LogMessage ; tidy:inLog tidyid:log/<log> ;
        tidy:topic "/detections" ; tidy:messageIndex <i> ; tidy:logTime "..."^^xsd:dateTime .
    tidyid:log/<log> a tidy:Log ; tidy:logFile "day-01.mcap" ; rdfs:label "<log>" .
    tidyid:episode/<log>/<n> a tidy:Patrol ; rdfs:label "patrol-1" ; prov:startedAtTime .. ;
        prov:endedAtTime .. ; tidy:robot .. ; prov:wasDerivedFrom tidyid:log/<log> .
    tidyid:robot/<name> a tidy:Robot ; rdfs:label "<name>" .
"""
from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from urllib.parse import quote

import numpy as np

from kb.store import PREFIXES
from kb.vocab import tidy

ID = PREFIXES["tidyid"]
_XSD = PREFIXES["xsd"]
_DOUBLE = f"^^<{_XSD}double>"
_INT = f"^^<{_XSD}integer>"
_DATETIME = f"^^<{_XSD}dateTime>"
RDF_TYPE = f"<{PREFIXES['rdf']}type>"
LABEL = f"<{PREFIXES['rdfs']}label>"
RESULT_TIME = f"<{PREFIXES['sosa']}resultTime>"
DERIVED_FROM = f"<{PREFIXES['prov']}wasDerivedFrom>"
STARTED = f"<{PREFIXES['prov']}startedAtTime>"
ENDED = f"<{PREFIXES['prov']}endedAtTime>"
# Through the generated vocabulary, so a term missing from the ontology fails at import, not silently.
T = {name: str(getattr(tidy, name)) for name in (
    "Detection", "LogMessage", "Log", "Episode", "Patrol", "TidyTask", "Robot", "detectedClass", "x", "y", "z",
    "confidence", "robot", "robotX", "robotY", "robotYaw", "inEpisode", "inLog", "logFile", "topic",
    "messageIndex", "logTime")}
EPISODE_CLASSES = {"patrol": T["Patrol"], "tidy": T["TidyTask"], "task": T["TidyTask"]}


@lru_cache(maxsize=4096)  # the same few topics and log ids, thousands of times per log
def segment(text: str) -> str:
    """Text as IRI path characters (slashes kept: a topic is a path)."""
    return quote(text.strip("/"), safe="-._~/")


def literal(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)  # JSON string escapes are valid N-Triples escapes


def dbl(value: float, digits: int = 4) -> str:
    # Fixed decimals keep the text identical across runs and platforms (0.1 mm, 1e-4 rad).
    return f'"{value:.{digits}f}"{_DOUBLE}'


def datetimes(stamps_ns: np.ndarray) -> list[str]:
    """xsd:dateTime literals (UTC, millisecond precision) for nanosecond stamps."""
    text = np.datetime_as_string(np.asarray(stamps_ns, dtype=np.int64).astype("datetime64[ns]"), unit="ms")
    return [f'"{t}Z"{_DATETIME}' for t in text]


@dataclass(frozen=True)
class LogIdentity:
    log_id: str
    file_name: str

    @property
    def iri(self) -> str:
        return f"<{ID}log/{segment(self.log_id)}>"

    def message_iri(self, topic: str, index: int) -> str:
        return f"<{ID}log/{segment(self.log_id)}/{segment(topic)}/{index}>"

    def detection_iri(self, topic: str, index: int, k: int) -> str:
        return f"<{ID}detection/{segment(self.log_id)}/{segment(topic)}/{index}-{k}>"

    def episode_iri(self, ordinal: int) -> str:
        return f"<{ID}episode/{segment(self.log_id)}/{ordinal}>"


def robot_iri(name: str) -> str:
    return f"<{ID}robot/{segment(name)}>"


@dataclass(frozen=True)
class Episode:
    ordinal: int
    start_ns: int
    end_ns: int | None
    name: str
    kind: str = "patrol"


@dataclass
class Placed:
    """The detections of a log that ingest placed, column-wise (one entry per detection)."""

    message_index: np.ndarray  # int64, index of the message on its channel
    log_time: np.ndarray       # int64, the message's log time
    k: np.ndarray              # int64, index of the detection within its message
    topic: list[str]
    stamp_ns: np.ndarray       # int64
    cls: list[str]             # class IRIs
    confidence: np.ndarray
    position: np.ndarray       # (N, 3) map frame
    robot_pose: np.ndarray     # (N, 3) x, y, yaw
    episode: np.ndarray        # int64 ordinal


def log_triples(log: LogIdentity, robot: str, placed: Placed, episodes: Iterable[Episode]) -> str:
    """N-Triples for one log: the log, robot, episodes, messages and detection events."""
    out: list[str] = []
    add = out.append
    L = log.iri
    add(f"{L} {RDF_TYPE} {T['Log']} .\n{L} {T['logFile']} {literal(log.file_name)} .\n"
        f"{L} {LABEL} {literal(log.log_id)} .")
    R = robot_iri(robot)
    add(f"{R} {RDF_TYPE} {T['Robot']} .\n{R} {LABEL} {literal(robot)} .")
    used = set(placed.episode.tolist())
    for ep in episodes:
        if ep.ordinal not in used:
            continue
        E = log.episode_iri(ep.ordinal)
        times = datetimes(np.array([ep.start_ns] + ([ep.end_ns] if ep.end_ns is not None else [])))
        add(f"{E} {RDF_TYPE} {EPISODE_CLASSES.get(ep.kind, T['Episode'])} .\n{E} {LABEL} {literal(ep.name)} .\n"
            f"{E} {STARTED} {times[0]} .\n{E} {T['robot']} {R} .\n{E} {DERIVED_FROM} {L} .")
        if len(times) > 1:
            add(f"{E} {ENDED} {times[1]} .")
    stamps = datetimes(placed.stamp_ns)
    log_times = datetimes(placed.log_time)
    seen: set[tuple[str, int]] = set()
    pos, pose, conf = placed.position, placed.robot_pose, placed.confidence
    x, y, z, rx, ry, ryaw = T["x"], T["y"], T["z"], T["robotX"], T["robotY"], T["robotYaw"]
    for i in range(len(placed.message_index)):
        index, topic = int(placed.message_index[i]), placed.topic[i]
        M = log.message_iri(topic, index)
        if (topic, index) not in seen:
            seen.add((topic, index))
            add(f"{M} {RDF_TYPE} {T['LogMessage']} .\n{M} {T['inLog']} {L} .\n"
                f"{M} {T['topic']} {literal(topic)} .\n{M} {T['messageIndex']} \"{index}\"{_INT} .\n"
                f"{M} {T['logTime']} {log_times[i]} .")
        D = log.detection_iri(topic, index, int(placed.k[i]))
        add(f"{D} {RDF_TYPE} {T['Detection']} .\n{D} {T['detectedClass']} <{placed.cls[i]}> .\n"
            f"{D} {x} {dbl(pos[i, 0])} .\n{D} {y} {dbl(pos[i, 1])} .\n{D} {z} {dbl(pos[i, 2])} .\n"
            f"{D} {T['confidence']} {dbl(conf[i], 3)} .\n{D} {RESULT_TIME} {stamps[i]} .\n"
            f"{D} {T['robot']} {R} .\n{D} {rx} {dbl(pose[i, 0])} .\n{D} {ry} {dbl(pose[i, 1])} .\n"
            f"{D} {ryaw} {dbl(pose[i, 2])} .\n{D} {T['inEpisode']} {log.episode_iri(int(placed.episode[i]))} .\n"
            f"{D} {DERIVED_FROM} {M} .")
    add("")
    return "\n".join(out)
