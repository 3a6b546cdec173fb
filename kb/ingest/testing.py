"""Write ROS 2 MCAP logs with the real writer, for tests and benchmarks (no committed binary fixtures).

:class:`LogWriter` writes the standard message types ingest reads. :func:`write_patrol_log` writes a whole
synthetic patrol: a robot driving a straight line while turning at a constant rate (so TF interpolation
is exact), a camera on a fixed mount, objects at known map positions and their detections, 3D (fast
mode) or 2D boxes with rendered depth images (render mode).
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap_ros2.writer import Writer

from kb.ingest import cdr, msgdefs

NS = 1_000_000_000


def _time(stamp_ns: int) -> dict:
    return {"sec": int(stamp_ns // NS), "nanosec": int(stamp_ns % NS)}


def _header(stamp_ns: int, frame: str) -> dict:
    return {"stamp": _time(stamp_ns), "frame_id": frame}


def quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def quat_matrix(q: Sequence[float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# base_link -> camera optical frame: camera 1.2 m up, 0.1 m forward, looking along base x
# (optical frame: z forward, x right, y down), i.e. the REP 103 optical rotation.
OPTICAL_Q = (-0.5, 0.5, -0.5, 0.5)
CAMERA_T = (0.1, 0.0, 1.2)


class LogWriter:
    """A thin layer over ``mcap_ros2.writer.Writer`` with one method per message kind."""

    def __init__(self, path: str | Path, *, chunk_size: int = 1024 * 64) -> None:
        self._fh = open(path, "wb")
        self.writer = Writer(self._fh, chunk_size=chunk_size)
        self._schemas: dict[str, object] = {}
        self._per_topic: dict[str, int] = {}
        self.count = 0

    def schema(self, ros_type: str):
        if ros_type not in self._schemas:
            self._schemas[ros_type] = self.writer.register_msgdef(ros_type, msgdefs.schema_text(ros_type))
        return self._schemas[ros_type]

    def write(self, topic: str, ros_type: str, message: dict, log_time: int) -> int:
        """Write one message; returns its index on its topic (what ``tidy:messageIndex`` records)."""
        self.writer.write_message(topic, self.schema(ros_type), message, log_time=log_time)
        self.count += 1
        index = self._per_topic.get(topic, 0)
        self._per_topic[topic] = index + 1
        return index

    def write_raw(self, topic: str, ros_type: str | None, data: bytes, log_time: int) -> None:
        """A message record with arbitrary payload bytes; ``ros_type=None`` declares the topic with no schema."""
        if topic not in self.writer._channel_ids:
            schema_id = self.schema(ros_type).id if ros_type else 0
            self.writer._channel_ids[topic] = self.writer._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schema_id)
        self.writer._writer.add_message(channel_id=self.writer._channel_ids[topic], log_time=log_time,
                                        publish_time=log_time, data=data)
        self.count += 1

    def tf(self, stamp: int, transforms: Sequence[tuple[str, str, Sequence[float], Sequence[float]]], *,
           static: bool = False, log_time: int | None = None) -> int:
        msg = {"transforms": [{"header": _header(stamp, parent), "child_frame_id": child,
                               "transform": {"translation": dict(zip("xyz", map(float, t))),
                                             "rotation": dict(zip("xyzw", map(float, q)))}}
                              for parent, child, t, q in transforms]}
        return self.write("/tf_static" if static else "/tf", "tf2_msgs/msg/TFMessage", msg,
                          stamp if log_time is None else log_time)

    def camera_info(self, stamp: int, frame: str, K: Sequence[float], width: int, height: int) -> int:
        fx, fy, cx, cy = K
        return self.write("/camera/camera_info", "sensor_msgs/msg/CameraInfo", {
            "header": _header(stamp, frame), "height": height, "width": width, "distortion_model": "plumb_bob",
            "d": [0.0] * 5, "k": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], "p": [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }, stamp)

    def depth(self, stamp: int, frame: str, image: np.ndarray) -> int:
        img = np.ascontiguousarray(image, dtype="<f4")
        h, w = img.shape
        return self.write("/camera/depth/image_raw", "sensor_msgs/msg/Image", {
            "header": _header(stamp, frame), "height": h, "width": w, "encoding": "32FC1", "is_bigendian": 0,
            "step": w * 4, "data": img.tobytes()}, stamp)

    def detections_3d(self, stamp: int, frame: str, dets: Sequence[tuple[str, float, Sequence[float]]],
                      topic: str = "/detections") -> int:
        return self.write(topic, "vision_msgs/msg/Detection3DArray", {
            "header": _header(stamp, frame),
            "detections": [{"header": _header(stamp, frame),
                            "results": [{"hypothesis": {"class_id": label, "score": float(score)}}],
                            "bbox": {"center": {"position": dict(zip("xyz", map(float, p)))},
                                     "size": {"x": 0.1, "y": 0.1, "z": 0.1}}}
                           for label, score, p in dets]}, stamp)

    def detections_2d(self, stamp: int, frame: str,
                      dets: Sequence[tuple[str, float, tuple[float, float, float, float]]],
                      topic: str = "/detections") -> int:
        return self.write(topic, "vision_msgs/msg/Detection2DArray", {
            "header": _header(stamp, frame),
            "detections": [{"header": _header(stamp, frame),
                            "results": [{"hypothesis": {"class_id": label, "score": float(score)}}],
                            "bbox": {"center": {"position": {"x": float(cx), "y": float(cy)}},
                                     "size_x": float(w), "size_y": float(h)}}
                           for label, score, (cx, cy, w, h) in dets]}, stamp)

    def episode(self, stamp: int, event: str, name: str, **extra: object) -> int:
        return self.write("/episode", "std_msgs/msg/String",
                          {"data": json.dumps({"event": event, "episode": name, **extra})}, stamp)

    def joint_states(self, stamp: int, names: Sequence[str], positions: Sequence[float]) -> int:
        return self.write("/joint_states", "sensor_msgs/msg/JointState", {
            "header": _header(stamp, ""), "name": list(names), "position": [float(p) for p in positions]}, stamp)

    def close(self) -> None:
        self.writer.finish()
        self._fh.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Truth:
    """What a synthetic log holds: each detection's message index (on its topic), k, label and true map
    position, and the number of messages."""

    detections: list[tuple[int, int, str, np.ndarray]] = field(default_factory=list)
    messages: int = 0


@dataclass(frozen=True)
class Patrol:
    start_ns: int = 1_709_280_000 * NS   # 2024-03-01T08:00:00Z
    duration_s: float = 20.0
    tf_hz: float = 10.0
    detection_hz: float = 2.0
    start_xy: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.1, 0.05)
    yaw0: float = 0.0
    yaw_rate: float = 0.05
    odom_offset: tuple[float, float, float] = (0.5, -0.2, 0.1)  # map -> odom (x, y, yaw)

    def base_pose(self, t_s: float) -> tuple[float, float, float]:
        """map -> base_link at t seconds after start."""
        return (self.start_xy[0] + self.velocity[0] * t_s, self.start_xy[1] + self.velocity[1] * t_s,
                self.yaw0 + self.yaw_rate * t_s)


def camera_to_map(patrol: Patrol, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) mapping optical-frame points into the map at t seconds."""
    x, y, yaw = patrol.base_pose(t_s)
    R_base = quat_matrix(quat_yaw(yaw))
    R = R_base @ quat_matrix(OPTICAL_Q)
    t = R_base @ np.array(CAMERA_T) + np.array([x, y, 0.0])
    return R, t


def _odom_chain(patrol: Patrol, t_s: float) -> list[tuple[str, str, tuple, tuple]]:
    """map->odom (fixed offset) and odom->base_link such that map->base_link is the patrol pose."""
    ox, oy, oyaw = patrol.odom_offset
    x, y, yaw = patrol.base_pose(t_s)
    c, s = math.cos(-oyaw), math.sin(-oyaw)
    dx, dy = x - ox, y - oy
    return [("map", "odom", (ox, oy, 0.0), quat_yaw(oyaw)),
            ("odom", "base_link", (c * dx - s * dy, s * dx + c * dy, 0.0), quat_yaw(yaw - oyaw))]


def write_patrol_log(path: str | Path, objects: Sequence[tuple[str, Sequence[float]]], *,
                     patrol: Patrol = Patrol(), mode: str = "3d", episodes: bool = True,
                     image_size: tuple[int, int] = (160, 120), focal: float = 120.0,
                     chunk_size: int = 64 * 1024, extra=None) -> Truth:
    """A patrol log. Every detection tick sees every object in front of the camera.

    ``mode="3d"``: Detection3DArray with exact optical-frame positions. ``mode="2d"``: Detection2DArray
    boxes and a rendered depth image (spheres of radius 0.05 m on a back wall at 6 m).
    ``extra(log, t0)`` may add messages at the start (tests use it to plant bad input).
    """
    truth = Truth()
    width, height = image_size
    K = (focal, focal, width / 2.0 - 0.5, height / 2.0 - 0.5)
    with LogWriter(path, chunk_size=chunk_size) as log:
        t0 = patrol.start_ns
        if extra is not None:
            extra(log, t0)
        log.tf(t0, [("base_link", "camera_link", CAMERA_T, (0, 0, 0, 1)),
                    ("camera_link", "camera_optical_frame", (0, 0, 0), OPTICAL_Q)], static=True)
        if mode == "2d":
            log.camera_info(t0, "camera_optical_frame", K, width, height)
        if episodes:
            log.episode(t0, "start", "patrol-1", robot="tiago")
        n_tf = int(patrol.duration_s * patrol.tf_hz) + 1
        tf_times = [t0 + int(i * NS / patrol.tf_hz) for i in range(n_tf)]
        det_period = NS / patrol.detection_hz
        det_times = [t0 + int((j + 0.37) * det_period) for j in range(int(patrol.duration_s * patrol.detection_hz))]
        events = [(t, "tf") for t in tf_times] + [(t, "det") for t in det_times]
        events.sort(key=lambda e: (e[0], e[1] == "det"))
        for stamp, kind in events:
            t_s = (stamp - t0) / NS
            if kind == "tf":
                log.tf(stamp, _odom_chain(patrol, t_s))
                log.joint_states(stamp, ["head_pan"], [0.0])
                continue
            R, t = camera_to_map(patrol, t_s)
            visible = []
            for label, pos in objects:
                p_cam = R.T @ (np.asarray(pos, dtype=float) - t)
                if p_cam[2] > 0.3:
                    visible.append((label, np.asarray(pos, dtype=float), p_cam))
            if mode == "3d":
                index = log.detections_3d(stamp, "camera_optical_frame",
                                          [(label, 0.9, p) for label, _, p in visible])
                truth.detections += [(index, k, label, pos) for k, (label, pos, _) in enumerate(visible)]
            else:
                image = np.full((height, width), 6.0, dtype=np.float32)
                boxes = []
                for label, pos, p in visible:
                    u, v = K[0] * p[0] / p[2] + K[2], K[1] * p[1] / p[2] + K[3]
                    r_px = focal * 0.05 / p[2]
                    _draw_sphere(image, K, p, 0.05)
                    boxes.append((label, 0.8, (u, v, 2 * r_px, 2 * r_px), pos))
                log.depth(stamp, "camera_optical_frame", image)
                kept = [b for b in boxes if 0 <= b[2][0] < width and 0 <= b[2][1] < height]
                index = log.detections_2d(stamp, "camera_optical_frame", [(lb, sc, box) for lb, sc, box, _ in kept])
                truth.detections += [(index, k, b[0], b[3]) for k, b in enumerate(kept)]
        if episodes:
            log.episode(tf_times[-1], "end", "patrol-1")
        truth.messages = log.count
    return truth


def _draw_sphere(image: np.ndarray, K: tuple[float, float, float, float], center: np.ndarray, r: float) -> None:
    """Ray-cast a sphere (camera frame) into a depth image, nearest surface wins."""
    h, w = image.shape
    fx, fy, cx, cy = K
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    d = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u, dtype=float)], axis=-1)
    # |s d - c|^2 = r^2 -> s^2 |d|^2 - 2 s d.c + |c|^2 - r^2 = 0, depth z = s (d_z = 1)
    a = np.sum(d * d, axis=-1)
    b = -2 * (d @ center)
    c = center @ center - r * r
    disc = b * b - 4 * a * c
    hit = disc >= 0
    s = np.where(hit, (-b - np.sqrt(np.where(hit, disc, 0))) / (2 * a), np.inf)
    image[:] = np.where(hit & (s > 0) & (s < image), s, image)


def top_level_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of each top-level record of an MCAP file, up to its Footer, read the plain
    way (no checks): where tests aim their damage."""
    import struct

    pos, out = 8, []
    while pos + 9 <= len(data) - 8:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, opcode, length))
        if opcode == 0x02:  # Footer
            break
        pos += 9 + length
    return out


def official_reader_accepts(path: str | Path) -> bool:
    """Whether the official mcap reader (CRCs validated) reads the whole file: every record, then every
    message through the summary. What strict ingest is measured against."""
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh, validate_crcs=True)
            for _ in reader.iter_messages():
                pass
            reader.get_summary()
        with open(path, "rb") as fh:
            for _ in StreamReader(fh, validate_crcs=True).records:
                pass
    except Exception:  # noqa: BLE001 - any error of the official reader is a detection
        return False
    return True


def store_snapshot(store) -> "Dataset":
    """A store's content, canonicalised: equal snapshots mean isomorphic datasets."""
    from pyoxigraph import CanonicalizationAlgorithm, Dataset

    dataset = Dataset(store.quads())
    dataset.canonicalize(CanonicalizationAlgorithm.UNSTABLE)
    return dataset


# -- the same messages as rosbag2 and ROS 1 write them (the ``rosbags`` package, an independent writer) -----
def write_bag(mcap_path: str | Path, out: str | Path, *, storage: str = "mcap", compression: str = "",
              split: int = 1, ros1: bool = False, frames: dict[str, str] | None = None,
              labels: dict[str, str] | None = None,
              topic_frames: dict[str, dict[str, str]] | None = None) -> Path:
    """Every message of an MCAP log (the sim's, say), rewritten by ``rosbags``' own writers.

    ``ros1``: one ROS 1 ``.bag`` file at ``out`` (messages converted from CDR by ``rosbags``, headers
    gaining ROS 1's ``seq``). Otherwise a rosbag2 folder at ``out``: ``storage`` ``mcap`` or ``sqlite3``,
    ``compression`` ``""``, ``"file"`` or ``"message"`` (zstd), ``split`` files as ``ros2 bag record
    --max-bag-duration`` writes them: consecutive stretches of time, each its own storage file, listed in
    one ``metadata.yaml`` (``rosbags`` does not split, so each stretch is written as its own bag and the
    metadata of the parts is merged the way rosbag2's does; ``/tf_static`` is then only in the first).

    ``frames`` renames TF frames and header frames (``{"base_link": "base_footprint"}``: a robot with
    other frame names) and ``labels`` detector labels (``{"bottle": "44"}``: numeric class ids), both by
    decoding and re-encoding the messages through ``rosbags``; ``topic_frames`` renames frames in one
    topic's messages only (``{"/camera/depth/image_raw": {"camera_optical_frame": "depth_frame"}}``)."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer as Writer2
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from kb.ingest.reader import LogReader

    reader = LogReader(mcap_path)
    messages = list(reader)
    types: dict[str, str] = {}
    for m in messages:
        schema = reader.schemas[reader.channels[m.channel_id].schema_id]
        types.setdefault(m.topic, schema.name)
    store = get_typestore(Stores.EMPTY)
    typs: dict = {}
    for schema in reader.schemas.values():
        typs.update(get_types_from_msg(schema.data.decode(), cdr.canonical(schema.name)))
    store.register(typs)
    if frames or labels or topic_frames:
        messages = [m._replace(data=bytes(_rename(store, m, {**(frames or {}), **(topic_frames or {}).get(m.topic, {})},
                                                  labels or {}))) for m in messages]
    topics = list(dict.fromkeys(m.topic for m in messages))
    out = Path(out)
    if ros1:
        # ROS 1's types: noetic's (std_msgs/Header with seq), plus the log's own for what noetic lacks.
        noetic = get_typestore(Stores.ROS1_NOETIC)
        noetic.register({k: v for k, v in typs.items() if k not in noetic.fielddefs})
        with Writer1(out) as writer:
            conns = {t: writer.add_connection(t, cdr.canonical(types[t]), typestore=noetic) for t in topics}
            for m in messages:
                name = cdr.canonical(m.type)
                msg = _to_ros1(noetic, store.deserialize_cdr(m.data, name))
                writer.write(conns[m.topic], m.log_time, noetic.serialize_ros1(msg, name))
        return out
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    bounds = [messages[len(messages) * i // split].log_time for i in range(1, split)] if split > 1 else []
    parts: list[list] = [[] for _ in range(split)]
    for m in messages:
        parts[sum(m.log_time >= b for b in bounds)].append(m)
    out.mkdir(parents=True)
    metas = []
    for i, part in enumerate(parts):
        where = out / f".part{i}"
        writer = Writer2(where, version=9, storage_plugin=plugin)
        if compression:
            writer.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
        with writer:
            conns = {t: writer.add_connection(t, cdr.canonical(types[t]), typestore=store) for t in topics}
            for m in part:
                writer.write(conns[m.topic], m.log_time, m.data)
        meta = yaml.safe_load((where / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        (name,) = meta["relative_file_paths"]
        target = f"{out.name}_{i}{name[len(where.name):]}"
        (where / name).rename(out / target)
        meta["relative_file_paths"] = [target]
        meta["files"][0]["path"] = target
        metas.append(meta)
        for leftover in where.iterdir():
            leftover.unlink()
        where.rmdir()
    merged = metas[0]
    for meta in metas[1:]:
        merged["relative_file_paths"] += meta["relative_file_paths"]
        merged["files"] += meta["files"]
        merged["message_count"] += meta["message_count"]
        for mine, theirs in zip(merged["topics_with_message_count"], meta["topics_with_message_count"]):
            mine["message_count"] += theirs["message_count"]
    first = min(m["starting_time"]["nanoseconds_since_epoch"] for m in metas if m["message_count"])
    last = max(m["starting_time"]["nanoseconds_since_epoch"] + m["duration"]["nanoseconds"] for m in metas
               if m["message_count"])
    merged["starting_time"] = {"nanoseconds_since_epoch": first}
    merged["duration"] = {"nanoseconds": last - first}
    (out / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": merged}, sort_keys=False))
    return out


def _to_ros1(noetic, obj: object) -> object:
    """A rosbags ROS 2 message object as the ROS 1 type of the same name (a header gains ``seq`` 0)."""
    if isinstance(obj, list):
        return [_to_ros1(noetic, o) for o in obj]
    if not hasattr(obj, "__dataclass_fields__"):
        return obj
    cls = noetic.types[obj.__msgtype__]
    values = {f: _to_ros1(noetic, getattr(obj, f)) for f in obj.__dataclass_fields__ if hasattr(obj, f)}
    # ROS 1 names some fields in capitals (CameraInfo's K, D, R, P); a field ROS 2 lacks (seq) is 0.
    return cls(**{f: values.get(f, values.get(f.lower(), 0)) for f in cls.__dataclass_fields__})


def _rename(store, m, frames: dict[str, str], labels: dict[str, str]):
    """A message with its frame names and detector labels replaced (decoded and re-encoded by rosbags)."""
    name = cdr.canonical(m.type)
    msg = store.deserialize_cdr(m.data, name)

    def visit(obj: object) -> None:
        if isinstance(obj, list):
            for item in obj:
                visit(item)
            return
        if not hasattr(obj, "__dataclass_fields__"):
            return
        for field_name in obj.__dataclass_fields__:
            value = getattr(obj, field_name)
            if field_name in ("frame_id", "child_frame_id") and isinstance(value, str):
                setattr(obj, field_name, frames.get(value.lstrip("/"), value))
            elif field_name == "class_id" and isinstance(value, str):
                setattr(obj, field_name, labels.get(value, value))
            else:
                visit(value)
    visit(msg)
    return store.serialize_cdr(msg, name)
