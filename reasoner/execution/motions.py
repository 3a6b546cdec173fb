"""Motion primitives of the tidy robot under MuJoCo physics.

Everything here moves the robot through its position actuators and steps physics; objects and doors
react to contacts, gravity, springs and joint limits. Two honest shortcuts, both confined to the
moment of holding, never to the outcome:

* holding an object is ``HomeEnv.grasp`` (a weld), made only when the grasp site is within a few
  centimetres of the object after the arm has physically reached for it;
* holding a door handle is a connect constraint (a ball joint) between the grasp site and the
  handle (``HandleGrip``), made only once the hand has physically reached the handle; the arm pulls
  the door about its real hinge (the angle is read back from the joint). The grip slips when it has
  to pull too hard, so a door that will not move is not dragged along.

The robot has one arm and carries objects on a rimmed tray on its base top (``sim.robot``), so the
hand is free for doors while it carries. The hand stays level whenever it holds something
(``solve_level``), so a bottle stays upright.
"""
from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from sim import robot
from sim.env import HomeEnv
from sim.world import Door

#: Base speed (m/s) and turn rate (rad/s) that set how long a drive segment takes.
BASE_SPEED = 0.6
BASE_TURN = 1.2
#: Peak acceleration (m/s^2) of the base, also at the tray's distance from the centre when turning: a
#: bottle standing on the tray tips over at g * radius / half height, about 2.7 m/s^2.
BASE_ACCEL = 1.0
#: Clearance kept between the base and furniture when planning a route (m).
CLEARANCE = 0.06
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
#: Door opening: the angle swept to (the farthest the arm follows the handle from the door stance).
DOOR_OPEN = math.radians(95)
#: Doors are worked with the torso all the way up: with the shoulder high the elbow stays well above
#: an object standing on the tray while the hand pulls the handle in towards the base.
DOOR_TORSO = 0.4

Pose = tuple[float, float, float]


def _act(env: HomeEnv, joint: str) -> int:
    return mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{joint}_act")


# -- handle grip ---------------------------------------------------------------------------------

HAND_GEOMS = ("palm_geom", "l_finger_geom", "r_finger_geom")
#: The pull (N) at which fingers slide off a handle: far above what a free door needs (a few N for
#: its spring, damping and inertia), far below what a door stuck by a caught seal would.
SLIP_FORCE = 80.0


class HandleGrip:
    """Holding a door handle: the scene's ``grip/<door>`` connect constraint (a ball joint) between the
    grasp site and the handle site, so the hand pulls the door about its real hinge and the door's
    spring, damping and friction pull back on the arm. When the constraint has to pull harder than
    ``slip_force`` (N) the grip is lost, as fingers slide off a handle that will not move.
    """

    def __init__(self, env: HomeEnv, door: Door, *, slip_force: float = SLIP_FORCE,
                 anchor: Sequence[float] | None = None) -> None:
        self.env, self.door = env, door
        m, d = env.model, env.data
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, door.handle_site)
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, door.body)
        self.eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"grip/{door.id}")
        self.slip_force = slip_force
        # Anchors: the handle site (or ``anchor``) in the door frame, and that same point where it is now
        # in the gripper frame (the hand has reached it to within GRASP_TOLERANCE): holding starts with
        # no error to correct, so no jolt.
        local = np.array(m.site_pos[self.site] if anchor is None else anchor, dtype=float)
        mujoco.mj_kinematics(m, d)
        point = d.xpos[self.body] + d.xmat[self.body].reshape(3, 3) @ local
        g = env.gripper_body_id
        m.eq_data[self.eq, 0:3] = d.xmat[g].reshape(3, 3).T @ (point - d.xpos[g])
        m.eq_data[self.eq, 3:6] = local
        self.by_edge = anchor is not None
        d.eq_active[self.eq] = 1
        self.held = True
        self.peak = 0.0  # the largest pull seen, for the log
        # The constraint stands for the fingers' contact with the handle, so while it holds, the hand's
        # own geoms do not also push on the handle and panel (the arm still collides as usual):
        # finger boxes wedged against a turning panel otherwise jam and shove the whole robot around.
        self._hand = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in HAND_GEOMS]
        self._saved = [(int(m.geom_contype[g]), int(m.geom_conaffinity[g])) for g in self._hand]
        for g in self._hand:
            m.geom_contype[g] = m.geom_conaffinity[g] = 0

    def force(self) -> float:
        """Magnitude of the constraint force now (N)."""
        d = self.env.data
        rows = (d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == self.eq)
        return float(np.linalg.norm(d.efc_force[rows])) if rows.any() else 0.0

    def check(self) -> None:
        """After a physics step: slip when pulled too hard."""
        if self.held:
            f = self.force()
            self.peak = max(self.peak, f)
            if f > self.slip_force:
                self.release()

    def release(self) -> None:
        """Let go of the handle. The hand's geoms stay without contacts until ``restore`` (after the
        hand has backed off): they may overlap the handle now, and would kick the robot away."""
        self.held = False
        self.env.data.eq_active[self.eq] = 0

    def restore(self) -> None:
        for g, (ct, ca) in zip(self._hand, self._saved):
            self.env.model.geom_contype[g], self.env.model.geom_conaffinity[g] = ct, ca


def step(env: HomeEnv, n: int, grip: HandleGrip | None = None) -> None:
    """Step physics n times, applying the handle grip (if any) before each step."""
    if grip is None or not grip.held:
        env.step(n)
        return
    for _ in range(n):
        mujoco.mj_step(env.model, env.data)
        grip.check()
        if not grip.held:
            env.step(n - 1 - _)
            return


def seconds(env: HomeEnv, s: float) -> int:
    return max(1, int(round(s / env.model.opt.timestep)))


# -- arm ------------------------------------------------------------------------------------------

ARM_AND_TORSO = (robot.TORSO_JOINT,) + robot.ARM_JOINTS


def move_joints(env: HomeEnv, goal: Sequence[float], duration: float, grip: HandleGrip | None = None,
                hold: float = 0.15) -> None:
    """Drive torso + arm actuator targets from where they are to ``goal`` (smoothstep), stepping physics."""
    acts = [_act(env, j) for j in ARM_AND_TORSO]
    start = np.array([env.data.ctrl[a] for a in acts])
    goal = np.asarray(goal, dtype=float)
    n = seconds(env, duration)
    chunk = max(1, n // 25)
    for i in range(0, n, chunk):
        a = min(1.0, (i + chunk) / n)
        q = start + (goal - start) * (3 * a * a - 2 * a ** 3)
        for act, v in zip(acts, q):
            env.data.ctrl[act] = v
        step(env, chunk, grip)
    step(env, seconds(env, hold), grip)


SHOULDER = (robot.BASE_TO_TORSO[0] + robot.TORSO_TO_SHOULDER[0], robot.BASE_TO_TORSO[2] + robot.TORSO_TO_SHOULDER[2])
_LIMITS = {"shoulder_pan_joint": (-1.8, 1.8), "shoulder_lift_joint": (-1.5, 1.7), "elbow_flex_joint": (-3.0, 3.0),
           "wrist_flex_joint": robot.WRIST_FLEX_RANGE}


def solve_level(base: Pose, target: Sequence[float], near: Sequence[float] | None = None,
                torso: float | None = None, elbow: str | None = None) -> tuple[float, ...] | None:
    """Torso + arm joints that put the grasp site at ``target`` with the hand level (fingers horizontal).

    Why not ``sim.reach.solve_reach``: it solves position only, so a held bottle would tilt and fall
    over when set down. With the wrist flexed against the shoulder and elbow (and no roll) the hand
    stays level, which leaves a planar two-link problem with a closed form. Of the solutions (torso
    height, elbow high or low) the one nearest ``near`` (torso + arm joints) wins, so a path does not
    jump between branches; without ``near``, a comfortable mid-range reach with the elbow high.
    ``torso`` fixes the torso height instead of searching it; ``elbow="low"`` (or ``"high"``) takes
    that branch wherever it exists (reaching into a shelf, an elbow held high brings the forearm down
    onto the shelf above).
    """
    x, y, yaw = base
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    heading = math.atan2(target[1] - sy, target[0] - sx)
    pan = math.remainder(heading - yaw, 2 * math.pi)
    if not _LIMITS["shoulder_pan_joint"][0] <= pan <= _LIMITS["shoulder_pan_joint"][1]:
        return None
    rho = math.hypot(target[0] - sx, target[1] - sy) - robot.HAND
    l1, l2 = robot.UPPER_ARM, robot.FOREARM
    best, best_score = None, math.inf
    heights = np.linspace(robot.TORSO_RANGE[0], robot.TORSO_RANGE[1], 21) if torso is None else [torso]
    for torso in heights:
        h = target[2] - (SHOULDER[1] + torso)
        d = math.hypot(rho, h)
        if not 0.12 < d < (l1 + l2) * 0.985:
            continue
        cb = (d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        gamma = math.atan2(-h, rho)  # angles positive downwards, as the joints are
        # Elbow high (forearm bending down) first; elbow low only where that is out of the joint limits.
        branches = ((0.0, math.acos(max(-1.0, min(1.0, cb)))), (0.3, -math.acos(max(-1.0, min(1.0, cb)))))
        if elbow is not None:
            branches = tuple((0.0 if (b > 0) == (elbow == "high") else 10.0, b) for _, b in branches)
        for penalty, beta in branches:
            alpha = gamma - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
            wrist = -(alpha + beta)
            q = {"shoulder_lift_joint": alpha, "elbow_flex_joint": beta, "wrist_flex_joint": wrist}
            if any(not lo <= q[n] <= hi for n, (lo, hi) in _LIMITS.items() if n in q):
                continue
            cand = (float(torso), pan, alpha, beta, wrist, 0.0)
            score = abs(d - 0.6) + penalty if near is None else float(np.linalg.norm(np.subtract(cand, near)))
            if elbow is not None:
                score += penalty
            if score < best_score:
                best, best_score = cand, score
    return best


# Tucked (elbow folded below the shoulder) and working (elbow high, hand level) poses lie on two sides
# of a straight arm; the arm changes between them overhead, where nothing is in the way.
# It does so to one side of the robot (shoulder pan +-90 degrees, ``_unfold``): the robot works facing
# furniture 0.35-0.4 m away, and a swing in its forward plane would sweep through it.
UNFOLD = ((0.15, 0.0, -1.4, -2.9, 1.2, 0.0), (0.3, 0.0, -1.4, 0.0, 0.0, 0.0), (0.3, 0.0, -1.0, 2.6, -1.6, 0.0))


def _free_side(env: HomeEnv) -> float:
    """+1 (left) or -1 (right): the side of the base with more room beside the shoulder."""
    obstacles = footprints(env)
    pose = env.base_pose()

    def room(side: float) -> float:
        x, y, _ = base_point(pose, SHOULDER[0], side * 0.6, 0.0)
        W, D = env.home.room_size
        return min([o.distance(x, y) for o in obstacles] + [x, y, W - x, D - y])
    return 1.0 if room(1.0) >= room(-1.0) else -1.0


def _unfold(side: float) -> list[tuple[float, ...]]:
    """From the carrying pose: turn the hanging arm to the side, then swing it up and over there."""
    pan = side * math.pi / 2
    return [(CARRY[0], pan) + CARRY[2:]] + [(q[0], pan) + q[2:] for q in UNFOLD]


def _level(env: HomeEnv) -> bool:
    """The arm is commanded to a level-hand pose (read from the actuator targets, not the joints,
    so a hand sagging under a load or pushed by a contact does not count as tucked)."""
    lift, elbow, wrist, roll = (env.data.ctrl[_act(env, n)] for n in robot.ARM_JOINTS[1:])
    return abs(lift + elbow + wrist) < 0.05 and abs(roll) < 0.05


def reach(env: HomeEnv, target: Sequence[float], duration: float = 0.8, grip: HandleGrip | None = None,
          base: Pose | None = None, torso: float | None = None, elbow: str | None = None) -> float:
    """Move the grasp site along a straight line to ``target`` (hand level) under physics.

    The line is followed by solving at points 2 cm apart, so the hand does not sweep through what
    is in front of it. From a non-level pose (tucked) the arm first goes to ``READY`` in joint space.
    ``torso`` (a height) is reached gradually along the line, else the torso is free.
    Returns the distance left to the target (inf when some point is out of reach).
    """
    base = base or env.base_pose()
    if not _level(env):
        for q in _unfold(_free_side(env)):
            move_joints(env, q, 0.5, grip, hold=0.02)
    start = env.grasp_site_pose()[0]
    goal = np.asarray(target, dtype=float)
    n = max(1, int(np.linalg.norm(goal - start) / 0.02))
    plan = []
    near = [env.data.ctrl[_act(env, j)] for j in ARM_AND_TORSO]
    t0 = near[0]
    for i in range(1, n + 1):
        q = solve_level(base, start + (goal - start) * i / n, near=near,
                        torso=None if torso is None else t0 + (torso - t0) * i / n, elbow=elbow)
        if q is None:
            return math.inf
        plan.append(q)
        near = q
    acts = [_act(env, j) for j in ARM_AND_TORSO]
    per = max(1, seconds(env, duration) // n)
    for k, q in enumerate(plan):
        for act, v in zip(acts, q):
            env.data.ctrl[act] = v
        step(env, per, grip)
    step(env, seconds(env, 0.15), grip)
    return float(np.linalg.norm(env.grasp_site_pose()[0] - goal))


#: The arm while driving and carrying: torso up, upper arm hanging behind the shoulder, hand pointing
#: down above the tray. (``robot.TUCKED_ARM`` at the patrol's torso height would put the elbow on the
#: top of a bottle standing on the tray, and its hand out ahead of the base.)
CARRY = (robot.TORSO_RANGE[1], 0.0, 1.68, -2.9, 2.6, 0.0)


def tuck(env: HomeEnv, duration: float = 0.5) -> None:
    if _level(env):
        # Pull the hand straight back along its own axis (away from whatever it just let go of or
        # missed), up clear of the furniture, over to the free side, and fold the arm overhead there.
        site = env.grasp_site_pose()[0]
        x, y, yaw = env.base_pose()
        sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
        d = math.hypot(site[0] - sx, site[1] - sy)
        if d > 0.4:
            k = 0.4 / d
            reach(env, (sx + (site[0] - sx) * k, sy + (site[1] - sy) * k, site[2]), 0.4)
        z = float(np.clip(site[2] + 0.1, 0.8, 1.2))
        back = env.grasp_site_pose()[0]
        reach(env, (back[0], back[1], z), 0.3)
        side = _free_side(env)
        reach(env, base_point(env.base_pose(), SHOULDER[0], side * 0.45, z), 0.5)
        for q in reversed(_unfold(side)):
            move_joints(env, q, duration, hold=0.02)
    move_joints(env, CARRY, duration)


def gripper(env: HomeEnv, opening: float, duration: float = 0.25) -> None:
    env.set_gripper(opening, teleport=False)
    step(env, seconds(env, duration))


def base_point(pose: Pose, u: float, v: float, z: float) -> tuple[float, float, float]:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * u - s * v, y + s * u + c * v, z)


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


def to_base(pose: Pose, point: Sequence[float]) -> tuple[float, float, float]:
    """A map point in the base frame of ``pose`` (u forward, v left, z up)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = point[0] - x, point[1] - y
    return (c * dx + s * dy, -s * dx + c * dy, float(point[2]))


def side_approach_from(pose: Pose, target: Sequence[float], back: float, up: float) -> tuple[float, float, float]:
    """``_side_approach`` for the base at ``pose``."""
    x, y, yaw = pose
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    dx, dy = target[0] - sx, target[1] - sy
    n = math.hypot(dx, dy) or 1.0
    return (target[0] - back * dx / n, target[1] - back * dy / n, target[2] + up)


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


# -- base -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Footprint:
    """An obstacle's footprint on the floor: an oriented rectangle (furniture) or a segment (a door)."""

    center: tuple[float, float]
    yaw: float
    half: tuple[float, float]

    def distance(self, x: float, y: float) -> float:
        dx, dy = x - self.center[0], y - self.center[1]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        u, v = abs(c * dx + s * dy) - self.half[0], abs(-s * dx + c * dy) - self.half[1]
        return math.hypot(max(u, 0.0), max(v, 0.0)) + min(max(u, v), 0.0)


def footprints(env: HomeEnv) -> list[Footprint]:
    """Furniture footprints and open door panels where they are now (doors move, so ask each time)."""
    out = [Footprint((f.pose[0], f.pose[1]), f.pose[2], (f.size[0] / 2, f.size[1] / 2)) for f in env.home.furniture]
    for f in env.home.furniture:
        d = f.door
        if d is None:
            continue
        angle = env.door_angle(d.id)
        if angle < 0.02:
            continue
        # The free edge points along -x of the furniture frame when shut (hinge on the right).
        a = f.pose[2] + math.pi + angle
        w = f.size[0]
        cx, cy = d.hinge_pos[0] + math.cos(a) * w / 2, d.hinge_pos[1] + math.sin(a) * w / 2
        out.append(Footprint((cx, cy), a, (w / 2, d.thickness / 2)))
    return out


def _free(env: HomeEnv, obstacles: list[Footprint], x: float, y: float, margin: float) -> bool:
    W, D = env.home.room_size
    r = robot.BASE_RADIUS + margin
    if not (r <= x <= W - r and r <= y <= D - r):
        return False
    return all(o.distance(x, y) > r for o in obstacles)


def _segment_free(env: HomeEnv, obstacles: list[Footprint], a, b, margin: float) -> bool:
    n = max(2, int(math.dist(a, b) / 0.05))
    return all(_free(env, obstacles, a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n, margin)
               for i in range(n + 1))


def route(env: HomeEnv, goal: tuple[float, float], grid: float = 0.2) -> list[tuple[float, float]] | None:
    """A collision-free polyline for the base from where it is to ``goal`` (grid search, then shortcuts).

    Start and goal may lie close to furniture (approach poses do); the clearance applies between them.
    """
    obstacles = footprints(env)
    x0, y0, _ = env.base_pose()
    start = (x0, y0)
    if _segment_free(env, obstacles, start, goal, 0.0):
        return [start, goal]
    W, D = env.home.room_size
    nx, ny = int(W / grid), int(D / grid)
    cells = {(i, j): ((i + 0.5) * grid, (j + 0.5) * grid) for i in range(nx) for j in range(ny)}
    free = {k for k, p in cells.items() if _free(env, obstacles, p[0], p[1], CLEARANCE)}

    def links(p):  # free cells that the point sees within two cells
        return [k for k in free if math.dist(cells[k], p) < 2.5 * grid and _segment_free(env, obstacles, p, cells[k], 0.0)]

    starts, goals = links(start), set(links(goal))
    if not starts or not goals:
        return None
    dist = {k: math.dist(start, cells[k]) for k in starts}
    prev: dict = {}
    heap = [(d, k) for k, d in dist.items()]
    heapq.heapify(heap)
    end = None
    while heap:
        d, k = heapq.heappop(heap)
        if d > dist.get(k, math.inf):
            continue
        if k in goals:
            end = k
            break
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                nk = (k[0] + di, k[1] + dj)
                if nk == k or nk not in free:
                    continue
                nd = d + grid * math.hypot(di, dj)
                if nd < dist.get(nk, math.inf):
                    dist[nk], prev[nk] = nd, k
                    heapq.heappush(heap, (nd, nk))
    if end is None:
        return None
    path = [goal, cells[end]]
    while end in prev:
        end = prev[end]
        path.append(cells[end])
    path.append(start)
    path.reverse()
    # Shortcut: keep a point only when the straight line past it is blocked.
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not _segment_free(env, obstacles, path[i], path[j], 0.0):
            j -= 1
        out.append(path[j])
        i = j
    return out


def drive_segment(env: HomeEnv, goal: Pose, grip: HandleGrip | None = None,
                  arm_target: Callable[[float], Sequence[float] | None] | None = None,
                  duration: float | None = None) -> None:
    """Drive the base actuators to ``goal`` along a straight line (smoothstep), stepping physics.

    ``arm_target(a)`` (a in 0..1) gives a point the grasp site should track meanwhile (holding a door).
    """
    acts = [_act(env, j) for j in robot.BASE_JOINTS]
    start = np.array(env.base_pose())
    g = np.array([goal[0], goal[1], start[2] + math.remainder(goal[2] - start[2], 2 * math.pi)])
    if duration is None:
        dist, turn = float(np.linalg.norm(g[:2] - start[:2])), abs(g[2] - start[2])
        # A smoothstep over T peaks at 6 d / T^2: keep that under BASE_ACCEL.
        duration = max(0.5, dist / BASE_SPEED, turn / BASE_TURN, math.sqrt(6 * dist / BASE_ACCEL),
                       math.sqrt(6 * turn * TRAY[0] / BASE_ACCEL))
    n = seconds(env, duration)
    chunk = max(1, seconds(env, 0.1) if arm_target else n // 40)
    arm_acts = [_act(env, j) for j in ARM_AND_TORSO]
    for i in range(0, n, chunk):
        a = min(1.0, (i + chunk) / n)
        target = start + (g - start) * (3 * a * a - 2 * a ** 3)
        for act, v in zip(acts, target):
            env.data.ctrl[act] = v
        if arm_target is not None:
            point = arm_target(a)
            q = None if point is None else solve_level(tuple(target), point, [env.data.ctrl[a] for a in arm_acts],
                                                       torso=DOOR_TORSO)
            if q is not None:
                for act, v in zip(arm_acts, q):
                    env.data.ctrl[act] = v
        step(env, chunk, grip)
    step(env, seconds(env, 0.3), grip)


def drive_to(env: HomeEnv, goal: Pose, tolerance: float = 0.05) -> bool:
    """Drive along a collision-free route to a base pose; True when the base got there."""
    path = route(env, (goal[0], goal[1]))
    if path is None:
        return False
    for k, p in enumerate(path[1:], start=1):
        yaw = goal[2] if k == len(path) - 1 else env.base_pose()[2]
        drive_segment(env, (p[0], p[1], yaw))
    x, y, yaw = env.base_pose()
    return math.hypot(x - goal[0], y - goal[1]) < tolerance and abs(math.remainder(yaw - goal[2], 2 * math.pi)) < 0.1


# -- doors ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DoorGeometry:
    """Where the robot stands to work a door, from the hinge and the handle (map frame)."""

    door: Door
    hinge: tuple[float, float]
    radius: float  # handle distance from the hinge axis
    handle_offset: float  # angle between the panel and the handle, seen from the hinge
    handle_z: float
    base_yaw: float  # furniture yaw
    outside: Pose  # stance outside the door's sweep: open / close from here
    inside: Pose  # stance in front of the opening (not used by the executor now; kept for callers)
    edge_local: tuple[float, float, float]  # the free edge at handle height, in the door's body frame
    edge_radius: float
    edge_offset: float

    def handle_at(self, angle: float) -> tuple[float, float, float]:
        a = self.base_yaw + math.pi + angle + self.handle_offset
        return (self.hinge[0] + self.radius * math.cos(a), self.hinge[1] + self.radius * math.sin(a), self.handle_z)

    def edge_at(self, angle: float) -> tuple[float, float, float]:
        a = self.base_yaw + math.pi + angle + self.edge_offset
        return (self.hinge[0] + self.edge_radius * math.cos(a), self.hinge[1] + self.edge_radius * math.sin(a),
                self.handle_z)


def door_geometry(env: HomeEnv, door_id: str) -> DoorGeometry:
    door = next(d for d in env.home.doors if d.id == door_id)
    furniture = env.home.furniture_by_id(door.furniture)
    saved = env.data.qpos.copy()
    env.set_door(door_id, 0.0)
    env.forward()
    handle = env.door_handle_pose(door_id)
    # The panel's free edge, mid-thickness, at the handle's height (the panel hangs from the hinge to -x
    # for a right-hand hinge, to +x for a left-hand one: see sim.mjcf).
    body = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, door.body)
    site = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_SITE, door.handle_site)
    side = 1.0 if door.axis[2] > 0 else -1.0
    edge_local = (-side * (furniture.size[0] - 0.004), -door.thickness / 2, float(env.model.site_pos[site][2]))
    edge = env.data.xpos[body] + env.data.xmat[body].reshape(3, 3) @ np.array(edge_local)
    env.data.qpos[:] = saved
    env.forward()
    yaw = furniture.pose[2]
    hx, hy = door.hinge_pos[0], door.hinge_pos[1]
    dx, dy = handle[0] - hx, handle[1] - hy
    radius = math.hypot(dx, dy)
    offset = math.remainder(math.atan2(dy, dx) - (yaw + math.pi), 2 * math.pi)
    # Stances measured for the fridge (0.7 m door) in the hinge frame, scaled with the door width.
    scale = furniture.size[0] / 0.7
    c, s = math.cos(yaw), math.sin(yaw)

    def stance(u: float, v: float, yaw_local: float) -> Pose:
        u, v = u * scale, v * scale
        return (hx + c * u - s * v, hy + s * u + c * v, yaw + yaw_local)

    ex, ey = edge[0] - hx, edge[1] - hy
    return DoorGeometry(door, (hx, hy), radius, offset, float(handle[2]), yaw,
                        outside=stance(-0.8, -1.0, 0.6), inside=stance(-0.5, -0.447, 1.0),
                        edge_local=edge_local, edge_radius=math.hypot(ex, ey),
                        edge_offset=math.remainder(math.atan2(ey, ex) - (yaw + math.pi), 2 * math.pi))


def grip_handle(env: HomeEnv, geo: DoorGeometry) -> HandleGrip | None:
    """Reach the handle where it is now (from in front of it) and hold it; None when out of reach."""
    handle = env.door_handle_pose(geo.door.id)
    # Pre-grasp a little off the door's outer face (its normal turns with the door), then onto the handle.
    facing = _door_facing(env, geo.door)
    pre = handle + 0.08 * np.array([math.cos(facing), math.sin(facing), 0.0])
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if env.door_angle(geo.door.id) > math.radians(45):
        # Opened wide, the handle faces away from the robot: come round the door's free edge.
        edge = geo.base_yaw + math.pi + env.door_angle(geo.door.id)
        reach(env, pre + 0.15 * np.array([math.cos(edge), math.sin(edge), 0.0]), 0.7, torso=DOOR_TORSO)
    if reach(env, pre, 0.7, torso=DOOR_TORSO) == math.inf:
        return None
    err = reach(env, env.door_handle_pose(geo.door.id), 0.4, torso=DOOR_TORSO)
    if err > GRASP_TOLERANCE:
        return None
    gripper(env, 0.012)
    return HandleGrip(env, geo.door)


def grip_edge(env: HomeEnv, geo: DoorGeometry) -> HandleGrip | None:
    """Pinch the open door's free edge (4 cm of panel between the fingers) from the robot's side, as
    one closes a wide-open fridge door whose handle faces away; None when out of reach."""
    angle = env.door_angle(geo.door.id)
    edge = np.array(geo.edge_at(angle))
    x, y, yaw = env.base_pose()
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    towards = np.array([sx - edge[0], sy - edge[1], 0.0])
    towards /= np.linalg.norm(towards) or 1.0
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if reach(env, edge + 0.1 * towards, 0.7) == math.inf:
        return None
    if reach(env, edge, 0.4) > GRASP_TOLERANCE:
        return None
    gripper(env, 0.015)
    return HandleGrip(env, geo.door, anchor=geo.edge_local)


def sweep_door(env: HomeEnv, geo: DoorGeometry, grip: HandleGrip, to_angle: float,
               step_deg: float = 2.5, dwell: float = 0.08, by_edge: bool = False) -> float:
    """Move the grasp site along the handle's (or the free edge's) arc about the hinge in one smooth
    motion (a door swung in jerks, stopping at each point, pulls hard on the grip and slips it);
    returns the door angle reached."""
    start = env.door_angle(geo.door.id)
    n = max(1, int(abs(math.degrees(to_angle - start)) / step_deg))
    point_at = geo.edge_at if by_edge else geo.handle_at
    acts = [_act(env, j) for j in ARM_AND_TORSO]
    near = [env.data.ctrl[a] for a in acts]
    plan = []
    for i in range(1, n + 1):
        q = solve_level(env.base_pose(), point_at(start + (to_angle - start) * i / n), near,
                        torso=None if by_edge else DOOR_TORSO)
        if q is None:
            break
        plan.append(q)
        near = q
    if plan:
        # One smooth motion through all the points (smoothstep in time over the whole sweep).
        path = np.array([[env.data.ctrl[a] for a in acts]] + plan)
        total = seconds(env, dwell * len(plan))
        chunk = max(1, seconds(env, 0.02))
        for t in range(chunk, total + chunk, chunk):
            if not grip.held:
                break
            a = min(1.0, t / total)
            x = (3 * a * a - 2 * a ** 3) * len(plan)
            k = min(int(x), len(plan) - 1)
            q = path[k] + (path[k + 1] - path[k]) * (x - k)
            for act, v in zip(acts, q):
                env.data.ctrl[act] = v
            step(env, chunk, grip)
    step(env, seconds(env, 0.3), grip)
    return env.door_angle(geo.door.id)


def _door_facing(env: HomeEnv, door: Door) -> float:
    """Direction (map yaw) of the door's outer face normal as it is now."""
    return env.home.furniture_by_id(door.furniture).pose[2] - math.pi / 2 + env.door_angle(door.id)


def let_go(env: HomeEnv, grip: HandleGrip) -> None:
    """Open the fingers and take the hand off the handle: out along the door's outer normal, then past
    the door's free edge (opened wide, the handle faces away from the robot, which reaches round
    that edge), then give the hand its contacts back."""
    grip.release()
    gripper(env, robot.GRIPPER_OPEN, 0.15)
    door = grip.door
    if grip.by_edge:  # straight back towards the shoulder, off the edge
        site = env.grasp_site_pose()[0]
        x, y, yaw = env.base_pose()
        back = np.array([x + math.cos(yaw) * SHOULDER[0] - site[0], y + math.sin(yaw) * SHOULDER[0] - site[1], 0.0])
        reach(env, site + 0.1 * back / (np.linalg.norm(back) or 1.0), 0.4)
        grip.restore()
        return
    facing = _door_facing(env, door)
    edge = env.home.furniture_by_id(door.furniture).pose[2] + math.pi + env.door_angle(door.id)
    off = env.door_handle_pose(door.id) + 0.06 * np.array([math.cos(facing), math.sin(facing), 0.0])
    for point in (off, off + 0.15 * np.array([math.cos(edge), math.sin(edge), 0.0])):
        reach(env, point, 0.4, torso=DOOR_TORSO)  # a point out of reach: on to the next one
    grip.restore()
