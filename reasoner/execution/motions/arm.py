"""The arm under physics: straight-line reaches with the hand level, tucking for driving and carrying."""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from reasoner.execution.motions.actuation import ARM_AND_TORSO, actuator, move_joints, seconds, step
from reasoner.execution.motions.base import footprints
from reasoner.execution.motions.kinematics import SHOULDER, Pose, base_point, solve_level
from sim import robot
from sim.env import HomeEnv

if TYPE_CHECKING:
    from reasoner.execution.motions.doors import HandleGrip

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


def hand_pitch(env: HomeEnv) -> float:
    """The pitch the arm is commanded to hold the hand at (0 level, pi/2 pointing down)."""
    lift, elbow, wrist, roll = (env.data.ctrl[actuator(env, n)] for n in robot.ARM_JOINTS[1:])
    return lift + elbow + wrist


def _working(env: HomeEnv) -> bool:
    """The arm is commanded to a working pose, hand level or pointing down (read from the actuator
    targets, not the joints, so a hand sagging under a load or pushed by a contact does not count as
    tucked)."""
    roll = env.data.ctrl[actuator(env, robot.ARM_JOINTS[-1])]
    pitch = hand_pitch(env)
    return (abs(pitch) < 0.05 and abs(roll) < 0.05) or abs(pitch - math.pi / 2) < 0.05


def reach(env: HomeEnv, target: Sequence[float], duration: float = 0.8, grip: HandleGrip | None = None,
          base: Pose | None = None, torso: float | None = None, elbow: str | None = None,
          pitch: float | None = None, roll: float | None = None) -> float:
    """Move the grasp site along a straight line to ``target`` (hand level) under physics.

    The line is followed by solving at points 2 cm apart, so the hand does not sweep through what
    is in front of it. From a non-working pose (tucked) the arm first unfolds, to a level hand.
    ``torso`` (a height), ``pitch`` and ``roll`` of the hand (``kinematics.solve_level``) are reached
    gradually along the line; the torso is free without one, the hand keeps its pitch and roll.
    Returns the distance left to the target (inf when some point is out of reach).
    """
    base = base or env.base_pose()
    if not _working(env):
        for q in _unfold(_free_side(env)):
            move_joints(env, q, 0.5, grip, hold=0.02)
    start = env.grasp_site_pose()[0]
    goal = np.asarray(target, dtype=float)
    near = [env.data.ctrl[actuator(env, j)] for j in ARM_AND_TORSO]
    t0, p0, r0 = near[0], hand_pitch(env), near[-1]
    p1, r1 = (p0 if pitch is None else pitch), (r0 if roll is None else roll)
    # Points 2 cm apart along the line, and no more than 0.1 rad of turn of the hand between two.
    n = max(1, int(np.linalg.norm(goal - start) / 0.02), int(abs(p1 - p0) / 0.1), int(abs(r1 - r0) / 0.1))
    plan = []
    for i in range(1, n + 1):
        q = solve_level(base, start + (goal - start) * i / n, near=near,
                        torso=None if torso is None else t0 + (torso - t0) * i / n, elbow=elbow,
                        pitch=p0 + (p1 - p0) * i / n, roll=r0 + (r1 - r0) * i / n)
        if q is None:
            return math.inf
        plan.append(q)
        near = q
    acts = [actuator(env, j) for j in ARM_AND_TORSO]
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
    if _working(env):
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
        reach(env, (back[0], back[1], z), 0.3 if abs(hand_pitch(env)) < 0.05 else 0.6, pitch=0.0, roll=0.0)
        side = _free_side(env)
        reach(env, base_point(env.base_pose(), SHOULDER[0], side * 0.45, z), 0.5)
        for q in reversed(_unfold(side)):
            move_joints(env, q, duration, hold=0.02)
    move_joints(env, CARRY, duration)

