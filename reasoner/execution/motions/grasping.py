"""Holding objects: reaching for one from the side or pinching it from above (``grasps`` says which),
the tray it is carried on, setting it down."""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from reasoner.execution.motions.actuation import actuator, gripper
from reasoner.execution.motions.arm import hand_pitch, reach
from reasoner.execution.motions.kinematics import SHOULDER, base_point, heading_to, roll_for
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
#: Where (m ahead of the base centre) the hand first comes in on its way to the tray, at the height it
#: holds the object: farther out than ``TRAY_AHEAD``, so that the arm is not folded up there. Folded at
#: 0.42 m with the hand 1.27 m high (a bottle taken off the counter, held from the side near its top),
#: the forearm came down onto the bottle and tipped it over in the hand; a vase the same.
TRAY_IN = 0.55
#: How far (m) the fingers of a hand pinching on the tray keep from the torso column (``finger_room``).
TORSO_CLEARANCE = 0.015
#: How far a held object is lifted off a surface before it is carried away (m).
LIFT = 0.15
#: How close the grasp site must be to the object centre (beyond its footprint radius) to hold it.
GRASP_TOLERANCE = 0.03


#: Half the fingers' height (a level hand), for checking they overlap what they close on.
FINGER_HALF = robot.FINGER_WIDTH / 2
#: How high above its spot (m) a hand pointing down comes in over an object, and leaves.
TOP_RISE = 0.12
#: Shares of the way over to above its target (at the height it is held) that a hand pointing down
#: tries in turn before it goes down (`set_down_from_above`).
LEVEL_SHARES = (1.0, 0.8, 0.6, 0.4)
#: A finger stopped at least this far (m) short of where it was told to close is resting on something.
BLOCKED = 0.001
#: How far out ahead of the shoulder (m) the hand passes on its way over a spot to the side (`_via_front`).
FRONT_REACH = 0.45


#: The tray's inside (between the torso, the front rim and the side rims), in the base frame (m).
TRAY_BACK = TRAY[0] - 0.01 - robot.TRAY_HALF[0]
TRAY_FRONT = TRAY[0] - 0.01 + robot.TRAY_HALF[0] - 0.005
TRAY_SIDE = robot.TRAY_HALF[1] - 0.005
#: Room (m) a carried object keeps from the torso and the front rim where the tray's depth allows.
TRAY_MARGIN = 0.01


def tray_lie(length: float, width: float) -> tuple[float, float, float]:
    """How an object held from above lies on the tray: the angle (rad) of its long side from the
    base's forward axis, and its extents across and along the base. Across the tray, inside the rims
    where it fits; turned diagonally where only that keeps it inside (a lid balanced on both rims by a
    few millimetres tips off); else across, resting on the side rims."""
    inside_across, inside_depth = 2 * TRAY_SIDE, TRAY_FRONT - TRAY_BACK
    if length <= inside_across and width <= inside_depth:
        return math.pi / 2, length, width
    diagonal = (length + width) / math.sqrt(2)
    if length < inside_across + 0.04 and diagonal <= min(inside_across, inside_depth) - 0.004:
        return math.pi / 4, diagonal, diagonal
    return math.pi / 2, length, width


def tray_height(length_across: float, depth: float) -> float:
    """The height (m) of a carried object's underside on the tray: on the plate when it fits between
    the rims, else on the rims' tops."""
    inside = length_across <= 2 * TRAY_SIDE and depth <= TRAY_FRONT - TRAY_BACK
    return TRAY_TOP + (0.0 if inside else robot.TRAY_RIM)


def tray_point(env: HomeEnv, half_height: float, hold: float, underside: float = TRAY_TOP,
               short: float = 0.0, depth: float = 0.0, least: float = 0.0) -> tuple[float, float, float]:
    """Where the grasp site goes to stand a held object (held ``hold`` above its centre, ``short`` of
    its axis towards the torso, ``depth`` deep along the base) on the tray: its centre on the tray's
    spot, or as near it as keeps it clear of the torso and the front rim: by ``TRAY_MARGIN``, or by half
    the room left where the object nearly fills the tray's depth (a 16 cm pot set 3 mm from the front
    rim was let go with its edge on it, by the few millimetres the hand and the base are off, and
    tipped back against the torso). ``least``: the centre at least this far ahead of the base (room for
    the fingers behind it), where it rests on the rims (``underside`` above the plate) and so may
    overhang the front rim."""
    slack = TRAY_FRONT - TRAY_BACK - depth
    margin = min(TRAY_MARGIN, slack / 2) if slack > 0 else 0.003
    x = float(np.clip(TRAY[0], TRAY_BACK + depth / 2 + margin, max(TRAY_FRONT - depth / 2 - margin, TRAY_BACK + depth / 2 + margin)))
    if underside > TRAY_TOP:
        x = max(x, least)
    return base_point(env.base_pose(), x - short, TRAY[1], underside + half_height + hold + 0.005)


def finger_room(opening: float, closing_from_forward: float) -> float:
    """How far ahead of the base (m) the centre of an object pinched from above must be for the fingers,
    at ``opening``, closing at ``closing_from_forward`` (rad) from the base's forward axis, to keep
    ``TORSO_CLEARANCE`` from the torso column behind the tray."""
    return robot.TORSO_FRONT + TORSO_CLEARANCE + (opening + robot.FINGER_OUTER) * abs(math.cos(closing_from_forward))


def on_tray(env: HomeEnv, object_id: str, half_height: float) -> bool:
    """The object stands on the tray: its centre over the plate, its bottom on the plate (or its rims)."""
    pos, _ = env.object_pose(object_id)
    x, y, yaw = env.base_pose()
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * (pos[0] - x) + s * (pos[1] - y), -s * (pos[0] - x) + c * (pos[1] - y)
    return (abs(u - (TRAY[0] - 0.01)) <= robot.TRAY_HALF[0] and abs(v) <= robot.TRAY_HALF[1]
            and abs(pos[2] - (TRAY_TOP + half_height)) < 0.03)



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
        ahead = base_point(pose, TRAY_IN, TRAY[1], high)
        # Then back past the edge before going down (nearer the torso the level hand reaches lower).
        mid = base_point(pose, TRAY_AHEAD - 0.08, TRAY[1], max(min(high, 0.9), target[2] + TRAY_RISE))
        # Then over the spot, higher than just above it, and straight down: on the slant from ``mid``
        # to just above the spot, the palm dipped into a tall object standing on the tray (a vase,
        # 0.25 m, knocked over the front rim). Straight over it at ``mid``'s height is out of reach.
        over = (target[0], target[1], target[2] + 2 * TRAY_RISE)
        return [ahead, mid, over, (target[0], target[1], target[2] + TRAY_RISE)]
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
    legs = [(points[0], 0.8)] + [(p, 0.4) for p in points[1:]] + [(target, duration)]
    for k, (point, t) in enumerate(legs):
        # The tray's first via point is out ahead of the base: any torso height will do there.
        if reach(env, point, t, torso=None if k == 0 else torso) == math.inf and \
                not _reach_around(env, point, t, None if k == 0 else torso):
            # A via point at the edge of the arm's range (a wrist at its limit) is passed by: the
            # line on to the next one is tried from where the hand is. The target itself is not.
            if k == len(legs) - 1 or (k == 0 and not _over_base(env, target)):
                return False
    return True


def _reach_around(env: HomeEnv, point: Sequence[float], duration: float, torso: float | None) -> bool:
    """``point`` along two straight lines where the one straight line to it leaves the arm's range:
    down (or up) to its height first, then across; else across first, then down. Near the torso a
    level hand reaches low only close in, so the slant from out ahead down to a spot on the tray can
    pass out of range where each of the two legs is in it."""
    here = env.grasp_site_pose()[0]
    for corner in ((here[0], here[1], point[2]), (point[0], point[1], here[2])):
        if reach(env, corner, duration / 2, torso=torso) < math.inf:
            return reach(env, point, duration / 2, torso=torso) < math.inf
    return False


def back_off(env: HomeEnv, target: Sequence[float]) -> None:
    if _over_base(env, target):  # straight up off the tray; tucking takes the arm on from there
        reach(env, (target[0], target[1], target[2] + TRAY_RISE), 0.4, torso=_tray_torso(env, target))
        return
    for point in reversed(_approaches(env, target)):
        reach(env, point, 0.4)


def between_fingers(env: HomeEnv, object_id: str, half_height: float, tolerance: float = GRASP_TOLERANCE) -> bool:
    """The grasp site is within ``tolerance`` of the object's vertical axis and the fingers overlap it
    in height: closing the fingers there closes them on the object."""
    pos, _ = env.object_pose(object_id)
    site, _ = env.grasp_site_pose()
    return math.hypot(*(site[:2] - pos[:2])) <= tolerance and abs(site[2] - pos[2]) <= half_height + FINGER_HALF - 0.004


def fingertips_around(env: HomeEnv, object_id: str, half_height: float, tolerance: float = GRASP_TOLERANCE) -> bool:
    """Pointing down: the grasp site is within ``tolerance`` of the object's vertical axis and the
    fingertips are below its top (not yet below its underside)."""
    pos, _ = env.object_pose(object_id)
    site, _ = env.grasp_site_pose()
    tips = site[2] - robot.FINGER_TIP
    return (math.hypot(*(site[:2] - pos[:2])) <= tolerance
            and pos[2] - half_height - 0.01 <= tips <= pos[2] + half_height - 0.003)


def fingers_blocked(env: HomeEnv, close: float) -> bool:
    """Both fingers stopped short of where they were told to close: each rests on the object."""
    return all(env.joint(j) >= close + BLOCKED for j in robot.FINGER_JOINTS)


def grasp_at(env: HomeEnv, object_id: str, seen_at: Sequence[float], half_height: float, opening: float,
             close: float, short: float = 0.0) -> bool:
    """Reach for the object where it was seen (from the side, hand level, fingers at ``opening``),
    close to ``close``, and hold it if the fingers really closed on it. ``short``: how far short of
    the object's axis ``seen_at`` is (a wide object is held nearer its near side)."""
    gripper(env, opening, 0.1)
    if not via(env, seen_at):
        return False
    # Fingers close onto the object's sides; the weld is made only if it is really between them.
    gripper(env, close)
    if not between_fingers(env, object_id, half_height, GRASP_TOLERANCE + short) or not fingers_blocked(env, close):
        return False
    return env.grasp(object_id, max_distance=half_height + GRASP_TOLERANCE + short)


def pinch_at(env: HomeEnv, object_id: str, seen_at: Sequence[float], half_height: float, opening: float,
             close: float, closing: float) -> bool:
    """Pinch the object from above where it was seen: the hand pointing down and turned so the fingers
    close along map yaw ``closing``, in from ``TOP_RISE`` straight above; hold it if the fingertips
    are around it and both fingers closed on it."""
    gripper(env, opening, 0.1)
    above = np.asarray(seen_at, dtype=float) + np.array([0.0, 0.0, TOP_RISE])
    pose = env.base_pose()
    roll = roll_for(heading_to(pose, above), closing)
    if reach(env, above, 0.9, pitch=math.pi / 2, roll=roll) == math.inf and not _via_front(env, above, roll):
        return False
    if reach(env, seen_at, 0.5, roll=roll_for(heading_to(pose, seen_at), closing, near=roll)) == math.inf:
        return False
    gripper(env, close)
    if not fingertips_around(env, object_id, half_height) or not fingers_blocked(env, close):
        return False
    return env.grasp(object_id, max_distance=half_height + GRASP_TOLERANCE)


def _via_front(env: HomeEnv, above: Sequence[float], roll: float) -> bool:
    """Straight over ``above``, pointing down, by way of a point out in front of the shoulder at its
    height, where the one line from the side the arm unfolded to leaves the arm's range (a spot out
    past the end of a shelf, on the side away from the one with room for the arm)."""
    x, y, z = base_point(env.base_pose(), SHOULDER[0] + FRONT_REACH, 0.0, float(above[2]))
    if reach(env, (x, y, z), 0.6) == math.inf:
        return False
    return reach(env, above, 0.6, pitch=math.pi / 2, roll=roll) < math.inf


def lift_off(env: HomeEnv, height: float | None = None) -> bool:
    """Lift the held object straight up off what it stands on (over the tray with the torso high)."""
    site = env.grasp_site_pose()[0]
    over = _over_base(env, site)
    lift = site + np.array([0.0, 0.0, height if height is not None else TRAY_RISE if over else LIFT])
    return reach(env, lift, 0.4, torso=_tray_torso(env, site) if over and not _pointing_down(env) else None) < 0.03


def _pointing_down(env: HomeEnv) -> bool:
    return abs(hand_pitch(env) - math.pi / 2) < 0.05


def put_down(env: HomeEnv, target: Sequence[float], lift: bool = True, opening: float = robot.GRIPPER_OPEN) -> bool:
    """Carry the held object to ``target`` (from the side), let go there and back off."""
    if lift:
        lift_off(env)
    if not via(env, target):
        return False
    env.release()
    gripper(env, opening, 0.2)
    back_off(env, target)
    return True


def set_down_from_above(env: HomeEnv, target: Sequence[float], closing: float, opening: float) -> bool:
    """Carry the object held from above to straight over ``target``, turned so the fingers close along
    map yaw ``closing``, lower it there, let go (fingers to ``opening``) and leave straight up."""
    pose = env.base_pose()
    above = np.asarray(target, dtype=float) + np.array([0.0, 0.0, TOP_RISE])
    roll = roll_for(heading_to(pose, above), closing, near=float(env.data.ctrl[actuator(env, robot.ARM_JOINTS[-1])]))
    site = env.grasp_site_pose()[0]
    if site[2] > above[2] + 0.02:
        # Over to above the target at the height the hand holds the object, then down: the straight line
        # down from a desk top to a tray that the base could only back 12 cm away from the desk (a
        # bookshelf behind it) ran the fingers and the banana through the desk's edge. Where straight over
        # the target is out of reach at that height (too near the shoulder), as far towards it as reaches.
        for share in LEVEL_SHARES:
            point = site + share * (np.array([above[0], above[1], site[2]]) - site)
            if reach(env, point, 0.6 * share) < math.inf:  # the hand not turned yet: clear of walls beside
                break
    if reach(env, above, 0.9, roll=roll) == math.inf:
        return False
    if reach(env, target, 0.5, roll=roll_for(heading_to(pose, target), closing, near=roll)) > GRASP_TOLERANCE:
        return False
    env.release()
    gripper(env, opening, 0.2)
    reach(env, above, 0.4)
    return True
