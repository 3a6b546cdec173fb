"""The physics executor: the state machine's actions carried out by the robot in the MuJoCo home.

Names are the sim's own: a spot is a region id (``fridge_shelf_1``), a location a furniture id
(``fridge``) or the robot's start (any other name), a door a sim door id, an item an object id.
Every outcome is decided by looking at the physics state after acting (``checks``), with the
taxonomy of ``statemachine.Outcome``:

* pick: not at the location / item not in its spot -> PRECONDITION_FAILED; grasp missed ->
  EXECUTION_FAILED; not on the tray afterwards -> POSTCONDITION_FAILED;
* place: spot seen occupied (another object's centre in the region) -> PRECONDITION_FAILED; cannot
  reach -> EXECUTION_FAILED; not at rest in the region after settling -> POSTCONDITION_FAILED;
* open: the door did not swing open -> EXECUTION_FAILED; close: not shut -> POSTCONDITION_FAILED.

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

from reasoner.execution import checks, motions
from reasoner.execution.action_log import ActionLog
from reasoner.execution.statemachine import Outcome
from sim.env import HomeEnv

#: How far off (m) a mis-perceived object is believed to be.
MISS_OFFSET = 0.13
#: Hinge friction (N m) of a stuck door: far above what the grip can pull before slipping.
STUCK_FRICTION = 200.0
#: A door counts as opened when it swung at least this far (rad).
OPENED = math.radians(60)
#: The base is "at" a furniture location within this distance of its approach pose (m).
AT_LOCATION = 0.7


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

    def _place_point(self, region_id: str, item: str) -> tuple[float, float, float]:
        """Where to stand the item in a region: the front half, at the support surface."""
        r = self.home.region(region_id)
        h = self.home.object(item).kind.half_height
        v = -min(0.5 * r.half_extents[1], 0.12)
        return r.to_world(0.0, v, r.floor_z + h + motions.GRASP_HIGH + 0.01)

    # -- actions ---------------------------------------------------------------------------------------
    @_logged
    def move_to(self, robot: str, origin: str, target: str) -> Outcome:
        if not self._at(origin):
            return self._fail(Outcome.PRECONDITION_FAILED, f"robot not at {origin}")
        goal = self._approach(target)
        if goal is None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"no base pose for {target}")
        motions.tuck(self.env)
        if not motions.drive_to(self.env, goal):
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
        if not self._at(location) or self.carrying is not None or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, "not at the location or hands/tray full")
        pos, _ = env.object_pose(item)
        if not checks.in_region(self.home.region(spot), pos):
            return self._fail(Outcome.PRECONDITION_FAILED, f"{item} not in {spot}")
        seen = self._perceive(item) + np.array([0.0, 0.0, motions.GRASP_HIGH])
        if not motions.grasp_at(env, item, seen):
            motions.gripper(env, motions.robot.GRIPPER_OPEN, 0.1)
            motions.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, "grasp missed")
        kind = self.home.object(item).kind
        ok = motions.put_down(env, motions.tray_point(env, kind.half_height))
        motions.tuck(env)
        env.settle(0.3)
        if not ok or not motions.on_tray(env, item):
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
        seen = checks.objects_in(env, region, exclude=(item,))
        if seen:
            return self._fail(Outcome.PRECONDITION_FAILED, f"{spot} occupied by {', '.join(seen)}")
        tray_pos, _ = env.object_pose(item)
        if not motions.grasp_at(env, item, tray_pos + np.array([0.0, 0.0, motions.GRASP_HIGH])):
            motions.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"could not take {item} from the tray")
        ok = motions.put_down(env, self._place_point(spot, item))
        if not ok:  # put it back on the tray so the robot still carries it
            motions.put_down(env, motions.tray_point(env, self.home.object(item).kind.half_height))
            motions.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"cannot reach {spot}")
        self.carrying = None
        motions.tuck(env)
        env.settle(0.8)
        if not checks.resting_in(env, item, region):
            pos, _ = env.object_pose(item)
            return self._fail(Outcome.POSTCONDITION_FAILED, f"{item} not at rest in {spot} (at {np.round(pos, 3)})")
        return Outcome.SUCCEEDED

    def _grip_from_outside(self, geo):
        """Drive to the door's outer stance (outside its swing) and grip the handle: the grip, or the
        failure outcome (open, close and regrasp_handle all start this way)."""
        motions.tuck(self.env)
        if not motions.drive_to(self.env, geo.outside):
            return self._fail(Outcome.EXECUTION_FAILED, "cannot reach the door stance")
        grip = motions.grip_handle(self.env, geo)
        if grip is None:
            motions.tuck(self.env)
            return self._fail(Outcome.EXECUTION_FAILED, "handle out of reach")
        return grip

    def _door(self, door_id: str):
        return motions.door_geometry(self.env, door_id)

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
            angle = motions.sweep_door(env, geo, grip, motions.DOOR_OPEN)
        finally:
            env.model.dof_frictionloss[dof] = friction
        if angle < OPENED:
            motions.let_go(env, grip)
            env.settle(0.5)
            motions.tuck(env)
            return self._fail(Outcome.EXECUTION_FAILED, f"door did not open (angle {math.degrees(angle):.0f} deg)")
        # Hold the door while driving in front of the opening, then let it rest against the base.
        motions.drive_segment(env, geo.inside, grip, lambda a: geo.handle_at(
            motions.DOOR_OPEN + (motions.DOOR_HOLD - motions.DOOR_OPEN) * a), duration=2.5)
        motions.let_go(env, grip)
        motions.tuck(env)
        env.settle(0.5)
        angle = env.door_angle(door)
        if angle < OPENED - math.radians(15):
            return self._fail(Outcome.POSTCONDITION_FAILED, f"door fell shut (angle {math.degrees(angle):.0f} deg)")
        return Outcome.SUCCEEDED

    @_logged
    def regrasp_handle(self, robot: str, door: str, location: str) -> Outcome:
        """Recovery after a door did not open: back to the stance, check the handle is reachable."""
        env = self.env
        grip = self._grip_from_outside(self._door(door))
        if isinstance(grip, Outcome):
            return grip
        motions.let_go(env, grip)
        return Outcome.SUCCEEDED

    @_logged
    def close(self, robot: str, door: str, location: str) -> Outcome:
        env = self.env
        if not self._at(location) or env.held is not None:
            return self._fail(Outcome.PRECONDITION_FAILED, f"not at {location} or hand full")
        geo = self._door(door)
        if env.door_angle(door) > checks.DOOR_SHUT:
            # From in front of the opening the handle faces away: step back to the outer stance first.
            grip = self._grip_from_outside(geo)
            if isinstance(grip, Outcome):
                return grip
            motions.sweep_door(env, geo, grip, 0.0)
            motions.let_go(env, grip)
            motions.tuck(env)
            env.settle(0.5)
        if not checks.door_shut(env, door):
            return self._fail(Outcome.POSTCONDITION_FAILED,
                              f"door not shut (angle {math.degrees(env.door_angle(door)):.1f} deg)")
        return Outcome.SUCCEEDED
