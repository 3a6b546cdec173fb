"""Physical checks of an action's effect, read from the MuJoCo state, never from the plan.

Each check looks at what the simulator says now: object centres against a region's oriented box
(``sim.world.Region``), free-joint velocities after settling, the door's hinge angle.
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from sim.env import HomeEnv
from sim.world import Region

#: An object counts as at rest below these speeds (m/s, rad/s) after settling.
REST_LINEAR = 0.02
REST_ANGULAR = 0.2
#: A door is shut below this hinge angle (rad, about 3 degrees).
DOOR_SHUT = 0.05


def in_region(region: Region, position: Iterable[float], margin: float = 0.0) -> bool:
    """True when ``position`` lies inside the region's oriented box (shrunk by ``margin``)."""
    x, y, z = (float(v) for v in position)
    dx, dy = x - region.center[0], y - region.center[1]
    c, s = math.cos(region.yaw), math.sin(region.yaw)
    u, v, w = c * dx + s * dy, -s * dx + c * dy, z - region.center[2]
    hx, hy, hz = region.half_extents
    return abs(u) <= hx - margin and abs(v) <= hy - margin and abs(w) <= hz - margin


def object_speed(env: HomeEnv, object_id: str) -> tuple[float, float]:
    """Linear and angular speed of an object's free joint."""
    d = env._obj_dadr[env.object_index[object_id]]  # the env exposes no velocity reader
    qvel = env.data.qvel[d:d + 6]
    return float(np.linalg.norm(qvel[:3])), float(np.linalg.norm(qvel[3:]))


def at_rest(env: HomeEnv, object_id: str) -> bool:
    lin, ang = object_speed(env, object_id)
    return lin < REST_LINEAR and ang < REST_ANGULAR


def resting_in(env: HomeEnv, object_id: str, region: Region) -> bool:
    """The postcondition of a place: the object is still and its centre is inside the region."""
    pos, _ = env.object_pose(object_id)
    return env.held != object_id and at_rest(env, object_id) and in_region(region, pos)


def objects_in(env: HomeEnv, region: Region, exclude: Iterable[str] = ()) -> list[str]:
    """Objects whose centre lies in the region: what looking at a spot shows."""
    skip = set(exclude)
    positions = env.object_positions()
    return [o.id for o, p in zip(env.home.objects, positions) if o.id not in skip and in_region(region, p)]


def door_shut(env: HomeEnv, door_id: str, threshold: float = DOOR_SHUT) -> bool:
    return env.door_angle(door_id) < threshold
