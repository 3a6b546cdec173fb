"""Placement facts read back: the latest stored model of each class as a probability map
(``queries/placement_mixtures.rq``) and as candidate places (``queries/placement_places.rq``).

Given a time (``at``), a class whose places depend on the time is read from its context model in force
then (``queries/placement_context_places.rq``: the SPARQL selects the context by its day part and the
weekday its day kind holds); the others keep their pooled model.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from datetime import datetime

import numpy as np

from kb.queries import select
from kb.store import Store


def _context_rows(store: Store, at: datetime, cls: str | None = None) -> dict[str, list[dict]]:
    """Class IRI -> the rows of its context model in force at ``at`` (none for a class without one)."""
    from reasoner.placement.context import _utc, day_part
    from kb.vocab import tidy

    t = _utc(at)
    out: dict[str, list[dict]] = {}
    for r in select(store, "placement_context_places", part=getattr(tidy, day_part(t)), weekday=t.isoweekday(),
                    cls=cls).python_rows():
        out.setdefault(str(r["class"]), []).append(r)
    return out


def stored_models(store: Store, at: datetime | None = None) -> dict[str, "PlacementProbability"]:  # noqa: F821
    """Class IRI -> the probability map of its latest stored model (its asserted clusters); at time
    ``at``, a class's context model in force then, where it has one."""
    from reasoner.placement import PlacementProbability

    latest: dict[str, str] = {}
    parts: dict[str, list[tuple[float, list[float], list[float]]]] = {}
    for r in select(store, "placement_mixtures").python_rows():
        cls, model = str(r["class"]), str(r["model"])
        if latest.setdefault(cls, model) != model:
            continue  # an older model of the class
        parts.setdefault(cls, []).append((float(r["weight"]), [float(r["x"]), float(r["y"]), float(r["z"])],  # type: ignore[arg-type]
                                          json.loads(str(r["covariance"]))))
    if at is not None:
        for cls, rows in _context_rows(store, at).items():
            if latest.get(cls) == str(rows[0]["pooled"]):
                parts[cls] = [(float(r["weight"]), [float(r["x"]), float(r["y"]), float(r["z"])],  # type: ignore[arg-type]
                               json.loads(str(r["covariance"]))) for r in rows]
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
    context: str | None = None      # the context model the places come from (read at a time), else None
    day_part: str | None = None     # its day part and day kind (class IRIs), None for any
    day_kind: str | None = None


def _opt(v: object) -> str | None:
    return None if v is None else str(v)


def _place(r: dict, model: str, c: str) -> Place:
    z = r["z"]
    w = float(r["weight"])  # type: ignore[arg-type]
    return Place(
        str(r["cluster"]), model, c, float(r["probability"]) if r["probability"] is not None else w,  # type: ignore[arg-type]
        None if r["cost"] is None else int(r["cost"]), w,  # type: ignore[arg-type]
        (float(r["x"]), float(r["y"]), None if z is None else float(z)),  # type: ignore[arg-type]
        np.asarray(json.loads(str(r["covariance"])), dtype=float),
        None if r["density"] is None else float(r["density"]),  # type: ignore[arg-type]
        _opt(r["region"]), _opt(r["regionLabel"]), _opt(r["furniture"]), _opt(r["furnitureLabel"]))


def stored_places(store: Store, cls: str | None = None, at: datetime | None = None) -> dict[str, StoredModel]:
    """Class IRI -> its latest stored model with its places, most probable first; at time ``at``, the
    places of its context model in force then, where it has one (``context``, ``day_part``, ``day_kind``
    say which; ``sample_count`` is then that context's)."""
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
        places.setdefault(c, []).append(_place(r, str(r["model"]), c))
    contexts: dict[str, tuple[dict, list[Place]]] = {}
    if at is not None:
        for c, crows in _context_rows(store, at, cls).items():
            if c in out and out[c].model == str(crows[0]["pooled"]):
                contexts[c] = (crows[0], [_place(r, str(r["model"]), c) for r in crows])
                places[c] = contexts[c][1]
    for c, m in out.items():
        ordered = tuple(sorted(places[c], key=lambda p: (-p.probability, p.cluster)))
        out[c] = StoredModel(m.model, m.cls, m.fitted_at, m.sample_count, m.covariance_type, m.n_components,
                             m.window, ordered)
        if c in contexts:
            r = contexts[c][0]
            out[c] = replace(out[c], context=str(r["model"]), day_part=_opt(r["dayPart"]), day_kind=_opt(r["dayKind"]),
                             sample_count=int(r["sampleCount"]))  # type: ignore[arg-type]
    return out


@dataclass(frozen=True)
class ContextScheme:
    """How a class's stored model depends on the time: the scheme chosen and the evidence."""

    model: str
    cls: str
    scheme: str
    gain: float | None
    folds_won: str | None
    contexts: tuple[tuple[str | None, str | None, int], ...]  # (day part, day kind, detections) per context


def stored_schemes(store: Store, cls: str | None = None) -> dict[str, ContextScheme]:
    """Class IRI -> the context scheme of its latest stored model (``queries/placement_context_schemes.rq``);
    classes learned without contexts are absent."""
    latest = {c: m.model for c, m in stored_places(store, cls).items()}
    rows: dict[str, list[dict]] = {}
    for r in select(store, "placement_context_schemes", cls=cls).python_rows():
        if latest.get(str(r["class"])) == str(r["model"]):
            rows.setdefault(str(r["class"]), []).append(r)
    return {c: ContextScheme(str(rs[0]["model"]), c, str(rs[0]["scheme"]),
                             None if rs[0]["gain"] is None else float(rs[0]["gain"]),  # type: ignore[arg-type]
                             _opt(rs[0]["foldsWon"]),
                             tuple((_opt(r["dayPart"]), _opt(r["dayKind"]), int(r["contextSamples"]))  # type: ignore[arg-type]
                                   for r in rs if r["context"] is not None))
            for c, rs in rows.items()}


def context_in_force(store: Store, cls: str, at: datetime) -> tuple[StoredModel | None, list[str]]:
    """The context model of ``cls`` in force at ``at`` (None: its pooled model holds then) and why, in
    words: which context's model decides, the scheme its memory follows and the held-out evidence."""
    from reasoner.placement.context import Context

    scheme = stored_schemes(store, cls).get(cls)
    model = stored_places(store, cls, at=at).get(cls)
    when = at.isoformat()
    if scheme is None:
        return None, [f"time context at {when}: none learned (placement learned without contexts); the pooled model decides"]
    if scheme.scheme == "pooled":
        return None, [f"time context at {when}: the pooled model decides: this class's memory does not depend on "
                      f"the time (no scheme of day parts or day kinds beat the pooled model in "
                      f"enough held-out weeks by enough)"]
    if model is None or model.context is None:
        return None, [f"time context at {when}: memory holds no detection in this context of scheme "
                      f"{scheme.scheme}; the pooled model decides"]
    ctx = Context(model.day_part and model.day_part.rsplit("#", 1)[-1],
                  model.day_kind and model.day_kind.rsplit("#", 1)[-1])
    return model, [f"time context at {when}: the {ctx.label()} model decides ({model.context}, "
                   f"{model.sample_count} detections): this class follows scheme {scheme.scheme}, chosen from "
                   f"held-out weeks ({scheme.folds_won} won against the pooled model, "
                   f"{scheme.gain or 0:+.2f} nats/day)"]


__all__ = ["stored_models", "stored_places", "stored_schemes", "context_in_force", "ContextScheme", "StoredModel",
           "Place"]
