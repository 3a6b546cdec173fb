"""Detection events as RDF: N-Triples text with deterministic IRIs, parsed once into pyoxigraph triples.

IRIs come from the log's identity, the topic and each message's index on its channel, so the same log
always yields the same triples (re-ingest gives an isomorphic graph, with no blank nodes to match). Text
is generated and parsed in one call because building ~20 pyoxigraph objects per detection in Python
costs more than letting the Rust parser build them (see benchmarks/ingest.py).

Shape (``<log>`` is the log id, ``<topic>`` the topic without its leading slash)::

    tidyid:detection/<log>/<topic>/<i>-<k> a tidy:Detection ;
        tidy:detectedClass tidy:Bottle ; tidy:x 1.2340 ; tidy:y 0.5000 ; tidy:z 0.8000 ;
        tidy:confidence 0.910 ; sosa:resultTime "2024-03-01T08:00:01.250Z"^^xsd:dateTime ;
        tidy:robotX .. ; tidy:robotY .. ; tidy:robotYaw .. ;
        tidy:inEpisode tidyid:episode/<log>/<n> ;
        prov:wasDerivedFrom tidyid:log/<log>/<topic>/<i> .
    tidyid:log/<log>/<topic>/<i> a tidy:LogMessage ; tidy:inLog tidyid:log/<log> ;
        tidy:topic "/detections" ; tidy:messageIndex <i> .
    tidyid:log/<log> a tidy:Log ; tidy:logFile "day-01.mcap" ; rdfs:label "<log>" .
    tidyid:episode/<log>/<n> a tidy:Patrol ; rdfs:label "patrol-1" ; prov:startedAtTime .. ;
        prov:endedAtTime .. ; tidy:robot .. ; prov:wasDerivedFrom tidyid:log/<log> .
    tidyid:robot/<name> a tidy:Robot ; rdfs:label "<name>" .
    tidyid:action/<log>/<n> a tidy:ActionEvent ; rdfs:label "pick bottle_1 counter" ;
        tidy:actionName "pick" ; tidy:actionArguments "bottle_1 counter" ; tidy:actionIndex <n> ;
        tidy:outcome "succeeded" ; tidy:outcomeNote ".." ; prov:startedAtTime .. ; prov:endedAtTime .. ;
        tidy:robot .. ; tidy:startRobotX/Y/Yaw .. ; tidy:endRobotX/Y/Yaw .. ; tidy:inEpisode .. ;
        prov:wasDerivedFrom tidyid:log/<log>/tidy/actions/<i>, tidyid:log/<log>/tidy/actions/<j> .
    tidyid:log/<log> tidy:detectionCount 331 ; tidy:firstDetectionTime .. ; tidy:lastDetectionTime .. ;
        tidy:detectionDay "2024-03-01T00:00:00Z"^^xsd:dateTime ; tidy:lastEpisodeStartTime .. .
    tidyid:summary/<log>/Bottle a tidy:ClassSummary ; tidy:summarisedClass tidy:Bottle ;
        tidy:detectionCount 12 ; tidy:firstDetectionTime .. ; tidy:lastDetectionTime .. ;
        tidy:latestDetection tidyid:detection/<log>/detections/<i>-<k> .

The summary (one node per detected class, ~3% of a log's triples) lets the memory queries (last_seen,
latest_patrol_detections) skip logs without reading their detections; it is in the log's graph, so forget and
re-ingest keep it consistent with no other bookkeeping. ``tidy:detectionCount`` on the log (0 when none)
marks a summarised log: the queries read every detection of a graph without it (an older ingest). The
log's ``tidy:detectionDay`` (the start of each UTC day with detections) and ``tidy:lastEpisodeStartTime`` are its
index: only logs carry them, so kb/memory.py finds the logs of a time window, or the newest logs, in one
index range (4,100 entries on a 100x memory) instead of joining every summary.

The robot of a detection is its episode's (``?d tidy:inEpisode/tidy:robot ?robot``; every detection has an
episode, the log itself being episode 0), and a message is named by its log, topic and index (its log
time is in the log): each triple costs ~6 us to write on disk (six index orders), and these two were
~10% of a memory's triples that no query needs on the detection itself.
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
    "messageIndex", "logTime", "ActionEvent", "actionName", "actionArguments", "actionIndex", "outcome",
    "outcomeNote", "startRobotX", "startRobotY", "startRobotYaw", "endRobotX", "endRobotY", "endRobotYaw",
    "ClassSummary", "summarisedClass", "detectionCount", "firstDetectionTime", "lastDetectionTime",
    "latestDetection", "lastEpisodeStartTime", "detectionDay")}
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

    def action_iri(self, index: int) -> str:
        return f"<{ID}action/{segment(self.log_id)}/{index}>"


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


@dataclass
class Action:
    """One action of the robot, from its start and end records on an action topic (either may be missing
    when the log was cut). Poses are map-frame (x, y, yaw); messages are (topic, index on its channel)."""

    index: int
    name: str
    args: tuple[str, ...]
    outcome: str | None
    note: str
    start_ns: int | None
    end_ns: int | None
    start_pose: tuple[float, float, float] | None
    end_pose: tuple[float, float, float] | None
    episode: int
    messages: list[tuple[str, int]]


def log_triples(log: LogIdentity, robot: str, placed: Placed, episodes: Iterable[Episode],
                actions: Iterable[Action] = ()) -> str:
    """N-Triples for one log: the log, robot, episodes, messages, detection and action events."""
    actions = list(actions)
    out: list[str] = []
    add = out.append
    L = log.iri
    add(f"{L} {RDF_TYPE} {T['Log']} .\n{L} {T['logFile']} {literal(log.file_name)} .\n"
        f"{L} {LABEL} {literal(log.log_id)} .")
    R = robot_iri(robot)
    add(f"{R} {RDF_TYPE} {T['Robot']} .\n{R} {LABEL} {literal(robot)} .")
    used = set(placed.episode.tolist()) | {a.episode for a in actions}
    starts: list[int] = []
    for ep in episodes:
        if ep.ordinal not in used:
            continue
        starts.append(ep.start_ns)
        E = log.episode_iri(ep.ordinal)
        times = datetimes(np.array([ep.start_ns] + ([ep.end_ns] if ep.end_ns is not None else [])))
        add(f"{E} {RDF_TYPE} {EPISODE_CLASSES.get(ep.kind, T['Episode'])} .\n{E} {LABEL} {literal(ep.name)} .\n"
            f"{E} {STARTED} {times[0]} .\n{E} {T['robot']} {R} .\n{E} {DERIVED_FROM} {L} .")
        if len(times) > 1:
            add(f"{E} {ENDED} {times[1]} .")
    stamps = datetimes(placed.stamp_ns)
    # Columns of literal text first (one list comprehension per column is several times cheaper than a
    # formatting call per value), then one f-string per detection.
    cols = [[f'"{v:.4f}"{_DOUBLE}' for v in placed.position[:, j].tolist()] for j in range(3)]
    cols += [[f'"{v:.4f}"{_DOUBLE}' for v in placed.robot_pose[:, j].tolist()] for j in range(3)]
    conf = [f'"{v:.3f}"{_DOUBLE}' for v in placed.confidence.tolist()]
    episode_iris = {int(e): log.episode_iri(int(e)) for e in used}
    seen: set[tuple[str, int]] = set()
    px, py, pz, rxs, rys, ryaws = cols
    x, y, z, rx, ry, ryaw = T["x"], T["y"], T["z"], T["robotX"], T["robotY"], T["robotYaw"]
    p_type, p_cls, p_conf, p_ep = RDF_TYPE, T["detectedClass"], T["confidence"], T["inEpisode"]
    t_det, t_msg = T["Detection"], T["LogMessage"]
    p_in_log, p_topic, p_index = T["inLog"], T["topic"], T["messageIndex"]
    topic_text: dict[str, tuple[str, str]] = {}
    for i, (index, k, topic, cls, episode) in enumerate(zip(placed.message_index.tolist(), placed.k.tolist(),
                                                            placed.topic, placed.cls, placed.episode.tolist())):
        seg = topic_text.get(topic)
        if seg is None:
            seg = topic_text[topic] = (segment(topic), literal(topic))
        M = f"<{ID}log/{segment(log.log_id)}/{seg[0]}/{index}>"
        if (topic, index) not in seen:
            seen.add((topic, index))
            add(f"{M} {p_type} {t_msg} .\n{M} {p_in_log} {L} .\n{M} {p_topic} {seg[1]} .\n"
                f"{M} {p_index} \"{index}\"{_INT} .")
        D = f"<{ID}detection/{segment(log.log_id)}/{seg[0]}/{index}-{k}>"
        add(f"{D} {p_type} {t_det} .\n{D} {p_cls} <{cls}> .\n"
            f"{D} {x} {px[i]} .\n{D} {y} {py[i]} .\n{D} {z} {pz[i]} .\n"
            f"{D} {p_conf} {conf[i]} .\n{D} {RESULT_TIME} {stamps[i]} .\n"
            f"{D} {rx} {rxs[i]} .\n{D} {ry} {rys[i]} .\n"
            f"{D} {ryaw} {ryaws[i]} .\n{D} {p_ep} {episode_iris[episode]} .\n"
            f"{D} {DERIVED_FROM} {M} .")
    add(_summary_text(log, placed, stamps))
    if starts:
        add(f"{L} {T['lastEpisodeStartTime']} {datetimes(np.array([max(starts)]))[0]} .")
    if actions:
        add(_action_text(log, R, actions, seen))
    add("")
    return "\n".join(out)


def summary_iri(log: LogIdentity, cls: str) -> str:
    """The class summary of a log: named by the log and the class IRI's local name (its fragment)."""
    local = cls.rsplit("#", 1)[-1] if "#" in cls else cls.rstrip("/").rsplit("/", 1)[-1]
    return f"<{ID}summary/{segment(log.log_id)}/{segment(local)}>"


def _summary_text(log: LogIdentity, placed: Placed, stamps: list[str]) -> str:
    """The log's detection summary (in its own graph, so forget and re-ingest keep it consistent): on the
    log its detection count (0 when none: the mark of a summarised log) and first/last detection time; per
    detected class a tidy:ClassSummary with count, first/last time and the latest detection (ties: the
    IRI that sorts first, as ``ORDER BY DESC(?time) ?detection``). Times are compared as their literal
    text (fixed-width UTC at ms precision sorts as time), so two stamps in one millisecond tie as in SPARQL."""
    L = log.iri
    out = [f"{L} {T['detectionCount']} \"{len(stamps)}\"{_INT} ."]
    if not stamps:
        return "\n".join(out)
    seg_log = segment(log.log_id)
    per: dict[str, list] = {}  # class -> [count, first, last, latest detection IRI]
    for i, (cls, stamp) in enumerate(zip(placed.cls, stamps)):
        D = f"<{ID}detection/{seg_log}/{segment(placed.topic[i])}/{placed.message_index[i]}-{placed.k[i]}>"
        s = per.get(cls)
        if s is None:
            per[cls] = [1, stamp, stamp, D]
            continue
        s[0] += 1
        if stamp < s[1]:
            s[1] = stamp
        if stamp > s[2] or (stamp == s[2] and D < s[3]):
            s[2], s[3] = stamp, D
    out.append(f"{L} {T['firstDetectionTime']} {min(stamps)} .\n{L} {T['lastDetectionTime']} {max(stamps)} .")
    # A stamp's text starts '"YYYY-MM-DD' (UTC): the days are its characters 1..10.
    out += [f"{L} {T['detectionDay']} \"{day}T00:00:00Z\"{_DATETIME} ." for day in sorted({s[1:11] for s in stamps})]
    for cls in sorted(per):
        n, first, last, latest = per[cls]
        S = summary_iri(log, cls)
        out.append(f"{S} {RDF_TYPE} {T['ClassSummary']} .\n"
                   f"{S} {T['summarisedClass']} <{cls}> .\n{S} {T['detectionCount']} \"{n}\"{_INT} .\n"
                   f"{S} {T['firstDetectionTime']} {first} .\n{S} {T['lastDetectionTime']} {last} .\n"
                   f"{S} {T['latestDetection']} {latest} .")
    return "\n".join(out)


def _action_text(log: LogIdentity, robot_iri_: str, actions: list[Action], seen: set[tuple[str, int]]) -> str:
    out: list[str] = []
    add = out.append
    L = log.iri
    for a in actions:
        A = log.action_iri(a.index)
        label = " ".join((a.name, *a.args))
        add(f"{A} {RDF_TYPE} {T['ActionEvent']} .\n{A} {LABEL} {literal(label)} .\n"
            f"{A} {T['actionName']} {literal(a.name)} .\n{A} {T['actionArguments']} {literal(' '.join(a.args))} .\n"
            f"{A} {T['actionIndex']} \"{a.index}\"{_INT} .\n{A} {T['robot']} {robot_iri_} .\n"
            f"{A} {T['inEpisode']} {log.episode_iri(a.episode)} .")
        if a.outcome is not None:
            add(f"{A} {T['outcome']} {literal(a.outcome)} .")
        if a.note:
            add(f"{A} {T['outcomeNote']} {literal(a.note)} .")
        for stamp, pred in ((a.start_ns, STARTED), (a.end_ns, ENDED)):
            if stamp is not None:
                add(f"{A} {pred} {datetimes(np.array([stamp]))[0]} .")
        for pose, names in ((a.start_pose, ("startRobotX", "startRobotY", "startRobotYaw")),
                            (a.end_pose, ("endRobotX", "endRobotY", "endRobotYaw"))):
            if pose is not None:
                add("\n".join(f"{A} {T[n]} {dbl(v)} ." for n, v in zip(names, pose)))
        for topic, index in a.messages:
            M = log.message_iri(topic, index)
            add(f"{A} {DERIVED_FROM} {M} .")
            if (topic, index) not in seen:
                seen.add((topic, index))
                add(f"{M} {RDF_TYPE} {T['LogMessage']} .\n{M} {T['inLog']} {L} .\n{M} {T['topic']} {literal(topic)} .\n"
                    f"{M} {T['messageIndex']} \"{index}\"{_INT} .")
    return "\n".join(out)
