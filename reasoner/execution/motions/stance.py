"""Where the base stands to work at a point on a piece of furniture (pure geometry over the home's
footprints, no physics).

A furniture's approach pose faces the middle of its front. A table 1.4 m long, a sofa 1.7 m long or
an object at the far side of a table is out of the arm's reach (0.8 m) from there, so the robot steps
to a *stance*: facing one side of the furniture's footprint, straight in front of the point (or a
little to either side of it), a small gap from the edge. The sides are all four where the furniture and the
room allow (a table with chairs at its ends is reached from its long sides; a sofa, with armrests
and a backrest against the wall, only from the front; a cabinet's levels through its front). ``stances`` lists the free ones, best first; whether the arm reaches the point from
one (with the grasp it would use there) is the caller's test (``kinematics.solve_level``).
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

from reasoner.execution.motions import base
from reasoner.execution.motions.kinematics import Pose
from sim import robot
from sim.env import HomeEnv
from sim.world import Furniture, Region

#: Gaps (m) between the base's rim and the furniture's edge, tried in order after the approach
#: pose's own gap: nearer reaches deeper, a little back leaves the elbow room over the edge.
GAPS = (0.05, 0.02, 0.12)
#: Sideways offsets (m) of the base from straight in front of the point, tried in this order (a
#: chair or a door beside the point can leave no room straight in front of it).
LATERAL = (0.0, 0.12, -0.12, 0.25, -0.25)
#: A surface on top is reached over a side of the footprint when it comes this near (m) to it.
OPEN_EDGE = 0.06
#: Clearance (m) the base keeps from other furniture, open doors and walls at a stance.
MARGIN = 0.01


def _open_sides(f: Furniture, region: Region, front_only: bool) -> Iterator[tuple[tuple[float, float], tuple[float, float], float]]:
    """The sides of the furniture's footprint the region is reached over: each one's middle, outward
    normal and half length. A surface on top is reached over every side it comes up to (within
    ``OPEN_EDGE``: nothing of the furniture, an armrest or a backrest, rises between); a level
    inside, ``front_only`` (a board above it), through the front, the side the approach pose faces; a
    basin open above (a sink's), over every side, its rims as high as the furniture."""
    x, y, yaw = f.pose
    c, s = math.cos(yaw), math.sin(yaw)
    hw, hd = f.size[0] / 2, f.size[1] / 2
    # The region's box in the furniture's frame (its axes are the furniture's, or turned by 90 deg).
    dx, dy = region.center[0] - x, region.center[1] - y
    cu, cv = c * dx + s * dy, -s * dx + c * dy
    turn = region.yaw - yaw
    hu = abs(math.cos(turn)) * region.half_extents[0] + abs(math.sin(turn)) * region.half_extents[1]
    hv = abs(math.sin(turn)) * region.half_extents[0] + abs(math.cos(turn)) * region.half_extents[1]
    front = None
    if f.approach is not None:
        au, av = c * (f.approach[0] - x) + s * (f.approach[1] - y), -s * (f.approach[0] - x) + c * (f.approach[1] - y)
        front = (0, 1 if av > 0 else -1) if abs(av) / hd >= abs(au) / hw else (1 if au > 0 else -1, 0)
    for (nu, nv), half, depth, gap in (((0, -1), hw, hd, hd + (cv - hv)), ((0, 1), hw, hd, hd - (cv + hv)),
                                       ((1, 0), hd, hw, hw - (cu + hu)), ((-1, 0), hd, hw, hw + (cu - hu))):
        if front_only and (nu, nv) != front or region.relation != "inside" and gap > OPEN_EDGE:
            continue
        nx, ny = c * nu - s * nv, s * nu + c * nv
        yield (x + nx * depth, y + ny * depth), (nx, ny), half


def _approach_gap(f: Furniture) -> float | None:
    """How far the approach pose's rim stands off the footprint (m), if it has one."""
    if f.approach is None:
        return None
    fp = base.Footprint((f.pose[0], f.pose[1]), f.pose[2], (f.size[0] / 2, f.size[1] / 2))
    return max(fp.distance(f.approach[0], f.approach[1]) - robot.BASE_RADIUS, 0.0)


def stances(env: HomeEnv, region: Region, point: Sequence[float], near: Pose | None = None) -> list[Pose]:
    """Free base poses facing a side of the region's furniture near ``point`` (a map point in the
    region), over the sides it is reached across (``_open_sides``), best first: the side nearest the point, the gap the approach pose keeps before smaller and larger
    ones, straight in front of the point before beside it, and, at equal rank, nearest ``near``
    (where the base is)."""
    furniture = env.home.furniture_by_id(region.furniture)
    gaps = tuple(dict.fromkeys(g for g in (_approach_gap(furniture), *GAPS) if g is not None))
    ranked: list[tuple[tuple[float, ...], Pose]] = []
    for (cx, cy), (nx, ny), half in _open_sides(furniture, region, not env.home.open_above(region)):
        tx, ty = -ny, nx  # along the side
        along = (point[0] - cx) * tx + (point[1] - cy) * ty
        inward = -((point[0] - cx) * nx + (point[1] - cy) * ny)  # how far in from this side
        yaw = math.atan2(-ny, -nx)
        for g_rank, gap in enumerate(gaps):
            out = robot.BASE_RADIUS + gap
            for l_rank, lateral in enumerate(LATERAL):
                s = max(-half, min(half, along + lateral))
                x, y = cx + tx * s + nx * out, cy + ty * s + ny * out
                if not base.free_at(env, x, y, MARGIN):
                    continue
                travel = math.hypot(x - near[0], y - near[1]) if near is not None else 0.0
                ranked.append(((round(inward, 2), g_rank, l_rank, travel), (x, y, yaw)))
    ranked.sort(key=lambda r: r[0])
    return [pose for _, pose in ranked]
