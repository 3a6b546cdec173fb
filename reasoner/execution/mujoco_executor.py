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
from reasoner.execution.handling import Hand, through_front
from reasoner.execution.motions import actuation, arm, base, doors, grasping, kinematics, stance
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
#: Pulls on a door's handle to open it (each from the stance for the angle it is at).
OPEN_PULLS = 3
#: Pushes to shut a door, as long as each makes headway: a cupboard door opened to 96 degrees went
#: 79, 43 and 10 degrees in three, and was left 10 degrees open.
CLOSE_PUSHES = 5
#: Room (m) the arm needs between the shoulder and an open door, to change poses out to the side.
WORK_ROOM = 0.45
#: Above this door angle (rad) the robot closes a door by its free edge, not its handle, down to
#: ``EDGE_HANDOVER``.
EDGE_GRIP = math.radians(45)
EDGE_HANDOVER = math.radians(30)
#: The base is "at" a furniture location within this distance of its approach pose (m: a door's
#: stances are up to 1.1 m from it), or with its rim within ``AT_FURNITURE`` of the furniture's
#: footprint (at a stance on another side of it).
AT_LOCATION = 1.5
AT_FURNITURE = 0.5
#: How much farther than a grasp point (m) the arm must still reach at a stance: the hand stops a
#: little short of a target at the edge of its range.
REACH_MARGIN = 0.03
#: A point at most this far (m) to a side of the work pose is worked at from there.
AHEAD = 0.2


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
        self._missed_from: dict[str, list] = {}  # item -> base poses a grasp of it missed from
        self._note = ""
        self.injected: list[str] = []

    # -- helpers -------------------------------------------------------------------------------------
    def forget_misses(self, item: str) -> None:
        """Let every stance be tried again for ``item`` (its neighbours have changed since it was missed)."""
        self._missed_from.pop(item, None)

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
        if math.hypot(x - goal[0], y - goal[1]) < AT_LOCATION:
            return True
        f = self.home.furniture_by_id(location)
        rim = base.Footprint((f.pose[0], f.pose[1]), f.pose[2], (f.size[0] / 2, f.size[1] / 2)).distance(x, y)
        return rim - robot_model.BASE_RADIUS < AT_FURNITURE

    def _reaches(self, pose, point, grasp: grasps.Grasp) -> bool:
        """From base pose ``pose`` the arm brings the grasp site to ``point`` with ``grasp`` the way
        it comes in (from straight above, or level from the side), with ``REACH_MARGIN`` to spare."""
        point = np.asarray(point, dtype=float)
        sx, sy, _ = kinematics.base_point(pose, kinematics.SHOULDER[0], 0.0, 0.0)
        out = point[:2] - (sx, sy)
        farther = point + np.append(REACH_MARGIN * out / (np.linalg.norm(out) or 1.0), 0.0)
        if grasp.top:
            legs = [point + (0.0, 0.0, grasping.TOP_RISE), point, farther]
        else:
            legs = [kinematics.side_approach_from(pose, point, 0.1, 0.1),
                    kinematics.side_approach_from(pose, point, 0.08, 0.0), point, farther]
        pitch = math.pi / 2 if grasp.top else 0.0
        return all(kinematics.solve_level(pose, p, pitch=pitch) is not None for p in legs)

    def _stance_for(self, location: str, spot: str, centre, choose: Callable[[tuple], grasps.Grasp], lift: float = 0.0,
                    avoid=()):
        """The base pose at ``location`` to hold an object centred at ``centre`` from (the grasp
        site ``lift`` higher than the grasp holds it), and the grasp to use there (``choose(pose)``):
        the work pose when the arm reaches it from there, else the first stance around the furniture
        (``stance.stances``) that it does; None when none does. Poses near one in ``avoid`` (a grasp
        missed from there) come last."""
        work = self._work_pose(location)
        if work is None:
            work = self.env.base_pose()
            return work, choose(work)
        # The work pose first when the point is about straight ahead of it (it also keeps the arm
        # clear of an open door); the hand reaching far out to a side misses more often.
        ahead = [work] if abs(kinematics.to_base(work, centre)[1]) <= AHEAD else []
        candidates = ahead + stance.stances(self.env, self.home.region(spot), centre, near=self.env.base_pose())

        def missed_from(pose) -> bool:
            return any(math.hypot(pose[0] - a[0], pose[1] - a[1]) < 0.05 for a in avoid)
        candidates = [p for p in candidates if not missed_from(p)] + [p for p in candidates if missed_from(p)]
        for pose in candidates:
            grasp = choose(pose)
            if self._reaches(pose, np.asarray(centre) + (0.0, 0.0, grasp.hold + lift), grasp):
                return pose, grasp
        return None

    def _carrying_drive(self) -> dict[str, float]:
        """How the base drives with the item on the tray (``base.drive_to``'s options): gently, and
        with the room the item needs where it sticks out beyond the base's rim as it lies there."""
        if self.carrying is None:
            return {}
        shape, size, grasp = self.hand.shape(self.carrying)
        length, width, _ = grasps.footprint(shape, size)
        _, across, depth = grasping.tray_lie(length, width) if grasp.top else (0.0, width, length)
        corner = math.hypot(grasping.TRAY[0] + depth / 2, across / 2)
        return {"overhang": max(corner - robot_model.BASE_RADIUS, 0.0), "accel": base.CARRY_ACCEL}

    def _drive_to_stance(self, pose) -> bool:
        x, y, yaw = self.env.base_pose()
        if math.hypot(x - pose[0], y - pose[1]) < 0.03 and abs(math.remainder(yaw - pose[2], 2 * math.pi)) < 0.05:
            return True
        arm.tuck(self.env)
        return base.drive_to(self.env, pose, **self._carrying_drive())

    def _work_pose(self, location: str) -> tuple[float, float, float] | None:
        """The location's approach pose, slid sideways (up to 16 cm) away from a door opened beside
        it: the arm changes between its carrying and working poses out to the robot's side, and an
        open door 35 cm away leaves it no room there."""
        goal = self._approach(location)
        if goal is None:
            return None
        doors = base.door_panels(self.env)
        if not doors:
            return goal

        def room(pose) -> float:  # from the shoulder to the nearest open door
            x, y, _ = kinematics.base_point(pose, kinematics.SHOULDER[0], 0.0, 0.0)
            return min(o.distance(x, y) for o in doors)
        poses = [goal] + [kinematics.base_point(goal, 0.0, off, 0.0)[:2] + (goal[2],)
                          for off in (0.08, -0.08, 0.16, -0.16)]
        roomy = [p for p in poses if room(p) >= WORK_ROOM]
        return roomy[0] if roomy else max(poses, key=room)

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
        if not base.drive_to(self.env, goal, **self._carrying_drive()):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach {target}: {self.env.base_pose()}")
        return Outcome.SUCCEEDED

    @_logged
    def perceive(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        if spot == TRAY_SPOT:  # a pick "from the tray" fails only when the item is no longer on it
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not on the tray")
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
        if spot == TRAY_SPOT and self.carrying == item:
            if grasping.on_tray(env, item, h):
                return Outcome.SUCCEEDED  # a replanned task starts with the item already on the tray
            # It fell off on the way (pulling a door open, say): no longer carried; the next plan
            # starts from wherever it lies.
            self.carrying = None
            return self._fail(Outcome.EXECUTION_FAILED, f"{item} is no longer on the tray")
        if not self._at(location) or self.carrying is not None or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, "not at the location or hands/tray full")
        pos, _ = env.object_pose(item)
        if not checks.in_region(self.home.region(spot), pos):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not in {spot}")
        carry, why = grasps.can_carry(shape, size, self.home.object(item).kind.mass)
        if not carry:
            return self._fail(Outcome.PRECONDITION_FAILED, f"cannot carry {item}: {why}")
        seen = self._perceive(item)
        yaw = object_yaw(env, item)

        def choose(pose) -> grasps.Grasp:  # the grasp for how the object faces the arm from ``pose``
            return grasps.choose_grasp(shape, size, kinematics.heading_to(pose, seen) - yaw)
        found = self._stance_for(location, spot, seen, choose, avoid=self._missed_from.get(item, ()))
        if found is None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} is out of the arm's reach from every side of {location}")
        if not self._drive_to_stance(found[0]):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the stance at {location} (at {np.round(env.base_pose(), 2)})")
        work = env.base_pose()
        grasp = self.hand.grasps[item] = choose(work)
        seen = seen + np.array([0.0, 0.0, grasp.hold])
        if not self.hand.take(item, seen, shape, size, grasp):
            self.hand.let_go(grasp)
            # The next attempt from another stance where there is one: IK reaching a point near the
            # arm's limit is no promise that the hand gets there (a knife 0.48 m out on the coffee
            # table: the fingertips stopped 1 cm above it, twice from the same pose).
            self._missed_from.setdefault(item, []).append(work)
            return self._fail(Outcome.EXECUTION_FAILED, f"{grasp.kind.value} grasp missed")
        ok = self.hand.onto_tray(item, shape, size, grasp, work)
        if not ok:  # the next attempt from another stance where there is one, as after a miss
            self._missed_from.setdefault(item, []).append(work)
        if not ok and env.held == item:  # could not reach the tray: set it back where it was
            base.drive_segment(env, work)
            if grasp.top:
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
        front = through_front(env, region)
        if front and grasps.headroom(grasp, shape, size) > room:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} is {room:.2f} m high: no room above {item} for "
                              f"the hand ({grasp.kind.value} grasp needs {grasps.headroom(grasp, shape, size):.2f} m)")
        pose = free_place_pose(env, spot, item, self.hand.geometry, turnable=grasp.top,
                               into=grasp.top and front)
        if pose is None:
            seen = checks.objects_in(env, region, exclude=(item,))
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} occupied (no room left beside {', '.join(seen)})")
        target = (pose.x, pose.y, pose.z + grasp.hold + DROP)
        if front:  # into a cabinet level: straight in through its front
            work = self.hand.place_work_pose(self._work_pose(location) or env.base_pose(), region, target, grasp)
        else:  # onto an open surface: from whichever side of the furniture reaches the free place
            found = self._stance_for(location, spot, (pose.x, pose.y, pose.z), lambda _pose: grasp, lift=DROP)
            work = found[0] if found else self._work_pose(location) or env.base_pose()
        if kinematics.solve_level(work, target, pitch=math.pi / 2 if grasp.top else 0.0) is None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot}: the free place for {item} is out of the arm's "
                              f"reach with a {grasp.kind.value} grasp")
        # Take the item off the tray standing back from the furniture (the elbow sticks out ahead of
        # the base while the hand is over the tray, and would hit a tall cabinet), bring it to where
        # it goes in before the spot, drive in with the arm held still, set it down, back out.
        standoff = self.hand.standoff(work)
        arm.tuck(env)
        if not base.drive_to(env, standoff, **self._carrying_drive()):
            return self._fail(Outcome.EXECUTION_FAILED, f"base did not reach the stand-off pose at {location}")
        tray_pos, _ = env.object_pose(item)
        if not self.hand.take(item, tray_pos + np.array([0.0, 0.0, grasp.hold]), shape, size, grasp):
            self.hand.let_go(grasp)
            env.settle(0.3)
            if not grasping.on_tray(env, item, h):  # knocked off the tray: no longer carried
                self.carrying = None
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
            env.settle(0.3)
            if not grasping.on_tray(env, item, h):  # it fell on the way back: no longer carried
                self.carrying = None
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

    def _grip_from_outside(self, geo, stance_pose=None):
        """Drive to the door's outer stance (outside its swing; ``stance_pose`` if given) and grip the
        handle: the grip, or the failure outcome (open, close and regrasp_handle all start this way)."""
        arm.tuck(self.env)
        if not base.drive_to(self.env, stance_pose or geo.outside, **self._carrying_drive()):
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
        dof = env.model.jnt_dofadr[env.model.joint(geo.door.joint).id]
        friction = float(env.model.dof_frictionloss[dof])
        stuck = self._inject("door", self.door_stuck_rate)
        # Pulled by its handle from a stance outside its swing, as far as the arm follows the handle
        # clear of the panel; a door that the room lets be opened only partway from one stance (a
        # cupboard beside a wall) is pulled on from the stance for the angle it got to.
        for pull in range(OPEN_PULLS):
            start = env.door_angle(door)
            grip = self._grip_from_outside(geo, doors.stance_to_open(env, geo, start) if pull else None)
            if isinstance(grip, Outcome):
                return grip
            if stuck:
                env.model.dof_frictionloss[dof] = STUCK_FRICTION
            try:
                angle = doors.sweep_door(env, geo, grip, doors.DOOR_OPEN)
            finally:
                env.model.dof_frictionloss[dof] = friction
            # The hinge's hold-open friction keeps the door where the hand leaves it.
            doors.let_go(env, grip)
            env.settle(0.5)
            arm.tuck(env)
            if angle >= OPENED or angle < start + math.radians(5):
                break
        angle = env.door_angle(door)
        if angle < OPENED:
            return self._fail(Outcome.EXECUTION_FAILED, f"door did not open (angle {math.degrees(angle):.0f} deg)")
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
        # From a stance outside its swing: a wide-open door's handle faces away, so the hand pushes
        # it by its free edge (beside a wall to ``EDGE_HANDOVER``), then pulls it shut by its handle.
        # The first push is from the stance it was opened from.
        for pushes in range(CLOSE_PUSHES):
            start = env.door_angle(door)
            if start <= checks.DOOR_SHUT:
                break
            by_edge = start > EDGE_GRIP
            arm.tuck(env)
            stance_pose = doors.stance_to_close(env, geo, start, by_edge) if pushes else geo.outside
            if not base.drive_to(env, stance_pose, **self._carrying_drive()):
                return self._fail(Outcome.EXECUTION_FAILED, "cannot reach the door stance")
            grip = doors.grip_edge(env, geo) if by_edge else doors.grip_handle(env, geo)
            if grip is None:
                arm.tuck(env)
                return self._fail(Outcome.EXECUTION_FAILED, f"{'door edge' if by_edge else 'handle'} out of reach")
            # Beside a wall, by the edge only part of the way: pinched all the way shut, the fingers
            # would end up in the gap between the door and the wall.
            handover = EDGE_HANDOVER if by_edge and doors.edge_closes_by_a_wall(env, geo) else 0.0
            doors.sweep_door(env, geo, grip, handover, by_edge=by_edge)
            doors.let_go(env, grip)
            arm.tuck(env)
            env.settle(0.5)
            if env.door_angle(door) > start - math.radians(5) and pushes:
                break  # no headway from the stance chosen for this angle either
        if not checks.door_shut(env, door):
            return self._fail(Outcome.POSTCONDITION_FAILED,
                              f"door not shut (angle {math.degrees(env.door_angle(door)):.1f} deg)")
        return Outcome.SUCCEEDED
