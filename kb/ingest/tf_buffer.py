"""A TF buffer over ``/tf`` and ``/tf_static``: the transform between two frames at any stamp in the log.

Like tf2, the frames form a tree (each child has one parent). A dynamic edge is interpolated between the
two samples that bracket the stamp (translation lerp, rotation slerp); a stamp outside the samples, or in
a gap wider than ``max_gap``, is an extrapolation and is refused. A static edge holds at all times.
Lookups are vectorised over stamps because ingest places every detection of a log in one pass.

Convention: ``lookup(target, source, t)`` returns the transform that maps points expressed in ``source``
into ``target`` (tf2's ``lookupTransform(target, source, t)``): ``p_target = R @ p_source + t``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NS = 1_000_000_000


class TransformError(LookupError):
    """No transform exists between two frames at the requested time."""


@dataclass
class _Edge:
    parent: str
    static: bool
    stamps: list[int] = field(default_factory=list)
    values: list[tuple[float, ...]] = field(default_factory=list)  # tx ty tz qx qy qz qw
    # Earlier samples as arrays (blocks from ``add_packed``), in arrival order before ``stamps``/``values``.
    parts: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    _arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def add_block(self, stamps: np.ndarray, values: np.ndarray) -> None:
        if self.stamps:
            self.parts.append((np.asarray(self.stamps, dtype=np.int64),
                               np.asarray(self.values, dtype=np.float64).reshape(-1, 7)))
            self.stamps, self.values = [], []
        self.parts.append((stamps, values))
        self._arrays = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._arrays is None:
            parts = self.parts + [(np.asarray(self.stamps, dtype=np.int64),
                                   np.asarray(self.values, dtype=np.float64).reshape(-1, 7))]
            stamps = np.concatenate([p[0] for p in parts])
            values = np.concatenate([p[1] for p in parts])
            order = np.argsort(stamps, kind="stable")
            stamps, values = stamps[order], values[order]
            # Keep the last sample of duplicated stamps (a re-published transform supersedes).
            keep = np.ones(len(stamps), dtype=bool)
            keep[:-1] = stamps[1:] != stamps[:-1]
            stamps, values = stamps[keep], values[keep]
            quats = _normalize(values[:, 3:])
            # Make consecutive quaternions lie in the same hemisphere so slerp takes the short way: flip
            # q[i] when its (already flipped) predecessor points the other way, i.e. by the running
            # product of the signs of consecutive dot products.
            if len(quats) > 1:
                dots = np.einsum("ij,ij->i", quats[:-1], quats[1:])
                flip = np.cumprod(np.where(dots < 0, -1.0, 1.0))
                quats[1:] *= flip[:, None]
            self._arrays = (stamps, values[:, :3].copy(), quats)
        return self._arrays


class TFBuffer:
    """Transforms from a log, queried at detection stamps.

    ``tolerance_ns``: a stamp this close outside the first or last sample still counts as covered (clocks
    of different publishers differ by a few ms). ``max_gap_ns``: two samples further apart than this do
    not bracket anything (the robot may have moved in between; interpolating would guess its pose).
    """

    def __init__(self, *, tolerance_ns: int = 10_000_000, max_gap_ns: int = NS) -> None:
        self.tolerance_ns = tolerance_ns
        self.max_gap_ns = max_gap_ns
        self._edges: dict[str, _Edge] = {}  # child frame -> edge to its parent
        self._layouts: set[object] = set()  # TF layouts whose frames were checked against the tree
        self._pending_layout: object | None = None
        self._pending: list[tuple] = []

    # -- filling ----------------------------------------------------------------------------------------
    def add(self, parent: str, child: str, stamp_ns: int, translation: tuple[float, float, float],
            rotation: tuple[float, float, float, float], *, static: bool = False) -> None:
        """One transform sample (``rotation`` as x, y, z, w). A child changing parent is refused."""
        if self._pending:
            self._flush()
        parent, child = parent.lstrip("/"), child.lstrip("/")
        if parent == child:
            raise ValueError(f"transform from frame {child!r} to itself")
        edge = self._edges.get(child)
        if edge is None:
            edge = self._edges[child] = _Edge(parent, static)
        elif edge.parent != parent:
            raise ValueError(f"frame {child!r} has two parents: {edge.parent!r} and {parent!r}")
        if static:
            edge.static = True
            edge.stamps, edge.values, edge.parts = [0], [(*translation, *rotation)], []
        elif not edge.static:
            edge.stamps.append(int(stamp_ns))
            edge.values.append((*translation, *rotation))
        edge._arrays = None

    def add_tf_message(self, message: object, *, static: bool = False) -> None:
        """Every transform of a decoded ``tf2_msgs/msg/TFMessage``."""
        for ts in message.transforms:  # type: ignore[attr-defined]
            tr, q = ts.transform.translation, ts.transform.rotation
            stamp = ts.header.stamp.sec * NS + ts.header.stamp.nanosec
            self.add(ts.header.frame_id, ts.child_frame_id, stamp, (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w),
                     static=static)

    def add_samples(self, samples: list[tuple], *, static: bool = False) -> None:
        """Transforms as ``(parent, child, stamp_ns, tx, ty, tz, qx, qy, qz, qw)`` (see :mod:`kb.ingest.cdr`)."""
        for parent, child, stamp, tx, ty, tz, qx, qy, qz, qw in samples:
            self.add(parent, child, stamp, (tx, ty, tz), (qx, qy, qz, qw), static=static)

    def add_packed(self, layout: object, numbers: tuple) -> None:
        """One dynamic TF message read by a :class:`kb.ingest.cdr.TFLayout`: its samples are kept as rows
        and turned into arrays in one go (a 41-day memory has ~80k samples; one Python call per sample
        was a tenth of ingest). Same checks and the same order of samples as :meth:`add_samples`."""
        if layout is not self._pending_layout:
            if self._pending:
                self._flush()
            if layout not in self._layouts:
                for parent, child in layout.frames:  # type: ignore[attr-defined]
                    parent, child = parent.lstrip("/"), child.lstrip("/")
                    if parent == child:
                        raise ValueError(f"transform from frame {child!r} to itself")
                    edge = self._edges.get(child)
                    if edge is None:
                        self._edges[child] = _Edge(parent, False)
                    elif edge.parent != parent:
                        raise ValueError(f"frame {child!r} has two parents: {edge.parent!r} and {parent!r}")
                self._layouts.add(layout)
            self._pending_layout = layout
        self._pending.append(numbers)

    def _flush(self) -> None:
        layout, rows = self._pending_layout, self._pending
        self._pending, self._pending_layout = [], None
        if not rows:
            return
        frames = layout.frames  # type: ignore[attr-defined]
        table = np.array(rows, dtype=np.float64).reshape(len(rows), len(frames), 9)
        stamps = table[:, :, 0].astype(np.int64) * NS + table[:, :, 1].astype(np.int64)
        for i, (_, child) in enumerate(frames):
            edge = self._edges[child.lstrip("/")]
            if not edge.static:
                edge.add_block(stamps[:, i].copy(), table[:, i, 2:].copy())

    @property
    def frames(self) -> set[str]:
        if self._pending:
            self._flush()
        return set(self._edges) | {e.parent for e in self._edges.values()}

    # -- lookups ----------------------------------------------------------------------------------------
    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._edges:
            chain.append(self._edges[chain[-1]].parent)
            if len(chain) > 1000:
                raise TransformError(f"TF tree has a cycle through {frame!r}")
        return chain

    def lookup_many(self, target: str, source: str, stamps_ns: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, t, ok)`` for each stamp: rotations (N, 3, 3), translations (N, 3) and a mask of stamps
        at which every edge on the path is covered. Where ``ok`` is False the values are meaningless.

        Raises :class:`TransformError` when the frames are not connected at all.
        """
        if self._pending:
            self._flush()
        target, source = target.lstrip("/"), source.lstrip("/")
        stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
        up_source, up_target = self._chain(source), self._chain(target)
        common = next((f for f in up_source if f in up_target), None)
        if common is None:
            known = "known" if source in self.frames else "unknown"
            raise TransformError(f"no TF path from {source!r} ({known} frame) to {target!r}")
        # root <- source and root <- target, then target <- source = inv(root<-target) * (root<-source)
        q_s, t_s, ok_s = self._to_ancestor(up_source[: up_source.index(common)], stamps)
        q_t, t_t, ok_t = self._to_ancestor(up_target[: up_target.index(common)], stamps)
        q_ti = q_t * np.array([-1.0, -1.0, -1.0, 1.0])
        q = _qmul(q_ti, q_s)
        t = _qrot(q_ti, t_s - t_t)
        return _qmat(q), t, ok_s & ok_t

    def lookup(self, target: str, source: str, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """``(R, t)`` at one stamp, or :class:`TransformError` naming the edge that is not covered."""
        R, t, ok = self.lookup_many(target, source, np.array([stamp_ns]))
        if not ok[0]:
            raise TransformError(self.explain(target, source, stamp_ns))
        return R[0], t[0]

    def explain(self, target: str, source: str, stamp_ns: int) -> str:
        """Why ``lookup`` fails at a stamp: the first edge without bracketing samples."""
        if self._pending:
            self._flush()
        for frame in self._chain(source.lstrip("/")) + self._chain(target.lstrip("/")):
            edge = self._edges.get(frame)
            if edge is None or edge.static:
                continue
            stamps = edge.arrays()[0]
            if not _covered(stamps, np.array([stamp_ns]), self.tolerance_ns, self.max_gap_ns)[1][0]:
                span = f"{stamps[0] / NS:.3f}..{stamps[-1] / NS:.3f}" if len(stamps) else "none"
                return (f"no transform {edge.parent}->{frame} at t={stamp_ns / NS:.3f} s "
                        f"(samples {span}, max gap {self.max_gap_ns / NS:g} s)")
        return f"no transform {target}<-{source} at t={stamp_ns / NS:.3f} s"

    def _to_ancestor(self, frames: list[str], stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ancestor <- frames[0] composed over the edges frames[0]->frames[1]->...->ancestor."""
        n = len(stamps)
        q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        t = np.zeros((n, 3))
        ok = np.ones(n, dtype=bool)
        for frame in frames:  # from the source upward: p_parent = q_e p_child + t_e
            q_e, t_e, ok_e = self._edge_at(self._edges[frame], stamps)
            t = _qrot(q_e, t) + t_e
            q = _qmul(q_e, q)
            ok &= ok_e
        return q, t, ok

    def _edge_at(self, edge: _Edge, stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        e_stamps, e_trans, e_quats = edge.arrays()
        n = len(stamps)
        if edge.static:
            return np.tile(e_quats[0], (n, 1)), np.tile(e_trans[0], (n, 1)), np.ones(n, dtype=bool)
        if len(e_stamps) == 0:
            return np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), np.zeros((n, 3)), np.zeros(n, dtype=bool)
        hi, ok = _covered(e_stamps, stamps, self.tolerance_ns, self.max_gap_ns)
        lo = np.maximum(hi - 1, 0)
        span = (e_stamps[hi] - e_stamps[lo]).astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            a = np.where(span > 0, (stamps - e_stamps[lo]) / np.where(span > 0, span, 1.0), 0.0)
        a = np.clip(a, 0.0, 1.0)
        trans = e_trans[lo] + (e_trans[hi] - e_trans[lo]) * a[:, None]
        quats = _slerp(e_quats[lo], e_quats[hi], a)
        return quats, trans, ok


def _covered(e_stamps: np.ndarray, stamps: np.ndarray, tol: int, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """For each stamp: the index of the upper bracketing sample and whether the stamp is covered.

    A stamp equal to a sample is covered; one within ``tol`` outside the sampled span snaps to the end.
    """
    last = len(e_stamps) - 1
    hi = np.searchsorted(e_stamps, stamps, side="left")
    exact = (hi <= last) & (e_stamps[np.minimum(hi, last)] == stamps)
    inside = (hi > 0) & (hi <= last)
    hi_c = np.clip(hi, 0, last)
    gap = e_stamps[hi_c] - e_stamps[np.maximum(hi_c - 1, 0)]
    ok = exact | (inside & (gap <= max_gap))
    before = (hi == 0) & (e_stamps[0] - stamps <= tol)
    after = (hi > last) & (stamps - e_stamps[last] <= tol)
    ok |= before | after
    # hi_c == 0 (lo == hi) yields the first sample; past the end the weight clips to the last one.
    return hi_c, ok


def _normalize(q: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(norm > 0, norm, 1.0)


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def _qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    u, w = q[..., :3], q[..., 3:4]
    uv = np.cross(u, v)
    return v + 2.0 * (w * uv + np.cross(u, uv))


def _qmat(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1)], axis=-2)


def _slerp(q0: np.ndarray, q1: np.ndarray, a: np.ndarray) -> np.ndarray:
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-9
    safe = np.where(small, 1.0, sin)
    w0 = np.where(small, 1.0 - a, np.sin((1.0 - a) * theta) / safe)
    w1 = np.where(small, a, np.sin(a * theta) / safe)
    return _normalize(w0[:, None] * q0 + w1[:, None] * q1)


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Heading (rotation about z) of rotation matrices (..., 3, 3)."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])
