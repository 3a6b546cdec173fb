"""Holding objects: reaching for one from the side, the tray it is carried on, setting it down."""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from reasoner.execution.motions.actuation import gripper
from reasoner.execution.motions.arm import reach
from reasoner.execution.motions.kinematics import SHOULDER, base_point
from sim import robot
from sim.env import HomeEnv

#: The tray (``sim.robot``): the point on it in the base frame (x forward) where carried objects stand.
TRAY = robot.TRAY_SPOT
TRAY_TOP = robot.TRAY_TOP
#: How far above its spot on the tray the hand comes in and leaves (m): enough for the fingers' lower
#: edge to clear the top of an object held ``GRASP_BELOW_TOP`` under it.
TRAY_RISE = 0.06
#: Where (m ahead of the base centre) the hand passes, at the height it holds the object, on its way
#: to and from the tray: about over the furniture edge (0.35-0.4 m ahead at the work poses), so the
#: object clears it, and near enough the torso for the way down to the tray to stay clear of it.
TRAY_AHEAD = 0.42
#: How far a held object is lifted off a surface before it is carried away (m).
LIFT = 0.15
#: How close the grasp site must be to the object centre (beyond its footprint radius) to hold it.
GRASP_TOLERANCE = 0.03


#: Objects are held this far below their top, so little of them stands above the hand: right above
#: the tray the forearm slopes up over the object from the wrist, and would hit a tall object's top.
GRASP_BELOW_TOP = 0.02
#: Half the fingers' height, and half the palm's: a flat object is held with the palm's lower edge (it
#: reaches lower than the fingers) just above the surface it lies on.
FINGER_HALF = 0.018
PALM_HALF = 0.03


def grasp_height(half_height: float) -> float:
    """Where the hand holds an object, above its centre: near the top, but never with the fingers
    below the surface it stands on."""
    return max(half_height - GRASP_BELOW_TOP, PALM_HALF + 0.004 - half_height)


def tray_point(env: HomeEnv, half_height: float) -> tuple[float, float, float]:
    """Where the grasp site goes to stand a held object on the tray."""
    return base_point(env.base_pose(), TRAY[0], TRAY[1], TRAY_TOP + half_height + grasp_height(half_height) + 0.005)


def on_tray(env: HomeEnv, object_id: str) -> bool:
    """The object stands on the tray: its centre over the plate, its bottom on the plate."""
    pos, _ = env.object_pose(object_id)
    x, y, yaw = env.base_pose()
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * (pos[0] - x) + s * (pos[1] - y), -s * (pos[0] - x) + c * (pos[1] - y)
    h = env.home.object(object_id).kind.half_height
    return (abs(u - (TRAY[0] - 0.01)) <= robot.TRAY_HALF[0] and abs(v) <= robot.TRAY_HALF[1]
            and abs(pos[2] - (TRAY_TOP + h)) < 0.03)



def _side_approach(env: HomeEnv, target: Sequence[float], back: float, up: float) -> tuple[float, float, float]:
    """A point ``back`` towards the shoulder from ``target`` and ``up`` above it: hands come in level, from the side."""
    x, y, yaw = env.base_pose()
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    dx, dy = target[0] - sx, target[1] - sy
    n = math.hypot(dx, dy) or 1.0
    return (target[0] - back * dx / n, target[1] - back * dy / n, target[2] + up)


def _approaches(env: HomeEnv, target: Sequence[float]) -> list[tuple[float, float, float]]:
    """Via points to ``target``: from the side (high and back, then level and back) or, for the tray
    (right in front of the torso), from straight above, so the hand can also leave straight up and
    clear what it set down there."""
    x, y, _ = env.base_pose()
    if math.hypot(target[0] - x, target[1] - y) < robot.BASE_RADIUS:
        # In from ahead of the base at the height the hand is at (clear of the furniture edge it comes
        # back over), then down to just above the spot.
        high = max(float(env.grasp_site_pose()[0][2]), target[2] + TRAY_RISE)
        pose = env.base_pose()
        ahead = base_point(pose, TRAY_AHEAD, TRAY[1], high)
        # Then back past the edge before going down (nearer the torso the level hand reaches lower).
        mid = base_point(pose, TRAY_AHEAD - 0.08, TRAY[1], max(min(high, 0.9), target[2] + TRAY_RISE))
        return [ahead, mid, (target[0], target[1], target[2] + TRAY_RISE)]
    return [_side_approach(env, target, 0.1, 0.1), _side_approach(env, target, 0.08, 0.0)]


def _over_base(env: HomeEnv, target: Sequence[float]) -> bool:
    x, y, _ = env.base_pose()
    return math.hypot(target[0] - x, target[1] - y) < robot.BASE_RADIUS


def _tray_torso(env: HomeEnv, target: Sequence[float]) -> float:
    """The torso height for working over the tray: as high as still reaches ``target`` comfortably (the
    highest shoulder gives the steepest forearm, clear of the top of what the hand holds)."""
    x, y, yaw = env.base_pose()
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    rho = math.hypot(target[0] - sx, target[1] - sy) - robot.HAND
    reach_ = 0.95 * (robot.UPPER_ARM + robot.FOREARM)
    t = target[2] - SHOULDER[1] + math.sqrt(max(reach_ ** 2 - rho ** 2, 0.0))
    return float(np.clip(t, robot.TORSO_RANGE[0], robot.TORSO_RANGE[1]))


def via(env: HomeEnv, target: Sequence[float], *, duration: float = 0.5) -> bool:
    """Come in to ``target`` through its approach points, then onto it (over the tray with the torso
    high: ``_tray_torso``)."""
    torso = _tray_torso(env, target) if _over_base(env, target) else None
    points = _approaches(env, target)
    for k, (point, t) in enumerate([(points[0], 0.8)] + [(p, 0.4) for p in points[1:]] + [(target, duration)]):
        # The tray's first via point is out ahead of the base: any torso height will do there.
        if reach(env, point, t, torso=None if k == 0 else torso) == math.inf:
            return False
    return True


def back_off(env: HomeEnv, target: Sequence[float]) -> None:
    if _over_base(env, target):  # straight up off the tray; tucking takes the arm on from there
        reach(env, (target[0], target[1], target[2] + TRAY_RISE), 0.4, torso=_tray_torso(env, target))
        return
    for point in reversed(_approaches(env, target)):
        reach(env, point, 0.4)


def between_fingers(env: HomeEnv, object_id: str, tolerance: float = GRASP_TOLERANCE) -> bool:
    """The grasp site is within ``tolerance`` of the object's vertical axis and the fingers overlap it
    in height: closing the fingers there closes them on the object."""
    pos, _ = env.object_pose(object_id)
    site, _ = env.grasp_site_pose()
    h = env.home.object(object_id).kind.half_height
    return math.hypot(*(site[:2] - pos[:2])) <= tolerance and abs(site[2] - pos[2]) <= h + FINGER_HALF - 0.004


def grasp_at(env: HomeEnv, object_id: str, seen_at: Sequence[float]) -> bool:
    """Reach for the object where it was seen (from the side, hand level), close, hold if within reach."""
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if not via(env, seen_at):
        return False
    # Fingers close onto the object's sides; the weld is made only if it is really between them.
    gripper(env, min(robot.GRIPPER_OPEN, env.home.object(object_id).kind.size[1] / 2 - 0.003))
    if not between_fingers(env, object_id):
        return False
    return env.grasp(object_id, max_distance=env.home.object(object_id).kind.half_height + GRASP_TOLERANCE)


def lift_off(env: HomeEnv) -> bool:
    """Lift the held object straight up off what it stands on (over the tray with the torso high)."""
    site = env.grasp_site_pose()[0]
    over = _over_base(env, site)
    lift = site + np.array([0.0, 0.0, TRAY_RISE if over else LIFT])
    return reach(env, lift, 0.4, torso=_tray_torso(env, site) if over else None) < 0.03


def put_down(env: HomeEnv, target: Sequence[float], lift: bool = True) -> bool:
    """Carry the held object to ``target`` (from the side), let go there and back off."""
    if lift:
        lift_off(env)
    if not via(env, target):
        return False
    env.release()
    gripper(env, robot.GRIPPER_OPEN, 0.2)
    back_off(env, target)
    return True

