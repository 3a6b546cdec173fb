"""Free space on a region's support surface: where an object of a given size can stand.

Pure geometry, no KB: ``reasoner.semantic.goal_poses`` feeds it the semantic map's region boxes, the
latest patrol's objects (with their classes' typical footprints) and the objects being put away.

Shapes on the surface:

* the object to place is an oriented rectangle (its footprint, half sizes ``hx >= hy``) whose yaw we choose:
  along the region's x axis or across it (a disc, for a cylinder or a sphere);
* an object already there is a set of discs (``Obstacle``): one covering disc when its yaw is unknown
  (a detection gives a position, not an orientation), a row of discs along its long side when it is known
  (a pose reserved for another object of the same task), so a keyboard does not block a table's width.

A pose is free when the footprint lies inside the region (less ``EDGE``) and keeps ``CLEARANCE`` from every
disc. ``free_pose`` searches a grid (``STEP``) for the free pose nearest a preferred point (the placement
cluster's mean, the paper's goal point), within a radius (the cluster's spread).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Gap (m) kept between the object placed and its neighbours: the fingers need room to let go.
CLEARANCE = 0.02
#: Gap (m) kept from the region's edges (a shelf's walls, a table's rim).
EDGE = 0.01
#: Grid step (m) of the search.
STEP = 0.02
#: Footprint used for a class the ontology gives no size for (m, full extent).
DEFAULT_SIZE = (0.12, 0.12, 0.12)


@dataclass(frozen=True)
class Geometry:
    """A class's typical shape and full size (x the longer horizontal side), resting."""

    shape: str
    size: tuple[float, float, float]

    @property
    def half(self) -> tuple[float, float]:
        return self.size[0] / 2, self.size[1] / 2

    @property
    def round(self) -> bool:
        return self.shape in ("cylinder", "sphere")

    @property
    def radius(self) -> float:
        """The covering disc of the footprint."""
        return self.size[0] / 2 if self.round else math.hypot(*self.half)

    @property
    def area(self) -> float:
        return math.pi * (self.size[0] / 2) ** 2 if self.round else self.size[0] * self.size[1]


DEFAULT_GEOMETRY = Geometry("box", DEFAULT_SIZE)


@dataclass(frozen=True)
class Obstacle:
    """Something standing on a surface, as discs (centres (n, 2), radii (n,)), with a name for messages."""

    centres: tuple[tuple[float, float], ...]
    radii: tuple[float, ...]
    name: str = ""

    @classmethod
    def seen(cls, x: float, y: float, geometry: Geometry, name: str = "") -> Obstacle:
        """An object seen at (x, y), orientation unknown: its covering disc."""
        return cls(((x, y),), (geometry.radius,), name)

    @classmethod
    def placed(cls, x: float, y: float, yaw: float, geometry: Geometry, name: str = "") -> Obstacle:
        """An object of known yaw: discs along its long side that cover its rectangle."""
        if geometry.round:
            return cls(((x, y),), (geometry.radius,), name)
        hx, hy = geometry.half
        n = max(1, math.ceil(hx / max(hy, 1e-3)))
        r = math.hypot(hx / n, hy)
        c, s = math.cos(yaw), math.sin(yaw)
        offsets = [(-hx + (2 * k + 1) * hx / n) for k in range(n)]
        return cls(tuple((x + c * o, y + s * o) for o in offsets), (r,) * n, name)


@dataclass(frozen=True)
class Surface:
    """A region's support surface: an oriented rectangle at height ``z`` (its floor), with ``height`` of
    room above it (to the board of the level above, for a shelf level)."""

    centre: tuple[float, float]
    yaw: float
    half: tuple[float, float]
    z: float
    height: float = math.inf

    @property
    def area(self) -> float:
        return 4 * self.half[0] * self.half[1]

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(xy, dtype=float).reshape(-1, 2) - np.asarray(self.centre)
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return np.stack([self.centre[0] + c * uv[:, 0] - s * uv[:, 1],
                         self.centre[1] + s * uv[:, 0] + c * uv[:, 1]], axis=1)


@dataclass(frozen=True)
class Pose:
    """A free pose: the object's centre on the surface (z: its centre resting there) and its yaw."""

    x: float
    y: float
    z: float
    yaw: float
    offset: float  # distance (m) from the preferred point


def _clear(points: np.ndarray, yaw: float, half: tuple[float, float], discs: np.ndarray, radii: np.ndarray,
           clearance: float) -> np.ndarray:
    """For each candidate centre (world xy), whether a rectangle of ``half`` sizes at ``yaw`` keeps
    ``clearance`` from every disc."""
    if not len(discs):
        return np.ones(len(points), dtype=bool)
    c, s = math.cos(yaw), math.sin(yaw)
    d = discs[None, :, :] - points[:, None, :]  # (points, discs, 2)
    u = np.abs(c * d[..., 0] + s * d[..., 1]) - half[0]
    v = np.abs(-s * d[..., 0] + c * d[..., 1]) - half[1]
    gap = np.hypot(np.maximum(u, 0), np.maximum(v, 0))  # 0 when the disc centre is inside the rectangle
    return np.all(gap >= radii[None, :] + clearance, axis=1)


def free_poses(surface: Surface, geometry: Geometry, obstacles: Sequence[Obstacle], *,
               clearance: float = CLEARANCE, step: float = STEP) -> list[tuple[np.ndarray, float]]:
    """Every free pose on the grid: (centres (n, 2) in the map, yaw) per orientation tried."""
    discs = np.array([c for o in obstacles for c in o.centres], dtype=float).reshape(-1, 2)
    radii = np.array([r for o in obstacles for r in o.radii], dtype=float)
    orientations = (0.0,) if geometry.round else (0.0, math.pi / 2)
    out = []
    for turn in orientations:
        hx, hy = geometry.half if not geometry.round else (geometry.radius, geometry.radius)
        ex, ey = (hx, hy) if turn == 0.0 else (hy, hx)  # the footprint's extent along the region's axes
        lu, lv = surface.half[0] - ex - EDGE, surface.half[1] - ey - EDGE
        if lu < 0 or lv < 0:
            continue
        us = np.arange(-lu, lu + 1e-9, step) if lu > 0 else np.zeros(1)
        vs = np.arange(-lv, lv + 1e-9, step) if lv > 0 else np.zeros(1)
        uv = np.stack(np.meshgrid(us, vs, indexing="ij"), axis=-1).reshape(-1, 2)
        world = surface.to_world(uv)
        yaw = surface.yaw + turn
        ok = _clear(world, yaw, (hx, hy), discs, radii, clearance)
        out.append((world[ok], yaw))
    return out


def free_pose(surface: Surface, geometry: Geometry, obstacles: Sequence[Obstacle], near: Sequence[float],
              within: float, *, clearance: float = CLEARANCE, step: float = STEP) -> Pose | None:
    """The free pose nearest ``near`` (x, y) within ``within`` metres of it; None when there is none:
    the region is OCCUPIED for this object. Ties go to the footprint along the region's x axis."""
    best: Pose | None = None
    for centres, yaw in free_poses(surface, geometry, obstacles, clearance=clearance, step=step):
        if not len(centres):
            continue
        dist = np.hypot(centres[:, 0] - near[0], centres[:, 1] - near[1])
        i = int(np.argmin(dist))
        if dist[i] <= within and (best is None or dist[i] < best.offset - 1e-9):
            best = Pose(float(centres[i, 0]), float(centres[i, 1]), surface.z + geometry.size[2] / 2,
                        float(math.remainder(yaw, 2 * math.pi)), float(dist[i]))
    return best


def covered_area(surface: Surface, obstacles: Sequence[Obstacle], step: float = STEP) -> float:
    """The area (m^2) of the surface that the obstacles' discs cover (on the grid)."""
    lu, lv = surface.half
    us = np.arange(-lu + step / 2, lu, step)
    vs = np.arange(-lv + step / 2, lv, step)
    if not len(us) or not len(vs) or not obstacles:
        return 0.0
    world = surface.to_world(np.stack(np.meshgrid(us, vs, indexing="ij"), axis=-1).reshape(-1, 2))
    discs = np.array([c for o in obstacles for c in o.centres], dtype=float).reshape(-1, 2)
    radii = np.array([r for o in obstacles for r in o.radii], dtype=float)
    covered = np.any(np.hypot(world[:, None, 0] - discs[None, :, 0], world[:, None, 1] - discs[None, :, 1])
                     <= radii[None, :], axis=1)
    return float(covered.sum() * step * step)


__all__ = ["Geometry", "DEFAULT_GEOMETRY", "Obstacle", "Surface", "Pose", "free_pose", "free_poses",
           "covered_area", "CLEARANCE", "EDGE", "STEP"]
