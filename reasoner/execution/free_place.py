"""Where in a region an object can be set down, as the home is now (read from the physics state).

Each object's footprint is its geometry's (``grasps.footprint``: an oriented rectangle for a box, a
circle for a cylinder or a ball) at the yaw it has in the simulator; the search is
``reasoner.semantic.free_space.free_poses`` (the grid the KB's goal poses come from), nearest the
region's front middle, with ``free_space.CLEARANCE`` to every neighbour and the long side along the
region's long axis wherever that fits (turned across only where it does not). What the hand cannot turn on the way (an object held from the side
keeps its yaw to the arm) is given its covering circle instead.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from reasoner.execution import checks, grasps
from reasoner.semantic.free_space import Geometry, Obstacle, Pose, Surface, free_poses
from sim.env import HomeEnv

#: Shape and full size (x, y, z, x the longer horizontal side) of an object, by object id.
GeometryMap = Mapping[str, tuple[str, Sequence[float]]]
#: How far above its resting height (m) an object is let go of.
DROP = 0.008
#: How far in from the region's front edge (m, at most half its depth) an object is preferably put:
#: the front is nearest the robot, and easiest to reach. (Measured from the centre instead, a bottle went
#: 0.8 m out onto the dining table beyond a cup, short of the arm's reach, and knocked the cup off.)
FRONT = 0.12


#: Deeper into a region counts this many times a step sideways, when looking for the free pose nearest
#: the front: a bottle put straight behind a cup at the front of the table was set down over the cup.
DEPTH_WEIGHT = 2.0


def geometry_of(env: HomeEnv, object_id: str, geometry: GeometryMap | None = None) -> tuple[str, tuple[float, ...]]:
    """An object's (shape, size): from ``geometry`` when it has the object, else from its sim kind."""
    if geometry and object_id in geometry:
        shape, size = geometry[object_id]
        return shape, tuple(float(v) for v in size)
    kind = env.home.object(object_id).kind
    return kind.shape, tuple(kind.size)


def object_yaw(env: HomeEnv, object_id: str) -> float:
    """The yaw (rad) of an object's own x axis in the map."""
    _, (w, x, y, z) = env.object_pose(object_id)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _footprint_geometry(shape: str, size: Sequence[float], turnable: bool = True) -> Geometry:
    length, width, height = grasps.footprint(shape, size)
    if shape != "box":
        return Geometry(shape, (length, length, height))
    if not turnable:
        d = math.hypot(length, width)
        return Geometry("cylinder", (d, d, height))
    return Geometry("box", (length, width, height))


def free_place_pose(env: HomeEnv, region_id: str, item: str, geometry: GeometryMap | None = None, *,
                    turnable: bool = True, into: bool = False) -> Pose | None:
    """The free pose for ``item`` in a region (its centre resting there, and its yaw), nearest the
    front middle; None when the region has no room left for it, which is what "the spot is
    occupied" means. ``turnable``: the hand can set the object down at any yaw. ``into``: its long
    side preferably pointing into the region, not along it (a hand pointing down leaves a shelf
    straight back out, its fingers either side of the long sides)."""
    r = env.home.region(region_id)
    shape, size = geometry_of(env, item, geometry)
    obstacles = []
    for o, p in zip(env.home.objects, env.object_positions()):
        if o.id == item or not checks.in_region(r, p):
            continue
        other = _footprint_geometry(*geometry_of(env, o.id, geometry))
        obstacles.append(Obstacle.placed(float(p[0]), float(p[1]), object_yaw(env, o.id), other, o.id))
    surface = Surface((r.center[0], r.center[1]), r.yaw, (r.half_extents[0], r.half_extents[1]), r.floor_z)
    front = np.asarray(r.to_world(0.0, -r.half_extents[1] + min(r.half_extents[1], FRONT), 0.0)[:2])
    footprint = _footprint_geometry(shape, size, turnable)
    # The long side along the region's long axis wherever that fits; turned across only where not.
    along = r.yaw if (r.half_extents[0] >= r.half_extents[1]) != into else r.yaw + math.pi / 2
    best: Pose | None = None
    for centres, yaw in free_poses(surface, footprint, obstacles):
        if not len(centres):
            continue
        local = surface.to_local(centres) - surface.to_local(front[None, :])
        dist = np.hypot(local[:, 0], DEPTH_WEIGHT * local[:, 1])
        i = int(np.argmin(dist))
        aligned = footprint.round or abs(math.remainder(yaw - along, math.pi)) < 1e-6
        pose = Pose(float(centres[i, 0]), float(centres[i, 1]), r.floor_z + footprint.size[2] / 2,
                    float(math.remainder(yaw, 2 * math.pi)), float(dist[i]))
        if aligned:
            return pose
        best = best or pose
    return best


def free_place_point(env: HomeEnv, region_id: str, item: str,
                     geometry: GeometryMap | None = None) -> tuple[float, float, float] | None:
    """Where the grasp site goes to set ``item`` down in a region with its grasp (``free_place_pose``);
    None when there is no room."""
    shape, size = geometry_of(env, item, geometry)
    grasp = grasps.choose_grasp(shape, size)
    pose = free_place_pose(env, region_id, item, geometry, turnable=grasp.top)
    return None if pose is None else (pose.x, pose.y, pose.z + grasp.hold + DROP)
