from __future__ import annotations

import numpy as np
import pytest

from kb.ingest.depth import DepthSettings, Intrinsics, NoDepth, back_project, depth_image_meters, point_in_box

INTR = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
FLAT = DepthSettings(center_offset=0.0)


def _plane(z: float) -> np.ndarray:
    return np.full((480, 640), z, dtype=np.float32)


def test_back_projection_of_a_pixel() -> None:
    p = back_project(INTR, 419.5, 139.5, 2.0)
    np.testing.assert_allclose(p, [0.4, -0.4, 2.0])


def test_box_on_a_flat_object_in_front_of_a_wall() -> None:
    depth = _plane(4.0)
    depth[200:280, 300:340] = 1.5  # the object
    p = point_in_box(depth, INTR, 319.5, 239.5, 40, 80, FLAT)
    assert p[2] == pytest.approx(1.5)
    np.testing.assert_allclose(p[:2], [0.0, 0.0], atol=0.01)


def test_holes_zeros_and_nan_are_ignored() -> None:
    depth = _plane(2.0)
    rng = np.random.default_rng(0)
    holes = rng.random(depth.shape) < 0.4
    depth[holes] = 0.0
    depth[rng.random(depth.shape) < 0.2] = np.nan
    p = point_in_box(depth, INTR, 319.5, 239.5, 60, 60, FLAT)
    assert p[2] == pytest.approx(2.0)


def test_edges_of_the_box_see_the_background_not_the_object() -> None:
    # An object covering only the box's centre: the shrunk box stays on it; the full box would not.
    depth = _plane(5.0)
    depth[220:260, 300:340] = 1.0
    p = point_in_box(depth, INTR, 319.5, 239.5, 80, 80, FLAT)
    assert p[2] == pytest.approx(1.0)


def test_a_few_near_speckles_do_not_win_over_the_object() -> None:
    depth = _plane(2.0)
    depth[235:237, 315:317] = 0.3  # 4 pixels of noise in front
    p = point_in_box(depth, INTR, 319.5, 239.5, 40, 40, FLAT)
    assert p[2] == pytest.approx(2.0)


def test_box_partly_outside_the_image_is_clipped() -> None:
    depth = _plane(3.0)
    p = point_in_box(depth, INTR, 5.0, 5.0, 40, 40, FLAT)
    assert p[2] == pytest.approx(3.0)


@pytest.mark.parametrize("fill", [0.0, np.nan])
def test_no_valid_depth_raises(fill: float) -> None:
    depth = np.full((480, 640), fill, dtype=np.float32)
    with pytest.raises(NoDepth):
        point_in_box(depth, INTR, 319.5, 239.5, 40, 40)


def test_box_outside_the_image_raises() -> None:
    with pytest.raises(NoDepth, match="outside"):
        point_in_box(_plane(1.0), INTR, 900.0, 100.0, 20, 20)


def test_sphere_centre_recovered_within_a_few_millimetres() -> None:
    # A rendered sphere (r = 5 cm) at a known point: the centre offset undoes the near-surface bias.
    from kb.ingest.testing import _draw_sphere

    center = np.array([0.3, -0.1, 1.8])
    img = _plane(6.0)
    _draw_sphere(img, (INTR.fx, INTR.fy, INTR.cx, INTR.cy), center, 0.05)
    u = INTR.fx * center[0] / center[2] + INTR.cx
    v = INTR.fy * center[1] / center[2] + INTR.cy
    r_px = INTR.fx * 0.05 / center[2]
    p = point_in_box(img, INTR, u, v, 2 * r_px, 2 * r_px)
    assert np.linalg.norm(p - center) < 0.006


def test_depth_image_encodings() -> None:
    mm = np.array([[0, 1500], [2000, 65535]], dtype="<u2")
    img = depth_image_meters("16UC1", 2, 2, 4, mm.tobytes())
    assert np.isnan(img[0, 0]) and img[0, 1] == pytest.approx(1.5)
    m = np.array([[1.0, 2.0]], dtype="<f4")
    # a row step with padding
    data = m.tobytes() + b"\0" * 8
    assert depth_image_meters("32FC1", 1, 2, 16, data).tolist() == [[1.0, 2.0]]
    with pytest.raises(ValueError, match="unsupported depth encoding"):
        depth_image_meters("rgb8", 1, 1, 3, b"\0\0\0")


def test_distortion_is_undone() -> None:
    import cv2

    intr = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480, (-0.2, 0.05, 0.0, 0.0, 0.0), "plumb_bob")
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    world = np.array([[[0.3, 0.2, 1.0]]])
    uv, _ = cv2.projectPoints(world, np.zeros(3), np.zeros(3), K, np.array(intr.distortion))
    p = back_project(intr, uv[0, 0, 0], uv[0, 0, 1], 1.0)
    np.testing.assert_allclose(p, [0.3, 0.2, 1.0], atol=1e-4)
