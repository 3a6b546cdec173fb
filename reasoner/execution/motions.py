"""Motion primitives of the tidy robot under MuJoCo physics.

Everything here moves the robot through its position actuators and steps physics; objects and doors
react to contacts, gravity, springs and joint limits. Two honest shortcuts, both confined to the
moment of holding, never to the outcome:

* holding an object is ``HomeEnv.grasp`` (a weld), made only when the grasp site is within a few
  centimetres of the object after the arm has physically reached for it;
* holding a door handle is a stiff spring-damper between the grasp site and the handle
  (``HandleGrip``): the scene has welds for objects only, and the spring pulls the door about its
  real hinge (the angle is read back from the joint). The grip slips when stretched too far, so a
  door that will not move is not dragged along.

The robot has one arm and carries objects on its base top (a tray, as Fetch- or HSR-like robots do),
so the hand is free for doors while it carries.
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
#: Clearance kept between the base and furniture when planning a route (m).
CLEARANCE = 0.06
#: The tray: a point on the base top in the base frame (x forward), where carried objects stand.
TRAY = (0.22, 0.0)
TRAY_TOP = 0.31
#: How far above the tray the level hand still reaches (the wrist limit binds): approaches come in low.
TRAY_CLEAR = 0.01
#: How close the grasp site must be to the object centre (beyond its footprint radius) to hold it.
GRASP_TOLERANCE = 0.03
#: Door opening: the angle swept to, and the angle it is held at while the base drives in.
DOOR_OPEN = math.radians(95)
DOOR_HOLD = math.radians(75)

Pose = tuple[float, float, float]


def _act(env: HomeEnv, joint: str) -> int:
    return mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{joint}_act")


# -- handle grip ---------------------------------------------------------------------------------

class HandleGrip:
    """A spring-damper from the grasp site to a door's handle site, applied every physics step.

    Equal and opposite forces act on the door body (at the handle) and on the gripper (at the grasp
    site). Stretched beyond ``slip`` the grip is lost, as fingers would slide off a handle.
    """

    def __init__(self, env: HomeEnv, door: Door, *, stiffness: float = 1500.0, damping: float = 40.0,
                 slip: float = 0.05) -> None:
        self.env, self.door = env, door
        m = env.model
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, door.handle_site)
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, door.body)
        self.k, self.c, self.slip = stiffness, damping, slip
        self.held = True
        self._jac_a = np.zeros((3, m.nv))
        self._jac_b = np.zeros((3, m.nv))

    def apply(self) -> None:
        env, d, m = self.env, self.env.data, self.env.model
        d.qfrc_applied[:] = 0.0
        if not self.held:
            return
        pa, pb = d.site_xpos[env.grasp_site_id], d.site_xpos[self.site]
        stretch = pa - pb
        if np.linalg.norm(stretch) > self.slip:
            self.held = False
            return
        mujoco.mj_jacSite(m, d, self._jac_a, None, env.grasp_site_id)
        mujoco.mj_jacSite(m, d, self._jac_b, None, self.site)
        rel_vel = (self._jac_a - self._jac_b) @ d.qvel
        force = self.k * stretch + self.c * rel_vel
        d.qfrc_applied[:] = self._jac_b.T @ force - self._jac_a.T @ force

    def release(self) -> None:
        self.held = False
        self.env.data.qfrc_applied[:] = 0.0


def step(env: HomeEnv, n: int, grip: HandleGrip | None = None) -> None:
    """Step physics n times, applying the handle grip (if any) before each step."""
    if grip is None or not grip.held:
        env.step(n)
        return
    for _ in range(n):
        grip.apply()
        mujoco.mj_step(env.model, env.data)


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
           "wrist_flex_joint": (-2.2, 2.2)}


def solve_level(base: Pose, target: Sequence[float], near: Sequence[float] | None = None) -> tuple[float, ...] | None:
    """Torso + arm joints that put the grasp site at ``target`` with the hand level (fingers horizontal).

    Why not ``sim.reach.solve_reach``: it solves position only, so a held bottle would tilt and fall
    over when set down. With the wrist flexed against the shoulder and elbow (and no roll) the hand
    stays level, which leaves a planar two-link problem with a closed form. Of the solutions (torso
    height, elbow high or low) the one nearest ``near`` (torso + arm joints) wins, so a path does not
    jump between branches; without ``near``, a comfortable mid-range reach with the elbow high.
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
    for torso in np.linspace(robot.TORSO_RANGE[0], robot.TORSO_RANGE[1], 21):
        h = target[2] - (SHOULDER[1] + torso)
        d = math.hypot(rho, h)
        if not 0.12 < d < (l1 + l2) * 0.985:
            continue
        cb = (d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        gamma = math.atan2(-h, rho)  # angles positive downwards, as the joints are
        # Elbow high (forearm bending down) first; elbow low only where that is out of the joint limits.
        for penalty, beta in ((0.0, math.acos(max(-1.0, min(1.0, cb)))), (0.3, -math.acos(max(-1.0, min(1.0, cb))))):
            alpha = gamma - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
            wrist = -(alpha + beta)
            q = {"shoulder_lift_joint": alpha, "elbow_flex_joint": beta, "wrist_flex_joint": wrist}
            if any(not lo <= q[n] <= hi for n, (lo, hi) in _LIMITS.items() if n in q):
                continue
            cand = (float(torso), pan, alpha, beta, wrist, 0.0)
            score = abs(d - 0.6) + penalty if near is None else float(np.linalg.norm(np.subtract(cand, near)))
            if score < best_score:
                best, best_score = cand, score
    return best


# Tucked (elbow folded below the shoulder) and working (elbow high, hand level) poses lie on two sides
# of a straight arm; the arm changes between them overhead, where nothing is in the way.
UNFOLD = ((0.15, 0.0, -1.4, -2.9, 1.2, 0.0), (0.3, 0.0, -1.4, 0.0, 0.0, 0.0), (0.3, 0.0, -1.0, 2.6, -1.6, 0.0))


def _level(env: HomeEnv) -> bool:
    """The arm is commanded to a level-hand pose (read from the actuator targets, not the joints,
    so a hand sagging under a load or pushed by a contact does not count as tucked)."""
    lift, elbow, wrist, roll = (env.data.ctrl[_act(env, n)] for n in robot.ARM_JOINTS[1:])
    return abs(lift + elbow + wrist) < 0.05 and abs(roll) < 0.05


def reach(env: HomeEnv, target: Sequence[float], duration: float = 0.8, grip: HandleGrip | None = None,
          base: Pose | None = None) -> float:
    """Move the grasp site along a straight line to ``target`` (hand level) under physics.

    The line is followed by solving at points 2 cm apart, so the hand does not sweep through what
    is in front of it. From a non-level pose (tucked) the arm first goes to ``READY`` in joint space.
    Returns the distance left to the target (inf when some point is out of reach).
    """
    base = base or env.base_pose()
    if not _level(env):
        for q in UNFOLD:
            move_joints(env, q, 0.5, grip, hold=0.02)
    start = env.grasp_site_pose()[0]
    goal = np.asarray(target, dtype=float)
    n = max(1, int(np.linalg.norm(goal - start) / 0.02))
    plan = []
    near = [env.data.ctrl[_act(env, j)] for j in ARM_AND_TORSO]
    for i in range(1, n + 1):
        q = solve_level(base, start + (goal - start) * i / n, near=near)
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


def tuck(env: HomeEnv, duration: float = 0.5) -> None:
    if _level(env):
        for q in reversed(UNFOLD):
            move_joints(env, q, duration, hold=0.02)
    move_joints(env, (0.15,) + robot.TUCKED_ARM, duration)


def gripper(env: HomeEnv, opening: float, duration: float = 0.25) -> None:
    env.set_gripper(opening, teleport=False)
    step(env, seconds(env, duration))


def base_point(pose: Pose, u: float, v: float, z: float) -> tuple[float, float, float]:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * u - s * v, y + s * u + c * v, z)


#: Objects are held this far above their centre, so little of them stands above the hand: with the
#: hand low and close to the torso the forearm comes down steeply behind the wrist and would hit a
#: tall object's top.
GRASP_HIGH = 0.05


def tray_point(env: HomeEnv, half_height: float) -> tuple[float, float, float]:
    """Where the grasp site goes to stand a held object on the tray."""
    return base_point(env.base_pose(), TRAY[0], TRAY[1], TRAY_TOP + half_height + GRASP_HIGH + 0.005)


def on_tray(env: HomeEnv, object_id: str) -> bool:
    """The object stands on the base top: within the tray's footprint and just above the top."""
    pos, _ = env.object_pose(object_id)
    x, y, yaw = env.base_pose()
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * (pos[0] - x) + s * (pos[1] - y), -s * (pos[0] - x) + c * (pos[1] - y)
    h = env.home.object(object_id).kind.half_height
    return math.hypot(u, v) < robot.BASE_RADIUS and abs(pos[2] - (TRAY_TOP + h)) < 0.03


def _side_approach(env: HomeEnv, target: Sequence[float], back: float, up: float) -> tuple[float, float, float]:
    """A point ``back`` towards the shoulder from ``target`` and ``up`` above it: hands come in level, from the side."""
    x, y, yaw = env.base_pose()
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    dx, dy = target[0] - sx, target[1] - sy
    n = math.hypot(dx, dy) or 1.0
    return (target[0] - back * dx / n, target[1] - back * dy / n, target[2] + up)


def _approaches(env: HomeEnv, target: Sequence[float]) -> list[tuple[float, float, float]]:
    """Via points to ``target``: from the side (high and back, then level and back) or, for the tray
    (right below the shoulder), from above."""
    pose = env.base_pose()
    x, y, yaw = pose
    if math.hypot(target[0] - x, target[1] - y) < robot.BASE_RADIUS:
        # Right in front of the torso the level hand only reaches a few cm above the tray: come in
        # from the front, just above the tray top, then lower onto it.
        u = math.cos(yaw) * (target[0] - x) + math.sin(yaw) * (target[1] - y)
        v = -math.sin(yaw) * (target[0] - x) + math.cos(yaw) * (target[1] - y)
        return [base_point(pose, u + 0.25, v, target[2] + 0.12),
                base_point(pose, u + 0.1, v, target[2] + TRAY_CLEAR)]
    return [_side_approach(env, target, 0.1, 0.1), _side_approach(env, target, 0.08, 0.0)]


def via(env: HomeEnv, target: Sequence[float], *, duration: float = 0.5) -> bool:
    """Come in to ``target`` through its approach points, then onto it."""
    points = _approaches(env, target)
    for point, t in [(points[0], 0.8)] + [(p, 0.4) for p in points[1:]] + [(target, duration)]:
        if reach(env, point, t) == math.inf:
            return False
    return True


def back_off(env: HomeEnv, target: Sequence[float]) -> None:
    for point in reversed(_approaches(env, target)):
        reach(env, point, 0.4)


def grasp_at(env: HomeEnv, object_id: str, seen_at: Sequence[float]) -> bool:
    """Reach for the object where it was seen (from the side, hand level), close, hold if within reach."""
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if not via(env, seen_at):
        return False
    # Fingers close onto the object's sides; the weld is made only if it is really between them.
    gripper(env, min(robot.GRIPPER_OPEN, env.home.object(object_id).kind.size[1] / 2 - 0.003))
    return env.grasp(object_id, max_distance=GRASP_TOLERANCE)


def put_down(env: HomeEnv, target: Sequence[float]) -> bool:
    """Carry the held object to ``target`` (from the side), let go there and back off."""
    lift = env.grasp_site_pose()[0] + np.array([0.0, 0.0, 0.1])
    reach(env, lift, 0.4)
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
        duration = max(0.5, float(np.linalg.norm(g[:2] - start[:2])) / BASE_SPEED, abs(g[2] - start[2]) / BASE_TURN)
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
            q = None if point is None else solve_level(tuple(target), point, [env.data.ctrl[a] for a in arm_acts])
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
    inside: Pose  # stance in front of the opening, the open door resting on the base

    def handle_at(self, angle: float) -> tuple[float, float, float]:
        a = self.base_yaw + math.pi + angle + self.handle_offset
        return (self.hinge[0] + self.radius * math.cos(a), self.hinge[1] + self.radius * math.sin(a), self.handle_z)


def door_geometry(env: HomeEnv, door_id: str) -> DoorGeometry:
    door = next(d for d in env.home.doors if d.id == door_id)
    furniture = env.home.furniture_by_id(door.furniture)
    saved = env.data.qpos.copy()
    env.set_door(door_id, 0.0)
    env.forward()
    handle = env.door_handle_pose(door_id)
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

    return DoorGeometry(door, (hx, hy), radius, offset, float(handle[2]), yaw,
                        outside=stance(-0.8, -0.797, 0.8), inside=stance(-0.5, -0.447, 1.0))


def grip_handle(env: HomeEnv, geo: DoorGeometry) -> HandleGrip | None:
    """Reach the handle where it is now (from in front of it) and hold it; None when out of reach."""
    angle = env.door_angle(geo.door.id)
    handle = env.door_handle_pose(geo.door.id)
    # Pre-grasp a little off the door's outer face (its normal turns with the door), then onto the handle.
    facing = geo.base_yaw - math.pi / 2 + angle
    pre = handle + 0.08 * np.array([math.cos(facing), math.sin(facing), 0.0])
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if reach(env, pre, 0.7) == math.inf:
        return None
    err = reach(env, env.door_handle_pose(geo.door.id), 0.4)
    if err > GRASP_TOLERANCE:
        return None
    gripper(env, 0.012)
    return HandleGrip(env, geo.door)


def sweep_door(env: HomeEnv, geo: DoorGeometry, grip: HandleGrip, to_angle: float,
               step_deg: float = 5.0, dwell: float = 0.12) -> float:
    """Move the grasp site along the handle's arc about the hinge; returns the door angle reached."""
    start = env.door_angle(geo.door.id)
    n = max(1, int(abs(math.degrees(to_angle - start)) / step_deg))
    for i in range(1, n + 1):
        if not grip.held:
            break
        q = solve_level(env.base_pose(), geo.handle_at(start + (to_angle - start) * i / n),
                        [env.data.ctrl[_act(env, j)] for j in ARM_AND_TORSO])
        if q is None:
            break
        move_joints(env, q, dwell, grip, hold=0.02)
    step(env, seconds(env, 0.2), grip)
    return env.door_angle(geo.door.id)


def let_go(env: HomeEnv, grip: HandleGrip) -> None:
    grip.release()
    gripper(env, robot.GRIPPER_OPEN, 0.15)
