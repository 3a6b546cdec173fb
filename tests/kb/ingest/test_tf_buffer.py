from __future__ import annotations

import math

import numpy as np
import pytest

from kb.ingest.tf_buffer import NS, TFBuffer, TransformError, yaw_of
from kb.ingest.testing import quat_yaw


def _buffer() -> TFBuffer:
    tf = TFBuffer(tolerance_ns=5_000_000, max_gap_ns=NS)
    # map -> odom fixed (static), odom -> base moves from (0,0) yaw 0 at t=1 s to (2,0) yaw 90 deg at t=2 s
    tf.add("map", "odom", 0, (1.0, 0.0, 0.0), (0, 0, 0, 1), static=True)
    tf.add("odom", "base_link", 1 * NS, (0.0, 0.0, 0.0), quat_yaw(0.0))
    tf.add("odom", "base_link", 2 * NS, (2.0, 0.0, 0.0), quat_yaw(math.pi / 2))
    tf.add("base_link", "camera", 0, (0.5, 0.0, 1.0), (0, 0, 0, 1), static=True)
    return tf


def test_interpolates_translation_and_rotation_at_midpoint() -> None:
    R, t = _buffer().lookup("map", "base_link", int(1.5 * NS))
    # lerp: odom (1, 0) + map offset 1 -> x = 2; slerp: yaw 45 degrees
    np.testing.assert_allclose(t, [2.0, 0.0, 0.0], atol=1e-12)
    assert yaw_of(R) == pytest.approx(math.pi / 4)


def test_chains_through_static_and_dynamic_edges() -> None:
    R, t = _buffer().lookup("map", "camera", int(1.5 * NS))
    # camera origin = base + R(45 deg) (0.5, 0, 1)
    c = math.cos(math.pi / 4) * 0.5
    np.testing.assert_allclose(t, [2.0 + c, c, 1.0], atol=1e-12)
    # a point 1 m ahead of the camera
    p = R @ np.array([1.0, 0.0, 0.0]) + t
    np.testing.assert_allclose(p, [2.0 + 3 * c, 3 * c, 1.0], atol=1e-12)


def test_inverse_direction() -> None:
    tf = _buffer()
    R, t = tf.lookup("camera", "map", int(1.25 * NS))
    R2, t2 = tf.lookup("map", "camera", int(1.25 * NS))
    np.testing.assert_allclose(R @ R2, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ t2 + t, 0.0, atol=1e-12)


def test_exact_samples_and_small_tolerance() -> None:
    tf = _buffer()
    _, t = tf.lookup("map", "base_link", 2 * NS)
    np.testing.assert_allclose(t, [3.0, 0.0, 0.0])
    _, t = tf.lookup("map", "base_link", 2 * NS + 4_000_000)  # 4 ms past the last sample: within 5 ms
    np.testing.assert_allclose(t, [3.0, 0.0, 0.0])


@pytest.mark.parametrize("stamp", [int(0.9 * NS), int(2.1 * NS)])
def test_refuses_to_extrapolate(stamp: int) -> None:
    with pytest.raises(TransformError, match="no transform odom->base_link"):
        _buffer().lookup("map", "camera", stamp)


def test_refuses_to_interpolate_across_a_gap() -> None:
    tf = TFBuffer(max_gap_ns=NS // 2)
    tf.add("map", "base_link", 0, (0, 0, 0), (0, 0, 0, 1))
    tf.add("map", "base_link", NS, (1, 0, 0), (0, 0, 0, 1))
    _, _, ok = tf.lookup_many("map", "base_link", np.array([0, NS // 2, NS]))
    assert ok.tolist() == [True, False, True]


def test_unconnected_frames() -> None:
    tf = _buffer()
    tf.add("world", "table", 0, (0, 0, 0), (0, 0, 0, 1), static=True)
    with pytest.raises(TransformError, match="no TF path"):
        tf.lookup("map", "table", NS)


def test_vectorised_lookup_matches_single() -> None:
    tf = _buffer()
    stamps = np.linspace(1.0, 2.0, 11) * NS
    R, t, ok = tf.lookup_many("map", "camera", stamps.astype(np.int64))
    assert ok.all()
    for i, s in enumerate(stamps.astype(np.int64)):
        R1, t1 = tf.lookup("map", "camera", int(s))
        np.testing.assert_allclose(R[i], R1, atol=1e-12)
        np.testing.assert_allclose(t[i], t1, atol=1e-12)


def test_slerp_takes_the_short_way_round() -> None:
    tf = TFBuffer()
    tf.add("map", "b", 0, (0, 0, 0), quat_yaw(math.radians(170)))
    tf.add("map", "b", NS, (0, 0, 0), quat_yaw(math.radians(-170)))
    R, _ = tf.lookup("map", "b", NS // 2)
    assert abs(abs(yaw_of(R)) - math.pi) < 1e-9


def test_a_frame_with_two_parents_is_refused() -> None:
    tf = _buffer()
    with pytest.raises(ValueError, match="two parents"):
        tf.add("map", "base_link", 3 * NS, (0, 0, 0), (0, 0, 0, 1))


def test_packed_tf_messages_give_the_same_transforms_as_samples() -> None:
    """The fast path of /tf (one struct call per message, rows turned into arrays in one go) against the
    per-sample path, on messages from the sim's CDR encoder: same lookups, static edges still win, and a
    frame that changes parent is still refused."""
    import math

    from kb.ingest import cdr
    from kb.ingest.tf_buffer import TFBuffer

    sim_cdr = pytest.importorskip("sim.cdr")
    rng = np.random.default_rng(3)
    messages = []
    for i in range(40):
        yaw = 0.3 * i
        messages.append(sim_cdr.tf_message(i * NS // 10, [
            ("map", "odom", (0.01 * i, 0.0, 0.0), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))),
            ("odom", "base_link", tuple(rng.normal(size=3)), tuple(np.array([0, 0, 0.2, 1.0]) / np.hypot(0.2, 1.0))),
        ]))
    slow, fast = TFBuffer(max_gap_ns=NS), TFBuffer(max_gap_ns=NS)
    packed = 0
    for i, b in enumerate(messages):
        slow.add_samples(cdr.decode_tf(b))
        p = cdr.tf_packed(b)
        if p is None:
            fast.add_samples(cdr.decode_tf(b))
        else:
            packed += 1
            fast.add_packed(*p)
        if i == 20:  # a static sample in the middle: flushes the rows and overrides the edge for both
            for buf in (slow, fast):
                buf.add("map", "odom", 0, (1.0, 2.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    assert packed >= len(messages) - 1  # all but the message the layout was learnt from
    stamps = np.linspace(0, 3.9 * NS, 57).astype(np.int64)
    for a, b in zip(slow.lookup_many("map", "base_link", stamps), fast.lookup_many("map", "base_link", stamps)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    conflict = sim_cdr.tf_message(5 * NS, [("map", "base_link", (0, 0, 0), (0, 0, 0, 1)),
                                           ("odom", "base_link", (0, 0, 0), (0, 0, 0, 1))])
    cdr.decode_tf(conflict)  # learn its layout
    layout = cdr.tf_packed(conflict)
    assert layout is not None
    with pytest.raises(ValueError, match="two parents"):
        fast.add_packed(*layout)
