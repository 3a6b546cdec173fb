"""The base: obstacle footprints, collision-free routes and driving under physics."""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from reasoner.execution.motions.actuation import actuator, ramp, seconds, step
from reasoner.execution.motions.kinematics import Pose
from sim import robot
from sim.env import HomeEnv

if TYPE_CHECKING:
    from reasoner.execution.motions.doors import HandleGrip

#: Base speed (m/s) and turn rate (rad/s) that set how long a drive segment takes.
BASE_SPEED = 0.6
BASE_TURN = 1.2
#: Peak acceleration (m/s^2) of the base, also at the tray's distance from the centre when turning: a
#: bottle standing on the tray tips over at g * radius / half height, about 2.7 m/s^2.
BASE_ACCEL = 1.0
#: Peak acceleration (m/s^2) while something is on the tray: an object too big to sit between the
#: tray's rims rests on them and slides off them sideways at BASE_ACCEL (a baseball glove did).
CARRY_ACCEL = 0.5
#: Drives along a fresh route before a base pose counts as not reached.
DRIVE_TRIES = 2
#: Clearance kept between the base and furniture when planning a route (m).
CLEARANCE = 0.06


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


#: Half the size (m) of a door handle's footprint: the bar and its posts stand 9 cm out of a shut
#: fridge's front, at the height of the tucked arm.
HANDLE_HALF = 0.02


def footprints(env: HomeEnv) -> list[Footprint]:
    """Everything the base must keep clear of where it is now (doors move, so ask each time): the
    furniture, open door panels and door handles."""
    out = [Footprint((f.pose[0], f.pose[1]), f.pose[2], (f.size[0] / 2, f.size[1] / 2)) for f in env.home.furniture]
    handles = []
    for d in env.home.doors:
        handle = env.door_handle_pose(d.id)
        handles.append(Footprint((float(handle[0]), float(handle[1])), 0.0, (HANDLE_HALF, HANDLE_HALF)))
    return out + door_panels(env) + handles


def door_panels(env: HomeEnv) -> list[Footprint]:
    """The footprints of the open door panels where they are now."""
    out = []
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


def free_at(env: HomeEnv, x: float, y: float, margin: float = 0.0) -> bool:
    """The base fits at (x, y), ``margin`` clear of furniture, open doors and walls."""
    return _free(env, footprints(env), x, y, margin)


def _segment_free(env: HomeEnv, obstacles: list[Footprint], a, b, margin: float,
                  ends: Sequence[tuple[float, float]] = ()) -> bool:
    """The base fits all along a to b, ``margin`` clear (but only itself near the points ``ends``)."""
    n = max(2, int(math.dist(a, b) / 0.05))
    near_end = margin + 0.1
    for i in range(n + 1):
        x, y = a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n
        m = 0.0 if any(math.dist((x, y), e) < near_end for e in ends) else margin
        if not _free(env, obstacles, x, y, m):
            return False
    return True


def route(env: HomeEnv, goal: tuple[float, float], grid: float = 0.2,
          overhang: float = 0.0) -> list[tuple[float, float]] | None:
    """A collision-free polyline for the base from where it is to ``goal`` (grid search, then shortcuts).

    Start and goal may lie close to furniture (approach poses do); the clearance applies between them
    (a handle or a door's edge sticks out of a footprint, and what the tray carries out over the
    base's front). ``overhang``: how far (m) what the robot carries sticks out beyond its base; on
    the way it is kept clear too (it is over the furniture's edge at a stance, where it was picked
    up).
    """
    margin = CLEARANCE + overhang
    obstacles = footprints(env)
    x0, y0, _ = env.base_pose()
    start = (x0, y0)
    ends = (start, tuple(goal))
    if _segment_free(env, obstacles, start, goal, margin, ends):
        return [start, goal]
    W, D = env.home.room_size
    nx, ny = int(W / grid), int(D / grid)
    cells = {(i, j): ((i + 0.5) * grid, (j + 0.5) * grid) for i in range(nx) for j in range(ny)}
    free = {k for k, p in cells.items() if _free(env, obstacles, p[0], p[1], margin)}

    def links(p):  # free cells that the point sees within two cells
        return [k for k in free if math.dist(cells[k], p) < 2.5 * grid
                and _segment_free(env, obstacles, p, cells[k], margin, ends)]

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
        while j > i + 1 and not _segment_free(env, obstacles, path[i], path[j], margin, ends):
            j -= 1
        out.append(path[j])
        i = j
    return out


def drive_segment(env: HomeEnv, goal: Pose, grip: HandleGrip | None = None,
                  duration: float | None = None, accel: float = BASE_ACCEL) -> None:
    """Drive the base actuators to ``goal`` along a straight line (smoothstep, peak acceleration
    ``accel``), stepping physics."""
    acts = [actuator(env, j) for j in robot.BASE_JOINTS]
    start = np.array(env.base_pose())
    g = np.array([goal[0], goal[1], start[2] + math.remainder(goal[2] - start[2], 2 * math.pi)])
    if duration is None:
        dist, turn = float(np.linalg.norm(g[:2] - start[:2])), abs(g[2] - start[2])
        # A smoothstep over T peaks at 6 d / T^2: keep that under ``accel``.
        duration = max(0.5, dist / BASE_SPEED, turn / BASE_TURN, math.sqrt(6 * dist / accel),
                       math.sqrt(6 * turn * robot.TRAY_SPOT[0] / accel))
    # The targets move on at every step: a position servo as stiff as the base's, handed targets far
    # apart (a long drive in a few dozen pieces), jerks the base, and what stands on the tray tips.
    ramp(env, acts, start, g, seconds(env, duration), 1, grip)
    step(env, seconds(env, 0.3), grip)


def drive_to(env: HomeEnv, goal: Pose, tolerance: float = 0.05, overhang: float = 0.0,
             accel: float = BASE_ACCEL) -> bool:
    """Drive along a collision-free route to a base pose (what it carries ``overhang`` beyond the
    base kept clear too, where a route allows; peak acceleration ``accel``); True when the base got
    there. A base knocked off its line (it started against a wall, say, and turned driving off) tries
    once more from where it ended up."""
    for _ in range(DRIVE_TRIES):
        path = route(env, (goal[0], goal[1]), overhang=overhang) if overhang > 0 else None
        path = path or route(env, (goal[0], goal[1]))
        if path is None:
            return False
        for k, p in enumerate(path[1:], start=1):
            yaw = goal[2] if k == len(path) - 1 else env.base_pose()[2]
            drive_segment(env, (p[0], p[1], yaw), accel=accel)
        x, y, yaw = env.base_pose()
        if math.hypot(x - goal[0], y - goal[1]) < tolerance and abs(math.remainder(yaw - goal[2], 2 * math.pi)) < 0.1:
            return True
    return False
