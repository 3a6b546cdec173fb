"""Hand-written CDR (XCDR1, little endian) encoders for the message types the recorder writes.

Why not ``mcap_ros2``'s generic encoder: it walks the message definition for every field of every message,
which made CDR encoding most of a 41-day recording's time. These encoders write the same bytes (the
tests compare them with ``mcap_ros2``'s output and decode the logs with ``mcap_ros2.reader``) at a
fraction of the cost. Field order and types follow ``sim.rosmsg``.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence

_HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


class Encoder:
    """A CDR buffer; alignment is relative to the end of the 4-byte encapsulation header."""

    __slots__ = ("b",)

    def __init__(self) -> None:
        self.b = bytearray(_HEADER)

    def _align(self, n: int) -> None:
        pad = -(len(self.b) - 4) % n
        if pad:
            self.b += b"\x00" * pad

    def u32(self, v: int) -> None:
        self._align(4)
        self.b += _U32.pack(v)

    def u8(self, v: int) -> None:
        self.b.append(v)

    def boolean(self, v: bool) -> None:
        self.b.append(1 if v else 0)

    def f64(self, *values: float) -> None:
        self._align(8)
        self.b += struct.pack(f"<{len(values)}d", *values)

    def f64_seq(self, values: Sequence[float]) -> None:
        self.u32(len(values))
        if values:
            self.f64(*values)

    def string(self, s: str) -> None:
        raw = s.encode()
        self.u32(len(raw) + 1)
        self.b += raw
        self.b.append(0)

    def string_seq(self, values: Sequence[str]) -> None:
        self.u32(len(values))
        for s in values:
            self.string(s)

    def bytes_seq(self, data: bytes) -> None:
        self.u32(len(data))
        self.b += data

    def header(self, t_ns: int, frame_id: str) -> None:
        self._align(4)
        self.b += _STAMP.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        self.string(frame_id)

    def done(self) -> bytes:
        return bytes(self.b)


Transform = tuple[str, str, Sequence[float], Sequence[float]]  # parent, child, (x, y, z), (qx, qy, qz, qw)


def tf_message(t_ns: int, transforms: Sequence[Transform]) -> bytes:
    """tf2_msgs/TFMessage, every transform stamped ``t_ns``."""
    e = Encoder()
    e.u32(len(transforms))
    for parent, child, t, q in transforms:
        e.header(t_ns, parent)
        e.string(child)
        e.f64(t[0], t[1], t[2], q[0], q[1], q[2], q[3])
    return e.done()


def joint_state(t_ns: int, frame_id: str, names: Sequence[str], positions: Sequence[float]) -> bytes:
    """sensor_msgs/JointState with positions only (velocity and effort empty)."""
    e = Encoder()
    e.header(t_ns, frame_id)
    e.string_seq(names)
    e.f64_seq(positions)
    e.u32(0)
    e.u32(0)
    return e.done()


def camera_info(t_ns: int, frame_id: str, height: int, width: int, distortion_model: str, d: Sequence[float],
                k: Sequence[float], r: Sequence[float], p: Sequence[float]) -> bytes:
    e = Encoder()
    e.header(t_ns, frame_id)
    e.u32(height)
    e.u32(width)
    e.string(distortion_model)
    e.f64_seq(d)
    e.f64(*k)
    e.f64(*r)
    e.f64(*p)
    e.u32(0)  # binning_x
    e.u32(0)  # binning_y
    for _ in range(4):  # roi: x_offset, y_offset, height, width
        e.u32(0)
    e.boolean(False)  # roi.do_rectify
    return e.done()


def compressed_image(t_ns: int, frame_id: str, fmt: str, data: bytes) -> bytes:
    e = Encoder()
    e.header(t_ns, frame_id)
    e.string(fmt)
    e.bytes_seq(data)
    return e.done()


def image(t_ns: int, frame_id: str, height: int, width: int, encoding: str, is_bigendian: int, step: int,
          data: bytes) -> bytes:
    e = Encoder()
    e.header(t_ns, frame_id)
    e.u32(height)
    e.u32(width)
    e.string(encoding)
    e.u8(is_bigendian)
    e.u32(step)
    e.bytes_seq(data)
    return e.done()


def string_msg(data: str) -> bytes:
    e = Encoder()
    e.string(data)
    return e.done()


_IDENTITY_Q = (0.0, 0.0, 0.0, 1.0)
_ZERO_COV = (0.0,) * 36


class Det:
    """The fields of one detection the encoders need (positions in the camera frame)."""

    __slots__ = ("class_id", "score", "center", "size", "bbox", "id")

    def __init__(self, class_id: str, score: float, center: Sequence[float], size: Sequence[float],
                 bbox: Sequence[float] | None, det_id: str) -> None:
        self.class_id, self.score, self.center, self.size, self.bbox, self.id = class_id, score, center, size, bbox, det_id


def _hypothesis(e: Encoder, d: Det) -> None:
    e.u32(1)  # results: one hypothesis per detection
    e.string(d.class_id)
    e.f64(d.score)
    c = d.center
    e.f64(c[0], c[1], c[2], *_IDENTITY_Q)  # pose.pose
    e.f64(*_ZERO_COV)  # pose.covariance


def detection_3d_array(t_ns: int, frame_id: str, detections: Sequence[Det]) -> bytes:
    e = Encoder()
    e.header(t_ns, frame_id)
    e.u32(len(detections))
    for d in detections:
        e.header(t_ns, frame_id)
        _hypothesis(e, d)
        c, s = d.center, d.size
        e.f64(c[0], c[1], c[2], *_IDENTITY_Q, s[0], s[1], s[2])  # bbox.center, bbox.size
        e.string(d.id)
    return e.done()


def detection_2d_array(t_ns: int, frame_id: str, detections: Sequence[Det]) -> bytes:
    e = Encoder()
    e.header(t_ns, frame_id)
    e.u32(len(detections))
    for d in detections:
        e.header(t_ns, frame_id)
        _hypothesis(e, d)
        u0, v0, u1, v1 = d.bbox or (0.0, 0.0, 0.0, 0.0)
        e.f64((u0 + u1) / 2, (v0 + v1) / 2, 0.0, u1 - u0, v1 - v0)  # center.position.x/y, theta, size_x, size_y
        e.string(d.id)
    return e.done()
