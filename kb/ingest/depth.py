"""Robust depth inside a 2D detection box, and back-projection through the CameraInfo intrinsics.

A box around an object also holds background (its corners), holes (zero or NaN depth where the sensor
saw nothing) and edge pixels whose depth mixes object and background. So: shrink the box about its
centre, keep the valid depths, split them into depth layers at gaps, take the nearest layer that holds
a fair share of the pixels (the object in front of its background; a few speckles nearer than the
object do not count), and return the median 3D point of that layer's pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics from a ``sensor_msgs/CameraInfo``: K and the distortion coefficients D."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    distortion: tuple[float, ...] = ()
    model: str = ""

    @classmethod
    def from_camera_info(cls, info: object) -> "Intrinsics":
        k = list(info.k)  # type: ignore[attr-defined]
        if len(k) != 9 or k[0] <= 0 or k[4] <= 0:
            raise ValueError(f"CameraInfo has no usable K ({k})")
        return cls(k[0], k[4], k[2], k[5], int(info.width), int(info.height),  # type: ignore[attr-defined]
                   tuple(float(d) for d in info.d), str(info.distortion_model))  # type: ignore[attr-defined]

    @property
    def distorted(self) -> bool:
        return any(abs(d) > 0 for d in self.distortion)

    def rays(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised image coordinates (x/z, y/z) of pixel coordinates, undistorted when D is set."""
        if not self.distorted or self.model not in ("plumb_bob", "rational_polynomial", ""):
            return (u - self.cx) / self.fx, (v - self.cy) / self.fy
        K = np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=np.float64)
        pts = np.stack([u, v], axis=-1).reshape(-1, 1, 2).astype(np.float64)
        und = cv2.undistortPoints(pts, K, np.asarray(self.distortion, dtype=np.float64)).reshape(-1, 2)
        return und[:, 0].reshape(np.shape(u)), und[:, 1].reshape(np.shape(v))


def depth_image_meters(encoding: str, height: int, width: int, step: int, data: bytes,
                       is_bigendian: int = 0) -> np.ndarray:
    """A ``sensor_msgs/Image`` depth image as float32 metres (NaN where there is no reading).

    Supports the REP 118 encodings: ``32FC1`` in metres and ``16UC1`` in millimetres (0 = no reading).
    """
    enc = encoding.upper()
    if enc in ("32FC1", "TYPE_32FC1"):
        dtype, scale = np.dtype(">f4" if is_bigendian else "<f4"), 1.0
    elif enc in ("16UC1", "MONO16", "TYPE_16UC1"):
        dtype, scale = np.dtype(">u2" if is_bigendian else "<u2"), 0.001
    else:
        raise ValueError(f"unsupported depth encoding {encoding!r} (use 32FC1 metres or 16UC1 millimetres)")
    if step < width * dtype.itemsize or len(data) < step * height:
        raise ValueError(f"depth image data too short: {len(data)} bytes for {height}x{width} step {step}")
    rows = np.frombuffer(data, dtype=np.uint8, count=step * height).reshape(height, step)
    img = rows[:, : width * dtype.itemsize].copy().view(dtype).reshape(height, width).astype(np.float32)
    if scale != 1.0:
        img[img == 0] = np.nan
        img *= scale
    return img


@dataclass(frozen=True)
class DepthSettings:
    shrink: float = 0.5          # keep this fraction of the box's width and height, about its centre
    min_depth: float = 0.1       # metres; nearer readings are sensor noise
    max_depth: float = 10.0
    min_pixels: int = 4          # fewer valid pixels than this: no depth
    min_valid_share: float = 0.05  # of the shrunk box
    layer_gap: float = 0.05      # metres between depth layers
    min_layer_share: float = 0.2  # a layer needs this share of the valid pixels to be the object
    # The camera sees the object's near surface; its centre lies further along the ray by about its
    # half-thickness, which for compact objects is close to half the box's smaller side in metres
    # (0.9 of it: the sampled central patch of a round object sits slightly behind its nearest point).
    center_offset: float = 0.9


class NoDepth(ValueError):
    """The box holds too few valid depth readings to place the object."""


def point_in_box(depth: np.ndarray, intr: Intrinsics, center_u: float, center_v: float,
                 size_u: float, size_v: float, settings: DepthSettings = DepthSettings()) -> np.ndarray:
    """The object's 3D point (camera optical frame, metres) from the depth inside a 2D box.

    Raises :class:`NoDepth` when the box is outside the image or holds too few valid depths.
    """
    h, w = depth.shape
    half_u = max(size_u * settings.shrink / 2.0, 0.5)
    half_v = max(size_v * settings.shrink / 2.0, 0.5)
    u0, u1 = int(np.floor(center_u - half_u)), int(np.ceil(center_u + half_u))
    v0, v1 = int(np.floor(center_v - half_v)), int(np.ceil(center_v + half_v))
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, w), min(v1, h)
    if u1 <= u0 or v1 <= v0:
        raise NoDepth(f"box centre ({center_u:.0f}, {center_v:.0f}) is outside the {w}x{h} image")
    patch = depth[v0:v1, u0:u1]
    valid = np.isfinite(patch) & (patch > settings.min_depth) & (patch < settings.max_depth)
    n_valid = int(valid.sum())
    if n_valid < settings.min_pixels or n_valid < settings.min_valid_share * patch.size:
        raise NoDepth(f"{n_valid} valid depth pixels of {patch.size} in the box")
    vs, us = np.nonzero(valid)
    z = patch[vs, us].astype(np.float64)
    order = np.argsort(z)
    z_sorted = z[order]
    # Depth layers: split where consecutive sorted depths jump by more than layer_gap.
    breaks = np.nonzero(np.diff(z_sorted) > settings.layer_gap)[0] + 1
    bounds = np.concatenate([[0], breaks, [len(z_sorted)]])
    need = settings.min_layer_share * len(z_sorted)
    start, stop = bounds[0], bounds[-1]
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b - a >= need:
            start, stop = a, b
            break
    chosen = order[start:stop]
    zc = z[chosen]
    # OpenCV/ROS convention: the centre of pixel column u is at image coordinate u (as cx in K).
    uc = us[chosen].astype(np.float64) + u0
    vc = vs[chosen].astype(np.float64) + v0
    xn, yn = intr.rays(uc, vc)
    pts = np.stack([xn * zc, yn * zc, zc], axis=-1)
    point = np.median(pts, axis=0)
    if settings.center_offset:
        half = 0.5 * min(size_u / intr.fx, size_v / intr.fy) * point[2]
        point = point + settings.center_offset * half * point / np.linalg.norm(point)
    return point


def back_project(intr: Intrinsics, u: float, v: float, z: float) -> np.ndarray:
    """The camera-frame point at pixel (u, v) and depth z (optical frame: x right, y down, z forward)."""
    xn, yn = intr.rays(np.array([u], dtype=np.float64), np.array([v], dtype=np.float64))
    return np.array([xn[0] * z, yn[0] * z, z])
