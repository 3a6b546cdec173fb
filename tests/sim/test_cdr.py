"""The hand-written CDR encoders write exactly what mcap_ros2's generic encoder writes."""
from __future__ import annotations

import pytest
from mcap_ros2._dynamic import serialize_dynamic

from sim import cdr
from sim.rosmsg import definition, schema_name

T = 1_767_571_200_123_456_789


def _ref(type_name: str, msg: dict) -> bytes:
    return serialize_dynamic(schema_name(type_name), definition(type_name))[schema_name(type_name)](msg)


def _hdr(frame: str) -> dict:
    return {"stamp": {"sec": T // 10**9, "nanosec": T % 10**9}, "frame_id": frame}


def _pose(c) -> dict:
    return {"position": {"x": c[0], "y": c[1], "z": c[2]}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def test_tf_message():
    tfs = [("map", "odom", (1.0, 2.0, 0.0), (0.0, 0.0, 0.1, 0.99)), ("odom", "base_link_x", (0.5, -1.0, 0.25), (0.1, 0.2, 0.3, 0.9))]
    ref = {"transforms": [{"header": _hdr(p), "child_frame_id": c, "transform": {
        "translation": dict(zip("xyz", t)), "rotation": dict(zip("xyzw", q))}} for p, c, t, q in tfs]}
    assert cdr.tf_message(T, tfs) == _ref("tf2_msgs/TFMessage", ref)


def test_joint_state_and_string():
    names, pos = ["a", "bb_joint", "ccc"], [0.1, -2.0, 3.5]
    ref = {"header": _hdr(""), "name": names, "position": pos, "velocity": [], "effort": []}
    assert cdr.joint_state(T, "", names, pos) == _ref("sensor_msgs/JointState", ref)
    assert cdr.string_msg('{"event": "x"}') == _ref("std_msgs/String", {"data": '{"event": "x"}'})


def test_camera_info_and_images():
    k, r, p = [525.0, 0, 319.5, 0, 525.0, 239.5, 0, 0, 1], [1.0, 0, 0, 0, 1, 0, 0, 0, 1], [float(i) for i in range(12)]
    ref = {"header": _hdr("cam"), "height": 480, "width": 640, "distortion_model": "plumb_bob", "d": [0.0] * 5,
           "k": k, "r": r, "p": p, "binning_x": 0, "binning_y": 0,
           "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}}
    assert cdr.camera_info(T, "cam", 480, 640, "plumb_bob", [0.0] * 5, k, r, p) == _ref("sensor_msgs/CameraInfo", ref)
    data = bytes(range(7))
    assert cdr.compressed_image(T, "cam", "jpeg", data) == _ref("sensor_msgs/CompressedImage",
                                                              {"header": _hdr("cam"), "format": "jpeg", "data": data})
    ref = {"header": _hdr("cam"), "height": 1, "width": 3, "encoding": "16UC1", "is_bigendian": 0, "step": 6, "data": data[:6]}
    assert cdr.image(T, "cam", 1, 3, "16UC1", 0, 6, data[:6]) == _ref("sensor_msgs/Image", ref)


@pytest.mark.parametrize("n", [0, 1, 3])
def test_detection_arrays(n):
    dets = [cdr.Det(f"class {i}", 0.5 + i / 10, (0.1 * i, -0.2, 1.5 + i), (0.1, 0.2, 0.3), (10.0 + i, 20.0, 50.0, 80.5), f"id/{i}")
            for i in range(n)]

    def hyp(d):
        return [{"hypothesis": {"class_id": d.class_id, "score": d.score},
                 "pose": {"pose": _pose(d.center), "covariance": [0.0] * 36}}]

    ref3 = {"header": _hdr("cam"), "detections": [
        {"header": _hdr("cam"), "results": hyp(d), "bbox": {"center": _pose(d.center), "size": dict(zip("xyz", d.size))},
         "id": d.id} for d in dets]}
    assert cdr.detection_3d_array(T, "cam", dets) == _ref("vision_msgs/Detection3DArray", ref3)
    ref2 = {"header": _hdr("cam"), "detections": [
        {"header": _hdr("cam"), "results": hyp(d),
         "bbox": {"center": {"position": {"x": (d.bbox[0] + d.bbox[2]) / 2, "y": (d.bbox[1] + d.bbox[3]) / 2}, "theta": 0.0},
                  "size_x": d.bbox[2] - d.bbox[0], "size_y": d.bbox[3] - d.bbox[1]}, "id": d.id} for d in dets]}
    assert cdr.detection_2d_array(T, "cam", dets) == _ref("vision_msgs/Detection2DArray", ref2)
