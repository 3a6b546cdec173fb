"""The recorder: deterministic ROS 2 MCAP logs that read back, with the ground truth beside them."""
from __future__ import annotations

import bisect
import json
from collections import Counter

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages

from sim.mcaplog import (TOPIC_CAMERA_INFO, TOPIC_DEPTH, TOPIC_DETECTIONS, TOPIC_JOINTS, TOPIC_PATROL, TOPIC_RGB,
                         TOPIC_TF, TOPIC_TF_STATIC)
from sim.record import load_truth, record_days
from sim.world import load_home

# 41 days should give ~13,848 detections: ~338 a day.
PER_DAY = 13848 / 41


@pytest.fixture(scope="module")
def two_days(tmp_path_factory):
    out = tmp_path_factory.mktemp("fast")
    summary = record_days(out, days=2, seed=3, mode="fast", final_misplacements=[("bottle_1", "coffee_table_top")])
    return out, summary


def test_same_seed_gives_identical_logs(two_days, tmp_path):
    out, summary = two_days
    again = record_days(tmp_path, days=2, seed=3, mode="fast", final_misplacements=[("bottle_1", "coffee_table_top")])
    for a, b in zip(summary.files, again.files):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert (out / "truth.json").read_bytes() == (tmp_path / "truth.json").read_bytes()
    other = record_days(tmp_path / "other", days=1, seed=4, mode="fast")
    assert other.files[0].read_bytes() != summary.files[0].read_bytes()


def test_ideal_localization_changes_only_the_logged_pose(tmp_path):
    kw = dict(days=1, seed=3, mode="fast", patrols_per_day=1)
    real, ideal = record_days(tmp_path / "real", **kw), record_days(tmp_path / "ideal", **kw, localization="ideal")
    a, b = load_truth(real.truth), load_truth(ideal.truth)
    assert (a["localization"], b["localization"]) == ("realistic", "ideal")
    stops = [(s, t) for p, q in zip(a["patrols"], b["patrols"]) for s, t in zip(p["stops"], q["stops"])]
    assert stops and all(s["true_pose"] == t["true_pose"] == t["estimate"][:2] + t["true_pose"][2:] for s, t in stops)
    assert a["detections"] == b["detections"]

    def not_tf(path):
        with open(path, "rb") as fh:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fh).iter_messages() if c.topic != TOPIC_TF]

    assert not_tf(real.files[0]) == not_tf(ideal.files[0])
    map_to_odom = [t.transform.translation for m in read_ros2_messages(str(ideal.files[0]), topics=[TOPIC_TF])
                   for t in m.ros_msg.transforms if t.child_frame_id == "odom"]
    assert map_to_odom and max(np.hypot(v.x, v.y) for v in map_to_odom) < 1e-4


def test_logs_read_back_with_standard_types(two_days):
    _, summary = two_days
    types = {}
    counts = Counter()
    for m in read_ros2_messages(str(summary.files[0])):
        types[m.channel.topic] = m.schema.name
        counts[m.channel.topic] += 1
        assert m.channel.message_encoding == "cdr"
    assert types[TOPIC_TF] == types[TOPIC_TF_STATIC] == "tf2_msgs/msg/TFMessage"
    assert types[TOPIC_JOINTS] == "sensor_msgs/msg/JointState"
    assert types[TOPIC_CAMERA_INFO] == "sensor_msgs/msg/CameraInfo"
    assert types[TOPIC_DETECTIONS] == "vision_msgs/msg/Detection3DArray"
    assert types[TOPIC_PATROL] == "std_msgs/msg/String"
    assert counts[TOPIC_TF_STATIC] == 1
    assert counts[TOPIC_DETECTIONS] == summary.views // 2  # one array per view, two days


def test_detections_are_bracketed_by_tf_and_name_coco_classes(two_days):
    _, summary = two_days
    classes = set(load_home().coco_classes)
    tf_times, det_times, frames = [], [], set()
    patrol_events = []
    for m in read_ros2_messages(str(summary.files[1])):
        t = m.log_time_ns
        if m.channel.topic == TOPIC_TF:
            tf_times.append(t)
            frames |= {(tr.header.frame_id, tr.child_frame_id) for tr in m.ros_msg.transforms}
        elif m.channel.topic == TOPIC_TF_STATIC:
            frames |= {(tr.header.frame_id, tr.child_frame_id) for tr in m.ros_msg.transforms}
        elif m.channel.topic == TOPIC_DETECTIONS:
            det_times.append(t)
            assert m.ros_msg.header.frame_id == "head_camera_optical_frame"
            stamp = m.ros_msg.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == t
            for d in m.ros_msg.detections:
                hyp = d.results[0].hypothesis
                assert hyp.class_id in classes and 0.0 < hyp.score <= 1.0
                assert d.bbox.center.position.z > 0 and d.id
        elif m.channel.topic == TOPIC_PATROL:
            patrol_events.append(json.loads(m.ros_msg.data)["event"])
    chain = [("map", "odom"), ("odom", "base_link"), ("base_link", "torso_lift_link"),
             ("torso_lift_link", "head_pan_link"), ("head_pan_link", "head_tilt_link"),
             ("head_tilt_link", "head_camera_link"), ("head_camera_link", "head_camera_optical_frame")]
    assert set(chain) <= frames
    tf_times.sort()
    for t in det_times:
        i = bisect.bisect_left(tf_times, t)
        assert 0 < i < len(tf_times) and tf_times[i - 1] < t < tf_times[i]
        assert tf_times[i] - tf_times[i - 1] <= 3 * 10**9  # both samples from the same head stop
    assert patrol_events.count("patrol_start") == patrol_events.count("patrol_end") == 4


def test_detection_counts_and_truth(two_days):
    out, summary = two_days
    for n in summary.per_day:
        assert 0.75 * PER_DAY <= n <= 1.25 * PER_DAY, summary.per_day
    assert len(summary.classes) >= 25
    truth = load_truth(out / "truth.json")
    assert truth["files"] == [p.name for p in summary.files]
    assert len(truth["patrols"]) == 8
    home = load_home()
    last = truth["patrols"][-1]
    assert set(last["objects"]) == {o.id for o in home.objects}
    bottle = last["objects"]["bottle_1"]
    assert bottle["region"] == "coffee_table_top" and bottle["unusual"]
    assert any(u["object"] == "bottle_1" and u["region"] == "coffee_table_top" and last["id"] in u["patrols"]
               for u in truth["unusual_placements"])
    assert "bottle" in truth["habits"]["classes"]
    # Each logged detection id is in the truth, mapped to its object (or None for a false positive).
    assert len(truth["detections"]) == summary.detections
    ids = {o.id for o in home.objects}
    assert all(v is None or v in ids for v in truth["detections"].values())
    # The logged localization is an estimate: close to the truth, not equal to it.
    errors = [np.hypot(s["true_pose"][0] - s["estimate"][0], s["true_pose"][1] - s["estimate"][1])
              for p in truth["patrols"] for s in p["stops"]]
    assert 0.005 < float(np.mean(errors)) < 0.15


def test_detections_are_mostly_right(two_days):
    """The error model errs, but a detection is usually of its object's true class, near its true position."""
    out, _ = two_days
    truth = load_truth(out / "truth.json")
    home = load_home()
    coco = {o.id: o.coco for o in home.objects}
    right = wrong = 0
    fp = sum(obj is None for obj in truth["detections"].values())
    for m in read_ros2_messages(str(out / truth["files"][0]), topics=[TOPIC_DETECTIONS]):
        for d in m.ros_msg.detections:
            obj = truth["detections"][d.id]
            if obj is None:
                continue
            if coco[obj] == d.results[0].hypothesis.class_id:
                right += 1
            else:
                wrong += 1
    assert right > 10 * wrong > 0
    assert 0 < fp < 0.05 * len(truth["detections"])


def test_render_mode_writes_images_depth_and_2d_detections(tmp_path):
    summary = record_days(tmp_path, days=1, seed=0, mode="render", patrols_per_day=1)
    seen = Counter()
    n_det = 0
    for m in read_ros2_messages(str(summary.files[0])):
        seen[m.channel.topic] += 1
        if m.channel.topic == TOPIC_DETECTIONS:
            assert m.schema.name == "vision_msgs/msg/Detection2DArray"
            for d in m.ros_msg.detections:
                n_det += 1
                assert d.bbox.size_x > 0 and d.bbox.size_y > 0
                assert d.results[0].hypothesis.class_id
        elif m.channel.topic == TOPIC_DEPTH:
            assert m.ros_msg.encoding == "16UC1" and m.ros_msg.step == 2 * m.ros_msg.width
            depth = np.frombuffer(bytes(m.ros_msg.data), dtype="<u2")
            assert depth.max() > 0
        elif m.channel.topic == TOPIC_RGB:
            assert m.ros_msg.format == "jpeg" and bytes(m.ros_msg.data[:2]) == b"\xff\xd8"
    assert seen[TOPIC_RGB] == seen[TOPIC_DEPTH] == seen[TOPIC_DETECTIONS] == summary.views > 0
    assert n_det == summary.detections > 0.3 * PER_DAY / 4
