"""The robot's patrols: a route of stops in front of furniture, the views it takes there, and their timing.

``PatrolPlan`` is fixed for a home (computed once from ``scenes/patrol.yaml``); ``timeline`` turns it into
the timed stops of one patrol, with where the base really stopped (ground truth) and where the robot
believed it was (the localization estimate that goes into the log).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from sim.env import head_angles_for
from sim.world import SCENES, Home

NS = 1_000_000_000


@dataclass(frozen=True)
class View:
    """One head pose held for ``dwell`` seconds: what it aims at (a region id, or None for a glance)."""

    target_region: str | None
    torso: float
    pan: float
    tilt: float


@dataclass(frozen=True)
class Stop:
    furniture: str
    approach: tuple[float, float, float]
    door: str | None
    views: tuple[View, ...]


@dataclass(frozen=True)
class PatrolPlan:
    times: tuple[tuple[int, int], ...]  # (hour, minute) of each daily patrol
    stops: tuple[Stop, ...]
    dock: tuple[float, float, float]
    config: dict

    @property
    def views_per_patrol(self) -> int:
        return sum(len(s.views) for s in self.stops)


def load_plan(home: Home, path: Path | None = None) -> PatrolPlan:
    """The patrol of ``home``: every furniture on the route, a view per region there plus glances."""
    cfg = yaml.safe_load((path or SCENES / "patrol.yaml").read_text())
    v = cfg["views"]
    stops = []
    for fid in cfg["route"]:
        f = home.furniture_by_id(fid)
        if f.approach is None:
            raise ValueError(f"patrol: {fid} has no approach pose")
        views = []
        for r in f.regions:
            torso = v["high_torso"] if r.floor_z > v["high_region_z"] else v["low_torso"]
            target = (r.center[0], r.center[1], r.floor_z + 0.08)
            pan, tilt = head_angles_for(f.approach, torso, target)
            views.append(View(r.id, torso, round(pan, 4), round(tilt, 4)))
        centre = (f.pose[0], f.pose[1], f.size[2] * 0.6)
        pan0, _ = head_angles_for(f.approach, v["low_torso"], centre)
        for g in v["glances"]:
            views.append(View(None, v["low_torso"], round(pan0 + g, 4), v["glance_tilt"]))
        stops.append(Stop(fid, f.approach, f.door.id if f.door else None, tuple(views)))
    times = tuple(tuple(int(x) for x in t.split(":")) for t in cfg["times"])
    return PatrolPlan(times, tuple(stops), home.dock, cfg)  # type: ignore[arg-type]


@dataclass(frozen=True)
class TimedView:
    view: View
    t_start_ns: int  # head settled: TF and joint states logged
    t_capture_ns: int  # the camera frame (detections, images)
    t_end_ns: int  # still there: TF and joint states logged again


@dataclass(frozen=True)
class TimedStop:
    stop: Stop
    true_pose: tuple[float, float, float]  # where the base is (map), ground truth
    estimate: tuple[float, float, float]  # the localization estimate (map)
    odom: tuple[float, float, float]  # odometry pose (odom frame)
    door_open_ns: tuple[int, int] | None  # door opened over [t0, t1] ...
    door_close_ns: tuple[int, int] | None  # ... and closed again over [t0, t1]
    views: tuple[TimedView, ...]


@dataclass(frozen=True)
class PatrolTimeline:
    start_ns: int
    end_ns: int
    stops: tuple[TimedStop, ...]


def compose(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """SE(2) composition a * b."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], math.remainder(a[2] + b[2], 2 * math.pi))


def inverse(a: tuple[float, float, float]) -> tuple[float, float, float]:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])


LOCALIZATION = ("realistic", "ideal")


def timeline(plan: PatrolPlan, start_ns: int, rng: np.random.Generator,
             localization: str = "realistic") -> PatrolTimeline:
    """The timed stops of one patrol starting at ``start_ns``, with docking and localization errors.

    ``localization="ideal"``: the estimate is the true pose and odometry does not drift (docking still errs).
    """
    if localization not in LOCALIZATION:
        raise ValueError(f"localization must be one of {', '.join(LOCALIZATION)}, not {localization!r}")
    cfg = plan.config
    motion, loc, dock, dwell = cfg["motion"], cfg["localization"], cfg["docking"], float(cfg["views"]["dwell"])
    # Ideal localization still draws every error, scaled to zero: the rng stream, hence docking, detector
    # noise and all later patrols, stays the same as with realistic localization (and 1.0 * x is exact).
    k = 1.0 if localization == "realistic" else 0.0
    bias = (k * rng.normal(0, loc["patrol_bias_xy"]), k * rng.normal(0, loc["patrol_bias_xy"]),
            k * rng.normal(0, loc["patrol_bias_yaw"]))
    drift = (0.0, 0.0, 0.0)
    t = start_ns + 2 * NS
    pose = plan.dock
    stops = []
    for stop in plan.stops:
        ax, ay, ayaw = stop.approach
        dist = math.hypot(ax - pose[0], ay - pose[1])
        turn = abs(math.remainder(ayaw - pose[2], 2 * math.pi)) + abs(math.atan2(ay - pose[1], ax - pose[0]) - pose[2]) % math.pi
        t += int((dist / motion["speed"] + turn / motion["turn_rate"] + 1.0) * NS)
        true = (ax + rng.normal(0, dock["xy"]), ay + rng.normal(0, dock["xy"]), ayaw + rng.normal(0, dock["yaw"]))
        err = (bias[0] + k * rng.normal(0, loc["stop_xy"]), bias[1] + k * rng.normal(0, loc["stop_xy"]),
               bias[2] + k * rng.normal(0, loc["stop_yaw"]))
        estimate = (true[0] + err[0], true[1] + err[1], math.remainder(true[2] + err[2], 2 * math.pi))
        drift = compose(drift, (k * rng.normal(0, loc["odom_drift_xy"]), k * rng.normal(0, loc["odom_drift_xy"]),
                                k * rng.normal(0, loc["odom_drift_yaw"])))
        odom = compose(drift, true)
        door_open = door_close = None
        if stop.door:
            door_open = (t, t + int(motion["door_time"] * NS))
            t = door_open[1]
        views = []
        for v in stop.views:
            t0 = t + int(0.5 * NS)
            views.append(TimedView(v, t0, t0 + int(dwell / 2 * NS), t0 + int(dwell * NS)))
            t = t0 + int(dwell * NS)
        if stop.door:
            door_close = (t, t + int(motion["door_time"] * NS))
            t = door_close[1]
        r = lambda p: tuple(round(float(x), 5) for x in p)  # noqa: E731
        stops.append(TimedStop(stop, r(true), r(estimate), r(odom), door_open, door_close, tuple(views)))  # type: ignore[arg-type]
        pose = true
    t += int((math.hypot(plan.dock[0] - pose[0], plan.dock[1] - pose[1]) / motion["speed"] + 3.0) * NS)
    return PatrolTimeline(start_ns, t, tuple(stops))
