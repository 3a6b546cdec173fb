"""The physics executor: the state machine's actions carried out by the robot in the MuJoCo home.

Names are the sim's own: a spot is a region id (``fridge_shelf_1``), a location a furniture id
(``fridge``) or the robot's start (any other name), a door a sim door id, an item an object id.
Every outcome is decided by looking at the physics state after acting (``checks``), with the
taxonomy of ``statemachine.Outcome``:

* pick: not at the location / item not in its spot / the robot cannot carry it
  (``grasps.can_carry``) -> PRECONDITION_FAILED; grasp missed -> EXECUTION_FAILED; not on the
  tray on its resting face afterwards -> POSTCONDITION_FAILED;
* place: no room left in the spot for the item (``free_place.free_place_pose``), no room above it
  for the hand, or the free place out of the arm's reach -> PRECONDITION_FAILED; cannot reach ->
  EXECUTION_FAILED; not let go of, at rest, inside the region, on its resting face and clear of its
  neighbours after settling (``checks.placed_checks``) -> POSTCONDITION_FAILED;
* open: the door did not swing open -> EXECUTION_FAILED; close: not shut -> POSTCONDITION_FAILED.

How the one-armed robot works (``motions``; holding, the tray and setting down: ``handling``): it
picks each item with the grasp its geometry calls for (``grasps``: from the side, opened wide, or
pinched from above), carries it on its tray, so its hand is free for doors; it opens a door by its
handle from a stance outside the door's swing (the hinge's hold-open friction keeps it open), takes
an item off the tray standing back from the furniture and drives in with it held, and closes a
wide-open door by pinching its free edge and sweeping it shut.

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

from reasoner.execution import checks, grasps
from reasoner.execution.action_log import ActionLog
from reasoner.execution.free_place import DROP, GeometryMap, free_place_pose, geometry_of, object_yaw
from reasoner.execution.handling import Hand
from reasoner.execution.motions import actuation, arm, base, doors, grasping, kinematics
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
#: Room (m) the arm needs between the shoulder and an open door, to change poses out to the side.
WORK_ROOM = 0.45
#: Above this door angle (rad) the robot closes a door by its free edge, not its handle.
EDGE_GRIP = math.radians(45)
#: The base is "at" a furniture location within this distance of its approach pose (m).
AT_LOCATION = 1.0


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
                 door_stuck_rate: float = 0.0, seed: int = 0, forced: Mapping[str, int] | None = None,
                 geometry: GeometryMap | None = None) -> None:
        self.env = env
        self.hand = Hand(env, geometry)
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
        shape, size = geometry_of(env, item, self.hand.geometry)
        h = grasps.footprint(shape, size)[2] / 2
        if spot == TRAY_SPOT and self.carrying == item and grasping.on_tray(env, item, h):
            return Outcome.SUCCEEDED  # a replanned task starts with the item already on the tray
        if not self._at(location) or self.carrying is not None or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, "not at the location or hands/tray full")
        pos, _ = env.object_pose(item)
        if not checks.in_region(self.home.region(spot), pos):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not in {spot}")
        carry, why = grasps.can_carry(shape, size, self.home.object(item).kind.mass)
        if not carry:
            return self._fail(Outcome.PRECONDITION_FAILED, f"cannot carry {item}: {why}")
        if not self._to_work_pose(location):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the work pose at {location} (at {np.round(env.base_pose(), 2)})")
        work = env.base_pose()
        seen = self._perceive(item)
        facing = kinematics.heading_to(work, seen) - object_yaw(env, item)
        grasp = self.hand.grasps[item] = grasps.choose_grasp(shape, size, facing)
        seen = seen + np.array([0.0, 0.0, grasp.hold])
        if not self.hand.take(item, seen, shape, size, grasp):
            self.hand.let_go(grasp)
            return self._fail(Outcome.EXECUTION_FAILED, f"{grasp.kind.value} grasp missed")
        ok = self.hand.onto_tray(item, shape, size, grasp, work)
        if not ok and env.held == item:  # could not reach the tray: set it back where it was
            if grasp.top:
                base.drive_segment(env, work)
                grasping.set_down_from_above(env, seen, self.hand.closing_now(), grasp.opening)
            else:
                grasping.put_down(env, seen, opening=grasp.opening)
            env.release()
        actuation.gripper(env, robot_model.GRIPPER_OPEN, 0.1)
        arm.tuck(env)
        env.settle(0.3)
        if not ok or not grasping.on_tray(env, item, h) or not (shape == "sphere" or checks.upright(env, item)):
            return self._fail(Outcome.POSTCONDITION_FAILED, f"{item} not on the tray on its resting face "
                              f"({grasp.kind.value} grasp)")
        self.carrying = item
        self._note = f"{grasp.kind.value} grasp"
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
        shape, size, grasp = self.hand.shape(item)
        h = grasps.footprint(shape, size)[2] / 2
        room = 2 * region.half_extents[2]
        if region.relation == "inside" and grasps.headroom(grasp, shape, size) > room:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} is {room:.2f} m high: no room above {item} for "
                              f"the hand ({grasp.kind.value} grasp needs {grasps.headroom(grasp, shape, size):.2f} m)")
        pose = free_place_pose(env, spot, item, self.hand.geometry, turnable=grasp.top,
                               into=grasp.top and region.relation == "inside")
        if pose is None:
            seen = checks.objects_in(env, region, exclude=(item,))
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} occupied (no room left beside {', '.join(seen)})")
        target = (pose.x, pose.y, pose.z + grasp.hold + DROP)
        work = self.hand.place_work_pose(self._work_pose(location) or env.base_pose(), region, target, grasp)
        if kinematics.solve_level(work, target, pitch=math.pi / 2 if grasp.top else 0.0) is None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot}: the free place for {item} is out of the arm's "
                              f"reach with a {grasp.kind.value} grasp")
        # Take the item off the tray standing back from the furniture (the elbow sticks out ahead of
        # the base while the hand is over the tray, and would hit a tall cabinet), bring it to where
        # it goes in before the spot, drive in with the arm held still, set it down, back out.
        standoff = self.hand.standoff(work)
        arm.tuck(env)
        if not base.drive_to(env, standoff):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the stand-off pose at {location}")
        tray_pos, _ = env.object_pose(item)
        if not self.hand.take(item, tray_pos + np.array([0.0, 0.0, grasp.hold]), shape, size, grasp):
            self.hand.let_go(grasp)
            return self._fail(Outcome.EXECUTION_FAILED, f"could not take {item} from the tray")
        ok = self.hand.set_down(item, target, pose.yaw, grasp, region, work, standoff)
        if not ok:  # put it back on the tray so the robot still carries it
            if env.held == item:
                base.drive_segment(env, standoff)
                if grasp.top:
                    grasping.set_down_from_above(env, *self.hand.tray_target(shape, size, grasp), grasp.opening)
                else:
                    grasping.put_down(env, self.hand.tray_target(shape, size, grasp)[0], opening=grasp.opening)
            actuation.gripper(env, robot_model.GRIPPER_OPEN, 0.1)
            arm.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"cannot reach {spot}")
        self.carrying = None
        actuation.gripper(env, robot_model.GRIPPER_OPEN, 0.1)
        arm.tuck(env)
        env.settle(0.8)
        verdict = checks.placed_checks(env, item, region, round_=shape == "sphere")
        if not all(verdict.values()):
            pos, _ = env.object_pose(item)
            failed = ", ".join(k for k, v in verdict.items() if not v)
            touching = checks.touching(env, item)
            return self._fail(Outcome.POSTCONDITION_FAILED,
                              f"{item} in {spot} not {failed} (at {np.round(pos, 3)}"
                              f"{', touching ' + ', '.join(touching) if touching else ''})")
        self._note = f"{grasp.kind.value} grasp, yaw {math.degrees(object_yaw(env, item)):.0f} deg"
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
