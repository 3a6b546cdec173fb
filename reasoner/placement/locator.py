"""Points to semantic-map regions, many at once."""
from __future__ import annotations

import numpy as np

from kb.queries import select
from kb.store import Store


class Locator:
    """Which semantic-map region holds each of many points: the innermost box (``containment.Boxes``),
    read once from ``queries/map_boxes.rq``; a spot stands for the region it is in."""

    def __init__(self, store: Store, tolerance: float = 0.05) -> None:
        from reasoner.semantic.containment import POINT_SPOT_HALF, Boxes

        rows: dict[str, dict] = {}
        for r in select(store, "map_boxes").python_rows():
            rows.setdefault(str(r["node"]), r)
        iris = tuple(rows)
        n = len(iris)
        centers, yaws, halves = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
        for i, r in enumerate(rows.values()):
            z = r["z"]
            centers[i] = (r["x"], r["y"], 0.0 if z is None else z)
            yaws[i] = r["yaw"] or 0.0
            halves[i] = (POINT_SPOT_HALF if r["hx"] is None else r["hx"], POINT_SPOT_HALF if r["hy"] is None else r["hy"],
                         np.inf if z is None or r["hz"] is None else r["hz"])
        self.parent = {iri: _opt(r["parent"]) for iri, r in rows.items()}
        self.label = {iri: _opt(r["label"]) for iri, r in rows.items()}
        self.boxes = Boxes(iris, tuple(self.label[i] for i in iris), (None,) * n, centers, yaws, halves)
        self.depth = [self._depth(i) for i in iris]
        self.tolerance = tolerance

    def _depth(self, iri: str) -> int:
        d, seen = 0, {iri}
        while (up := self.parent.get(iri)) is not None and up not in seen:
            d, iri = d + 1, up
            seen.add(up)
        return d

    def resting_region(self, node: str | None, point) -> str | None:
        """The region an object sighted at ``point`` rests in, given the innermost node holding it
        (`regions`): the node itself, or for a point inside a piece of furniture but in none of its regions
        (a sighting placed a little off, below a table top or between two shelves), the furniture's
        region nearest to the point. Things rest in regions; nothing stands inside a table."""
        kids = [j for j, iri in enumerate(self.boxes.iris) if self.parent.get(iri) == node and "/spot/" not in iri]
        if node is None or not kids or self.parent.get(node) is None:
            return node  # a region (its children are spots), or the room itself
        b = self.boxes
        d = np.asarray(point, dtype=float) - b.centers[kids]
        c, s = np.cos(b.yaws[kids]), np.sin(b.yaws[kids])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
        gap = np.linalg.norm(np.maximum(np.abs(local) - b.halves[kids], 0.0), axis=1)
        return b.iris[kids[int(np.argmin(gap))]]

    def regions(self, points) -> list[tuple[str | None, str | None]]:
        """(region IRI, label) holding each point: the spot's region, not the spot itself."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        out: list[tuple[str | None, str | None]] = []
        for j in self.boxes.innermost(pts, self.tolerance, self.depth) if len(pts) else []:
            if j is None:
                out.append((None, None))
                continue
            iri = self.boxes.iris[j]
            up = self.parent.get(iri)
            if "/spot/" in iri and up is not None:
                iri = up
            out.append((iri, self.label.get(iri)))
        return out


def _opt(v: object) -> str | None:
    return None if v is None else str(v)


__all__ = ["Locator"]
