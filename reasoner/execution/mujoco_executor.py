"""The physics executor: the state machine's actions carried out by the robot in the MuJoCo home.

Names are the sim's own: a spot is a region id (``fridge_shelf_1``), a location a furniture id
(``fridge``) or the robot's start (any other name), a door a sim door id, an item an object id.
Every outcome is decided by looking at the physics state after acting (``checks``), with the
taxonomy of ``statemachine.Outcome``:

* pick: not at the location / item not in its spot -> PRECONDITION_FAILED; grasp missed ->
  EXECUTION_FAILED; not on the tray afterwards -> POSTCONDITION_FAILED;
* place: no room left in the spot for the item (``free_place_point``) -> PRECONDITION_FAILED;
  cannot reach -> EXECUTION_FAILED; not at rest in the region after settling -> POSTCONDITION_FAILED;
* open: the door did not swing open -> EXECUTION_FAILED; close: not shut -> POSTCONDITION_FAILED.

How the one-armed robot works (``motions``): it carries an item on its tray, so its hand is free for
doors; it opens a door by its handle from a stance outside the door's swing (the hinge's hold-open
friction keeps it open), takes an item off the tray standing back from the furniture and drives in
with it held, and closes a wide-open door by pinching its free edge and sweeping it shut.

Failure injection, seeded: ``grasp_failure_rate`` shifts where the robot believes the object is
(a perception error of ``MISS_OFFSET``), so the grasp really misses; ``door_stuck_rate`` gives the
hinge a large friction for that attempt (a caught seal), so the pull really does not move it.
``forced`` queues the first failures deterministically, e.g. ``{"grasp": 1, "door": 1}``.
"""
from __future__ import annotations

import functools
import math
import random
from collections.abc import Callable, Mapping

import numpy as np

from reasoner.execution import checks
from reasoner.execution.motions import actuation, arm, base, doors, grasping, kinematics
from reasoner.execution.action_log import ActionLog
from reasoner.execution.statemachine import Outcome
from sim import robot as robot_model
from sim.env import HomeEnv

#: The spot name a replanned task gives the item already on the robot's tray (``sim_task.TRAY``).
TRAY_SPOT = "tray"
#: How far off (m) a mis-perceived object is believed to be.
MISS_OFFSET = 0.13
#: Hinge friction (N m) of a stuck door: far above what the grip can pull before slipping.
STUCK_FRICTION = 200.0
#: A door counts as opened when it swung at least this far (rad).
OPENED = math.radians(60)
#: Horizontal wrist distance from the shoulder (m) when reaching into a cabinet level: the arm (0.8 m)
#: almost straight.
INSERT_REACH = 0.72
#: How far above its spot a held item is carried in (m): clear of the spot's surface, and low enough
#: under a shelf above for the forearm.
INSERT_ABOVE = 0.03
#: How far back from its work pose the robot takes an item off its tray (m).
STANDOFF = 0.3
#: Room (m) the arm needs between the shoulder and an open door, to change poses out to the side.
WORK_ROOM = 0.45
#: Above this door angle (rad) the robot closes a door by its free edge, not its handle.
EDGE_GRIP = math.radians(45)
#: The base is "at" a furniture location within this distance of its approach pose (m).
AT_LOCATION = 1.0


def free_place_point(env: HomeEnv, region_id: str, item: str) -> tuple[float, float, float] | None:
    """Where to stand ``item`` in a region (the grasp site's target): the free spot nearest the front
    middle, clear of every object already there (its footprint and theirs, 2 cm apart); None when
    the region has no room left, which is what "the spot is occupied" means."""
    home = env.home
    r = home.region(region_id)
    kind = home.object(item).kind
    h, radius = kind.half_height, kind.footprint_radius
    others = [(p, o.kind.footprint_radius) for o, p in zip(home.objects, env.object_positions())
              if o.id != item and checks.in_region(r, p)]
    hx, hy = r.half_extents[0] - radius - 0.02, r.half_extents[1] - radius - 0.02
    if hx < 0 or hy < 0:
        return None
    v0 = max(-min(0.5 * r.half_extents[1], 0.12), -hy)
    us = sorted({float(np.clip(k * 0.06, -hx, hx)) for k in range(-8, 9)}, key=abs)
    vs = sorted({float(np.clip(v0 + k * 0.06, -hy, hy)) for k in range(0, 5)}, key=lambda v: abs(v - v0))
    for u, v in sorted(((u, v) for u in us for v in vs), key=lambda p: abs(p[0]) + abs(p[1] - v0)):
        x, y, _ = r.to_world(u, v, 0.0)
        if all(math.hypot(x - p[0], y - p[1]) > radius + q + 0.02 for p, q in others):
            return r.to_world(u, v, r.floor_z + h + grasping.grasp_height(h) + 0.01)
    return None


def _logged(method: Callable[..., Outcome]) -> Callable[..., Outcome]:
    """Log the action's start and end (with its outcome) to the action log."""
    @functools.wraps(method)
    def wrapper(self: MujocoExecutor, robot: str, *args: str) -> Outcome:
        action = method.__name__.replace("_", "-")
        self.log.start(action, (robot, *args), self.env)
        try:
            outcome = method(self, robot, *args)
        except Exception as err:  # a crash in one action is an execution failure, recorded as such
            self.log.end(action, (robot, *args), Outcome.EXECUTION_FAILED, self.env, note=f"error: {err}")
            raise
        self.log.end(action, (robot, *args), outcome, self.env, note=self._note)
        self._note = ""
        return outcome
    return wrapper


class MujocoExecutor:
    """Implements ``statemachine.Executor`` over a ``HomeEnv``."""

    def __init__(self, env: HomeEnv, *, log: ActionLog | None = None, grasp_failure_rate: float = 0.0,
                 door_stuck_rate: float = 0.0, seed: int = 0, forced: Mapping[str, int] | None = None) -> None:
        self.env = env
        self.home = env.home
        self.log = log or ActionLog(None)
        self.grasp_failure_rate, self.door_stuck_rate = grasp_failure_rate, door_stuck_rate
        self.rng = random.Random(seed)
        self.forced = dict(forced or {})
        self.carrying: str | None = None  # the item on the tray
        self._belief: dict[str, np.ndarray] = {}  # where the robot believes each item is
        self._note = ""
        self.injected: list[str] = []

    # -- helpers -------------------------------------------------------------------------------------
    def _inject(self, kind: str, rate: float) -> bool:
        if self.forced.get(kind, 0) > 0:
            self.forced[kind] -= 1
            hit = True
        else:
            hit = self.rng.random() < rate
        if hit:
            self.injected.append(kind)
        return hit

    def _approach(self, location: str) -> tuple[float, float, float] | None:
        try:
            return self.home.furniture_by_id(location).approach
        except KeyError:
            return None

    def _at(self, location: str) -> bool:
        goal = self._approach(location)
        if goal is None:
            return True  # the start, or a place without a pose: wherever the robot is
        x, y, _ = self.env.base_pose()
        return math.hypot(x - goal[0], y - goal[1]) < AT_LOCATION

    def _work_pose(self, location: str) -> tuple[float, float, float] | None:
        """The location's approach pose, slid sideways (up to 16 cm) away from a door opened beside
        it: the arm changes between its carrying and working poses out to the robot's side, and an
        open door 35 cm away leaves it no room there."""
        goal = self._approach(location)
        if goal is None:
            return None
        doors = [o for o in base.footprints(self.env)[len(self.home.furniture):]]
        if not doors:
            return goal

        def room(pose) -> float:  # from the shoulder to the nearest open door
            x, y, _ = kinematics.base_point(pose, kinematics.SHOULDER[0], 0.0, 0.0)
            return min(o.distance(x, y) for o in doors)
        poses = [goal] + [kinematics.base_point(goal, 0.0, off, 0.0)[:2] + (goal[2],)
                          for off in (0.08, -0.08, 0.16, -0.16)]
        roomy = [p for p in poses if room(p) >= WORK_ROOM]
        return roomy[0] if roomy else max(poses, key=room)

    def _to_work_pose(self, location: str) -> bool:
        """From anywhere at a location (a door stance, say) to its work pose, where the regions are
        within reach."""
        goal = self._work_pose(location)
        if goal is None:
            return True
        x, y, yaw = self.env.base_pose()
        if math.hypot(x - goal[0], y - goal[1]) < 0.03 and abs(math.remainder(yaw - goal[2], 2 * math.pi)) < 0.05:
            return True
        arm.tuck(self.env)
        return base.drive_to(self.env, goal)

    def _fail(self, outcome: Outcome, note: str) -> Outcome:
        self._note = note
        return outcome

    def _perceive(self, item: str) -> np.ndarray:
        """Where the robot sees the item: its true centre, or off by MISS_OFFSET when injected."""
        pos, _ = self.env.object_pose(item)
        if self._inject("grasp", self.grasp_failure_rate):
            yaw = self.env.base_pose()[2]
            pos = pos + MISS_OFFSET * np.array([math.cos(yaw - math.pi / 2), math.sin(yaw - math.pi / 2), 0.0])
        return pos

    def _place_point(self, region_id: str, item: str) -> tuple[float, float, float] | None:
        return free_place_point(self.env, region_id, item)

    # -- actions ---------------------------------------------------------------------------------------
    @_logged
    def move_to(self, robot: str, origin: str, target: str) -> Outcome:
        if not self._at(origin):
            return self._fail(Outcome.PRECONDITION_FAILED, f"robot not at {origin}")
        goal = self._approach(target)
        if goal is None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"no base pose for {target}")
        arm.tuck(self.env)
        if not base.drive_to(self.env, goal):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach {target}: {self.env.base_pose()}")
        return Outcome.SUCCEEDED

    @_logged
    def perceive(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        pos, _ = self.env.object_pose(item)
        if not checks.in_region(self.home.region(spot), pos):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not seen in {spot}")
        self._belief.pop(item, None)  # look again on the next attempt
        return Outcome.SUCCEEDED

    @_logged
    def pick(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        env = self.env
        if spot == TRAY_SPOT and self.carrying == item and grasping.on_tray(env, item):
            return Outcome.SUCCEEDED  # a replanned task starts with the item already on the tray
        if not self._at(location) or self.carrying is not None or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, "not at the location or hands/tray full")
        pos, _ = env.object_pose(item)
        if not checks.in_region(self.home.region(spot), pos):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not in {spot}")
        if not self._to_work_pose(location):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the work pose at {location} (at {np.round(env.base_pose(), 2)})")
        seen = self._perceive(item) + np.array([0.0, 0.0, grasping.grasp_height(self.home.object(item).kind.half_height)])
        if not grasping.grasp_at(env, item, seen):
            actuation.gripper(env, robot_model.GRIPPER_OPEN, 0.1)
            arm.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, "grasp missed")
        kind = self.home.object(item).kind
        ok = grasping.put_down(env, grasping.tray_point(env, kind.half_height))
        if not ok and env.held == item:  # could not reach the tray: set it back where it was
            grasping.put_down(env, seen)
            env.release()
        arm.tuck(env)
        env.settle(0.3)
        if not ok or not grasping.on_tray(env, item):
            return self._fail(Outcome.POSTCONDITION_FAILED, f"{item} not on the tray")
        self.carrying = item
        return Outcome.SUCCEEDED

    @_logged
    def place(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        env = self.env
        region = self.home.region(spot)
        if not self._at(location) or self.carrying != item:
            return self._fail(Outcome.PRECONDITION_FAILED, f"not at {location} or not carrying {item}")
        door = next((d for d in self.home.doors if d.furniture == region.furniture), None)
        if door is not None and env.door_angle(door.id) < OPENED - math.radians(15):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{door.id} is shut")
        target = self._place_point(spot, item)
        if target is None:
            seen = checks.objects_in(env, region, exclude=(item,))
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} occupied (no room left beside {', '.join(seen)})")
        work = self._work_pose(location) or env.base_pose()
        if region.relation == "inside":
            # Into a cabinet level the arm goes in almost straight, from farther back: bent at the
            # elbow, it would put the elbow (or the forearm) on the shelf board above or below.
            c, s_ = math.cos(work[2]), math.sin(work[2])
            along = (target[0] - work[0]) * c + (target[1] - work[1]) * s_
            back = along - (INSERT_REACH + robot_model.HAND + kinematics.SHOULDER[0])
            work = (work[0] + back * c, work[1] + back * s_, work[2])
        # Take the item off the tray standing back from the furniture (the elbow sticks out ahead of
        # the base while the hand is over the tray, and would hit a tall cabinet), bring it to where
        # it goes in before the spot, drive in with the arm held still, set it down, back out.
        standoff = kinematics.base_point(work, -STANDOFF, 0.0, 0.0)[:2] + (work[2],)
        arm.tuck(env)
        if not base.drive_to(env, standoff):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the stand-off pose at {location}")
        h = self.home.object(item).kind.half_height
        tray_pos, _ = env.object_pose(item)
        if not grasping.grasp_at(env, item, tray_pos + np.array([0.0, 0.0, grasping.grasp_height(h)])):
            arm.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"could not take {item} from the tray")
        # In level and low: just above the spot's height, the shoulder at the hand's height, so the
        # forearm passes under a shelf above (held higher, it slopes up onto the shelf's front edge).
        pre = kinematics.side_approach_from(work, target, 0.1, INSERT_ABOVE)
        u, v, z = kinematics.to_base(work, pre)
        torso = float(np.clip(z - kinematics.SHOULDER[1], *robot_model.TORSO_RANGE))
        ok = grasping.lift_off(env) and arm.reach(env, kinematics.base_point(standoff, u, v, z), 0.8,
                                                     torso=torso) < 0.05
        if ok:
            base.drive_segment(env, work)
            ok = arm.reach(env, target, 0.6) < grasping.GRASP_TOLERANCE
            if ok:
                env.release()
                actuation.gripper(env, robot_model.GRIPPER_OPEN, 0.2)
                arm.reach(env, pre, 0.4)
            base.drive_segment(env, standoff)
        if not ok:  # put it back on the tray so the robot still carries it
            if env.held == item:
                grasping.put_down(env, grasping.tray_point(env, h))
            arm.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"cannot reach {spot}")
        self.carrying = None
        arm.tuck(env)
        env.settle(0.8)
        if not checks.resting_in(env, item, region):
            pos, _ = env.object_pose(item)
            return self._fail(Outcome.POSTCONDITION_FAILED, f"{item} not at rest in {spot} (at {np.round(pos, 3)})")
        return Outcome.SUCCEEDED

    def _grip_from_outside(self, geo):
        """Drive to the door's outer stance (outside its swing) and grip the handle: the grip, or the
        failure outcome (open, close and regrasp_handle all start this way)."""
        arm.tuck(self.env)
        if not base.drive_to(self.env, geo.outside):
            return self._fail(Outcome.EXECUTION_FAILED, "cannot reach the door stance")
        grip = doors.grip_handle(self.env, geo)
        if grip is None:
            arm.tuck(self.env)
            return self._fail(Outcome.EXECUTION_FAILED, "handle out of reach")
        return grip

    def _door(self, door_id: str):
        return doors.door_geometry(self.env, door_id)

    @_logged
    def open(self, robot: str, door: str, location: str) -> Outcome:
        env = self.env
        if not self._at(location) or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"not at {location} or hand full")
        if env.door_angle(door) > OPENED:
            return Outcome.SUCCEEDED
        geo = self._door(door)
        grip = self._grip_from_outside(geo)
        if isinstance(grip, Outcome):
            return grip
        dof = env.model.jnt_dofadr[env.model.joint(geo.door.joint).id]
        friction = float(env.model.dof_frictionloss[dof])
        stuck = self._inject("door", self.door_stuck_rate)
        if stuck:
            env.model.dof_frictionloss[dof] = STUCK_FRICTION
        try:
            angle = doors.sweep_door(env, geo, grip, doors.DOOR_OPEN)
        finally:
            env.model.dof_frictionloss[dof] = friction
        if angle < OPENED:
            doors.let_go(env, grip)
            env.settle(0.5)
            arm.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"door did not open (angle {math.degrees(angle):.0f} deg)")
        # The hinge's hold-open friction keeps the door where the hand leaves it.
        doors.let_go(env, grip)
        arm.tuck(env)
        env.settle(0.5)
        angle = env.door_angle(door)
        if angle < OPENED:
            return self._fail(Outcome.POSTCONDITION_FAILED, f"door swung back (angle {math.degrees(angle):.0f} deg)")
        return Outcome.SUCCEEDED

    @_logged
    def regrasp_handle(self, robot: str, door: str, location: str) -> Outcome:
        """Recovery after a door did not open: back to the stance, check the handle is reachable."""
        env = self.env
        grip = self._grip_from_outside(self._door(door))
        if isinstance(grip, Outcome):
            return grip
        doors.let_go(env, grip)
        return Outcome.SUCCEEDED

    @_logged
    def close(self, robot: str, door: str, location: str) -> Outcome:
        env = self.env
        if not self._at(location) or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"not at {location} or hand full")
        geo = self._door(door)
        if env.door_angle(door) > checks.DOOR_SHUT:
            # From the outer stance: a wide-open door's handle faces away, so the hand pinches its free
            # edge instead; a door open a little is pulled shut by its handle.
            arm.tuck(env)
            if not base.drive_to(env, geo.outside):
                return self._fail(Outcome.EXECUTION_FAILED, "cannot reach the door stance")
            by_edge = env.door_angle(door) > EDGE_GRIP
            grip = doors.grip_edge(env, geo) if by_edge else doors.grip_handle(env, geo)
            if grip is None:
                arm.tuck(env)
                return self._fail(Outcome.EXECUTION_FAILED, f"{'door edge' if by_edge else 'handle'} out of reach")
            doors.sweep_door(env, geo, grip, 0.0, by_edge=by_edge)
            doors.let_go(env, grip)
            arm.tuck(env)
            env.settle(0.5)
        if not checks.door_shut(env, door):
            return self._fail(Outcome.POSTCONDITION_FAILED,
                              f"door not shut (angle {math.degrees(env.door_angle(door)):.1f} deg)")
        return Outcome.SUCCEEDED
