"""Place unseen objects the way this household does (TidyBot-style scenarios).

Input: the receptacles by name, a few seen placements (this home's examples), and the unseen objects.
Output: a receptacle per unseen object with the scores that chose it.

The score of receptacle r for object u combines

- local evidence: how similar u is to the objects this home put in r (best match, plus a smaller
  share for the mean, so one stray example does not own a receptacle);
- commonsense: the Housekeep strength of u's nearest Housekeep objects on r's furniture class,
  and how well u's name fits r's name ("pineapple" -> "fruit bowl");

weighted by how strong the local evidence is: when u is close to some seen example, the local term
dominates; when nothing seen resembles u, commonsense fills in.

On top of both, the home's examples are first summarized into rules (reasoner.rule_induction: per
receptacle, the WordNet categories, modifiers and name words that cover its examples and no other
receptacle's); a receptacle whose rule covers u gains ``rule_weight x`` the rule's strength. The
weights are a :class:`Settings`; the defaults were chosen by cross-validation (benchmarks/tidybot.py),
never on single development scenarios.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from reasoner import lexicon, rule_induction
from reasoner.rule_induction import Rule

# Fixed by hand from what the terms mean, not fitted per scenario (the scenarios are a dev split).
LOCAL_MEAN_SHARE = 0.25  # weight of the mean similarity beside the max, within a receptacle
COMMONSENSE_WEIGHT = 0.15  # Housekeep prior, at full strength when no local evidence resembles u
NAME_FIT_WEIGHT = 0.15  # object name vs receptacle name


@dataclass(frozen=True)
class Settings:
    """The design choices that cross-validation compares (benchmarks/tidybot.py --grid)."""

    rule_weight: float = 0.5  # a covering rule's strength (about 1) against the similarity score (0.3 .. 1)
    senses: int | str = 1  # WordNet senses of a head noun that give categories, "household" or "context"
    min_cover: int = rule_induction.MIN_COVER  # examples a rule must cover to count

    def label(self) -> str:
        if not self.rule_weight:
            return "no rules"
        senses = {"context": "senses by context", "household": "household senses"}.get(
            str(self.senses), f"{self.senses} sense{'s' if self.senses != 1 else ''}")
        return f"rules x{self.rule_weight:g}, {senses}, cover >= {self.min_cover}"


DEFAULT = Settings()
#: The settings that cross-validation chooses among (the shipped ones included).
GRID: tuple[Settings, ...] = (Settings(rule_weight=0.0),) + tuple(
    Settings(rule_weight=w, senses=n, min_cover=c) for w in (0.25, 0.5, 1.0) for n in (1, "household", "context")
    for c in (1, 2))


@dataclass(frozen=True)
class Placement:
    obj: str
    receptacle: str
    score: float
    scores: dict[str, float] = field(default_factory=dict)  # every receptacle's score, for explanations
    nearest_example: str | None = None
    rule: Rule | None = None  # the induced rule that covers the object on the chosen receptacle, if any


def _local_scores(unseen: Sequence[str], receptacles: Sequence[str], seen: Sequence[tuple[str, str]]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(score matrix unseen x receptacles, best similarity per unseen, nearest seen example per unseen)."""
    local = np.zeros((len(unseen), len(receptacles)))
    if not seen:
        return local, np.zeros(len(unseen)), [""] * len(unseen)
    sim = lexicon.similarity(list(unseen), [o for o, _ in seen])
    for col, r in enumerate(receptacles):
        idx = [i for i, (_, rr) in enumerate(seen) if rr == r]
        if idx:
            block = sim[:, idx]
            local[:, col] = (1 - LOCAL_MEAN_SHARE) * block.max(axis=1) + LOCAL_MEAN_SHARE * block.mean(axis=1)
        else:
            local[:, col] = np.nan  # no example: only commonsense can speak for it
    nearest = [seen[int(j)][0] for j in sim.argmax(axis=1)]
    return local, sim.max(axis=1), nearest


def commonsense_scores(unseen: Sequence[str], receptacles: Sequence[str]) -> np.ndarray:
    """Commonsense alone: Housekeep prior on the receptacle's class plus the name fit."""
    classes = [lexicon.receptacle_class(r) for r in receptacles]
    prior = lexicon.commonsense_prior(list(unseen), classes)
    fit = lexicon.similarity(list(unseen), list(receptacles))
    return COMMONSENSE_WEIGHT * prior + NAME_FIT_WEIGHT * fit


def resolve(
    receptacles: Sequence[str],
    seen_placements: Sequence[tuple[str, str]],
    unseen_objects: Sequence[str],
    settings: Settings = DEFAULT,
) -> list[Placement]:
    """Choose a receptacle for each unseen object: induced rules, then similarity to the examples, then commonsense."""
    receptacles = list(receptacles)
    seen = [(o, r) for o, r in seen_placements if r in receptacles]
    if not unseen_objects:
        return []
    local, best_sim, nearest = _local_scores(unseen_objects, receptacles, seen)
    common = commonsense_scores(unseen_objects, receptacles)
    # Evidence strength in [0, 1]: cosine 0.3 is "unrelated" for MiniLM names, 0.8 "same kind".
    evidence = np.clip((best_sim - 0.3) / 0.5, 0.0, 1.0)[:, None]
    total = np.nan_to_num(local, nan=0.0) + (1.0 - evidence) * common
    rules: dict[str, list[Rule]] = {}
    known: dict[str, frozenset[rule_induction.Concept]] = {}
    if settings.rule_weight:
        known = rule_induction.in_context([*(o for o, _ in seen), *unseen_objects], settings.senses)
        rules = rule_induction.induce(seen, receptacles, known, min_cover=settings.min_cover)
    covering: list[list[Rule | None]] = []
    for row, obj in enumerate(unseen_objects):
        per = [rule_induction.best_rule(known[obj], rules.get(r, ())) if rules else None for r in receptacles]
        covering.append(per)
        for col, rule in enumerate(per):
            if rule is not None:
                total[row, col] += settings.rule_weight * rule.strength()
    out = []
    for row, obj in enumerate(unseen_objects):
        col = int(np.argmax(total[row]))
        out.append(
            Placement(
                obj=obj,
                receptacle=receptacles[col],
                score=float(total[row, col]),
                scores={r: float(total[row, c]) for c, r in enumerate(receptacles)},
                nearest_example=nearest[row] or None,
                rule=covering[row][col],
            )
        )
    return out


def resolve_commonsense_only(receptacles: Sequence[str], unseen_objects: Sequence[str]) -> list[str]:
    """Baseline: ignore this home's examples."""
    if not unseen_objects:
        return []
    s = commonsense_scores(unseen_objects, receptacles)
    return [receptacles[int(i)] for i in s.argmax(axis=1)]


def resolve_nearest_example(seen_placements: Sequence[tuple[str, str]], unseen_objects: Sequence[str], receptacles: Sequence[str]) -> list[str]:
    """Baseline: copy the receptacle of the most similar seen object (phrase embeddings only)."""
    if not seen_placements:
        return resolve_commonsense_only(receptacles, unseen_objects)
    names = [lexicon.normalise(o) for o, _ in seen_placements]
    sim = lexicon.cosine(lexicon.embed([lexicon.normalise(u) for u in unseen_objects]), lexicon.embed(names))
    return [seen_placements[int(j)][1] for j in sim.argmax(axis=1)]
