"""The home as data: object kinds, furniture, regions, doors and object instances, read from ``scenes/``.

This is the description every other part builds on: the MJCF builder turns it into a MuJoCo model, the
household places objects into its regions, the semantic-map exporter reads furniture and regions from it.
Nothing here touches MuJoCo.

Frames: the map frame has x east, y north, z up (metres); a yaw is radians about z. A region is an
oriented box: ``center`` in the map, ``yaw`` about z, ``half_extents`` in the box's own axes.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

SCENES = Path(__file__).with_name("scenes")


@dataclass(frozen=True)
class ObjectKind:
    """A kind of object. ``size`` is the full extent (x, y, z) of its bounding box when resting."""

    name: str
    coco: str
    shape: str  # "box" | "cylinder" | "sphere"
    size: tuple[float, float, float]
    colour: tuple[float, float, float, float]
    mass: float
    portable: bool

    @property
    def half_height(self) -> float:
        return self.size[2] / 2

    @property
    def footprint_radius(self) -> float:
        """Radius of the circle that covers the object's footprint (for non-overlapping placement)."""
        return math.hypot(self.size[0], self.size[1]) / 2


@dataclass(frozen=True)
class ObjectInstance:
    id: str
    kind: ObjectKind
    colour: tuple[float, float, float, float]

    @property
    def coco(self) -> str:
        return self.kind.coco


@dataclass(frozen=True)
class Region:
    """A place where objects rest: an oriented box owned by a piece of furniture.

    ``relation`` is ``on_top`` (the volume just above a support surface) or ``inside`` (an enclosed level).
    The support surface is the bottom face of the box (``floor_z``).
    """

    id: str
    kind: str
    relation: str
    furniture: str
    center: tuple[float, float, float]
    yaw: float
    half_extents: tuple[float, float, float]
    local_center: tuple[float, float, float]

    @property
    def floor_z(self) -> float:
        return self.center[2] - self.half_extents[2]

    def to_world(self, u: float, v: float, z: float) -> tuple[float, float, float]:
        """Map a point given in the box's axes (offsets from its centre in x, y; absolute z) to the map."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (self.center[0] + c * u - s * v, self.center[1] + s * u + c * v, z)


@dataclass(frozen=True)
class Door:
    """A hinged door: ``joint`` is the MuJoCo hinge name, angle 0 = shut, positive = open (radians)."""

    id: str
    furniture: str
    joint: str
    body: str
    handle_site: str
    hinge_pos: tuple[float, float, float]
    axis: tuple[float, float, float]
    range: tuple[float, float]
    thickness: float
    rgba: tuple[float, float, float, float]
    hinge_local: tuple[float, float, float]


@dataclass(frozen=True)
class Furniture:
    """A piece of furniture. ``cls`` is the ontology class local name (``tidy:<cls>``)."""

    id: str
    cls: str
    template: str
    pose: tuple[float, float, float]  # x, y, yaw
    size: tuple[float, float, float]  # width, depth, height
    params: dict
    regions: tuple[Region, ...]
    door: Door | None
    approach: tuple[float, float, float] | None  # base pose [x, y, yaw] in front of it, facing it


@dataclass(frozen=True)
class Decor:
    """Visual-only geometry (TV, rug, pictures): no collisions, no regions."""

    name: str
    pose: tuple[float, float, float]
    half: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Home:
    """The whole home description. Look-ups by id: ``region(id)``, ``furniture_by_id(id)``, ``object(id)``."""

    name: str
    room_size: tuple[float, float]
    room: dict
    dock: tuple[float, float, float]
    kinds: dict[str, ObjectKind]
    furniture: tuple[Furniture, ...]
    objects: tuple[ObjectInstance, ...]
    decor: tuple[Decor, ...]
    _regions: dict[str, Region] = field(default_factory=dict, repr=False)

    @property
    def regions(self) -> tuple[Region, ...]:
        return tuple(r for f in self.furniture for r in f.regions)

    @property
    def doors(self) -> tuple[Door, ...]:
        return tuple(f.door for f in self.furniture if f.door is not None)

    def region(self, region_id: str) -> Region:
        try:
            return self._regions[region_id]
        except KeyError:
            raise KeyError(f"no region {region_id!r}") from None

    def furniture_by_id(self, furniture_id: str) -> Furniture:
        for f in self.furniture:
            if f.id == furniture_id:
                return f
        raise KeyError(f"no furniture {furniture_id!r}")

    def open_above(self, region: Region) -> bool:
        """Whether the hand comes down into the region from above: a surface on top of its furniture, or
        a level inside it that nothing of the furniture covers (a sink's basin, a bin). A cabinet's or a
        shelf's level, with a board above it, is reached only through its front."""
        if region.relation != "inside":
            return True
        return region.floor_z + 2 * region.half_extents[2] >= self.furniture_by_id(region.furniture).size[2] - 1e-6

    def object(self, object_id: str) -> ObjectInstance:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"no object {object_id!r}")

    @property
    def coco_classes(self) -> list[str]:
        """The distinct COCO labels of the objects in the home, sorted."""
        return sorted({o.coco for o in self.objects})


def _t(values, n: int | None = None) -> tuple:
    out = tuple(float(v) for v in values)
    if n is not None and len(out) != n:
        raise ValueError(f"expected {n} numbers, got {values!r}")
    return out


def load_kinds(path: Path | None = None) -> dict[str, ObjectKind]:
    """Object kinds from ``object_kinds.yaml``; sizes are normalised to a full (x, y, z) box."""
    raw = yaml.safe_load((path or SCENES / "object_kinds.yaml").read_text())["kinds"]
    kinds = {}
    for name, k in raw.items():
        size = k["size"]
        if k["shape"] == "box":
            full = _t(size, 3)
        elif k["shape"] == "cylinder":
            full = (float(size[0]), float(size[0]), float(size[1]))
        elif k["shape"] == "sphere":
            full = (float(size[0]),) * 3
        else:
            raise ValueError(f"kind {name}: unknown shape {k['shape']!r}")
        kinds[name] = ObjectKind(name, k["coco"], k["shape"], full, _t(k["colour"], 4), float(k["mass"]),
                                 bool(k.get("portable", True)))
    return kinds


@functools.lru_cache(maxsize=4)
def load_home(world_path: str | None = None, kinds_path: str | None = None) -> Home:
    """Read the home from ``sim/scenes/world.yaml`` and ``object_kinds.yaml`` (or the given files).

    The result is immutable and cached: call it freely.
    """
    kinds = load_kinds(Path(kinds_path) if kinds_path else None)
    raw = yaml.safe_load(Path(world_path or SCENES / "world.yaml").read_text())
    furniture = []
    for f in raw["furniture"]:
        regions = tuple(Region(r["id"], r["kind"], r["relation"], f["id"], _t(r["center"], 3), float(r["yaw"]),
                               _t(r["half_extents"], 3), _t(r["local_center"], 3)) for r in f.get("regions", []))
        door = None
        if "door" in f:
            d = f["door"]
            door = Door(d["id"], f["id"], d["joint"], d["id"], d["handle"], _t(d["hinge_pos"], 3), _t(d["axis"], 3),
                        _t(d["range"], 2), float(d["thickness"]), _t(d["rgba"], 4), _t(d["hinge_local"], 3))
        furniture.append(Furniture(f["id"], f["class"], f["template"], _t(f["pose"], 3), _t(f["size"], 3),
                                   dict(f.get("params", {})), regions, door,
                                   _t(f["approach"], 3) if "approach" in f else None))
    objects = []
    for o in raw["objects"]:
        kind = kinds[o["kind"]]
        objects.append(ObjectInstance(o["id"], kind, _t(o["colour"], 4) if "colour" in o else kind.colour))
    decor = tuple(Decor(d["name"], _t(d["pose"], 3), _t(d["half"], 3), _t(d["rgba"], 4)) for d in raw.get("decor", []))
    home = Home(raw["name"], _t(raw["room"]["size"], 2), raw["room"], _t(raw["robot"]["dock"], 3), kinds,
                tuple(furniture), tuple(objects), decor)
    ids = [r.id for r in home.regions]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate region ids in world file")
    home._regions.update({r.id: r for r in home.regions})
    return home
