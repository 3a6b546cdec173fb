"""Logging: one day of the robot's life as a ROS 2 MCAP file (CDR encoding, standard message types).

Topics and frames are documented in ``sim/README.md``. Files are deterministic: log times come from the
simulation clock only, and the writer's options (zstd chunks of a fixed size) do not depend on the run.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from sim import cdr, robot
from sim.perception import Detection
from sim.rosmsg import definition, schema_name

LIBRARY = "tidykb-sim (mcap python writer, CDR encoders in sim/cdr.py)"

FRAME_MAP, FRAME_ODOM, FRAME_BASE = "map", "odom", "base_link"
FRAME_TORSO, FRAME_PAN, FRAME_TILT = "torso_lift_link", "head_pan_link", "head_tilt_link"
FRAME_CAMERA, FRAME_OPTICAL = "head_camera_link", "head_camera_optical_frame"

TOPIC_TF, TOPIC_TF_STATIC = "/tf", "/tf_static"
TOPIC_JOINTS, TOPIC_DOORS = "/joint_states", "/door_states"
TOPIC_CAMERA_INFO = "/head_camera/camera_info"
TOPIC_RGB = "/head_camera/rgb/image_raw/compressed"
TOPIC_DEPTH = "/head_camera/depth/image_raw"
TOPIC_DETECTIONS = "/detections"
TOPIC_PATROL = "/patrol"

_IDENTITY = (0.0, 0.0, 0.0, 1.0)
# head_camera_link (x forward) -> optical frame (z forward, x right, y down): rpy (-pi/2, 0, -pi/2).
_OPTICAL_Q = (-0.5, 0.5, -0.5, 0.5)


def _yaw_q(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


class DayLog:
    """A writer for one day's MCAP file. Use as a context manager; every ``log_*`` takes a sim time in ns."""

    TYPES = ("tf2_msgs/TFMessage", "sensor_msgs/JointState", "sensor_msgs/CameraInfo", "sensor_msgs/CompressedImage",
             "sensor_msgs/Image", "vision_msgs/Detection2DArray", "vision_msgs/Detection3DArray", "std_msgs/String")

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh = open(path, "wb")
        self._w = McapWriter(self._fh, chunk_size=4 * 1024 * 1024, compression=CompressionType.ZSTD)
        self._w.start(profile="ros2", library=LIBRARY)
        self._schemas = {t: self._w.register_schema(schema_name(t), SchemaEncoding.ROS2, definition(t).encode())
                         for t in self.TYPES}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._K = robot.INTRINSICS

    def __enter__(self) -> "DayLog":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._fh.closed:
            return
        self._w.finish()
        self._fh.close()

    def _write(self, topic: str, type_name: str, data: bytes, t_ns: int) -> None:
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = self._w.register_channel(topic, MessageEncoding.CDR,
                                                                       self._schemas[type_name])
        seq = self.counts.get(topic, 0)
        self._w.add_message(channel, log_time=t_ns, data=data, publish_time=t_ns, sequence=seq)
        self.counts[topic] = seq + 1

    # -- transforms and joints --------------------------------------------------------------------------------
    def log_tf_static(self, t_ns: int) -> None:
        data = cdr.tf_message(t_ns, [(FRAME_TILT, FRAME_CAMERA, robot.TILT_TO_CAMERA, _IDENTITY),
                                     (FRAME_CAMERA, FRAME_OPTICAL, (0.0, 0.0, 0.0), _OPTICAL_Q)])
        self._write(TOPIC_TF_STATIC, "tf2_msgs/TFMessage", data, t_ns)

    def log_tf(self, t_ns: int, map_to_odom: Sequence[float], odom_to_base: Sequence[float], torso: float,
               pan: float, tilt: float) -> None:
        """The dynamic tree: map->odom (localization), odom->base_link (odometry), torso and head joints."""
        bt = robot.BASE_TO_TORSO
        data = cdr.tf_message(t_ns, [
            (FRAME_MAP, FRAME_ODOM, (map_to_odom[0], map_to_odom[1], 0.0), _yaw_q(map_to_odom[2])),
            (FRAME_ODOM, FRAME_BASE, (odom_to_base[0], odom_to_base[1], 0.0), _yaw_q(odom_to_base[2])),
            (FRAME_BASE, FRAME_TORSO, (bt[0], bt[1], bt[2] + torso), _IDENTITY),
            (FRAME_TORSO, FRAME_PAN, robot.TORSO_TO_HEAD_PAN, _yaw_q(pan)),
            (FRAME_PAN, FRAME_TILT, robot.HEAD_PAN_TO_TILT, (0.0, math.sin(tilt / 2), 0.0, math.cos(tilt / 2))),
        ])
        self._write(TOPIC_TF, "tf2_msgs/TFMessage", data, t_ns)

    def log_joint_states(self, t_ns: int, names: Sequence[str], positions: Sequence[float],
                         topic: str = TOPIC_JOINTS) -> None:
        self._write(topic, "sensor_msgs/JointState",
                    cdr.joint_state(t_ns, "", names, [float(p) for p in positions]), t_ns)

    # -- camera -----------------------------------------------------------------------------------------------
    def log_camera_info(self, t_ns: int) -> None:
        K = self._K
        data = cdr.camera_info(t_ns, FRAME_OPTICAL, K.height, K.width, "plumb_bob", [0.0] * 5, K.K,
                               [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                               [K.fx, 0.0, K.cx, 0.0, 0.0, K.fy, K.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
        self._write(TOPIC_CAMERA_INFO, "sensor_msgs/CameraInfo", data, t_ns)

    def log_rgb_jpeg(self, t_ns: int, jpeg: bytes) -> None:
        self._write(TOPIC_RGB, "sensor_msgs/CompressedImage", cdr.compressed_image(t_ns, FRAME_OPTICAL, "jpeg", jpeg), t_ns)

    def log_depth(self, t_ns: int, depth_m: np.ndarray) -> None:
        """Depth as 16UC1 millimetres (0 = no return), the usual OpenNI/RealSense encoding."""
        lo, hi = robot.DEPTH_RANGE
        mm = np.where((depth_m > lo) & (depth_m < hi), np.round(depth_m * 1000.0), 0).astype("<u2")
        h, w = mm.shape
        self._write(TOPIC_DEPTH, "sensor_msgs/Image",
                    cdr.image(t_ns, FRAME_OPTICAL, h, w, "16UC1", 0, w * 2, mm.tobytes()), t_ns)

    # -- detections -------------------------------------------------------------------------------------------
    @staticmethod
    def _dets(detections: Sequence[Detection], ids: Sequence[str]) -> list[cdr.Det]:
        return [cdr.Det(d.class_id, float(d.score), d.center, d.size, d.bbox, i) for d, i in zip(detections, ids)]

    def log_detections_3d(self, t_ns: int, detections: Sequence[Detection], ids: Sequence[str]) -> None:
        data = cdr.detection_3d_array(t_ns, FRAME_OPTICAL, self._dets(detections, ids))
        self._write(TOPIC_DETECTIONS, "vision_msgs/Detection3DArray", data, t_ns)

    def log_detections_2d(self, t_ns: int, detections: Sequence[Detection], ids: Sequence[str]) -> None:
        data = cdr.detection_2d_array(t_ns, FRAME_OPTICAL, self._dets(detections, ids))
        self._write(TOPIC_DETECTIONS, "vision_msgs/Detection2DArray", data, t_ns)

    # -- episodes ---------------------------------------------------------------------------------------------
    def log_patrol_event(self, t_ns: int, payload: dict) -> None:
        """A patrol/episode marker: std_msgs/String carrying a small JSON object (see README)."""
        self._write(TOPIC_PATROL, "std_msgs/String", cdr.string_msg(json.dumps(payload, sort_keys=True)), t_ns)
