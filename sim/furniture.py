"""Furniture templates: the solid parts of each piece and the places on it where objects can rest.

A piece of furniture is described in its own frame: x along its width, y along its depth with the
front face at ``y = -depth/2``, z up from the floor. A template turns (size, parameters) into box and
cylinder geoms and into the regions (oriented boxes) that the world file lists. ``world.yaml`` states
the regions explicitly, because the semantic map is exported from it; the tests check that the file and
these templates agree, so the geometry and the named regions cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field

# Clearance above a surface that counts as "on top of it" (an "on_top" region is this tall).
ON_TOP_HEIGHT = 0.40
# Regions stay this far inside the walls/edges, so a placed object never overlaps a wall.
EDGE_MARGIN = 0.015


@dataclass(frozen=True)
class GeomSpec:
    """One primitive geom in the furniture frame. ``size`` is MuJoCo's (half extents, radius...)."""

    name: str
    type: str  # "box" | "cylinder"
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class RegionSpec:
    """A region in the furniture frame: an axis-aligned box there (oriented once the piece is posed)."""

    suffix: str
    kind: str
    relation: str  # "on_top" | "inside"
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]


@dataclass
class Template:
    geoms: list[GeomSpec] = field(default_factory=list)
    regions: list[RegionSpec] = field(default_factory=list)


def _r(*values: float) -> tuple[float, ...]:
    return tuple(round(v, 4) for v in values)


def _box(tpl: Template, name: str, lo: tuple[float, float, float], hi: tuple[float, float, float],
         rgba: tuple[float, ...]) -> None:
    center = _r(*((a + b) / 2 for a, b in zip(lo, hi)))
    half = _r(*((b - a) / 2 for a, b in zip(lo, hi)))
    tpl.geoms.append(GeomSpec(name, "box", half, center, tuple(rgba)))  # type: ignore[arg-type]


def _on_top(tpl: Template, w: float, d: float, z: float, kind: str, suffix: str = "top",
            y0: float = 0.0) -> None:
    tpl.regions.append(RegionSpec(suffix, kind, "on_top", _r(0.0, y0, z + ON_TOP_HEIGHT / 2),
                                  _r(w / 2 - EDGE_MARGIN - 0.02, d / 2 - EDGE_MARGIN - 0.02, ON_TOP_HEIGHT / 2)))


def table(w: float, d: float, h: float, rgba: tuple[float, ...], region_kind: str = "TableTop",
          **_: object) -> Template:
    tpl = Template()
    top = 0.04
    _box(tpl, "top", (-w / 2, -d / 2, h - top), (w / 2, d / 2, h), rgba)
    leg = (rgba[0] * 0.7, rgba[1] * 0.7, rgba[2] * 0.7, 1.0)
    for i, (sx, sy) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        x, y = sx * (w / 2 - 0.06), sy * (d / 2 - 0.06)
        tpl.geoms.append(GeomSpec(f"leg{i}", "cylinder", _r(0.025, (h - top) / 2), _r(x, y, (h - top) / 2), leg))
    _on_top(tpl, w, d, h, region_kind)
    return tpl


def cabinet(w: float, d: float, h: float, rgba: tuple[float, ...], levels: list[float],
            wall: float = 0.02, region_kind: str = "ShelfLevel", region_prefix: str = "level",
            top_region: str | None = None, inner_rgba: tuple[float, ...] | None = None,
            **_: object) -> Template:
    """An open-fronted carcass (sides, back, top, bottom) with boards whose upper faces are ``levels``.

    ``levels[0]`` is the bottom board. Region ``i`` spans from board ``i`` to the underside of the next
    board (or of the top). A door, if any, is added by the MJCF builder in front of ``y = -d/2``.
    """
    tpl = Template()
    inner = tuple(inner_rgba or rgba)
    _box(tpl, "side_l", (-w / 2, -d / 2, 0.0), (-w / 2 + wall, d / 2, h), rgba)
    _box(tpl, "side_r", (w / 2 - wall, -d / 2, 0.0), (w / 2, d / 2, h), rgba)
    _box(tpl, "back", (-w / 2 + wall, d / 2 - wall, 0.0), (w / 2 - wall, d / 2, h), inner)
    _box(tpl, "top", (-w / 2 + wall, -d / 2, h - wall), (w / 2 - wall, d / 2 - wall, h), rgba)
    _box(tpl, "plinth", (-w / 2 + wall, -d / 2, 0.0), (w / 2 - wall, d / 2 - wall, levels[0] - wall), rgba)
    for i, z in enumerate(levels):
        _box(tpl, f"board{i}", (-w / 2 + wall, -d / 2, z - wall), (w / 2 - wall, d / 2 - wall, z), inner)
    ceilings = [z - wall for z in levels[1:]] + [h - wall]
    x_half = w / 2 - wall - EDGE_MARGIN
    y_lo, y_hi = -d / 2 + EDGE_MARGIN, d / 2 - wall - EDGE_MARGIN
    for i, (z0, z1) in enumerate(zip(levels, ceilings)):
        tpl.regions.append(RegionSpec(f"{region_prefix}_{i + 1}", region_kind, "inside",
                                      _r(0.0, (y_lo + y_hi) / 2, (z0 + z1) / 2),
                                      _r(x_half, (y_hi - y_lo) / 2, (z1 - z0) / 2)))
    if top_region:
        _on_top(tpl, w, d, h, top_region)
    return tpl


def counter(w: float, d: float, h: float, rgba: tuple[float, ...], top_rgba: tuple[float, ...],
            **_: object) -> Template:
    tpl = Template()
    _box(tpl, "body", (-w / 2, -d / 2 + 0.03, 0.0), (w / 2, d / 2, h - 0.04), rgba)
    _box(tpl, "top", (-w / 2, -d / 2, h - 0.04), (w / 2, d / 2, h), top_rgba)
    _on_top(tpl, w, d, h, "CounterTop")
    return tpl


def sink(w: float, d: float, h: float, rgba: tuple[float, ...], top_rgba: tuple[float, ...],
         basin: tuple[float, float, float] = (0.5, 0.38, 0.2), **_: object) -> Template:
    """A counter block with a rectangular basin (inner width, depth, and how deep it is)."""
    tpl = Template()
    bw, bd, bz = basin
    floor = h - bz
    steel = (0.72, 0.74, 0.78, 1.0)
    _box(tpl, "body", (-w / 2, -d / 2 + 0.03, 0.0), (w / 2, d / 2, floor - 0.02), rgba)
    _box(tpl, "basin_floor", (-bw / 2, -bd / 2, floor - 0.02), (bw / 2, bd / 2, floor), steel)
    _box(tpl, "rim_l", (-w / 2, -d / 2, floor - 0.02), (-bw / 2, d / 2, h), top_rgba)
    _box(tpl, "rim_r", (bw / 2, -d / 2, floor - 0.02), (w / 2, d / 2, h), top_rgba)
    _box(tpl, "rim_f", (-bw / 2, -d / 2, floor - 0.02), (bw / 2, -bd / 2, h), top_rgba)
    _box(tpl, "rim_b", (-bw / 2, bd / 2, floor - 0.02), (bw / 2, d / 2, h), top_rgba)
    tpl.geoms.append(GeomSpec("faucet", "cylinder", (0.015, 0.12), _r(0.0, d / 2 - 0.05, h + 0.12), steel))
    tpl.regions.append(RegionSpec("basin", "SinkBasin", "inside", _r(0.0, 0.0, floor + 0.15),
                                  _r(bw / 2 - EDGE_MARGIN, bd / 2 - EDGE_MARGIN, 0.15)))
    return tpl


def sofa(w: float, d: float, h: float, rgba: tuple[float, ...], seat_height: float = 0.42,
         arm: float = 0.15, back: float = 0.2, **_: object) -> Template:
    tpl = Template()
    cushion = (min(1.0, rgba[0] * 1.15), min(1.0, rgba[1] * 1.15), min(1.0, rgba[2] * 1.15), 1.0)
    _box(tpl, "seat", (-w / 2 + arm, -d / 2, 0.0), (w / 2 - arm, d / 2 - back, seat_height), cushion)
    _box(tpl, "back", (-w / 2, d / 2 - back, 0.0), (w / 2, d / 2, h), rgba)
    _box(tpl, "arm_l", (-w / 2, -d / 2, 0.0), (-w / 2 + arm, d / 2 - back, 0.6), rgba)
    _box(tpl, "arm_r", (w / 2 - arm, -d / 2, 0.0), (w / 2, d / 2 - back, 0.6), rgba)
    y_lo, y_hi = -d / 2 + EDGE_MARGIN, d / 2 - back - EDGE_MARGIN
    tpl.regions.append(RegionSpec("seat", "SofaSeat", "on_top", _r(0.0, (y_lo + y_hi) / 2, seat_height + ON_TOP_HEIGHT / 2),
                                  _r(w / 2 - arm - EDGE_MARGIN, (y_hi - y_lo) / 2, ON_TOP_HEIGHT / 2)))
    return tpl


def bin_(w: float, d: float, h: float, rgba: tuple[float, ...], wall: float = 0.015, **_: object) -> Template:
    tpl = Template()
    _box(tpl, "bottom", (-w / 2, -d / 2, 0.0), (w / 2, d / 2, 0.02), rgba)
    _box(tpl, "wall_l", (-w / 2, -d / 2, 0.02), (-w / 2 + wall, d / 2, h), rgba)
    _box(tpl, "wall_r", (w / 2 - wall, -d / 2, 0.02), (w / 2, d / 2, h), rgba)
    _box(tpl, "wall_f", (-w / 2 + wall, -d / 2, 0.02), (w / 2 - wall, -d / 2 + wall, h), rgba)
    _box(tpl, "wall_b", (-w / 2 + wall, d / 2 - wall, 0.02), (w / 2 - wall, d / 2, h), rgba)
    tpl.regions.append(RegionSpec("inside", "BinInside", "inside", _r(0.0, 0.0, (0.02 + h) / 2),
                                  _r(w / 2 - wall - EDGE_MARGIN, d / 2 - wall - EDGE_MARGIN, (h - 0.02) / 2)))
    return tpl


def chair(w: float, d: float, h: float, rgba: tuple[float, ...], seat_height: float = 0.45, **_: object) -> Template:
    tpl = Template()
    _box(tpl, "seat", (-w / 2, -d / 2, seat_height - 0.04), (w / 2, d / 2, seat_height), rgba)
    _box(tpl, "back", (-w / 2, d / 2 - 0.04, seat_height), (w / 2, d / 2, h), rgba)
    for i, (sx, sy) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        tpl.geoms.append(GeomSpec(f"leg{i}", "cylinder", _r(0.018, (seat_height - 0.04) / 2),
                                  _r(sx * (w / 2 - 0.03), sy * (d / 2 - 0.03), (seat_height - 0.04) / 2), rgba))
    return tpl


TEMPLATES = {"table": table, "cabinet": cabinet, "counter": counter, "sink": sink, "sofa": sofa,
             "bin": bin_, "chair": chair}


def build(template: str, size: tuple[float, float, float], params: dict) -> Template:
    """Geoms and regions of a template at a size; ``params`` come from the furniture's world entry."""
    try:
        fn = TEMPLATES[template]
    except KeyError:
        raise ValueError(f"unknown furniture template {template!r} (known: {', '.join(sorted(TEMPLATES))})") from None
    w, d, h = size
    kwargs = {k: (tuple(v) if isinstance(v, list) and k.endswith("rgba") else v) for k, v in params.items()}
    return fn(w, d, h, **kwargs)
