"""Where the hand can be: the closed-form level-hand IK of torso + arm and base-frame conversions
(pure geometry, no physics)."""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from sim import robot

Pose = tuple[float, float, float]

SHOULDER = (robot.BASE_TO_TORSO[0] + robot.TORSO_TO_SHOULDER[0], robot.BASE_TO_TORSO[2] + robot.TORSO_TO_SHOULDER[2])
_LIMITS = {"shoulder_pan_joint": (-1.8, 1.8), "shoulder_lift_joint": (-1.5, 1.7), "elbow_flex_joint": (-3.0, 3.0),
           "wrist_flex_joint": robot.WRIST_FLEX_RANGE}
#: The wrist roll's joint limit, less a margin.
ROLL_LIMIT = 3.0


def solve_level(base: Pose, target: Sequence[float], near: Sequence[float] | None = None,
                torso: float | None = None, elbow: str | None = None, pitch: float = 0.0,
                roll: float = 0.0, accept: Callable[[tuple[float, ...]], bool] | None = None) -> tuple[float, ...] | None:
    """Torso + arm joints that put the grasp site at ``target`` with the hand level (fingers horizontal),
    or pitched down by ``pitch`` (pi/2: pointing straight down, for a pinch from above) and rolled by
    ``roll`` about its own axis (pointing down, that turns the fingers about the vertical:
    ``closing_yaw``).

    Why not ``sim.reach.solve_reach``: it solves position only, so a held bottle would tilt and fall
    over when set down. With the wrist flexed against the shoulder and elbow (and no roll) the hand
    stays level, which leaves a planar two-link problem with a closed form. Of the solutions (torso
    height, elbow high or low) the one nearest ``near`` (torso + arm joints) wins, so a path does not
    jump between branches; without ``near``, a comfortable mid-range reach with the elbow high.
    ``torso`` fixes the torso height instead of searching it; ``elbow="low"`` (or ``"high"``) takes
    that branch wherever it exists (reaching into a shelf, an elbow held high brings the forearm down
    onto the shelf above). ``accept``: only solutions it accepts (one clear of a door panel, say).
    """
    x, y, yaw = base
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    heading = math.atan2(target[1] - sy, target[0] - sx)
    pan = math.remainder(heading - yaw, 2 * math.pi)
    if not _LIMITS["shoulder_pan_joint"][0] <= pan <= _LIMITS["shoulder_pan_joint"][1]:
        return None
    # The wrist is HAND back along the hand from the grasp site: behind it when level, above it
    # when pointing down.
    rho = math.hypot(target[0] - sx, target[1] - sy) - robot.HAND * math.cos(pitch)
    lift = robot.HAND * math.sin(pitch)
    l1, l2 = robot.UPPER_ARM, robot.FOREARM
    best, best_score = None, math.inf
    heights = np.linspace(robot.TORSO_RANGE[0], robot.TORSO_RANGE[1], 21) if torso is None else [torso]
    for torso in heights:
        h = target[2] + lift - (SHOULDER[1] + torso)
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
            wrist = pitch - (alpha + beta)
            q = {"shoulder_lift_joint": alpha, "elbow_flex_joint": beta, "wrist_flex_joint": wrist}
            if any(not lo <= q[n] <= hi for n, (lo, hi) in _LIMITS.items() if n in q):
                continue
            cand = (float(torso), pan, alpha, beta, wrist, roll)
            if accept is not None and not accept(cand):
                continue
            score = abs(d - 0.6) + penalty if near is None else float(np.linalg.norm(np.subtract(cand, near)))
            if elbow is not None:
                score += penalty
            if score < best_score:
                best, best_score = cand, score
    return best



def arm_on_floor(base: Pose, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the shoulder, elbow and wrist of joints ``q`` (``solve_level``'s) stand over the floor
    (x, y): the arm is planar, all three lie on the line at the shoulder's pan, an elbow bent back
    past the hand beyond it."""
    x, y, yaw = base
    _, pan, alpha, beta = q[:4]
    shoulder = np.array([x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]])
    out = np.array([math.cos(yaw + pan), math.sin(yaw + pan)])
    elbow = shoulder + robot.UPPER_ARM * math.cos(alpha) * out
    return shoulder, elbow, elbow + robot.FOREARM * math.cos(alpha + beta) * out


def segment_distance(p: Sequence[float], q: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    """The distance (m) between segments pq and ab in the plane (0 where they cross)."""
    p, q, a, b = (np.asarray(v, dtype=float)[:2] for v in (p, q, a, b))

    def cross(o, u, v) -> float:
        return float((u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0]))

    def to_segment(x, u, v) -> float:
        uv = v - u
        t = float(np.clip(np.dot(x - u, uv) / (np.dot(uv, uv) or 1.0), 0.0, 1.0))
        return float(np.linalg.norm(x - (u + t * uv)))
    if cross(a, b, p) * cross(a, b, q) < 0 and cross(p, q, a) * cross(p, q, b) < 0:
        return 0.0
    return min(to_segment(p, a, b), to_segment(q, a, b), to_segment(a, p, q), to_segment(b, p, q))


def closing_yaw(heading: float, roll: float) -> float:
    """The map yaw of the fingers' closing direction for a hand pointing down, with the arm's plane at
    ``heading`` (map yaw from the shoulder) and the wrist rolled by ``roll``."""
    return heading + math.pi / 2 - roll


def roll_for(heading: float, closing: float, near: float = 0.0) -> float:
    """The wrist roll that closes the fingers along map yaw ``closing`` (either way round: the fingers
    are symmetric) with the arm's plane at ``heading``, the one nearest ``near`` within the joint."""
    r = heading + math.pi / 2 - closing
    options = [r + k * math.pi for k in range(-4, 5)]
    return min((o for o in options if abs(o) <= ROLL_LIMIT), key=lambda o: abs(o - near))


def heading_to(base: Pose, point: Sequence[float]) -> float:
    """The map yaw from the shoulder of a base at ``base`` to ``point``: the arm's plane."""
    x, y, yaw = base
    sx, sy = x + math.cos(yaw) * SHOULDER[0], y + math.sin(yaw) * SHOULDER[0]
    return math.atan2(point[1] - sy, point[0] - sx)


def base_point(pose: Pose, u: float, v: float, z: float) -> tuple[float, float, float]:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * u - s * v, y + s * u + c * v, z)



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
