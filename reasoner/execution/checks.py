"""Physical checks of an action's effect, read from the MuJoCo state, never from the plan.

Each check looks at what the simulator says now: object centres against a region's oriented box
(``sim.world.Region``), free-joint velocities after settling, an object's up axis (still on its
resting face), the contacts MuJoCo found between objects, the door's hinge angle.
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import mujoco
import numpy as np

from sim.env import HomeEnv
from sim.world import Region

#: An object counts as at rest below these speeds (m/s, rad/s) after settling.
REST_LINEAR = 0.02
REST_ANGULAR = 0.2
#: A door is shut below this hinge angle (rad, about 3 degrees).
DOOR_SHUT = 0.05
#: An object still rests on its resting face when its up axis is within this angle of vertical (rad,
#: about 15 degrees: a book leaning on a shelf's back wall would not be).
UPRIGHT = math.radians(15)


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


def tilt(env: HomeEnv, object_id: str) -> float:
    """The angle (rad) between the object's own up axis and the vertical."""
    _, quat = env.object_pose(object_id)
    w, x, y, _ = quat / np.linalg.norm(quat)
    up_z = 1.0 - 2.0 * (x * x + y * y)  # the z component of the body z axis in the world
    return float(math.acos(max(-1.0, min(1.0, up_z))))


def upright(env: HomeEnv, object_id: str, tolerance: float = UPRIGHT) -> bool:
    """The object still rests on the face it rests on (its up axis up), within ``tolerance``."""
    return tilt(env, object_id) <= tolerance


def touching(env: HomeEnv, object_id: str) -> list[str]:
    """The other objects the object is in contact with now (MuJoCo's contacts)."""
    mujoco.mj_forward(env.model, env.data)
    geom = env.object_geom[env.object_index[object_id]]
    geom_object = {int(g): o.id for g, o in zip(env.object_geom, env.home.objects)}
    out = set()
    for c in env.data.contact[: env.data.ncon]:
        if c.geom1 == geom or c.geom2 == geom:
            other = geom_object.get(int(c.geom2 if c.geom1 == geom else c.geom1))
            if other is not None:
                out.add(other)
    return sorted(out)


def placed_checks(env: HomeEnv, object_id: str, region: Region, *, round_: bool = False) -> dict[str, bool]:
    """What a place must have achieved, each read from the physics state: let go of, at rest, its
    centre inside the region, on its resting face (not asked of a ball: ``round_``), touching no other
    object."""
    pos, _ = env.object_pose(object_id)
    out = {"released": env.held != object_id, "at rest": at_rest(env, object_id),
           "in region": in_region(region, pos)}
    if not round_:
        out["upright"] = upright(env, object_id)
    out["clear of neighbours"] = not touching(env, object_id)
    return out
