"""Hand-written CDR decoders for the message types ingest reads, straight into the plain values it needs.

Why: ``mcap_ros2``'s generic decoder walks the message definition for every field of every message and
builds a Python object per nested message (~0.5 ms per message); it was most of the time of reading a
41-day memory. These decoders read the same bytes (XCDR1 little endian, the ROS 2 default) with
precompiled ``struct`` formats. They are used only for a channel whose schema has exactly the standard
(Humble) layout of :mod:`kb.ingest.msgdefs` (compared field by field, comments and defaults ignored) and
a little-endian payload; anything else goes through ``mcap_ros2`` and is converted to the same values by the
``*_from_ros`` functions, so the rest of ingest sees one representation. TF messages, most of a log,
are read by :class:`TFLayout` once their layout is known (one ``struct`` call for the whole message).
``tests/kb/ingest/test_cdr.py`` checks both paths agree on every message of real logs.

Values:
  * TF: a list of ``(parent, child, stamp_ns, tx, ty, tz, qx, qy, qz, qw)``
  * detection arrays: ``(stamp_ns, frame, [(stamp_ns, frame, (label, score) | None, geometry), ...])`` where
    geometry is the 3D point (bbox centre, or the first hypothesis' pose when the centre is all zeros) or the
    2D box ``(cx, cy, size_x, size_y)``; the hypothesis is the best-scoring one
  * ``std_msgs/String``: the text
  * CameraInfo and Image: a small object with the fields ingest reads (``header.frame_id``, ``header.stamp``,
    ``k``, ``d``, ``width`` ... / ``encoding``, ``data`` ...)
"""
from __future__ import annotations

import struct
from collections.abc import Callable
from functools import lru_cache
from types import SimpleNamespace
from typing import Any

from kb.ingest import msgdefs

NS = 1_000_000_000
_U32 = struct.Struct("<I").unpack_from
_STAMP = struct.Struct("<iI").unpack_from
_F64 = struct.Struct("<d").unpack_from
_F64x2 = struct.Struct("<2d").unpack_from
_F64x3 = struct.Struct("<3d").unpack_from
_F64x5 = struct.Struct("<5d").unpack_from
_F64x7 = struct.Struct("<7d").unpack_from
_F64x9 = struct.Struct("<9d").unpack_from
_F64x12 = struct.Struct("<12d").unpack_from
# Alignment is relative to the end of the 4-byte encapsulation header: offset p (into the whole payload)
# is n-aligned when (p - 4) % n == 0.


def _a8(p: int) -> int:
    return p + (-(p - 4) % 8)


def _a4(p: int) -> int:
    return p + (-p % 4)


def _string(b: bytes, p: int) -> tuple[str, int]:
    p = _a4(p)
    (n,) = _U32(b, p)
    p += 4
    end = p + n
    if end > len(b):
        raise struct.error("string runs past the end of the message")
    # A CDR string is NUL-terminated; writers differ on whether "" is length 0 or 1.
    return (b[p:end - 1].decode("utf-8") if n > 1 else ""), end


def _header(b: bytes, p: int) -> tuple[int, str, int]:
    p = _a4(p)
    sec, nsec = _STAMP(b, p)
    frame, p = _string(b, p + 8)
    return sec * NS + nsec, frame, p


def header_frame(b: bytes) -> str:
    """The ``header.frame_id`` of a message that starts with a ``std_msgs/Header`` (little endian)."""
    _check(b)
    return _header(b, 4)[1]


def _check(b: bytes) -> None:
    if len(b) < 4 or b[1] != 1:
        raise ValueError("not a little-endian CDR payload")


# -- decoders -------------------------------------------------------------------------------------------------
def _decode_tf_walk(b: bytes) -> list[tuple]:
    _check(b)
    (n,) = _U32(b, 4)
    p, out = 8, []
    for _ in range(n):
        stamp, parent, p = _header(b, p)
        child, p = _string(b, p)
        p = _a8(p)
        out.append((parent, child, stamp, *_F64x7(b, p)))
        p += 56
    return out


class TFLayout:
    """The byte layout of one publisher's TF messages: the same transforms between the same frames, so
    every field sits at the same offset. Learnt from a message decoded field by field; a later message of
    the same length whose frame names and counts (read by one ``struct`` call) are the same is read by a
    second call that returns only its numbers: ``(sec, nanosec, tx, ty, tz, qx, qy, qz, qw)`` per
    transform. This is how ingest reads most of ``/tf`` (see :meth:`TFBuffer.add_packed`)."""

    __slots__ = ("frames", "_names", "_expected", "_numbers", "size")

    def __init__(self, b: bytes) -> None:
        names, numbers = ["<2s2xI"], ["<8x"]
        expected: list = [bytes(b[:2])]
        p = 8
        (n,) = _U32(b, 4)
        expected.append(n)
        frames = []
        for _ in range(n):
            pair = []
            for is_child in (False, True):
                q = _a4(p)
                pad = q - p
                p = q
                if not is_child:
                    names.append(f"{pad + 8}x")
                    numbers.append(f"{pad}xiI")
                    p += 8
                    pad = 0
                (length,) = _U32(b, p)
                names.append(f"{pad}xI{length}s")
                numbers.append(f"{pad + 4 + length}x")
                raw = bytes(b[p + 4:p + 4 + length])
                expected += [length, raw]
                if length < 1 or raw[-1:] != b"\0":
                    raise ValueError("not a NUL-terminated frame name")
                pair.append(raw[:-1].decode("utf-8"))
                p += 4 + length
            q = _a8(p)
            names.append(f"{q - p + 56}x")
            numbers.append(f"{q - p}x7d")
            p = q + 56
            frames.append(tuple(pair))
        name_struct, number_struct = struct.Struct("".join(names)), struct.Struct("".join(numbers))
        if name_struct.size != len(b) or number_struct.size != len(b):
            raise ValueError("TF message with trailing bytes")
        self.frames: tuple[tuple[str, str], ...] = tuple(frames)
        self._names, self._numbers = name_struct.unpack_from, number_struct.unpack_from
        self._expected = tuple(expected)
        self.size = len(b)

    def numbers(self, b: bytes) -> tuple | None:
        """The message's numbers, or None when it does not have this layout."""
        if len(b) != self.size or self._names(b) != self._expected:
            return None
        return self._numbers(b)

    def samples(self, numbers: tuple) -> list[tuple]:
        """The :func:`decode_tf` values from :meth:`numbers`."""
        out = []
        for i, (parent, child) in enumerate(self.frames):
            v = numbers[9 * i:9 * i + 9]
            out.append((parent, child, v[0] * NS + v[1], *v[2:]))
        return out


_TF_LAYOUTS: dict[int, TFLayout] = {}


def tf_packed(b: bytes) -> tuple[TFLayout, tuple] | None:
    """``(layout, numbers)`` for a TF message of a layout seen before (see :class:`TFLayout`), else None."""
    layout = _TF_LAYOUTS.get(len(b))
    if layout is None:
        return None
    numbers = layout.numbers(b)
    return None if numbers is None else (layout, numbers)


def decode_tf(b: bytes) -> list[tuple]:
    packed = tf_packed(b)
    if packed is not None:
        return packed[0].samples(packed[1])
    out = _decode_tf_walk(b)
    try:
        # Learn the layout only where reading by it gives exactly what the field walk gave.
        candidate = TFLayout(b)
        if candidate.samples(candidate.numbers(b) or ()) == out:
            if len(_TF_LAYOUTS) > 256:
                _TF_LAYOUTS.clear()
            _TF_LAYOUTS[len(b)] = candidate
    except (struct.error, ValueError, UnicodeDecodeError, IndexError):
        pass
    return out


def _results(b: bytes, p: int) -> tuple[tuple[str, float] | None, tuple[float, float, float] | None, int]:
    """A detection's ObjectHypothesisWithPose[]: the best hypothesis and the first one's pose position."""
    (n,) = _U32(b, _a4(p))
    p = _a4(p) + 4
    best, first = None, None
    for _ in range(n):
        label, p = _string(b, p)
        p = _a8(p)
        (score,) = _F64(b, p)
        if first is None:
            first = _F64x3(b, p + 8)
        p += 8 + 56 + 288  # score, pose.pose (7 f64), pose.covariance (36 f64)
        if p > len(b):
            raise struct.error("hypothesis runs past the end of the message")
        if best is None or score > best[1]:
            best = (label, score)
    return best, first, p


def decode_det3d(b: bytes) -> tuple:
    _check(b)
    stamp, frame, p = _header(b, 4)
    (n,) = _U32(b, _a4(p))
    p = _a4(p) + 4
    dets = []
    for _ in range(n):
        d_stamp, d_frame, p = _header(b, p)
        best, first, p = _results(b, p)
        p = _a8(p)
        point = _F64x3(b, p)  # bbox.center.position; then orientation (4) and size (3)
        p += 80
        _, p = _string(b, p)  # id
        if point == (0.0, 0.0, 0.0) and first is not None:
            point = first
        dets.append((d_stamp, d_frame, best, point))
    return stamp, frame, dets


def decode_det2d(b: bytes) -> tuple:
    _check(b)
    stamp, frame, p = _header(b, 4)
    (n,) = _U32(b, _a4(p))
    p = _a4(p) + 4
    dets = []
    for _ in range(n):
        d_stamp, d_frame, p = _header(b, p)
        best, _, p = _results(b, p)
        p = _a8(p)
        cx, cy, _theta, sx, sy = _F64x5(b, p)
        p += 40
        _, p = _string(b, p)  # id
        dets.append((d_stamp, d_frame, best, (cx, cy, sx, sy)))
    return stamp, frame, dets


def decode_string(b: bytes) -> str:
    _check(b)
    text, _ = _string(b, 4)
    return text


def _ns_header(stamp: int, frame: str) -> SimpleNamespace:
    return SimpleNamespace(frame_id=frame, stamp=SimpleNamespace(sec=stamp // NS, nanosec=stamp % NS))


def decode_camera_info(b: bytes) -> SimpleNamespace:
    _check(b)
    stamp, frame, p = _header(b, 4)
    p = _a4(p)
    height, width = _U32(b, p)[0], _U32(b, p + 4)[0]
    model, p = _string(b, p + 8)
    (nd,) = _U32(b, _a4(p))
    p = _a8(_a4(p) + 4)
    d = list(struct.unpack_from(f"<{nd}d", b, p))
    p = _a8(p + 8 * nd)
    k, r, pm = list(_F64x9(b, p)), list(_F64x9(b, p + 72)), list(_F64x12(b, p + 144))
    return SimpleNamespace(header=_ns_header(stamp, frame), height=height, width=width, distortion_model=model,
                           d=d, k=k, r=r, p=pm)


def decode_image(b: bytes) -> SimpleNamespace:
    _check(b)
    stamp, frame, p = _header(b, 4)
    p = _a4(p)
    height, width = _U32(b, p)[0], _U32(b, p + 4)[0]
    encoding, p = _string(b, p + 8)
    is_bigendian = b[p]
    p = _a4(p + 1)
    (step,) = _U32(b, p)
    (n,) = _U32(b, p + 4)
    p += 8
    if p + n > len(b):
        raise struct.error("image data runs past the end of the message")
    return SimpleNamespace(header=_ns_header(stamp, frame), height=height, width=width, encoding=encoding,
                           is_bigendian=is_bigendian, step=step, data=b[p:p + n])


FAST: dict[str, Callable[[bytes], Any]] = {
    "tf2_msgs/msg/TFMessage": decode_tf,
    "vision_msgs/msg/Detection3DArray": decode_det3d,
    "vision_msgs/msg/Detection2DArray": decode_det2d,
    "std_msgs/msg/String": decode_string,
    "sensor_msgs/msg/CameraInfo": decode_camera_info,
    "sensor_msgs/msg/Image": decode_image,
}


# -- the same values from mcap_ros2's objects ---------------------------------------------------------------
def _stamp(header: Any) -> int:
    return header.stamp.sec * NS + header.stamp.nanosec


def tf_from_ros(msg: Any) -> list[tuple]:
    out = []
    for ts in msg.transforms:
        tr, q = ts.transform.translation, ts.transform.rotation
        out.append((ts.header.frame_id, ts.child_frame_id, _stamp(ts.header), tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w))
    return out


def _best_hypothesis(det: Any) -> tuple[str, float] | None:
    best = None
    for result in det.results:
        hyp = getattr(result, "hypothesis", result)  # vision_msgs >= 4 nests it; 2.x/3.x does not
        label = getattr(hyp, "class_id", None)
        if label is None:
            label = getattr(hyp, "id", "")
        score = float(hyp.score)
        if best is None or score > best[1]:
            best = (str(label), score)
    return best


def _point_3d(det: Any) -> tuple[float, float, float]:
    p = det.bbox.center.position
    point = (float(p.x), float(p.y), float(p.z))
    if point == (0.0, 0.0, 0.0) and det.results:
        q = det.results[0].pose.pose.position
        point = (float(q.x), float(q.y), float(q.z))
    return point


def _box_2d(det: Any) -> tuple[float, float, float, float]:
    bbox = det.bbox
    center = bbox.center
    pos = getattr(center, "position", center)  # vision_msgs >= 4: Pose2D.position; older: Pose2D.x/y
    return float(pos.x), float(pos.y), float(bbox.size_x), float(bbox.size_y)


def detections_from_ros(msg: Any, three_d: bool) -> tuple:
    geometry = _point_3d if three_d else _box_2d
    dets = [(_stamp(d.header), d.header.frame_id, _best_hypothesis(d), geometry(d)) for d in msg.detections]
    return _stamp(msg.header), msg.header.frame_id, dets


CONVERT: dict[str, Callable[[Any], Any]] = {
    "tf2_msgs/msg/TFMessage": tf_from_ros,
    "tf/msg/tfMessage": tf_from_ros,
    "vision_msgs/msg/Detection3DArray": lambda m: detections_from_ros(m, True),
    "vision_msgs/msg/Detection2DArray": lambda m: detections_from_ros(m, False),
    "std_msgs/msg/String": lambda m: m.data,
}


# -- which schemas the fast decoders fit ----------------------------------------------------------------------
def _signature(name: str, text: str) -> dict[str, tuple]:
    from mcap_ros2._dynamic import _for_each_msgdef

    out: dict[str, tuple] = {}

    def visit(full: str, short: str, msgdef: Any) -> None:
        out[short] = tuple((str(f.type), f.name) for f in msgdef.fields)

    _for_each_msgdef(name, text, visit)
    return out


@lru_cache(maxsize=64)
def fits(type_name: str, schema_text: str) -> bool:
    """True when ``schema_text`` lays out ``type_name`` exactly as the standard definition does."""
    full = type_name.replace("/msg/", "/").replace("/", "/msg/", 1)
    if full not in FAST:
        return False
    try:
        return _signature(full, schema_text) == _signature(full, msgdefs.schema_text(full))
    except Exception:  # noqa: BLE001 - a schema we cannot parse goes the generic way (and fails there)
        return False


def canonical(type_name: str) -> str:
    return type_name.replace("/msg/", "/").replace("/", "/msg/", 1)
