"""The robot's own actions and their outcomes, logged as ROS 2 MCAP with the recorder's writer.

Topics: ``/tidy/actions`` (``std_msgs/msg/String``, one JSON object per action start and end:
``{"event": "action_start"|"action_end", "index", "action", "args", "outcome", "note", "t_ns"}``) and
``/tf`` (``map -> base_link`` at each start and end). Times are the simulation clock from ``start_ns``.
``records`` keeps the same entries as dicts, for writing back into episodic memory.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from sim import cdr
from sim.env import HomeEnv
from sim.mcaplog import FRAME_BASE, FRAME_MAP, LIBRARY
from sim.rosmsg import definition, schema_name

TOPIC_ACTIONS = "/tidy/actions"
TOPIC_TF = "/tf"
#: 2026-01-05T00:00:00Z, the recorder's default start, so both kinds of log share a clock.
DEFAULT_START_NS = 1_767_571_200_000_000_000


@dataclass
class ActionLog:
    """Writes to ``path`` (or only keeps ``records`` when path is None). Call ``close`` when done."""

    path: Path | None
    start_ns: int = DEFAULT_START_NS
    records: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._w = self._fh = None
        self._index = 0
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "wb")
            self._w = McapWriter(self._fh, compression=CompressionType.ZSTD)
            self._w.start(profile="ros2", library=LIBRARY)
            schemas = {t: self._w.register_schema(schema_name(t), SchemaEncoding.ROS2, definition(t).encode())
                       for t in ("std_msgs/String", "tf2_msgs/TFMessage")}
            self._channels = {
                TOPIC_ACTIONS: self._w.register_channel(TOPIC_ACTIONS, MessageEncoding.CDR, schemas["std_msgs/String"]),
                TOPIC_TF: self._w.register_channel(TOPIC_TF, MessageEncoding.CDR, schemas["tf2_msgs/TFMessage"]),
            }
            self._seq = {TOPIC_ACTIONS: 0, TOPIC_TF: 0}

    def _t(self, env: HomeEnv) -> int:
        return self.start_ns + int(round(env.data.time * 1e9))

    def _write(self, topic: str, data: bytes, t_ns: int) -> None:
        if self._w is None:
            return
        self._w.add_message(self._channels[topic], log_time=t_ns, publish_time=t_ns, data=data,
                            sequence=self._seq[topic])
        self._seq[topic] += 1

    def _event(self, event: str, action: str, args: tuple[str, ...], env: HomeEnv, outcome=None,
               note: str = "") -> dict:
        t = self._t(env)
        x, y, yaw = env.base_pose()
        rec = {"event": event, "index": self._index, "action": action, "args": list(args), "t_ns": t,
               "base": [round(x, 4), round(y, 4), round(yaw, 4)]}
        if outcome is not None:
            rec["outcome"] = outcome.value
            rec["note"] = note
        self.records.append(rec)
        self._write(TOPIC_ACTIONS, cdr.string_msg(json.dumps(rec, sort_keys=True)), t)
        self._write(TOPIC_TF, cdr.tf_message(t, [(FRAME_MAP, FRAME_BASE, (x, y, 0.0),
                                                  (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))]), t)
        return rec

    def start(self, action: str, args: tuple[str, ...], env: HomeEnv) -> None:
        self._event("action_start", action, args, env)

    def end(self, action: str, args: tuple[str, ...], outcome, env: HomeEnv, note: str = "") -> None:
        self._event("action_end", action, args, env, outcome, note)
        self._index += 1

    @property
    def actions(self) -> list[dict]:
        """One record per finished action (the end events)."""
        return [r for r in self.records if r["event"] == "action_end"]

    def close(self) -> None:
        if self._w is not None:
            self._w.finish()
            self._fh.close()
            self._w = None

    def __enter__(self) -> ActionLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
