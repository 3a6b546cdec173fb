"""Placement facts read back: the latest stored model of each class as a probability map
(``queries/placement_mixtures.rq``) and as candidate places (``queries/placement_places.rq``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from kb.queries import select
from kb.store import Store


def stored_models(store: Store) -> dict[str, "PlacementProbability"]:  # noqa: F821
    """Class IRI -> the probability map of its latest stored model (its asserted clusters)."""
    from reasoner.placement import PlacementProbability

    latest: dict[str, str] = {}
    parts: dict[str, list[tuple[float, list[float], list[float]]]] = {}
    for r in select(store, "placement_mixtures").python_rows():
        cls, model = str(r["class"]), str(r["model"])
        if latest.setdefault(cls, model) != model:
            continue  # an older model of the class
        parts.setdefault(cls, []).append((float(r["weight"]), [float(r["x"]), float(r["y"]), float(r["z"])],  # type: ignore[arg-type]
                                          json.loads(str(r["covariance"]))))
    out = {}
    for cls, rows in parts.items():
        w = np.array([p[0] for p in rows])
        out[cls] = PlacementProbability(w / w.sum(), [p[1] for p in rows], [p[2] for p in rows])
    return out


@dataclass(frozen=True)
class Place:
    """A candidate place of a class: one asserted cluster of its latest model."""

    cluster: str
    model: str
    cls: str
    probability: float
    cost: int | None
    weight: float
    mean: tuple[float, float, float | None]
    covariance: np.ndarray
    density: float | None
    region: str | None
    region_label: str | None
    furniture: str | None
    furniture_label: str | None

    def as_dict(self) -> dict[str, object]:
        return {"cluster": self.cluster, "class": self.cls, "probability": self.probability, "cost": self.cost,
                "weight": self.weight, "mean": list(self.mean), "density_at_mean": self.density,
                "region": self.region, "region_label": self.region_label, "furniture": self.furniture,
                "furniture_label": self.furniture_label}


@dataclass(frozen=True)
class StoredModel:
    model: str
    cls: str
    fitted_at: str | None
    sample_count: int
    covariance_type: str
    n_components: int
    window: tuple[str | None, str | None]
    places: tuple[Place, ...]


def _opt(v: object) -> str | None:
    return None if v is None else str(v)


def stored_places(store: Store, cls: str | None = None) -> dict[str, StoredModel]:
    """Class IRI -> its latest stored model with its places, most probable first."""
    rows = select(store, "placement_places", cls=cls).python_rows()
    latest: dict[str, tuple[str, str]] = {}
    for r in rows:
        key = (str(r["fittedAt"] or ""), str(r["model"]))
        if key > latest.get(str(r["class"]), ("", "")):
            latest[str(r["class"])] = key
    out: dict[str, StoredModel] = {}
    places: dict[str, list[Place]] = {}
    for r in rows:
        c = str(r["class"])
        if latest[c][1] != str(r["model"]):
            continue
        if c not in out:
            out[c] = StoredModel(str(r["model"]), c, _opt(r["fittedAt"]), int(r["sampleCount"]),  # type: ignore[arg-type]
                                 str(r["covarianceType"]), int(r["nComponents"]),  # type: ignore[arg-type]
                                 (_opt(r["windowStart"]), _opt(r["windowEnd"])), ())
        z = r["z"]
        w = float(r["weight"])  # type: ignore[arg-type]
        places.setdefault(c, []).append(Place(
            str(r["cluster"]), str(r["model"]), c, float(r["probability"]) if r["probability"] is not None else w,  # type: ignore[arg-type]
            None if r["cost"] is None else int(r["cost"]), w,  # type: ignore[arg-type]
            (float(r["x"]), float(r["y"]), None if z is None else float(z)),  # type: ignore[arg-type]
            np.asarray(json.loads(str(r["covariance"])), dtype=float),
            None if r["density"] is None else float(r["density"]),  # type: ignore[arg-type]
            _opt(r["region"]), _opt(r["regionLabel"]), _opt(r["furniture"]), _opt(r["furnitureLabel"])))
    for c, m in out.items():
        ordered = tuple(sorted(places[c], key=lambda p: (-p.probability, p.cluster)))
        out[c] = StoredModel(m.model, m.cls, m.fitted_at, m.sample_count, m.covariance_type, m.n_components,
                             m.window, ordered)
    return out


__all__ = ["stored_models", "stored_places", "StoredModel", "Place"]
