"""Resolution: where an object of a class belongs in this home, when its habits and commonsense disagree.

For an object class C the resolver builds a posterior over candidate places and says why:

* **local evidence**: the clusters of C's latest placement model (``tidy:PlacementModel`` in
  ``graphs.PLACEMENT``), each located in a region / piece of furniture of the semantic map. A cluster's
  evidence is ``n = weight x sampleCount``: how many of the model's samples it explains.
* **rules of this home**: only when C has no local evidence at all, the placement rules induced from the
  home's memory (reasoner.home_rules, in the KB) that cover C lend the clusters of the classes they cover
  on their receptacle, x ``RULE_DISCOUNT`` (0.5) x the rule's confidence: a tidy:Thermos added under
  tidy:Bottle goes where this home keeps its bottles, because the fridge's rule is "a kind of Bottle";
* **borrowed evidence**: only when C has no local evidence and no rule covers it, the clusters of its ontology relatives
  (``queries/class_relatives.rq``), discounted: siblings and subclasses x ``SIBLING_DISCOUNT`` (0.5),
  relatives through a further ancestor x ``RELATIVE_DISCOUNT`` (0.25). A wine glass never seen borrows
  where this home keeps its cups.
* **commonsense prior**: the Housekeep receptacle classes of C (``graphs.COMMONSENSE``), each grounded to
  the furniture of the map of that class (or, when the home has none, of its nearest furniture superclass:
  tidy:TopCabinet -> the cupboard). A receptacle class's share of the prior is its strength over the sum of
  the strengths of the grounded ones, split equally among its pieces of furniture.

They combine as a Dirichlet posterior mean, the prior worth ``alpha`` pseudo-observations::

    posterior(place) = (alpha * prior(place) + n_local(place) + n_borrowed(place)) / (alpha + N)

A furniture's prior mass goes to the local places inside it (in proportion to their evidence), so a fridge
cluster collects the commonsense mass of the fridge; furniture with prior mass but no local place is a
candidate of its own. With N >> alpha the home's habits win; with N << alpha commonsense does. The planner
uses each candidate's probability p and cost ``floor(k / p)``, and a spot per candidate (the spot holding a
cluster's mean; the first spot of a region of the furniture for a commonsense candidate).

Each candidate's ``source`` is the largest of its three contributions; the winner's source is the rule
that won: ``local``, ``borrowed from siblings: Cup, WineGlass`` (or ``relatives``), ``commonsense``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime

from pyoxigraph import NamedNode

from kb import graphs
from kb.errors import UsageError
from kb.queries import select
from kb.store import Store
from kb.vocab import tidy

#: Pseudo-observations the commonsense prior is worth: 20 samples of this home outweigh it.
DEFAULT_ALPHA = 20.0
#: Cost scale: cost = floor(k / p).
DEFAULT_K = 100
#: Evidence borrowed from a sibling or subclass counts half, from a further relative a quarter.
SIBLING_DISCOUNT = 0.5
RELATIVE_DISCOUNT = 0.25
#: Evidence lent through one of the home's induced placement rules counts half, times the rule's confidence.
RULE_DISCOUNT = 0.5
_DISCOUNTS = {"sibling": SIBLING_DISCOUNT, "subclass": SIBLING_DISCOUNT, "relative": RELATIVE_DISCOUNT,
              "rule": RULE_DISCOUNT}
_RELATION_ORDER = {"sibling": 0, "subclass": 1, "relative": 2, "rule": 3}

LOCAL, BORROWED, COMMONSENSE = "local", "borrowed", "commonsense"


@dataclass(frozen=True)
class Candidate:
    """A place the object may go, with its posterior probability and where that comes from.

    ``place_iri``: the cluster (local), the region (borrowed) or the furniture (commonsense). ``evidence``,
    ``borrowed`` and ``prior_mass`` are its three contributions in samples (``prior_mass`` = alpha x prior);
    ``facts`` the IRIs they come from (clusters, commonsense placements).
    """

    place_iri: str
    region: str | None
    furniture: str | None
    furniture_class: str | None
    probability: float
    cost: int
    source: str
    facts: tuple[str, ...] = ()
    spot: str | None = None
    label: str | None = None
    evidence: float = 0.0
    borrowed: float = 0.0
    prior_mass: float = 0.0
    borrowed_from: tuple[str, ...] = ()

    @property
    def mass(self) -> float:
        return self.evidence + self.borrowed + self.prior_mass


@dataclass(frozen=True)
class Resolution:
    """The resolved goal for a class: its candidates (most probable first), the rule that won, and why."""

    cls: str
    candidates: tuple[Candidate, ...]
    rule: str
    explanation: tuple[str, ...]
    alpha: float
    k: int
    evidence: float = 0.0
    borrowed: float = 0.0
    borrowed_from: tuple[str, ...] = ()
    model: str | None = None
    commonsense_facts: tuple[str, ...] = ()

    @property
    def winner(self) -> Candidate | None:
        return self.candidates[0] if self.candidates else None

    def as_dict(self) -> dict[str, object]:
        return {"class": self.cls, "rule": self.rule, "alpha": self.alpha, "k": self.k, "evidence": self.evidence,
                "borrowed": self.borrowed, "borrowed_from": list(self.borrowed_from), "model": self.model,
                "commonsense_facts": list(self.commonsense_facts), "explanation": list(self.explanation),
                "candidates": [{"place": c.place_iri, "label": c.label, "region": c.region, "spot": c.spot,
                                "furniture": c.furniture, "furniture_class": c.furniture_class,
                                "probability": c.probability, "cost": c.cost, "source": c.source,
                                "evidence": c.evidence, "borrowed": c.borrowed, "prior_mass": c.prior_mass,
                                "borrowed_from": list(c.borrowed_from), "facts": list(c.facts)}
                               for c in self.candidates]}


# -- inputs -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Cluster:
    iri: str
    model: str
    cls: str
    support: float  # weight x sampleCount
    mean: tuple[float, float, float | None]
    region: str | None
    region_label: str | None
    furniture: str | None
    furniture_class: str | None
    furniture_label: str | None


def latest_clusters(store: Store, cls: str | None = None, *,
                    placement: NamedNode = graphs.PLACEMENT,
                    semantic_map: NamedNode = graphs.SEMANTIC_MAP) -> dict[str, list[_Cluster]]:
    """The clusters of each class's latest model (by ``tidy:fittedAt``, then IRI), by class IRI."""
    rows = select(store, "placement_clusters", cls=cls, placement=placement, map=semantic_map).python_rows()
    latest: dict[str, tuple[str, str]] = {}
    for r in rows:
        key = (str(r["fittedAt"] or ""), str(r["model"]))
        if key > latest.get(str(r["class"]), ("", "")):
            latest[str(r["class"])] = key
    out: dict[str, list[_Cluster]] = {}
    for r in rows:
        if latest[str(r["class"])][1] != r["model"]:
            continue
        z = r["z"]
        out.setdefault(str(r["class"]), []).append(_Cluster(
            str(r["cluster"]), str(r["model"]), str(r["class"]), float(r["weight"]) * float(r["sampleCount"]),  # type: ignore[arg-type]
            (float(r["x"]), float(r["y"]), None if z is None else float(z)),  # type: ignore[arg-type]
            _opt(r["region"]), _opt(r["regionLabel"]), _opt(r["furniture"]), _opt(r["furnitureClass"]),
            _opt(r["furnitureLabel"])))
    return out


@dataclass(frozen=True)
class PriorShare:
    """One piece of furniture's share of the commonsense prior, and the placements it comes from."""

    furniture: str
    furniture_class: str | None
    label: str | None
    prior: float
    facts: tuple[str, ...]
    receptacles: tuple[str, ...]


def commonsense_prior(store: Store, cls: str, *, commonsense: NamedNode = graphs.COMMONSENSE,
                      semantic_map: NamedNode = graphs.SEMANTIC_MAP) -> list[PriorShare]:
    """The commonsense prior of ``cls`` over the furniture of the map, most probable first (sums to 1).

    A receptacle class with no furniture in the home (neither its own class nor its nearest furniture
    superclass) drops out, and the others are renormalised: the prior speaks only of places that exist.
    """
    rows = select(store, "commonsense_for_class", cls=cls, commonsense=commonsense, map=semantic_map).python_rows()
    by_receptacle: dict[str, dict[str, object]] = {}
    for r in rows:
        entry = by_receptacle.setdefault(str(r["receptacle"]), {"placement": str(r["placement"]),
                                                                "strength": float(r["strength"]),  # type: ignore[arg-type]
                                                                "exact": {}, "parent": {}})
        if r["furniture"] is None:
            continue
        kind = "exact" if r["via"] == "class" else "parent"
        entry[kind][str(r["furniture"])] = (_opt(r["furnitureClass"]), _opt(r["furnitureLabel"]))  # type: ignore[index]
    grounded = {rc: (e["exact"] or e["parent"], e) for rc, e in by_receptacle.items() if e["exact"] or e["parent"]}
    total = sum(float(e["strength"]) for _, e in grounded.values())  # type: ignore[arg-type]
    if total <= 0:
        return []
    shares: dict[str, dict[str, object]] = {}
    for receptacle, (furniture, e) in grounded.items():
        each = float(e["strength"]) / total / len(furniture)  # type: ignore[arg-type]
        for iri, (fcls, label) in furniture.items():  # type: ignore[attr-defined]
            s = shares.setdefault(iri, {"cls": fcls, "label": label, "prior": 0.0, "facts": [], "receptacles": []})
            s["prior"] = float(s["prior"]) + each  # type: ignore[arg-type]
            s["facts"].append(e["placement"])  # type: ignore[attr-defined]
            s["receptacles"].append(receptacle)  # type: ignore[attr-defined]
    out = [PriorShare(iri, s["cls"], s["label"], float(s["prior"]), tuple(s["facts"]),  # type: ignore[arg-type]
                      tuple(s["receptacles"])) for iri, s in shares.items()]  # type: ignore[arg-type]
    return sorted(out, key=lambda p: (-p.prior, p.furniture))


@dataclass(frozen=True)
class Relative:
    cls: str
    relation: str  # "sibling", "subclass" or "relative"
    via: str


def relatives(store: Store, cls: str) -> list[Relative]:
    """The portable classes near ``cls`` in the ontology, each with its closest relation, closest first."""
    best: dict[str, Relative] = {}
    for r in select(store, "class_relatives", cls=cls).python_rows():
        rel = Relative(str(r["relative"]), str(r["relation"]), str(r["via"]))
        old = best.get(rel.cls)
        if old is None or _RELATION_ORDER[rel.relation] < _RELATION_ORDER[old.relation]:
            best[rel.cls] = rel
    return sorted(best.values(), key=lambda r: (_RELATION_ORDER[r.relation], r.cls))


# -- the model --------------------------------------------------------------------------------------------
@dataclass
class _Place:
    iri: str
    region: str | None
    label: str | None
    furniture: str | None
    furniture_class: str | None
    furniture_label: str | None
    mean: tuple[float, float, float | None] | None = None
    evidence: float = 0.0
    borrowed: float = 0.0
    prior_mass: float = 0.0
    facts: list[str] = field(default_factory=list)
    borrowed_from: list[str] = field(default_factory=list)
    heaviest: float = 0.0  # the support of the cluster whose mean locates a borrowed place

    @property
    def local_mass(self) -> float:
        return self.evidence + self.borrowed

    @property
    def source(self) -> str:
        # Ties go to the evidence: a home's habit over a prior of equal weight.
        parts = {LOCAL: self.evidence, BORROWED: self.borrowed, COMMONSENSE: self.prior_mass}
        return max((LOCAL, BORROWED, COMMONSENSE), key=lambda s: parts[s])


def resolve(store: Store, cls: str | NamedNode, *, k: int = DEFAULT_K, alpha: float = DEFAULT_ALPHA,
            max_candidates: int | None = None, borrow: bool = True,
            placement: NamedNode = graphs.PLACEMENT, commonsense: NamedNode = graphs.COMMONSENSE,
            semantic_map: NamedNode = graphs.SEMANTIC_MAP, at: datetime | None = None) -> Resolution:
    """The posterior over places for objects of ``cls`` (an IRI, ``tidy:Bottle``, ``Bottle`` or ``bottle``).

    ``alpha``: the commonsense prior's worth in samples (0: local evidence only); ``k``: cost scale;
    ``max_candidates``: keep only the most probable (their probabilities are not renormalised: they stay
    shares of the whole posterior); ``borrow=False`` turns off borrowing from ontology relatives.
    ``at``: the class's own evidence is that of its placement context in force at this time
    (`placement.places.context_in_force`), where its memory depends on the time.
    """
    if k <= 0:
        raise UsageError(f"k must be > 0, not {k}")
    if not (alpha >= 0 and math.isfinite(alpha)):
        raise UsageError(f"alpha must be a number >= 0, not {alpha}")
    cls_iri = class_iri(cls, store)
    clusters = latest_clusters(store, placement=placement, semantic_map=semantic_map)
    context_lines: list[str] = []
    if at is not None:
        clusters[cls_iri], context_lines = _in_context(store, cls_iri, clusters.get(cls_iri, []), at)
    own = [c for c in clusters.get(cls_iri, []) if c.support > 0]
    places: dict[str, _Place] = {}
    for c in own:
        p = places[c.iri] = _Place(c.iri, c.region, c.region_label, c.furniture, c.furniture_class,
                                   c.furniture_label, c.mean)
        p.evidence, p.facts = c.support, [c.iri]

    borrowed_total, lenders = 0.0, []
    # A class the home never placed: first the home's own placement rules that cover it (reasoner.home_rules,
    # asserted in the KB), else its ontology relatives.
    rule_hits = _covering_rules(store, cls_iri, placement) if not own and borrow else []
    for hit in rule_hits:
        for lender in hit.covers:
            lent = [c for c in clusters.get(lender, []) if c.support > 0 and c.furniture == hit.receptacle]
            if not lent:
                continue
            if local_name(lender) not in [local_name(x.cls) for x in lenders]:
                lenders.append(Relative(lender, "rule", hit.iri))
            for c in lent:
                key = c.region or c.iri
                p = places.get(key)
                if p is None:
                    p = places[key] = _Place(key, c.region, c.region_label, c.furniture, c.furniture_class,
                                             c.furniture_label)
                share = RULE_DISCOUNT * hit.confidence * c.support
                p.borrowed += share
                borrowed_total += share
                p.facts += [f for f in (hit.iri, c.iri) if f not in p.facts]
                if local_name(lender) not in p.borrowed_from:
                    p.borrowed_from.append(local_name(lender))
                if c.support > p.heaviest:
                    p.heaviest, p.mean = c.support, c.mean
    if not own and borrow and not rule_hits:
        for rel in relatives(store, cls_iri):
            lent = [c for c in clusters.get(rel.cls, []) if c.support > 0]
            if not lent:
                continue
            lenders.append(rel)
            for c in lent:
                key = c.region or c.iri  # the relatives' clusters in one region are one place
                p = places.get(key)
                if p is None:
                    p = places[key] = _Place(key, c.region, c.region_label, c.furniture, c.furniture_class,
                                             c.furniture_label)
                share = _DISCOUNTS[rel.relation] * c.support
                p.borrowed += share
                borrowed_total += share
                p.facts.append(c.iri)
                if local_name(rel.cls) not in p.borrowed_from:
                    p.borrowed_from.append(local_name(rel.cls))
                if c.support > p.heaviest:
                    p.heaviest, p.mean = c.support, c.mean

    prior = commonsense_prior(store, cls_iri, commonsense=commonsense, semantic_map=semantic_map) if alpha else []
    by_furniture: dict[str, list[_Place]] = {}
    for p in places.values():
        if p.furniture is not None:
            by_furniture.setdefault(p.furniture, []).append(p)
    for share in prior:
        holders = by_furniture.get(share.furniture)
        if holders:  # the furniture's prior mass goes to this home's places in it
            weight = sum(h.local_mass for h in holders)
            for h in holders:
                h.prior_mass += alpha * share.prior * h.local_mass / weight
                h.facts += [f for f in share.facts if f not in h.facts]
        else:
            region, label = _first_region(store, share.furniture, semantic_map)
            p = places[share.furniture] = _Place(share.furniture, region, label, share.furniture,
                                                 share.furniture_class, share.label)
            p.prior_mass, p.facts = alpha * share.prior, list(share.facts)

    total = sum(p.evidence + p.borrowed + p.prior_mass for p in places.values())
    ranked = sorted((p for p in places.values() if p.evidence + p.borrowed + p.prior_mass > 0),
                    key=lambda p: (-(p.evidence + p.borrowed + p.prior_mass), p.iri))
    if max_candidates is not None:
        ranked = ranked[:max(0, max_candidates)]
    spots = _spots(store, ranked, semantic_map)
    candidates = tuple(_candidate(p, total, k, spots.get(p.iri)) for p in ranked)
    evidence = sum(c.support for c in own)
    model = own[0].model if own else None
    rule = _rule(candidates[0], lenders, rule_hits) if candidates else "none"
    facts = tuple(dict.fromkeys(f for s in prior for f in s.facts))
    resolution = Resolution(cls_iri, candidates, rule, (), alpha, k, evidence, borrowed_total,
                            tuple(local_name(r.cls) for r in lenders), model, facts)
    explained = _with_explanation(resolution, own, lenders, prior, rule_hits)
    if context_lines:  # which time context's model decided, and why
        explained = replace(explained, explanation=(*explained.explanation, *context_lines))
    return explained


def _candidate(p: _Place, total: float, k: int, spot: str | None) -> Candidate:
    probability = (p.evidence + p.borrowed + p.prior_mass) / total
    return Candidate(p.iri, p.region, p.furniture, p.furniture_class, probability, cost(probability, k), p.source,
                     tuple(p.facts), spot, _place_label(p), p.evidence, p.borrowed, p.prior_mass,
                     tuple(p.borrowed_from))


def cost(probability: float, k: int = DEFAULT_K) -> int:
    """The planner's cost of a place: floor(k / p); an impossible place (p = 0) is not a candidate."""
    if probability <= 0:
        raise ValueError("a place of probability 0 has no cost")
    return math.floor(k / probability)


def _in_context(store: Store, cls: str, own: list[_Cluster], at: datetime) -> tuple[list[_Cluster], list[str]]:
    """The class's clusters reweighted by its context model in force at ``at`` (the same places), and why."""
    from reasoner.placement.places import context_in_force

    model, why = context_in_force(store, cls, at)
    if model is None:
        return own, why
    by_suffix = {c.iri.rsplit("/", 1)[-1]: c for c in own}
    out = []
    for p in model.places:
        c = by_suffix.get(p.cluster.rsplit("/", 1)[-1])
        if c is not None:
            out.append(replace(c, iri=p.cluster, model=model.context or c.model, support=p.weight * model.sample_count))
    return out, why


def _covering_rules(store: Store, cls: str, placement: NamedNode) -> list:
    """The home's stored placement rules that cover ``cls`` (none when no rules were induced, or when the
    placement models read are not the default graph's, which the stored rules come from)."""
    from reasoner import home_rules

    if placement != graphs.PLACEMENT or home_rules.RULES not in store.graphs():
        return []
    return home_rules.rules_for(store, cls)


def _rule(winner: Candidate, lenders: Sequence[Relative], rule_hits: Sequence = ()) -> str:
    if winner.source != BORROWED:
        return winner.source
    hit = next((h for h in rule_hits if h.receptacle == winner.furniture), None)
    if hit is not None:
        return f"home rule '{hit.statement()}'"
    names = list(winner.borrowed_from)
    kinds = {r.relation for r in lenders if local_name(r.cls) in names}
    return f"borrowed from {'siblings' if kinds <= {'sibling'} else 'relatives'}: {', '.join(names)}"


def _with_explanation(r: Resolution, own: Sequence[_Cluster], lenders: Sequence[Relative],
                      prior: Sequence[PriorShare], rule_hits: Sequence = ()) -> Resolution:
    name = local_name(r.cls)
    lines: list[str] = []
    w = r.winner
    if w is None:
        lines.append(f"{name}: no candidate place: no placement model, no relative with one, and no commonsense "
                     "receptacle of this class in the semantic map")
    else:
        lines.append(f"{name} -> {w.label}: rule {r.rule}; p = {w.probability:.3f} (share of the posterior), "
                     f"cost {w.cost}")
        lines.append(f"  evidence {w.evidence:.1f} samples, borrowed {w.borrowed:.1f}, prior mass "
                     f"{w.prior_mass:.1f} of alpha = {r.alpha:g}")
        lines.append(f"  facts: {', '.join(w.facts)}")
    if own:
        lines.append(f"local evidence: {r.evidence:.0f} samples in {len(own)} clusters of {own[0].model}")
    else:
        lines.append("local evidence: none for this class")
    if rule_hits:
        lines.append(f"{name} was never placed here: placed by this home's rules (induced from its memory of "
                     f"{', '.join(dict.fromkeys(local_name(c) for h in rule_hits for c in h.covers))}; "
                     f"x{RULE_DISCOUNT:g} x confidence)")
        lines += [f"  rule: {h.describe()}" for h in rule_hits]
    for rel in lenders:
        if rel.relation == "rule":
            continue
        lines.append(f"borrowed from {local_name(rel.cls)} ({rel.relation} via {local_name(rel.via)}, "
                     f"x{_DISCOUNTS[rel.relation]:g})")
    if prior:
        top = ", ".join(f"{_label(s.label, s.furniture)} {s.prior:.2f}" for s in prior[:3])
        lines.append(f"commonsense prior (alpha = {r.alpha:g} pseudo-observations): {top}")
    elif r.alpha:
        lines.append("commonsense prior: no receptacle class of this object is in the semantic map")
    return Resolution(r.cls, r.candidates, r.rule, tuple(lines), r.alpha, r.k, r.evidence, r.borrowed,
                      r.borrowed_from, r.model, r.commonsense_facts)


# -- the map: regions and spots for the planner -----------------------------------------------------------
def _first_region(store: Store, furniture: str, semantic_map: NamedNode) -> tuple[str | None, str | None]:
    """A region of the furniture for a commonsense candidate: the first by IRI (bottom shelf, top)."""
    rows = [r for r in _regions(store, semantic_map) if r["parent"] == furniture]
    if not rows:
        return None, None
    first = min(rows, key=lambda r: str(r["node"]))
    return str(first["node"]), _opt(first["label"])


def _regions(store: Store, semantic_map: NamedNode) -> list[dict[str, object]]:
    return [r for r in select(store, "regions", map=semantic_map, kind=tidy.Region).python_rows()
            if r["class"] != tidy.Spot.value]


def _spots(store: Store, places: Sequence[_Place], semantic_map: NamedNode) -> dict[str, str]:
    """A spot for each place: the spot that holds the cluster's mean, else the first spot of its region."""
    from reasoner.semantic.containment import locate  # numpy; only when there is something to place

    out: dict[str, str] = {}
    if not places:
        return out
    spot_rows = select(store, "regions", map=semantic_map, kind=tidy.Spot).python_rows()
    first_spot: dict[str, str] = {}
    for r in sorted(spot_rows, key=lambda r: str(r["node"])):
        first_spot.setdefault(str(r["parent"]), str(r["node"]))
    with_mean = [p for p in places if p.mean is not None]
    points = [(p.mean[0], p.mean[1], p.mean[2] if p.mean[2] is not None else 0.0) for p in with_mean]  # type: ignore[index]
    for p, where in zip(with_mean, locate(store, points, graph=semantic_map) if points else []):
        if where.node is not None and where.cls == tidy.Spot.value and (
                p.region is None or where.is_in(p.region)):
            out[p.iri] = where.node
    for p in places:
        if p.iri not in out and p.region is not None and p.region in first_spot:
            out[p.iri] = first_spot[p.region]
    return out


# -- names ------------------------------------------------------------------------------------------------
def class_iri(cls: str | NamedNode, store: Store | None = None) -> str:
    """The class IRI for an IRI, ``tidy:Bottle``, ``Bottle``, ``bottle``, a COCO label (``wine glass``) or a
    free-text name (``mug`` -> tidy:Cup: :func:`reasoner.class_names.resolve_class_name`, which also says why)."""
    if isinstance(cls, NamedNode):
        return cls.value
    from reasoner.class_names import resolve_class_name

    return resolve_class_name(cls, store).iri


def local_name(iri: str | None) -> str:
    if iri is None:
        return "?"
    return iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def _label(label: str | None, iri: str | None) -> str:
    return label or local_name(iri)


def _place_label(p: _Place) -> str:
    furniture = _label(p.furniture_label, p.furniture) if p.furniture else None
    region = _label(p.label, p.region) if p.region else None
    if region and furniture and region != furniture:
        return f"{region} ({furniture})"
    return region or furniture or local_name(p.iri)


def _opt(value: object) -> str | None:
    return None if value is None else str(value)


__all__ = ["resolve", "Resolution", "Candidate", "commonsense_prior", "PriorShare", "relatives", "Relative",
           "latest_clusters", "cost", "class_iri", "local_name", "DEFAULT_ALPHA", "DEFAULT_K",
           "SIBLING_DISCOUNT", "RELATIVE_DISCOUNT"]
