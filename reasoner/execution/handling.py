"""The hand's part of picking and placing: holding an item with its grasp (``grasps``), standing it
on the tray and taking it off again, setting it down in a region and leaving it there.

``Hand`` keeps what the executor's actions share about the items: each one's geometry (the KB's
class geometry, else the sim kind), the grasp it was picked with (it lies on the tray that way) and
how far short of its axis the hand holds it. The executor (``mujoco_executor``) decides where the
base goes and what counts as success; the motions are ``motions.*``.
"""
from __future__ import annotations

import math
import numpy as np

from reasoner.execution import grasps
from reasoner.execution.free_place import GeometryMap, geometry_of, object_yaw
from reasoner.execution.motions import actuation, arm, base, grasping, kinematics
from reasoner.execution.motions.kinematics import Pose
from sim import robot as robot_model
from sim.env import HomeEnv
from sim.world import Region

#: Horizontal wrist distance from the shoulder (m) when reaching into a cabinet level: the arm (0.8 m)
#: almost straight.
INSERT_REACH = 0.72
#: How far above its spot a held item is carried in (m): clear of the spot's surface, and low enough
#: under a shelf above for the forearm.
INSERT_ABOVE = 0.03
#: How high above its spot (m) an item held from the side is carried in over an open surface.
SIDE_RISE = 0.1
#: How far above the rim of a basin (m) the bottom of an item carried into it passes.
RIM_CLEARANCE = 0.05
#: How far back from its work pose the robot takes an item off its tray (m), or less where furniture
#: behind it leaves less room (the coffee table behind the desk's work pose).
STANDOFF = 0.3
STANDOFF_LEAST = 0.12
#: Back at least this far (m), the robot may also stand off shifted sideways by one of these (m).
STANDOFF_NEAR = 0.22
STANDOFF_SIDES = (0.15, 0.3)
#: How far (m) each finger comes in beside an item taken off the tray (from above).
TRAY_TAKE_CLEARANCE = 0.012
#: A wrist this far (m) below the lowest shoulder, in a cabinet level, is reached with the elbow low.
LOW_SHELF = 0.25
#: How near (m) its target the hand must get an item to let go of it: farther than a grasp may be
#: (an arm stretched into a shelf stops a few centimetres short); the place's checks then say
#: whether it stands where it should.
PLACE_TOLERANCE = 0.05


def through_front(env: HomeEnv, region: Region) -> bool:
    """A level inside its furniture with a board above it (a cabinet's, a shelf's): reached straight in
    through the front, not from above (``Home.open_above``)."""
    return not env.home.open_above(region)


class Hand:
    """Picking up, carrying on the tray and setting down items in ``env`` (see the module doc)."""

    def __init__(self, env: HomeEnv, geometry: GeometryMap | None = None) -> None:
        self.env = env
        self.geometry = dict(geometry or {})  # item -> (shape, size): the KB's class geometry
        self.grasps: dict[str, grasps.Grasp] = {}  # the grasp each item was picked with
        self.short = 0.0  # how far short of its axis the hand holds what it holds from the side

    def standoff(self, work):
        """The pose back from ``work`` where the robot works over its tray: ``STANDOFF`` straight back,
        else as far back as ``STANDOFF_NEAR`` with the base shifted sideways (``STANDOFF_SIDES``), else
        straight back as far as there is room for the base (the least: ``STANDOFF_LEAST``). At the
        desk with a bookshelf behind the base, 12 cm straight back left the elbow over the desk's edge:
        lowering a banana to the tray, the forearm came down on the desk top."""
        straight = [(float(b), 0.0) for b in np.linspace(STANDOFF, STANDOFF_LEAST, 7)]
        first = [c for c in straight if c[0] >= STANDOFF_NEAR - 1e-9]
        shifted = [(b, side * sign) for b, _ in first for side in STANDOFF_SIDES for sign in (1.0, -1.0)]
        for back, side in first + shifted + straight[len(first):]:
            pose = kinematics.base_point(work, -back, side, 0.0)[:2] + (work[2],)
            way = kinematics.base_point(work, -back / 2, side / 2, 0.0)
            if base.free_at(self.env, pose[0], pose[1]) and base.free_at(self.env, way[0], way[1]):
                return pose
        return pose

    def shape(self, item: str) -> tuple[str, tuple[float, ...], grasps.Grasp]:
        """The item's shape, size and grasp: the one it was picked with (it lies on the tray that way)."""
        shape, size = geometry_of(self.env, item, self.geometry)
        return shape, size, self.grasps.get(item) or grasps.choose_grasp(shape, size)

    def take(self, item: str, at, shape: str, size, grasp: grasps.Grasp) -> bool:
        """Hold the item whose grasp point (on its axis) is ``at`` with its grasp: from above, or from
        the side, closing across whatever extent of it faces the fingers from the shoulder of the
        base as it is, short of its axis if it is wide."""
        env = self.env
        h = grasps.footprint(shape, size)[2] / 2
        yaw = object_yaw(env, item)
        if grasp.top:
            # Round, any way across will do: across the arm's plane, so the fingers leave along it
            # clear of the object's sides (pointing down in a shelf, the hand may have no room to rise).
            closing = yaw + grasp.across
            x, y, base_yaw = env.base_pose()
            on_tray = math.hypot(at[0] - x, at[1] - y) < robot_model.BASE_RADIUS
            if shape != "box":  # on the tray, as it was set down there (``_tray_target``)
                closing = base_yaw if on_tray else kinematics.heading_to(env.base_pose(), at) + math.pi / 2
            opening = grasp.opening
            if on_tray:
                # Where the robot set it down itself, the fingers need not come in as wide as for an
                # object only seen: narrower, the one nearest the torso keeps clear of it (a potted plant
                # that fills the tray's depth: the rear finger came down on the torso column).
                opening = min(opening, max(grasp.width / 2 + TRAY_TAKE_CLEARANCE - robot_model.FINGER_INNER,
                                           grasp.close + 0.005))
            return grasping.pinch_at(env, item, at, h, opening, grasp.close, closing)
        heading = kinematics.heading_to(env.base_pose(), at)
        offset, width = grasps.side_fit(shape, size, grasp.hold, grasps.extent_along(shape, size, heading - yaw),
                                        grasps.extent_along(shape, size, heading + math.pi / 2 - yaw))
        fingers = grasps.fingers_for(width)
        if fingers is None:
            return False
        self.short = offset
        at = np.asarray(at, dtype=float) - offset * np.array([math.cos(heading), math.sin(heading), 0.0])
        return grasping.grasp_at(env, item, at, h, *fingers, short=offset)

    def tray_target(self, shape: str, size, grasp: grasps.Grasp) -> tuple[tuple[float, float, float], float]:
        """Where the grasp site sets the item down on the tray, and (held from above) the map yaw the
        fingers close along there."""
        length, width, height = grasps.footprint(shape, size)
        # Held from above it lies across the tray (``grasping.tray_lie``); from the side its length
        # points forwards.
        turn, across, depth = grasping.tray_lie(length, width) if grasp.top else (0.0, width, length)
        # Held short of its axis, the object stands that much ahead of the hand: its centre on the spot.
        short = 0.0 if grasp.top else self.short
        # Pinched from above with the fingers closing along the base, the one behind needs room before the
        # torso: a backpack lying on the rims 3 mm from the plate's back edge was set down, but the hand
        # coming down to take it off again met the torso column.
        least = grasping.finger_room(grasp.opening, turn + math.pi / 2) if grasp.top else 0.0
        point = grasping.tray_point(self.env, height / 2, grasp.hold, grasping.tray_height(across, depth), short,
                                    depth, least)
        return point, self.env.base_pose()[2] + turn + math.pi / 2

    def onto_tray(self, item: str, shape: str, size, grasp: grasps.Grasp, work) -> bool:
        """From holding the item over where it was: onto the tray. The robot first backs off from the
        furniture: the elbow sticks out ahead of the base while the hand works over the tray (held from
        the side, lowered onto it from a stance close to a counter, the elbow pushed against the
        counter's edge and shoved the base back 12 cm: the hand let go beyond the tray's front)."""
        env = self.env
        grasping.lift_off(env)
        base.drive_segment(env, self.standoff(work))
        if not grasp.top:
            return grasping.put_down(env, self.tray_target(shape, size, grasp)[0], lift=False, opening=grasp.opening)
        return grasping.set_down_from_above(env, *self.tray_target(shape, size, grasp), grasp.opening)

    def let_go(self, grasp: grasps.Grasp) -> None:
        """After a miss: open the fingers as wide as they came in (closed on a wide object, the normal
        opening would still hold it, and drag it along), then tuck."""
        actuation.gripper(self.env, max(grasp.opening, robot_model.GRIPPER_OPEN), 0.15)
        # Straight up off it first: tucking from down beside it, the fingers dragged a knife off the
        # coffee table.
        site = self.env.grasp_site_pose()[0]
        arm.reach(self.env, site + np.array([0.0, 0.0, grasping.TOP_RISE]), 0.3)
        arm.tuck(self.env)
        actuation.gripper(self.env, robot_model.GRIPPER_OPEN, 0.1)

    def closing_now(self) -> float:
        """The map yaw the fingers close along now (the gripper's y axis)."""
        _, rot = self.env.grasp_site_pose()
        return math.atan2(rot[1, 1], rot[0, 1])

    def place_work_pose(self, work: Pose, region: Region, target, grasp: grasps.Grasp) -> Pose:
        """Where the base stands to set an item down at ``target``: the location's work pose ``work``,
        or, into a cabinet level, farther back so the arm goes in almost straight (bent at the elbow,
        it would put the elbow or the forearm on the shelf board above or below)."""
        if not through_front(self.env, region):
            return work
        c, s_ = math.cos(work[2]), math.sin(work[2])
        along = (target[0] - work[0]) * c + (target[1] - work[1]) * s_
        # The wrist is HAND behind a level hand's grasp site, right above a hand pointing down. Below
        # the lowest shoulder, the arm reaches less far out the lower the wrist is.
        hand = 0.0 if grasp.top else robot_model.HAND
        drop = kinematics.SHOULDER[1] + robot_model.TORSO_RANGE[0] - (target[2] + robot_model.HAND - hand)
        arm_length = 0.95 * (robot_model.UPPER_ARM + robot_model.FOREARM)
        out = min(INSERT_REACH, math.sqrt(max(arm_length ** 2 - max(drop, 0.0) ** 2, 0.0)))
        back = along - (out + hand + kinematics.SHOULDER[0])
        return (work[0] + back * c, work[1] + back * s_, work[2])

    def set_down(self, item: str, target, yaw: float, grasp: grasps.Grasp, region, work, standoff) -> bool:
        """Holding the item at the stand-off pose: lift it off the tray, bring it to where it goes in
        before the spot, drive in with the arm held still, set it down at ``target`` (turned to
        ``yaw`` when held from above), let go, back out."""
        env = self.env
        shape = geometry_of(env, item, self.geometry)[0]
        if not grasp.top and self.short:  # held short of its axis: the hand stops short of the spot
            heading = kinematics.heading_to(work, target)
            target = (target[0] - self.short * math.cos(heading), target[1] - self.short * math.sin(heading), target[2])
        # Into a level: just above the spot's height, the shoulder at the wrist's height, so the
        # forearm passes under a shelf above (held higher, it slopes up onto the shelf's front edge).
        # Onto an open surface: in high over it, then down.
        # Held from the side onto an open surface: in over it at a height clear of what stands there
        # (level and low, the hand would sweep the neighbours of a crowded table), then down.
        front = through_front(self.env, region)
        if front:
            back, up = 0.1, INSERT_ABOVE
        else:
            back, up = (0.05, grasping.TOP_RISE) if grasp.top else (0.05, SIDE_RISE)
            if region.relation == "inside":  # down into a basin: the item carried in clear of its rim
                rim = self.env.home.furniture_by_id(region.furniture).size[2]
                up = max(up, rim + RIM_CLEARANCE - region.floor_z)
        pre = kinematics.side_approach_from(work, target, back, up)
        u, v, z = kinematics.to_base(work, pre)
        wrist = z + (robot_model.HAND if grasp.top else 0.0)
        torso = float(np.clip(wrist - kinematics.SHOULDER[1], *robot_model.TORSO_RANGE))
        roll = None
        if grasp.top:
            # The fingers keep their hold on the item: turn them by as much as the item must turn.
            closing = self.closing_now() + (yaw - object_yaw(env, item))
            if shape != "box":  # round: across the arm's plane at the spot (see ``_take``)
                closing = kinematics.heading_to(work, target) + math.pi / 2
            held = kinematics.base_point(standoff, u, v, z)
            roll = kinematics.roll_for(kinematics.heading_to(standoff, held), closing,
                                       near=float(env.data.ctrl[actuation.actuator(env, robot_model.ARM_JOINTS[-1])]))
        # Into a cabinet level far below the lowest shoulder, the elbow goes low: the upper arm steep
        # outside, the forearm level under the shelf board above.
        low = front and kinematics.SHOULDER[1] + robot_model.TORSO_RANGE[0] - wrist > LOW_SHELF
        if not grasping.lift_off(env):
            return False
        # Where the elbow chosen misses the approach pose, the other way may not: near the border (a ball
        # on the fridge's lowest shelf, 0.45 m up) the low elbow runs out of reach 7 cm short.
        for elbow in (("low", None) if low else (None, "low") if front else (None,)):
            if arm.reach(env, kinematics.base_point(standoff, u, v, z), 0.8, torso=torso, roll=roll,
                         elbow=elbow) < 0.05:
                break
        else:
            return False
        base.drive_segment(env, work)
        final = None if roll is None else kinematics.roll_for(kinematics.heading_to(work, target), closing, near=roll)
        if arm.reach(env, target, 0.6, roll=final, elbow=elbow) >= PLACE_TOLERANCE:
            base.drive_segment(env, standoff)
            return False
        env.release()
        actuation.gripper(env, grasp.opening, 0.2)
        if grasp.top:
            # Pointing down, the fingers reach down beside the object: straight up off it first (as far
            # as a shelf above leaves room), then back; sideways, they would drag it along.
            top = region.floor_z + 2 * region.half_extents[2] if front else math.inf
            up = min(grasps.TOP_DEPTH + 0.03, top - (target[2] + robot_model.HAND + 0.05))
            if up > 0.0:
                arm.reach(env, (target[0], target[1], target[2] + up), 0.4)
            pre = (pre[0], pre[1], max(pre[2], target[2] + up))
        arm.reach(env, pre, 0.4)
        base.drive_segment(env, standoff)
        return True
