"""Summarize a home's examples into rules, then place unseen objects by them (TidyBot's insight, no LLM).

The examples are (object name, receptacle) pairs. Every name has *concepts*, the evidence of what it is:

- ``category``: the WordNet hypernyms of its head noun, all the way up ("pear" -> pome, edible fruit,
  produce, food, ...), each with its depth below WordNet's root (deeper: more specific);
- ``attribute``: the WordNet hypernyms of its modifier ("stainless steel fork" -> steel, alloy, mixture;
  "copper pot" -> copper, metallic element);
- ``word``: the words of the name ("canned pears" -> canned, pear), for what WordNet lacks (brands, "stock").

For each receptacle the rules are the concepts that cover some of its examples and none of the other
receptacles' examples (the consistent hypotheses); a rule's ``coverage`` is the share of the receptacle's
examples it covers. The receptacle's *summary* is the most specific of its rules of the largest coverage
("pome" for a pear and an apple beside toys): the least general generalization of its examples.

A rule counts only when it generalizes: it covers at least ``min_cover`` of the receptacle's examples
(all of them when it has fewer). A concept that one example has and the others lack is no summary of
the receptacle; with two examples a receptacle, one shared concept is.

An unseen object matches a receptacle by the best of that receptacle's rules that the object has; a rule's
strength is its coverage times its *informativeness*, ``log(N / n_c) / log(N)`` for a concept that ``n_c``
of ``N`` reference names have (the Housekeep objects and the COCO classes, in reasoner/data): "artifact"
is true of most household things and says little, "edible fruit" or the word "plastic" says much.
Objects that no rule covers are left to similarity and commonsense (reasoner.tidybot).

Which WordNet sense of a head noun counts is a design choice cross-validated by benchmarks/tidybot.py:
the most frequent (``1``), the first of a household kind (``"household"``: WordNet's first "peach" is the
tree), or the one the home's other names share most (``"context"``).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

from reasoner import lexicon

#: Examples a rule must cover to count (or all of the receptacle's, when it has fewer).
MIN_COVER = 2
#: WordNet depth treated as fully specific; a name's own word counts as this deep.
FULL_DEPTH = 12
#: Concepts this near WordNet's root explain nothing ("entity", "physical entity", "object", "whole").
MIN_DEPTH = 4
#: WordNet senses of a name's head noun that count: the most frequent ones (or "household", "context": see
#: in_context).
SENSES: int | str = 1
#: Senses "household" and "context" choose among, and the lead (in informativeness summed over the home's
#: names) that a later sense needs over the first for "context".
CONTEXT_SENSES = 3
CONTEXT_MARGIN = 0.5
#: WordNet lexicographer files of what a home keeps: noun.artifact, noun.communication (books, letters),
#: noun.food, noun.substance (flour, detergent).
HOUSEHOLD_LEXFILES = frozenset({6, 10, 13, 27})
_STOPWORDS = frozenset({"a", "an", "and", "of", "the", "with", "for", "in", "on", "to", "set", "pack", "bag", "box",
                        "case", "jar", "can", "bottle", "piece", "slice"})


@dataclass(frozen=True)
class Concept:
    key: str
    label: str
    kind: str  # "category", "attribute", "word" (and "class", an ontology class, in reasoner.home_rules)
    depth: int

    @property
    def informativeness(self) -> float:
        """log(N / n) / log(N) for a concept that n of the N reference names have (1: none has it)."""
        counts, n = _reference_counts()
        return math.log((n + 1) / (counts.get(self.key, 0) + 1)) / math.log(n + 1)

    def describe(self) -> str:
        if self.kind == "category":
            return f"a kind of {self.label} (WordNet)"
        if self.kind == "attribute":
            return f"{self.label} (WordNet, of its modifier)"
        return f"'{self.label}' in its name"


@dataclass(frozen=True)
class Rule:
    """What goes in a receptacle: a concept, the examples it covers, and how well it explains them."""

    receptacle: str
    concept: Concept
    covers: tuple[str, ...]
    examples: int  # the receptacle's examples in all

    @property
    def coverage(self) -> float:
        return len(self.covers) / self.examples

    @property
    def confidence(self) -> float:
        """Laplace-smoothed share of covered examples: 2 of 2 -> 0.75, 3 of 3 -> 0.8, 1 of 2 -> 0.5."""
        return (len(self.covers) + 1) / (self.examples + 2)

    def strength(self) -> float:
        return self.coverage * self.concept.informativeness

    def describe(self) -> str:
        return (f"{self.receptacle}: {self.concept.describe()} (covers {', '.join(self.covers)}; "
                f"{len(self.covers)} of {self.examples} examples, none elsewhere)")


_DEPTHS: dict[int, int] = {}


def _depth(offset: int) -> int:
    """Shortest number of hypernym steps from WordNet's root to this synset."""
    memo = _DEPTHS
    if offset in memo:
        return memo[offset]
    wn = lexicon._wordnet()
    assert wn is not None
    memo[offset] = 0  # guards a cycle (WordNet has none among nouns, but a bad file must not recurse forever)
    _, hypernyms = wn.synset(offset)
    memo[offset] = 1 + min(_depth(h) for h in hypernyms) if hypernyms else 0
    return memo[offset]


def _ancestors(offset: int) -> dict[int, int]:
    """The synset and all its hypernyms (every path), with their depths below the root."""
    wn = lexicon._wordnet()
    assert wn is not None
    out: dict[int, int] = {}
    stack = [offset]
    while stack:
        o = stack.pop()
        if o in out:
            continue
        out[o] = _depth(o)
        stack.extend(wn.synset(o)[1])
    return out


def _split(words: list[str], senses: int = 1) -> tuple[list[str], list[int]]:
    """(modifier words, head senses) for the longest WordNet noun phrase that ends the name."""
    wn = lexicon._wordnet()
    if wn is None:
        return words, []
    for i in range(len(words)):
        # "wine glass" is WordNet's "wineglass": a compound may be written as one word
        joined = ["_".join(words[i:])] + (["".join(words[i:])] if len(words) - i > 1 else [])
        for form in (f for j in joined for f in lexicon._noun_forms(j)):
            found = wn.senses(form)
            if found:
                return words[:i], found[:senses]
    return words, []


def _singular(word: str) -> str:
    """The first of the word's noun forms that WordNet knows ('pears' -> pear, 'dress' stays), else the word."""
    wn = lexicon._wordnet()
    for form in lexicon._noun_forms(word):
        if wn is not None and wn.senses(form):
            return form
    return word


@lru_cache(maxsize=16384)
def concepts(name: str, senses: int = SENSES, sense: int | None = None) -> frozenset[Concept]:
    """Everything the lexicon says this name is (see the module docstring): its words, and the hypernyms of
    its head noun's first ``senses`` senses (or of sense number ``sense`` alone) and of its modifier's."""
    words = lexicon.tokens(lexicon.normalise(name))
    out: set[Concept] = set()
    for w in words:
        if len(w) >= 3 and w not in _STOPWORDS and not w.isdigit():
            singular = _singular(w)
            out.add(Concept(f"word:{singular}", singular, "word", FULL_DEPTH))
    wn = lexicon._wordnet()
    if wn is None:
        return frozenset(out)
    modifier, heads = _split(words, max(senses, (sense or 0) + 1))
    for head in (heads[sense:sense + 1] if sense is not None else heads[:senses]):
        for offset, depth in _ancestors(head).items():
            if depth >= MIN_DEPTH:
                out.add(Concept(f"wn:{offset}", wn.synset(offset)[0][0].replace("_", " "), "category", depth))
    for mod in (_split(modifier, 1)[1] if modifier else []):
        for offset, depth in _ancestors(mod).items():
            if depth >= MIN_DEPTH:
                out.add(Concept(f"mod:{offset}", wn.synset(offset)[0][0].replace("_", " "), "attribute", depth))
    return frozenset(out)


def head_senses(name: str, limit: int = CONTEXT_SENSES) -> int:
    """How many WordNet senses the name's head noun has (at most ``limit``)."""
    return len(_split(lexicon.tokens(lexicon.normalise(name)), limit)[1])


def household_sense(name: str) -> int:
    """Which of the head noun's first ``CONTEXT_SENSES`` senses a household object most likely means: the first
    in WordNet's lexicographer files of things a home keeps (``HOUSEHOLD_LEXFILES``: artifacts, food,
    substances, documents), else the first. WordNet's most frequent sense of "peach" is the tree, of
    "banana" the plant, of "stuffed animal" ... an animal; a home's peach is the fruit."""
    wn = lexicon._wordnet()
    heads = _split(lexicon.tokens(lexicon.normalise(name)), CONTEXT_SENSES)[1]
    if wn is None or not heads:
        return 0
    return next((i for i, h in enumerate(heads) if wn.lexfile(h) in HOUSEHOLD_LEXFILES), 0)


def in_context(names: Sequence[str], senses: int | str = SENSES) -> dict[str, frozenset[Concept]]:
    """The concepts of each name of one home. ``senses``: a number (the first senses of each head noun),
    ``"household"`` (:func:`household_sense`) or ``"context"``: for each name the sense (of its first ``CONTEXT_SENSES``) whose categories the home's
    other names share most, weighted by informativeness (a pantry's "oats" are food, not a grass; "peaches"
    beside apples are fruit, not trees). A sense needs a clear lead to displace the first, more frequent one."""
    unique = list(dict.fromkeys(names))
    if senses == "household":
        return {n: concepts(n, 1, household_sense(n)) for n in unique}
    if senses != "context":
        return {n: concepts(n, int(senses)) for n in unique}
    options = {n: [concepts(n, 1, i) for i in range(max(1, head_senses(n)))] for n in unique}
    out: dict[str, frozenset[Concept]] = {}
    for n in unique:
        if len(options[n]) == 1:
            out[n] = options[n][0]
            continue
        others = [frozenset().union(*options[m]) for m in unique if m != n]
        def support(cs: frozenset[Concept]) -> float:
            cats = [c for c in cs if c.kind == "category"]
            return sum(max((c.informativeness for c in cats if c in o), default=0.0) for o in others)
        scores = [support(cs) for cs in options[n]]
        best = max(range(len(scores)), key=lambda i: (scores[i] - (CONTEXT_MARGIN if i else 0.0), -i))
        out[n] = options[n][best]
    return out


def induce(seen: Sequence[tuple[str, str]], receptacles: Sequence[str], known: dict[str, frozenset[Concept]], *,
           min_cover: int = MIN_COVER) -> dict[str, list[Rule]]:
    """The rules of each receptacle (most general first): concepts that cover at least ``min_cover`` of its
    examples (all, when it has fewer) and none of the other receptacles' examples. ``known``: the concepts of
    each example (:func:`in_context`)."""
    by_receptacle: dict[str, list[str]] = {r: [] for r in receptacles}
    for obj, r in seen:
        if r in by_receptacle:
            by_receptacle[r].append(obj)
    owners: dict[Concept, set[str]] = {}
    for r, objs in by_receptacle.items():
        for o in objs:
            for c in known[o]:
                owners.setdefault(c, set()).add(r)
    rules: dict[str, list[Rule]] = {}
    for r, objs in by_receptacle.items():
        found = []
        for c, where in owners.items():
            if where == {r}:
                covers = tuple(o for o in objs if c in known[o])
                if len(covers) >= min(min_cover, len(objs)):
                    found.append(Rule(r, c, covers, len(objs)))
        rules[r] = sorted(found, key=lambda x: (-x.coverage, -x.concept.informativeness, x.concept.key))
    return rules


def summary(rules: Sequence[Rule]) -> Rule | None:
    """The receptacle's rule to state: the most specific (informative) one of the largest coverage."""
    return rules[0] if rules else None


def best_rule(mine: frozenset[Concept], rules: Sequence[Rule]) -> Rule | None:
    """The strongest of these rules that covers an object of these concepts, or None."""
    matching = [r for r in rules if r.concept in mine]
    return max(matching, key=lambda r: (r.strength(), r.concept.key)) if matching else None


@lru_cache(maxsize=1)
def _reference_counts() -> tuple[dict[str, int], int]:
    """How many reference names (Housekeep objects, COCO classes) have each concept; and how many names."""
    names = sorted({n.replace("_", " ") for n in lexicon.housekeep_priors()["placements"]}
                   | set(lexicon.housekeep_priors()["coco_to_housekeep"]))
    counts: dict[str, int] = {}
    for name in names:
        for c in concepts(name, 2):
            counts[c.key] = counts.get(c.key, 0) + 1
    return counts, len(names)


__all__ = ["Concept", "Rule", "concepts", "induce", "summary", "best_rule", "MIN_COVER", "FULL_DEPTH",
           "MIN_DEPTH", "SENSES", "in_context", "head_senses", "household_sense", "HOUSEHOLD_LEXFILES", "CONTEXT_SENSES", "CONTEXT_MARGIN"]
