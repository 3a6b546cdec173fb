"""Robot profiles: what ingest must know of a robot that its logs do not say (``tidykb ingest --profile FILE``).

A profile is a small YAML file (examples in ``robots/``; ``robots/README.md`` documents every key)::

    robot: pr2                    # the robot of each episode in the KB (default: the log's markers)
    frames:
      map: map                    # the fixed frame detections are placed in
      base: base_footprint        # the robot's base frame (its pose at each detection)
    topics:
      detections: [/detections]   # the detection streams to read (default: every vision_msgs topic)
      depth:                      # a 2D detection stream -> its registered depth image topic
        /detections_2d: /head_camera/depth_registered/image_raw
    labels:
      ids: coco91                 # numeric class ids: coco91 (COCO category ids 1..90), coco80 (0..79,
                                  # YOLO's order) or none (the default)
      map:                        # the detector's own labels -> a COCO name or an ontology class
        my_mug: cup
        "1001": tidy:Bottle

Every key is optional; an unknown key, a frame that is not a string or a label mapped to nothing the
ontology knows is an error naming it (:class:`~kb.errors.UsageError`), so a typo does not silently
change what is ingested.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from kb.errors import UsageError
from kb.ingest.labels import LabelMap, normalize

TIDY = "https://w3id.org/tidykb/ontology#"

# The 80 COCO classes in the order of the 2017 detection challenge: index i is YOLO's class i.
COCO80 = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
    "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors",
    "teddy bear", "hair drier", "toothbrush",
)
# COCO's category ids (1..90, 11 of them unused since the 2014 paper's 91): the id of COCO80[i].
COCO91_IDS = (*range(1, 12), *range(13, 26), 27, 28, *range(31, 45), *range(46, 66), 67, 70,
              *range(72, 83), *range(84, 91))
assert len(COCO91_IDS) == len(COCO80)

_KEYS = {"robot", "frames", "topics", "labels", "description"}
_SUB = {"frames": {"map", "base"}, "topics": {"detections", "depth"}, "labels": {"ids", "map"}}
_ID_SCHEMES = {"none": {}, "coco80": dict(enumerate(COCO80)),
               "coco91": dict(zip(COCO91_IDS, COCO80))}


@dataclass(frozen=True)
class RobotProfile:
    path: str
    robot: str | None = None
    map_frame: str | None = None
    base_frame: str | None = None
    detection_topics: tuple[str, ...] = ()
    depth_topics: dict[str, str] = field(default_factory=dict)
    ids: str = "none"
    label_map: dict[str, str] = field(default_factory=dict)

    def options(self, options: Any) -> Any:
        """``options`` (an :class:`~kb.ingest.ingest.IngestOptions`) with this robot's frames, topics and
        name; the caller's explicit choices are applied after."""
        changes: dict[str, Any] = {}
        if self.robot is not None:
            changes["robot"] = self.robot
        if self.map_frame is not None:
            changes["map_frame"] = self.map_frame
        if self.base_frame is not None:
            changes["base_frame"] = self.base_frame
        if self.detection_topics:
            changes["detection_topics"] = self.detection_topics
        if self.depth_topics:
            changes["depth_topics"] = tuple(sorted(self.depth_topics.items()))
        return replace(options, **changes)

    def labels(self, ontology: LabelMap) -> "ProfileLabels":
        return ProfileLabels(self, ontology)


class ProfileLabels(LabelMap):
    """The detector's labels through a profile: its own map first, then numeric ids by the id scheme,
    then the ontology's COCO names (``tidy:cocoLabel``)."""

    def __init__(self, profile: RobotProfile, ontology: LabelMap) -> None:
        self._ontology = ontology
        classes = set(ontology._classes.values())
        own: dict[str, str] = {}
        for label, target in profile.label_map.items():
            cls = _class_of(target, ontology, classes)
            if cls is None:
                raise UsageError(f"{profile.path}: labels.map: {label!r} -> {target!r}: neither a COCO name "
                                 "nor an ontology class with detector labels (tidy:Bottle)")
            own[normalize(label)] = cls
        self._own = own
        self._ids = _ID_SCHEMES[profile.ids]
        super().__init__({})
        self._classes = dict(ontology._classes)

    def get(self, label: str) -> str | None:
        key = normalize(label)
        if key in self._own:
            return self._own[key]
        if self._ids and key.isdigit():
            name = self._ids.get(int(key))
            return self._ontology.get(name) if name is not None else None
        return self._ontology.get(label)


def _class_of(target: str, ontology: LabelMap, classes: set[str]) -> str | None:
    if target.startswith(("tidy:", TIDY)):
        iri = TIDY + target.split(":", 1)[1] if target.startswith("tidy:") else target
        return iri if iri in classes else None
    return ontology.get(target)


def load_profile(path: str | os.PathLike[str]) -> RobotProfile:
    """Read and check a profile; :class:`~kb.errors.UsageError` names what is wrong."""
    import yaml

    where = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as err:
        raise UsageError(f"{where}: cannot read the robot profile ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise UsageError(f"{where}: not YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise UsageError(f"{where}: a robot profile is a YAML mapping (robot, frames, topics, labels)")
    _known(where, "", data, _KEYS)
    sections = {}
    for name, keys in _SUB.items():
        section = data.get(name) or {}
        if not isinstance(section, dict):
            raise UsageError(f"{where}: {name} must be a mapping of {', '.join(sorted(keys))}")
        _known(where, name + ".", section, keys)
        sections[name] = section
    frames, topics, labels = sections["frames"], sections["topics"], sections["labels"]
    detections = topics.get("detections") or []
    if isinstance(detections, str):
        detections = [detections]
    depth = topics.get("depth") or {}
    ids = str(labels.get("ids", "none")).lower()
    mapping = labels.get("map") or {}
    checks = [("robot", data.get("robot"), (str, type(None))), ("frames.map", frames.get("map"), (str, type(None))),
              ("frames.base", frames.get("base"), (str, type(None))), ("topics.detections", detections, list),
              ("topics.depth", depth, dict), ("labels.map", mapping, dict)]
    for key, value, kind in checks:
        if not isinstance(value, kind):
            raise UsageError(f"{where}: {key} has the wrong form ({value!r})")
    if ids not in _ID_SCHEMES:
        raise UsageError(f"{where}: labels.ids is {ids!r}; one of {', '.join(_ID_SCHEMES)}")
    return RobotProfile(where, data.get("robot"), frames.get("map"), frames.get("base"),
                        tuple(str(t) for t in detections), {str(k): str(v) for k, v in depth.items()}, ids,
                        {str(k): str(v) for k, v in mapping.items()})


def _known(where: str, prefix: str, section: dict, keys: set[str]) -> None:
    unknown = sorted(str(k) for k in section if k not in keys)
    if unknown:
        raise UsageError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(prefix + k for k in unknown)} (known: {', '.join(sorted(keys))})")
