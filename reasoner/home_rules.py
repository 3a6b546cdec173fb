"""Placement rules of this home, induced from its memory and kept in the KB (issue 17, items 1 and 3).

The examples are the home's placement models: a class is an example of a piece of furniture when a
cluster holding at least ``EXAMPLE_SHARE`` of the class's samples lies in it (the bottle: the fridge and
the dining table). A class's concepts are its ontology classes (itself and its ancestors below
tidy:HouseholdObject, so a new tidy:Thermos under tidy:Bottle has Bottle and Drinkware) and what WordNet
says of its label (reasoner.rule_induction). The rules per furniture are those of
:func:`reasoner.rule_induction.induce`: concepts that cover some of its classes and no class kept
elsewhere. One class suffices (``MIN_COVER``), unlike for a TidyBot scenario's single objects: an example
here is a class the robot saw placed there hundreds of times, and a new subclass of it (a thermos under
bottle) should follow it. They are asserted in the graph :data:`RULES` (``tidy:PlacementRule``: its
receptacle, concept, covered classes, examples, confidence, rank, and the models it was induced from) and
read back by ``queries/placement_rules.rq``: ``tidykb explain`` shows the rule that placed a class, and the
resolver (reasoner.resolution) places a class the home never placed by the rules that cover it.
"""
from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.queries import select
from kb.store import Store
from kb.vocab import RDF, XSD, individual, tidy
from reasoner import rule_induction
from reasoner.rule_induction import Concept

#: The graph of the induced rules.
RULES = NamedNode(graphs.GRAPH_BASE + "placement-rules")
#: A cluster with this share of its class's samples makes the class an example of the cluster's furniture.
EXAMPLE_SHARE = 0.25
#: Classes a rule must cover (see the module docstring).
MIN_COVER = 1
#: Rules kept per piece of furniture (the strongest; the first is its summary).
RULES_PER_RECEPTACLE = 10


@dataclass(frozen=True)
class HomeRule:
    """A rule as stored: what goes on ``receptacle``, and the classes it was induced from."""

    iri: str
    receptacle: str
    receptacle_label: str | None
    concept: str
    concept_label: str
    kind: str
    covers: tuple[str, ...]
    examples: int
    confidence: float
    rank: int

    def statement(self) -> str:
        """The rule alone: 'fridge holds a kind of bottle (ontology)'."""
        return self.describe().split(": covers ", 1)[0]

    def describe(self) -> str:
        what = {"class": f"a kind of {self.concept_label} (ontology)", "category": f"a kind of {self.concept_label} "
                "(WordNet)", "attribute": f"{self.concept_label} (WordNet, of its name's modifier)"}.get(
            self.kind, f"'{self.concept_label}' in its name")
        covers = ", ".join(_local(c) for c in self.covers)
        return (f"{self.receptacle_label or _local(self.receptacle)} holds {what}: covers {covers} "
                f"({len(self.covers)} of the {self.examples} classes kept there, none kept elsewhere; "
                f"confidence {self.confidence:.2f})")


def _local(iri: str) -> str:
    return iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def class_concepts(store: Store) -> dict[str, frozenset[Concept]]:
    """Every portable class's concepts: its ontology classes, and WordNet's and the words' of its label."""
    onto: dict[str, set[Concept]] = {}
    labels: dict[str, str] = {}
    for r in select(store, "class_ancestors").python_rows():
        cls, anc = str(r["class"]), str(r["ancestor"])
        labels.setdefault(cls, str(r["classLabel"] or _local(cls)))
        onto.setdefault(cls, set()).add(Concept(f"onto:{anc}", str(r["ancestorLabel"] or _local(anc)), "class",
                                                rule_induction.FULL_DEPTH))
    return {cls: frozenset(cs | rule_induction.concepts(labels[cls])) for cls, cs in onto.items()}


def induce_home_rules(store: Store) -> tuple[list[tuple[Concept, rule_induction.Rule]], list[str]]:
    """(the rules, strongest first per furniture; the models they come from) from the latest placement models."""
    from reasoner.resolution import latest_clusters

    clusters = latest_clusters(store)
    examples: list[tuple[str, str]] = []
    models: set[str] = set()
    for cls, cs in clusters.items():
        total = sum(c.support for c in cs)
        for c in cs:
            if c.furniture is not None and total > 0 and c.support / total >= EXAMPLE_SHARE \
                    and (cls, c.furniture) not in examples:
                examples.append((cls, c.furniture))
                models.add(c.model)
    known = class_concepts(store)
    examples = [(cls, f) for cls, f in examples if cls in known]
    furniture = sorted({f for _, f in examples})
    # A class kept on two pieces of furniture is an example of both; its concepts then belong to both and
    # make no rule for either (they do not tell the two apart), which is what the data says.
    rules = rule_induction.induce(examples, furniture, known, min_cover=MIN_COVER)
    out = [(r.concept, r) for f in furniture for r in rules[f][:RULES_PER_RECEPTACLE]]
    return out, sorted(models)


def rule_triples(rules: Sequence[tuple[Concept, rule_induction.Rule]], models: Sequence[str]) -> list[Triple]:
    out: list[Triple] = []
    rank: dict[str, int] = {}
    for concept, rule in rules:
        rank[rule.receptacle] = rank.get(rule.receptacle, 0) + 1
        key = hashlib.sha256(f"{rule.receptacle} {concept.key}".encode()).hexdigest()[:16]
        node = individual(f"placement-rule/{_local(rule.receptacle)}/{key}")
        out += [Triple(node, RDF.type, tidy.PlacementRule),
                Triple(node, tidy.ruleReceptacle, NamedNode(rule.receptacle)),
                Triple(node, tidy.ruleConcept, Literal(concept.key)),
                Triple(node, tidy.ruleConceptLabel, Literal(concept.label)),
                Triple(node, tidy.ruleConceptKind, Literal(concept.kind)),
                Triple(node, tidy.ruleExamples, Literal(str(rule.examples), datatype=XSD.integer)),
                Triple(node, tidy.ruleConfidence, Literal(f"{rule.confidence:.6g}", datatype=XSD.double)),
                Triple(node, tidy.ruleRank, Literal(str(rank[rule.receptacle]), datatype=XSD.integer))]
        out += [Triple(node, tidy.ruleCovers, NamedNode(c)) for c in rule.covers]
        out += [Triple(node, tidy.inducedFrom, NamedNode(m)) for m in models]
    return out


def assert_rules(store: Store) -> int:
    """Induce the rules from the latest placement models and make :data:`RULES` hold exactly them (atomic)."""
    rules, models = induce_home_rules(store)
    store.replace_graph(RULES, rule_triples(rules, models))
    return len(rules)


def ensure_rules(store: Store) -> bool:
    """Induce and assert the rules when the placement models changed since they were (True when rewritten)."""
    from reasoner.resolution import latest_clusters

    current = sorted({c.model for cs in latest_clusters(store).values() for c in cs})
    stored = select(store, "placement_rule_models", rules=RULES).python_rows()
    if sorted(str(r["model"]) for r in stored) == current and (stored or not current):
        return False
    assert_rules(store)
    return True


def stored_rules(store: Store, *, rules: NamedNode = RULES,
                 semantic_map: NamedNode = graphs.SEMANTIC_MAP) -> list[HomeRule]:
    """The rules in the KB, by receptacle and rank."""
    rows = select(store, "placement_rules", rules=rules, map=semantic_map).python_rows()
    by_iri: dict[str, dict] = {}
    for r in rows:
        entry = by_iri.setdefault(str(r["rule"]), {"row": r, "covers": []})
        entry["covers"].append(str(r["covers"]))
    out = []
    for iri, e in by_iri.items():
        r = e["row"]
        out.append(HomeRule(iri, str(r["receptacle"]), None if r["receptacleLabel"] is None else str(r["receptacleLabel"]),
                            str(r["concept"]), str(r["conceptLabel"]), str(r["kind"]), tuple(sorted(e["covers"])),
                            int(r["examples"]), float(r["confidence"]), int(r["rank"])))  # type: ignore[arg-type]
    return sorted(out, key=lambda h: (h.receptacle, h.rank))


def rules_for(store: Store, cls: str, rules: Sequence[HomeRule] | None = None) -> list[HomeRule]:
    """The stored rules that cover class ``cls`` (its concepts include the rule's), the best per receptacle
    (lowest rank), most confident first; none when the class is itself an example of the rule."""
    rules = stored_rules(store) if rules is None else rules
    mine = {c.key for c in class_concepts(store).get(cls, frozenset())}
    best: dict[str, HomeRule] = {}
    for h in rules:
        if h.concept in mine and cls not in h.covers and (h.receptacle not in best or h.rank < best[h.receptacle].rank):
            best[h.receptacle] = h
    return sorted(best.values(), key=lambda h: (-h.confidence, h.rank, h.receptacle))


__all__ = ["RULES", "HomeRule", "EXAMPLE_SHARE", "RULES_PER_RECEPTACLE", "class_concepts", "induce_home_rules",
           "assert_rules", "ensure_rules", "stored_rules", "rules_for", "rule_triples"]
