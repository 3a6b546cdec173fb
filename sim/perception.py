"""Perception: what the head camera sees in a view, and an object detector with an honest error model.

Two ways to find what is in view, one error model for both:

* ``sightings_fast`` (fast mode): the camera frustum and ray casts (``mj_multiRay``) from the camera to
  points on each object give its visible fraction, apparent size and truncation; no images.
* ``sightings_render`` (render mode): the same quantities from a rendered segmentation and depth image.

``Detector.detect`` turns sightings into detections: misses by occlusion, size and distance, score noise,
confusions between look-alike classes (``scenes/detector.yaml``) and rare false positives. Positions are
in the camera optical frame (x right, y down, z forward).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import yaml

from sim import robot
from sim.env import Frame, HomeEnv
from sim.world import SCENES

# Points on an object (fractions of its half extents, in its own axes) that the ray casts aim at.
_SAMPLES = np.array([[0, 0, 0], [0, 0, 0.7], [0.7, 0, 0], [-0.7, 0, 0], [0, 0.7, 0], [0, -0.7, 0]], dtype=float)


@dataclass(frozen=True)
class Sighting:
    """An object in the camera's view and how well it can be seen."""

    object_index: int
    center: np.ndarray  # true centre, camera optical frame (m)
    size: np.ndarray  # true extent (m)
    pixel_size: float  # apparent size (sqrt of the projected box area, px)
    visible: float  # fraction not occluded, 0..1
    inside: float  # fraction of the projected box inside the image, 0..1
    bbox: tuple[float, float, float, float]  # u0, v0, u1, v1 (px), clipped to the image


@dataclass(frozen=True)
class Detection:
    class_id: str
    score: float
    center: tuple[float, float, float]  # camera optical frame (m)
    size: tuple[float, float, float]
    bbox: tuple[float, float, float, float] | None  # u0, v0, u1, v1 (px) in render mode
    truth: str | None  # the object instance it came from (None for a false positive): ground truth only


def _project(points: np.ndarray, K: robot.CameraIntrinsics) -> np.ndarray:
    z = np.maximum(points[:, 2], 1e-6)
    return np.stack([K.fx * points[:, 0] / z + K.cx, K.fy * points[:, 1] / z + K.cy], axis=1)


def _box_corners(half: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return signs * half


class Sensor:
    """Precomputed per-object geometry for a ``HomeEnv``; computes sightings from the current state."""

    def __init__(self, env: HomeEnv, max_range: float) -> None:
        self.env = env
        self.K = robot.INTRINSICS
        self.max_range = max_range
        self.half = np.array([np.array(o.kind.size) / 2 for o in env.home.objects])
        self.corners = np.array([_box_corners(h) for h in self.half])  # (n, 8, 3) in object axes
        self.samples = _SAMPLES[None, :, :] * self.half[:, None, :]  # (n, s, 3)
        self.geomgroup = env.ray_geomgroup()

    def _object_frames(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.env.data
        b = self.env.object_body
        return d.xpos[b].copy(), d.xmat[b].reshape(-1, 3, 3).copy()

    def _geometry(self, cam_pos: np.ndarray, cam_rot: np.ndarray):
        pos, rot = self._object_frames()
        center_cam = (pos - cam_pos) @ cam_rot  # (n, 3) optical frame
        # Corners in the camera frame: R_cam^T (p + R_obj c - cam).
        corners_w = pos[:, None, :] + np.einsum("nij,nkj->nki", rot, self.corners)
        corners_cam = (corners_w - cam_pos) @ cam_rot
        return pos, rot, center_cam, corners_cam

    def _box_stats(self, corners_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Projected boxes (n, 4), their area (px^2) and the fraction inside the image."""
        n = corners_cam.shape[0]
        uv = _project(corners_cam.reshape(-1, 3), self.K).reshape(n, 8, 2)
        lo, hi = uv.min(axis=1), uv.max(axis=1)
        area = np.maximum(hi - lo, 1e-6).prod(axis=1)
        clo = np.clip(lo, [0, 0], [self.K.width, self.K.height])
        chi = np.clip(hi, [0, 0], [self.K.width, self.K.height])
        inside = np.maximum(chi - clo, 0).prod(axis=1) / area
        return np.concatenate([clo, chi], axis=1), area, inside

    def sightings_fast(self) -> list[Sighting]:
        """Objects in the frustum and range, with visibility from ray casts (no rendering)."""
        cam_pos, cam_rot = self.env.camera_pose()
        pos, rot, center_cam, corners_cam = self._geometry(cam_pos, cam_rot)
        z = center_cam[:, 2]
        in_front = (z > robot.DEPTH_RANGE[0]) & (z < self.max_range) & (corners_cam[:, :, 2] > 0.05).all(axis=1)
        idx = np.flatnonzero(in_front)
        if idx.size == 0:
            return []
        boxes, area, inside = self._box_stats(corners_cam[idx])
        keep = inside > 0.0
        idx, boxes, area, inside = idx[keep], boxes[keep], area[keep], inside[keep]
        if idx.size == 0:
            return []
        # Rays from the camera to sample points on every candidate, in one call.
        pts = pos[idx, None, :] + np.einsum("nij,nkj->nki", rot[idx], self.samples[idx])  # (m, s, 3)
        vec = (pts - cam_pos).reshape(-1, 3)
        dist_to_pt = np.linalg.norm(vec, axis=1)
        vec = vec / dist_to_pt[:, None]
        nray = vec.shape[0]
        geomid = np.zeros(nray, dtype=np.int32)
        dist = np.zeros(nray, dtype=np.float64)
        mujoco.mj_multiRay(self.env.model, self.env.data, cam_pos, vec.reshape(-1), self.geomgroup, 1, -1,
                           geomid, dist, None, nray, self.max_range + 1.0)
        own = self.env.object_geom[idx].repeat(_SAMPLES.shape[0])
        seen = (geomid == own) | (geomid < 0) | (dist >= dist_to_pt - 1e-3)
        visible = seen.reshape(len(idx), -1).mean(axis=1)
        out = []
        for j, i in enumerate(idx):
            if visible[j] <= 0.0:
                continue
            out.append(Sighting(int(i), center_cam[i], 2 * self.half[i], float(math.sqrt(area[j])), float(visible[j]),
                                float(inside[j]), tuple(float(b) for b in boxes[j])))  # type: ignore[arg-type]
        return out

    def sightings_render(self, frame: Frame) -> list[Sighting]:
        """Objects in a rendered frame: visible pixels from the segmentation, compared with the projected box."""
        cam_pos, cam_rot = self.env.camera_pose()
        _, _, center_cam, corners_cam = self._geometry(cam_pos, cam_rot)
        seg = frame.segmentation
        present = np.unique(seg[seg >= 0])
        out = []
        for i in present:
            if center_cam[i, 2] <= robot.DEPTH_RANGE[0] or center_cam[i, 2] > self.max_range or (corners_cam[i, :, 2] <= 0.05).any():
                continue
            mask = seg == i
            n = int(mask.sum())
            vs, us = np.nonzero(mask)
            boxes, area, inside = self._box_stats(corners_cam[i:i + 1])
            # A box's silhouette fills ~70% of its projected bounding box; visible = seen / expected pixels.
            expected = max(1.0, 0.7 * float(np.maximum(boxes[0, 2:] - boxes[0, :2], 1).prod()))
            visible = min(1.0, n / expected)
            bbox = (float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1))
            out.append(Sighting(int(i), center_cam[i], 2 * self.half[i], float(math.sqrt(area[0])), visible,
                                float(inside[0]), bbox))
        return out


class Detector:
    """The error model of ``scenes/detector.yaml`` applied to sightings."""

    def __init__(self, classes: list[str], params: dict | None = None, path: Path | None = None) -> None:
        self.p = params or yaml.safe_load((path or SCENES / "detector.yaml").read_text())
        self.classes = sorted(classes)
        self.lookalikes: dict[str, list[str]] = {c: [] for c in self.classes}
        for a, b in self.p["confusions"]:
            if a in self.lookalikes and b in self.lookalikes:
                self.lookalikes[a].append(b)
                self.lookalikes[b].append(a)

    def quality(self, s: Sighting) -> float:
        """How well an object can be seen, 0..1: the product of the size, range, occlusion and truncation terms."""
        p = self.p
        size = 1 / (1 + math.exp(-(s.pixel_size - p["size_px_mid"]) / p["size_px_scale"]))
        rng = 1 / (1 + math.exp((float(s.center[2]) - p["range_mid"]) / p["range_scale"]))
        occ = min(1.0, max(0.0, (s.visible - p["visible_min"]) / (p["visible_full"] - p["visible_min"])))
        trunc = min(1.0, max(0.0, (s.inside - p["truncation_min"]) / (1 - p["truncation_min"])))
        return size * rng * occ * trunc

    def detect(self, sightings: list[Sighting], coco_of: list[str], object_ids: list[str],
               rng: np.random.Generator,
               fp_points: Callable[[int], np.ndarray] | None = None) -> list[Detection]:
        """Detections for one view. ``fp_points(n)`` gives candidate 3D points (camera frame) for false positives."""
        p = self.p
        out = []
        for s in sightings:
            q = self.quality(s)
            # Draw every random number for every sighting, so one decision never shifts the others' stream.
            u_det, u_conf, noise = rng.random(), rng.random(), rng.normal(size=6)
            if u_det >= p["p_max"] * q:
                continue
            score = float(np.clip(0.3 + 0.62 * q ** 0.5 + p["score_noise"] * noise[0], 0.05, 0.995))
            if score < p["score_threshold"]:
                continue
            cls = coco_of[s.object_index]
            similar = self.lookalikes.get(cls, [])
            if similar and u_conf < p["confusion_rate"] * (2.0 - q):
                cls = similar[int(rng.integers(len(similar)))]
                score *= 0.85
            z = float(s.center[2])
            pn = p["position_noise"]
            center = s.center + np.array([pn["lateral"] * noise[1], pn["lateral"] * noise[2],
                                          (pn["depth_base"] + pn["depth_quadratic"] * z * z) * noise[3]])
            size = s.size * (1 + p["size_noise"] * np.abs(noise[4:6]).mean())
            out.append(Detection(cls, round(score, 4), tuple(round(float(c), 4) for c in center),  # type: ignore[arg-type]
                                 tuple(round(float(c), 4) for c in size), s.bbox, object_ids[s.object_index]))
        n_fp = int(rng.poisson(p["false_positives_per_view"]))
        points = fp_points(8) if (n_fp and fp_points is not None) else np.zeros((0, 3))
        for _ in range(min(n_fp, len(points))):
            pt = points[int(rng.integers(len(points)))]
            cls = self.classes[int(rng.integers(len(self.classes)))]
            score = float(rng.uniform(p["score_threshold"], 0.55))
            half = float(rng.uniform(0.03, 0.12))
            K = robot.INTRINSICS
            u, v = K.fx * pt[0] / pt[2] + K.cx, K.fy * pt[1] / pt[2] + K.cy
            r = K.fx * half / pt[2]
            bbox = (max(0.0, u - r), max(0.0, v - r), min(K.width, u + r), min(K.height, v + r))
            out.append(Detection(cls, round(score, 4), tuple(round(float(c), 4) for c in pt),  # type: ignore[arg-type]
                                 (round(2 * half, 4),) * 3, bbox, None))
        return out


def surface_points(env: HomeEnv, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points on visible surfaces through random pixels (camera frame): where false positives appear."""
    K = robot.INTRINSICS
    cam_pos, cam_rot = env.camera_pose()
    u = rng.uniform(0, K.width, n)
    v = rng.uniform(0, K.height, n)
    rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(n)], axis=1)
    rays_cam /= np.linalg.norm(rays_cam, axis=1, keepdims=True)
    rays_w = rays_cam @ cam_rot.T
    geomid = np.zeros(n, dtype=np.int32)
    dist = np.zeros(n)
    mujoco.mj_multiRay(env.model, env.data, cam_pos, rays_w.reshape(-1), env.ray_geomgroup(), 1, -1, geomid, dist,
                       None, n, 6.0)
    ok = (geomid >= 0) & (dist > 0.3)
    return rays_cam[ok] * dist[ok, None]
