"""Doors: where to stand, gripping the handle (or the free edge) and sweeping the door about its hinge."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from reasoner.execution.motions.actuation import ARM_AND_TORSO, actuator, gripper, seconds, step
from reasoner.execution.motions.arm import reach
from reasoner.execution.motions.base import Footprint, free_at
from reasoner.execution.motions.kinematics import (SHOULDER, Pose, arm_on_floor, base_point, segment_distance,
                                                   solve_level)
from reasoner.execution.motions.grasping import GRASP_TOLERANCE
from sim import robot
from sim.env import HomeEnv
from sim.world import Door

#: Door opening: the angle swept to (the farthest the arm follows the handle from the door stance).
DOOR_OPEN = math.radians(95)
#: Opened farther than this (rad), a door's handle faces away from the robot at its stance.
WIDE_OPEN = math.radians(45)
#: Room (m) the fingers need beside a door's free edge to pinch it shut.
FINGER_ROOM = 0.1
#: Doors are worked with the torso all the way up: with the shoulder high the elbow stays well above
#: an object standing on the tray while the hand pulls the handle in towards the base.
DOOR_TORSO = 0.4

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
    geo = DoorGeometry(door, (hx, hy), radius, offset, float(handle[2]), yaw,
                       outside=stance(-0.8, -1.0, 0.6), inside=stance(-0.5, -0.447, 1.0),
                       edge_local=edge_local, edge_radius=math.hypot(ex, ey),
                       edge_offset=math.remainder(math.atan2(ey, ex) - (yaw + math.pi), 2 * math.pi))
    return dataclasses.replace(geo, outside=stance_to_open(env, geo, 0.0))


#: The farthest (m) the outer stance may be from the handle: the arm's reach, less a margin.
HANDLE_REACH = 1.1
#: How near (m) the upper arm and the forearm may come to the door panel (seen from above) while
#: the hand pulls its handle: an elbow folded past the hand ends up behind the turning panel, which
#: then pushes the arm and slips the grip.
UPPER_ARM_CLEARANCE, FOREARM_CLEARANCE = 0.06, 0.0
#: The stance search (hinge frame, m and rad): where the base may stand, and how it may be turned.
_STANCE_U, _STANCE_V = np.arange(-1.2, -0.3, 0.05), np.arange(-1.5, -0.7, 0.05)
_STANCE_TURNS = (0.6, 0.9, 0.3, 1.2, 0.0)  # the measured stance's first
_STANCE_STEP = math.radians(5.0)
#: Clearance (m) of the base at a door stance from walls and furniture (its bumper is 5 mm wider than
#: ``BASE_RADIUS``; a base touching a wall turns when it drives off).
STANCE_MARGIN = 0.03
#: The most (rad) any joint may turn while the handle goes ``_STANCE_STEP`` round its arc: more is a
#: jump between the arm's solutions (elbow high or low), which would tear the hand off the handle.
MAX_JOINT_STEP = 0.6
_stances: dict[tuple, Pose] = {}


def clear_of_panel(geo: DoorGeometry, base: Pose, angle: float) -> Callable[[Sequence[float]], bool]:
    """``solve_level``'s ``accept`` for pulling the handle with the door at ``angle``: the arm of
    joints q at base pose ``base`` keeps clear of the panel (seen from above: a door panel is as
    tall as the arm is high)."""
    panel = (geo.hinge, geo.edge_at(angle)[:2])

    def accept(q: Sequence[float]) -> bool:
        shoulder, elbow, wrist = arm_on_floor(base, q)
        return (segment_distance(shoulder, elbow, *panel) >= UPPER_ARM_CLEARANCE
                and segment_distance(elbow, wrist, *panel) >= FOREARM_CLEARANCE)
    return accept


def edge_closes_by_a_wall(env: HomeEnv, geo: DoorGeometry) -> bool:
    """The door's free edge shuts within ``FINGER_ROOM`` of a wall or other furniture: fingers
    pinching it all the way shut would be trapped in the gap."""
    x, y, _ = geo.edge_at(0.0)
    W, D = env.home.room_size
    others = [Footprint((f.pose[0], f.pose[1]), f.pose[2], (f.size[0] / 2, f.size[1] / 2))
              for f in env.home.furniture if f.id != geo.door.furniture]
    return min([x, y, W - x, D - y] + [o.distance(x, y) for o in others]) < FINGER_ROOM


def swept_from(geo: DoorGeometry, pose: Pose, start: float, to: float = DOOR_OPEN, by_edge: bool = False) -> float:
    """How far (rad) the hand follows the handle (or the free edge) round from ``start`` towards
    ``to`` with the base at ``pose``, the torso at ``DOOR_TORSO`` and the arm clear of the panel all
    the way."""
    point_at = geo.edge_at if by_edge else geo.handle_at
    reached, near = start, None
    step = _STANCE_STEP if to >= start else -_STANCE_STEP
    for angle in np.arange(start, to + step / 2, step):
        q = solve_level(pose, point_at(float(angle)), near, torso=DOOR_TORSO,
                        accept=clear_of_panel(geo, pose, float(angle)))
        if q is None or _jump(q, near, step):
            break
        reached, near = float(angle), q
    return reached


def _jump(q: Sequence[float], near: Sequence[float] | None, step: float) -> bool:
    """From joints ``near`` to ``q`` for the handle ``step`` (rad) round: a jump to another branch of
    the arm's solutions (the hand would leave the handle on the way), not a step along one."""
    return near is not None and float(np.max(np.abs(np.subtract(q, near)))) > MAX_JOINT_STEP * max(abs(step) / _STANCE_STEP, 1.0)


def stance_to_open(env: HomeEnv, geo: DoorGeometry, start: float) -> Pose:
    """Where the base stands, outside the door's sweep, to pull its handle open from ``start`` (rad):
    the free pose from which the hand follows the handle farthest round its arc with the arm clear of
    the panel, the nearest the fridge's measured stance (scaled with the door) of those. A cupboard
    beside a wall may be opened only partway from one stance; the next pull starts from another."""
    return _door_stance(env, geo, start, DOOR_OPEN, by_edge=False)


def stance_to_close(env: HomeEnv, geo: DoorGeometry, start: float, by_edge: bool) -> Pose:
    """Where the base stands to push the door shut from ``start`` (rad) by its free edge (or pull it
    by its handle): as ``stance_to_open``, the hand following it towards shut."""
    return _door_stance(env, geo, start, 0.0, by_edge=by_edge)


def _door_stance(env: HomeEnv, geo: DoorGeometry, start: float, to: float, by_edge: bool) -> Pose:
    width = env.home.furniture_by_id(geo.door.furniture).size[0]
    # Every door's angle is in the key: an open door is an obstacle for the base (this one too).
    doors_now = tuple(round(env.door_angle(d.id), 1) for d in env.home.doors)
    layout = tuple((f.id, f.pose, f.size) for f in env.home.furniture)  # the same in every HomeEnv of a home
    key = (layout, geo.door.id, round(start / _STANCE_STEP), to, by_edge, doors_now)
    if key in _stances:
        return _stances[key]
    scale = width / 0.7
    c, s = math.cos(geo.base_yaw), math.sin(geo.base_yaw)
    hx, hy = geo.hinge
    ideal = (hx + c * -0.8 * scale + s * 1.0 * scale, hy + s * -0.8 * scale - c * 1.0 * scale, geo.base_yaw + 0.6)
    point = (geo.edge_at if by_edge else geo.handle_at)(start)

    def rank(pose: Pose, turn: int) -> tuple[float, ...]:
        # The farther round, the better; then turned as the measured stance is (an arm reaching for
        # the handle across the base from another turn can sweep the tray); then nearer that stance.
        return (abs(swept_from(geo, pose, start, to, by_edge) - start), -turn,
                -math.hypot(pose[0] - ideal[0], pose[1] - ideal[1]))
    best, best_key = ideal, (-1.0, 0.0, 0.0)
    if free_at(env, ideal[0], ideal[1], STANCE_MARGIN):
        best_key = rank(ideal, 0)
        if best_key[0] >= abs(to - start) - _STANCE_STEP - 1e-6:  # the measured stance goes (about) all the way
            _stances[key] = ideal
            return ideal
    for u in _STANCE_U:
        for v in _STANCE_V:
            x, y = hx + c * u - s * v, hy + s * u + c * v
            out = math.hypot(u, v) >= width + robot.BASE_RADIUS + 0.01  # the free edge passes clear
            if not (out and math.hypot(x - point[0], y - point[1]) <= HANDLE_REACH and free_at(env, x, y, STANCE_MARGIN)):
                continue
            for k, turn in enumerate(_STANCE_TURNS):
                pose = (x, y, geo.base_yaw + turn)
                r = rank(pose, k)
                if r > best_key:
                    best, best_key = pose, r
    _stances[key] = best
    return best


def grip_handle(env: HomeEnv, geo: DoorGeometry) -> HandleGrip | None:
    """Reach the handle where it is now (from in front of it) and hold it; None when out of reach."""
    handle = env.door_handle_pose(geo.door.id)
    # Pre-grasp a little off the door's outer face (its normal turns with the door), then onto the handle.
    facing = _door_facing(env, geo.door)
    pre = handle + 0.08 * np.array([math.cos(facing), math.sin(facing), 0.0])
    gripper(env, robot.GRIPPER_OPEN, 0.1)
    if env.door_angle(geo.door.id) > WIDE_OPEN:
        # Opened wide, the handle faces away from the robot: come round the door's free edge.
        edge = geo.base_yaw + math.pi + env.door_angle(geo.door.id)
        reach(env, pre + 0.15 * np.array([math.cos(edge), math.sin(edge), 0.0]), 0.7, torso=DOOR_TORSO)
    if reach(env, pre, 0.7, torso=DOOR_TORSO) == math.inf:
        # Unfolded on the side away from the handle, the straight line over passes behind the
        # shoulder: go round in front of it.
        reach(env, base_point(env.base_pose(), SHOULDER[0] + 0.45, 0.0, float(pre[2])), 0.5, torso=DOOR_TORSO)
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
    acts = [actuator(env, j) for j in ARM_AND_TORSO]
    near = [env.data.ctrl[a] for a in acts]
    plan = []
    for i in range(1, n + 1):
        angle = start + (to_angle - start) * i / n
        # The arm keeps clear of the panel it moves.
        q = solve_level(env.base_pose(), point_at(angle), near, torso=None if by_edge else DOOR_TORSO,
                        accept=clear_of_panel(geo, env.base_pose(), angle))
        if q is None or _jump(q, near, math.radians(step_deg)):
            # Cut short: stop a little before the last point the arm gets to clear of the panel (the
            # model of the arm is a line; the links have a thickness).
            del plan[max(len(plan) - int(round(math.degrees(_STANCE_STEP) / step_deg)), 0):]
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
    angle = env.door_angle(door.id)
    edge = env.home.furniture_by_id(door.furniture).pose[2] + math.pi + angle
    off = env.door_handle_pose(door.id) + 0.06 * np.array([math.cos(facing), math.sin(facing), 0.0])
    points = [off]
    if angle > WIDE_OPEN:  # the handle faces away: round the free edge (shut, that is into the wall beside)
        points.append(off + 0.15 * np.array([math.cos(edge), math.sin(edge), 0.0]))
    for point in points:
        reach(env, point, 0.4, torso=DOOR_TORSO)  # a point out of reach: on to the next one
    grip.restore()
