"""Record the robot's life in the home: days of patrols, one MCAP file per day, plus a ground-truth file.

``record_days`` ties the parts together: the household moves objects (``sim.household``), the robot
patrols (``sim.patrol``) in the physics model (``sim.env``), the camera and detector see (``sim.perception``)
and the log is written (``sim.mcaplog``). Same arguments, same bytes: every random draw comes from
generators seeded from ``seed``, and times from the simulated clock starting at ``start``.
"""
from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from sim import robot
from sim.env import HomeEnv
from sim.household import Habits, Household, NoRoom, Placement
from sim.mcaplog import TOPIC_DOORS, DayLog
from sim.patrol import LOCALIZATION, NS, PatrolPlan, TimedStop, compose, inverse, load_plan, timeline
from sim.perception import Detection, Detector, Sensor, surface_points
from sim.world import Home, load_home

DEFAULT_START = datetime(2026, 1, 5, tzinfo=timezone.utc)  # a Monday
TRUTH_FORMAT = "tidykb-sim-truth/1"
MODES = ("fast", "render")


@dataclass
class RecordingSummary:
    out_dir: Path
    mode: str
    seed: int
    days: int
    files: list[Path] = field(default_factory=list)
    truth: Path | None = None
    patrols: int = 0
    views: int = 0
    detections: int = 0
    per_day: list[int] = field(default_factory=list)
    classes: Counter = field(default_factory=Counter)
    unusual: int = 0

    def as_dict(self) -> dict:
        return {"out_dir": str(self.out_dir), "mode": self.mode, "seed": self.seed, "days": self.days,
                "files": [p.name for p in self.files], "truth": self.truth.name if self.truth else None,
                "patrols": self.patrols, "views": self.views, "detections": self.detections,
                "detections_per_day": self.per_day, "classes": dict(sorted(self.classes.items())),
                "unusual_placements": self.unusual}


def _ns(t: datetime) -> int:
    return int(round(t.timestamp())) * NS


def _iso(t_ns: int) -> str:
    return datetime.fromtimestamp(t_ns // NS, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def day_file_name(day: int, date: datetime) -> str:
    return f"day{day:02d}_{date:%Y-%m-%d}.mcap"


class _Recorder:
    """One recording's state; ``record_days`` is the public entry point."""

    def __init__(self, out_dir: Path, seed: int, mode: str, start: datetime, jpeg_quality: int,
                 localization: str = "realistic") -> None:
        self.out_dir, self.seed, self.mode, self.start = out_dir, seed, mode, start
        self.localization = localization
        self.home: Home = load_home()
        self.habits = Habits.load()
        self.plan: PatrolPlan = load_plan(self.home)
        self.env = HomeEnv(self.home)
        streams = np.random.SeedSequence(seed).spawn(3)
        self.rng_house, self.rng_patrol, self.rng_detect = (np.random.default_rng(s) for s in streams)
        self.household = Household(self.home, self.habits, self.rng_house)
        self.detector = Detector(self.home.coco_classes)
        self.sensor = Sensor(self.env, float(self.detector.p["max_range"]))
        self.coco_of = [o.coco for o in self.home.objects]
        self.object_ids = [o.id for o in self.home.objects]
        self.jpeg_quality = jpeg_quality
        self.truth_patrols: list[dict] = []
        self.detection_truth: dict[str, str | None] = {}
        self.unusual_log: dict[tuple, dict] = {}
        self.mark_context = False  # truth marks context violations per patrol object (record_days)

    # -- one patrol -------------------------------------------------------------------------------------------
    def _door_states(self, log: DayLog, ts: TimedStop) -> None:
        names = [d.joint for d in self.home.doors]
        angle = float(self.plan.config["motion"]["door_open_angle"])
        door = self.home.furniture_by_id(ts.stop.furniture).door
        assert door is not None and ts.door_open_ns and ts.door_close_ns
        for t_ns, a in ((ts.door_open_ns[0], 0.0), (ts.door_open_ns[1], angle), (ts.door_close_ns[1], 0.0)):
            log.log_joint_states(t_ns, names, [a if n == door.joint else 0.0 for n in names], topic=TOPIC_DOORS)

    def _view_detections(self, log: DayLog, t_ns: int) -> list[Detection]:
        env = self.env
        if self.mode == "render":
            import cv2

            frame = env.render()
            sightings = self.sensor.sightings_render(frame)
            ok, jpeg = cv2.imencode(".jpg", frame.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            log.log_rgb_jpeg(t_ns, jpeg.tobytes())
            log.log_depth(t_ns, frame.depth)
        else:
            sightings = self.sensor.sightings_fast()
        return self.detector.detect(sightings, self.coco_of, self.object_ids, self.rng_detect,
                                    fp_points=lambda n: surface_points(env, n, self.rng_detect))

    def patrol(self, log: DayLog, day: int, index: int, t: datetime, summary: RecordingSummary) -> None:
        env, plan = self.env, self.plan
        patrol_id = f"{t:%Y-%m-%d}/{index + 1}"
        env.reset()
        env.place(self.household.placements)
        tl = timeline(plan, _ns(t), self.rng_patrol, self.localization)
        dock = plan.dock
        log.log_patrol_event(tl.start_ns, {"event": "patrol_start", "patrol": patrol_id, "day": day, "index": index})
        log.log_tf(tl.start_ns, (0.0, 0.0, 0.0), dock, float(env.joint(robot.TORSO_JOINT)), 0.0, 0.3)
        n_det = 0
        stops_truth = []
        door_angle = float(plan.config["motion"]["door_open_angle"])
        for ts in tl.stops:
            env.set_base_pose(*ts.true_pose)
            map_to_odom = compose(ts.estimate, inverse(ts.odom))
            if ts.stop.door:
                env.set_door(ts.stop.door, door_angle)
                self._door_states(log, ts)
            log.log_patrol_event(ts.views[0].t_start_ns, {"event": "stop", "patrol": patrol_id,
                                                          "waypoint": ts.stop.furniture})
            for tv in ts.views:
                v = tv.view
                env.set_torso(v.torso)
                env.set_head(v.pan, v.tilt)
                env.forward()
                joints = env.joint_positions()
                for t_ns in (tv.t_start_ns, tv.t_end_ns):
                    if t_ns == tv.t_end_ns:
                        dets = self._view_detections(log, tv.t_capture_ns)
                        ids = [f"{patrol_id}/{n_det + k:04d}" for k in range(len(dets))]
                        n_det += len(dets)
                        log.log_camera_info(tv.t_capture_ns)
                        if self.mode == "render":
                            log.log_detections_2d(tv.t_capture_ns, dets, ids)
                        else:
                            log.log_detections_3d(tv.t_capture_ns, dets, ids)
                        for d, i in zip(dets, ids):
                            self.detection_truth[i] = d.truth
                            summary.classes[d.class_id] += 1
                    log.log_tf(t_ns, map_to_odom, ts.odom, v.torso, v.pan, v.tilt)
                    log.log_joint_states(t_ns, robot.STATE_JOINTS, joints)
                summary.views += 1
            if ts.stop.door:
                env.set_door(ts.stop.door, 0.0)
            stops_truth.append({"waypoint": ts.stop.furniture, "t": _iso(ts.views[0].t_start_ns),
                                "t_ns": ts.views[0].t_start_ns, "true_pose": list(ts.true_pose),
                                "estimate": list(ts.estimate)})
        log.log_tf(tl.end_ns, (0.0, 0.0, 0.0), dock, 0.15, 0.0, 0.3)
        log.log_patrol_event(tl.end_ns, {"event": "patrol_end", "patrol": patrol_id, "day": day, "index": index,
                                         "detections": n_det})
        summary.detections += n_det
        summary.patrols += 1
        self.truth_patrols.append(self._patrol_truth(patrol_id, day, index, tl.start_ns, tl.end_ns, log.path.name,
                                                     stops_truth, n_det))

    def _patrol_truth(self, patrol_id: str, day: int, index: int, start_ns: int, end_ns: int, file: str,
                      stops: list[dict], n_det: int) -> dict:
        objects = {}
        when = datetime.fromtimestamp(start_ns / 1e9, tz=timezone.utc)
        for o in self.home.objects:
            p: Placement = self.household.placements[o.id]
            objects[o.id] = {"class": o.coco, "region": p.region_id, "position": list(p.position), "yaw": p.yaw,
                             "unusual": p.unusual}
            if self.mark_context:  # only then, so that default recordings keep their bytes
                # Where it belongs at another time, not now (by the habits in force at the patrol's start).
                objects[o.id]["context_violation"] = p.region_id in self.habits.other_times(o.coco, when)
            if p.unusual:
                key = (o.id, p.region_id, p.position)
                entry = self.unusual_log.setdefault(key, {
                    "object": o.id, "class": o.coco, "region": p.region_id, "position": list(p.position),
                    "habit_regions": sorted(self.habits.support(o.coco)), "patrols": []})
                entry["patrols"].append(patrol_id)
        return {"id": patrol_id, "day": day, "index": index, "start": _iso(start_ns), "start_ns": start_ns,
                "end_ns": end_ns, "file": file, "detections": n_det, "objects": objects, "stops": stops}


def record_days(out_dir: str | Path, days: int = 41, seed: int = 0, mode: str = "fast",
                start: datetime = DEFAULT_START, *, final_misplacements: Iterable[tuple[str, str]] = (),
                patrols_per_day: int | None = None, habit_changes: Mapping[int, Habits | dict] | None = None,
                jpeg_quality: int = 85, progress: Callable[[int, int], None] | None = None,
                localization: str = "realistic", misplacements: Iterable[tuple[str, str, datetime]] = (),
                context_violations: float = 0.0) -> RecordingSummary:
    """Simulate ``days`` days from ``start`` (UTC midnight) and write them to ``out_dir``.

    Writes ``dayNN_YYYY-MM-DD.mcap`` per day and ``truth.json`` (true object positions per patrol, the
    habits, the unusual placements, the true robot poses and which object each detection came from).
    ``mode`` is ``fast`` (ray-cast visibility, Detection3DArray, no images) or ``render`` (RGB, depth and
    segmentation renders, Detection2DArray). ``final_misplacements``: (object id, region id) pairs put in
    place just before the last patrol (e.g. ``[("bottle_1", "coffee_table_top")]``) and marked unusual
    unless the habit wants them there. ``patrols_per_day`` limits the daily patrols (for short tests).
    ``progress(done_days, days)`` is called after each day. ``habit_changes`` maps a day index (0-based)
    to the habits the household follows from that day on (a ``Habits``, e.g. ``Habits.load().with_classes(...)``,
    or its raw dict; only the classes' rules are used): the truth file then lists them under
    ``habit_changes``, and placements are unusual by the habits in force. Without it nothing changes.
    ``localization`` is ``realistic`` (the logged map->odom carries the SLAM-like error of ``patrol.yaml``)
    or ``ideal`` (the logged pose is the true pose, no odometry drift; everything else is drawn the same,
    so only the TF differs); the truth file says which (``load_truth`` reads a missing entry as realistic).
    ``misplacements``: (object id, region id, time) put in place just before the first patrol at or after
    that time. ``context_violations`` (0..1): before each patrol, with this probability, a resident leaves
    one object of a class whose habits depend on the time in a region it is kept in at another time but not
    now (`Habits.other_times`; drawn from a generator of its own). With either, every patrol object in the
    truth says whether it is a ``context_violation`` (in a region of another time's habit, not of the
    habit in force), and ``context_misplacements`` lists what was put where and when; without them the
    truth file is as before.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
    if localization not in LOCALIZATION:
        raise ValueError(f"localization must be one of {', '.join(LOCALIZATION)}, not {localization!r}")
    if days < 1:
        raise ValueError("days must be at least 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = start.astimezone(timezone.utc).replace(hour=0, minute=0, second=0, microsecond=0)
    rec = _Recorder(out, seed, mode, start, jpeg_quality, localization)
    times = rec.plan.times[: patrols_per_day or len(rec.plan.times)]
    forced = list(final_misplacements)
    for obj, region in forced:
        rec.home.object(obj), rec.home.region(region)  # fail early on a typo
    timed = sorted(((o, r, w.astimezone(timezone.utc)) for o, r, w in misplacements), key=lambda m: m[2])
    for obj, region, _ in timed:
        rec.home.object(obj), rec.home.region(region)
    if not 0.0 <= context_violations <= 1.0:
        raise ValueError(f"context_violations must be in [0, 1], not {context_violations}")
    rec.mark_context = bool(timed) or context_violations > 0
    violation_rng = np.random.default_rng([seed, 16])  # its own stream: the residents' draws are unchanged
    context_forced: list[dict] = []
    summary = RecordingSummary(out, mode, seed, days)
    changes = {int(d): (h if isinstance(h, Habits) else Habits(h)) for d, h in (habit_changes or {}).items()}
    initial_habits = rec.habits
    first = start.replace(hour=times[0][0], minute=times[0][1])
    rec.household.settle_initial(first)
    for day in range(days):
        if day in changes:  # the residents change their habits from this day on
            rec.habits = rec.household.habits = changes[day]
        date = start + timedelta(days=day)
        path = out / day_file_name(day, date)
        before = summary.detections
        try:
            with DayLog(path) as log:
                log.log_tf_static(_ns(date))
                for index, (h, m) in enumerate(times):
                    t = date.replace(hour=h, minute=m)
                    if day or index:
                        rec.household.advance(t)
                    if day == days - 1 and index == len(times) - 1:
                        for obj, region in forced:
                            rec.household.force(obj, region, t)
                    while timed and timed[0][2] <= t:
                        obj, region, _ = timed.pop(0)
                        rec.household.force(obj, region, t)
                        context_forced.append({"patrol": f"{t:%Y-%m-%d}/{index + 1}", "object": obj, "region": region,
                                               "timed": True})
                    if context_violations > 0 and violation_rng.random() < context_violations:
                        made = _violate_context(rec, t, violation_rng)
                        if made is not None:
                            context_forced.append({"patrol": f"{t:%Y-%m-%d}/{index + 1}", **made, "timed": False})
                    rec.patrol(log, day, index, t, summary)
        except NoRoom:
            # A misplacement that finds no room leaves no half-written day behind it.
            path.unlink(missing_ok=True)
            raise
        summary.files.append(path)
        summary.per_day.append(summary.detections - before)
        if progress:
            progress(day + 1, days)
    rec.env.close()
    summary.unusual = len(rec.unusual_log)
    summary.truth = out / "truth.json"
    truth = {
        "format": TRUTH_FORMAT, "seed": seed, "mode": mode, "start": start.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "days": days, "home": rec.home.name, "files": [p.name for p in summary.files],
        # Written only when not the default, so that default recordings keep their bytes.
        **({"localization": localization} if localization != "realistic" else {}),
        "habits": initial_habits.raw,
        **({"habit_changes": [{"day": d, "habits": h.raw} for d, h in sorted(changes.items())]} if changes else {}),
        "unusual_placements": sorted(rec.unusual_log.values(), key=lambda e: (e["patrols"][0], e["object"])),
        "final_misplacements": [{"object": o, "region": r} for o, r in forced],
        **({"context_misplacements": context_forced} if rec.mark_context else {}),
        "moves": [{"t": m.time.strftime("%Y-%m-%dT%H:%M:%SZ"), "object": m.object_id, "from": m.from_region,
                   "to": m.to_region, "unusual": m.unusual, "forced": m.forced} for m in rec.household.moves],
        "patrols": rec.truth_patrols,
        "detections": rec.detection_truth,
        "summary": {k: v for k, v in summary.as_dict().items() if k not in ("out_dir", "truth")},
    }
    tmp = summary.truth.with_suffix(".json.partial")
    tmp.write_text(json.dumps(truth, indent=1, sort_keys=False))
    tmp.replace(summary.truth)
    return summary


def _violate_context(rec: "_Recorder", t: datetime, rng: np.random.Generator) -> dict | None:
    """Put one object of a time-dependent class where it belongs at another time (a random one, in a random
    region of `Habits.other_times`, with room for it); None when no object can be."""
    options = [(o.id, r) for o in rec.home.objects
               for r in sorted(rec.habits.other_times(o.coco, t))
               if rec.household.placements[o.id].region_id != r]
    for i in rng.permutation(len(options)):
        obj, region = options[int(i)]
        if rec.household.try_force(obj, region, t) is not None:  # else no room there now
            return {"object": obj, "region": region}
    return None


def load_truth(path: str | Path) -> dict:
    """Read a ``truth.json`` written by ``record_days`` (checks the format tag)."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != TRUTH_FORMAT:
        raise ValueError(f"{path}: not a {TRUTH_FORMAT} file")
    data.setdefault("localization", "realistic")
    return data
