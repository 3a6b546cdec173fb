"""Free-text class names: "mug", "telly", "thermos" -> an ontology class, with the reason for the choice.

Every verb that takes a class (``memory``, ``where``, ``explain``, ``plot``, ``query --param cls=``) reads its
argument with :func:`resolve_class_name`. The evidence, strongest first:

1. an IRI or prefixed name (``tidy:Cup``), taken as given;
2. a name of the class in the ontology: its local name (``WineGlass``), ``rdfs:label``, detector label
   (``tidy:cocoLabel``), singular or plural;
3. a synonym that the class's ``rdfs:comment`` names ("A cup or mug." -> mug, "A lorry." -> lorry);
4. WordNet (Debian ``wordnet-base``): the name is a synonym or a kind of a class's name, up to
   ``WORDNET_DEPTH`` hypernym steps ("thermos is a vacuum flask, a bottle");
5. the same three for the head noun of a longer name ("blue coffee mug" -> "mug");
6. the MiniLM embedding of the name, when it is close to one class's name (cosine >= ``EMBEDDING_MIN``) and
   clearly closer than to the next class's.

Steps 4 and 6 propose only classes the robot may move (``tidy:PortableObject``): a free-text name given to
these verbs means an object, and WordNet would otherwise take "glass" for a container of the map. When
nothing is close the name is refused (:class:`kb.errors.UsageError`, exit 2) with the nearest names.

The classes come from the store's ontology graph when a store is given (so a class added by ``tidykb onto
add-class`` is found by its name), else from the packaged ontology.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from difflib import get_close_matches
from functools import lru_cache

from kb.errors import UsageError
from kb.queries import expand_iri, select
from kb.store import Store

#: Hypernym steps WordNet may climb from the name to a class's name (thermos -> vacuum flask -> bottle: 2).
WORDNET_DEPTH = 4
#: Only a name's most frequent WordNet senses count (index.noun lists them by frequency).
WORDNET_SENSES = 4
#: Cosine of MiniLM name embeddings above which a name is taken for a class ("beer stein" -> cup) ...
EMBEDDING_MIN = 0.62
#: ... when the runner-up class is at least this much further.
EMBEDDING_MARGIN = 0.04


@dataclass(frozen=True)
class ClassName:
    """What a free-text class name was taken for, and why (``how``: iri, name, head, comment, wordnet, embedding)."""

    text: str
    iri: str
    how: str
    reason: str

    @property
    def exact(self) -> bool:
        """True when the text names the class itself (no note needed)."""
        return self.how in ("iri", "name")

    @property
    def local_name(self) -> str:
        return self.iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1]

    def note(self) -> str:
        """The line for stderr: ``mug: taken as tidy:Cup (ontology: tidy:Cup is "A cup or mug.")``."""
        return f"{self.text}: taken as tidy:{self.local_name} ({self.reason})"


@dataclass(frozen=True)
class _Class:
    iri: str
    names: tuple[str, ...]  # label, local name, detector label (display forms)
    comment_names: tuple[str, ...]  # synonyms the comment lists
    comment: str
    portable: bool

    @property
    def local_name(self) -> str:
        return self.iri.rsplit("#", 1)[-1]


_WORD = re.compile(r"[a-z0-9]+")


def fold(text: str) -> str:
    """The comparison key of a name: lower case, no spaces, underscores, hyphens ('Wine_glass' -> 'wineglass')."""
    return "".join(_WORD.findall(text.lower()))


def _words(text: str) -> list[str]:
    # CamelCase local names read as words: WineGlass -> wine glass
    return _WORD.findall(re.sub(r"(?<=[a-z])(?=[A-Z])", " ", text).lower().replace("_", " "))


def _singulars(key: str) -> list[str]:
    out = [key]
    for pat, rep in ((r"ies$", "y"), (r"(ch|sh|s|x|o)es$", r"\1"), (r"s$", "")):
        s = re.sub(pat, rep, key)
        if s != key and s not in out:
            out.append(s)
    return out


def comment_names(comment: str) -> tuple[str, ...]:
    """The nouns a class comment names: 'A cup or mug.' -> (cup, mug); 'A television set (COCO: tv).' -> ..."""
    text = re.sub(r"\([^)]*\)", " ", comment.split(";")[0]).strip().rstrip(".").strip()
    if not text or len(text.split()) > 6:  # a sentence, not a name
        return ()
    text = re.sub(r"^(an?|the)\s+(pair of\s+)?", "", text, flags=re.I)
    return tuple(p.strip().lower() for p in re.split(r"\s+or\s+|,\s*", text) if p.strip())


@lru_cache(maxsize=1)
def _packaged_classes() -> tuple[_Class, ...]:
    from kb import bootstrap
    from kb.store import open_store

    store = open_store("memory:")
    try:
        bootstrap.ensure_ontology(store)
        return _classes_of(store)
    finally:
        store.close()


def _classes_of(store: Store) -> tuple[_Class, ...]:
    by_iri: dict[str, dict] = {}
    for r in select(store, "class_names").python_rows():
        iri = str(r["class"])
        c = by_iri.setdefault(iri, {"names": [iri.rsplit("#", 1)[-1]], "comment": "", "portable": bool(r["portable"])})
        for name in (r["label"], r["cocoLabel"]):
            if name is not None and str(name) not in c["names"]:
                c["names"].append(str(name))
        if r["comment"] is not None and not c["comment"]:
            c["comment"] = str(r["comment"])
    return tuple(_Class(iri, tuple(c["names"]), comment_names(c["comment"]), c["comment"], c["portable"])
                 for iri, c in sorted(by_iri.items()))


def classes(store: Store | None = None) -> tuple[_Class, ...]:
    """The ontology's object classes with their names (the store's ontology, else the packaged one)."""
    if store is None:
        return _packaged_classes()
    found = _classes_of(store)
    return found or _packaged_classes()  # a store without an ontology graph yet: the one it will get


def resolve_class_name(text: str, store: Store | None = None) -> ClassName:
    """The class a free-text name means, with the evidence; :class:`UsageError` with the nearest names if none."""
    raw = text.strip()
    if not raw:
        raise UsageError("empty class name")
    if ":" in raw or raw.startswith("<"):
        try:
            return ClassName(raw, expand_iri(raw), "iri", "as given")
        except ValueError as err:
            raise UsageError(f"class {text!r}: {err}") from None
    table = classes(store)
    words = _words(raw)
    # The whole name first, then its head noun with fewer modifiers: "blue coffee mug", "coffee mug", "mug".
    for i in range(len(words)):
        phrase = " ".join(words[i:])
        found = _by_name(raw, phrase, table) or _by_comment(raw, phrase, table) or _by_wordnet(raw, phrase, table)
        if found is not None:
            if i == 0:
                return found
            how = "head" if found.how == "name" else found.how
            return ClassName(found.text, found.iri, how, f"head noun {phrase!r}; {found.reason}")
    found = _by_embedding(raw, table)
    if found is not None:
        return found
    raise UsageError(f"unknown class {text!r}: nothing in the ontology or the lexicon is close; nearest names: "
                     f"{', '.join(_nearest(raw, table))} (or give a tidy: class, e.g. tidy:Bottle)")


def _by_name(text: str, phrase: str, table: tuple[_Class, ...]) -> ClassName | None:
    keys = _singulars(fold(phrase))
    for c in table:
        if any(fold(n) in keys for n in c.names):
            return ClassName(text, c.iri, "name", "its name in the ontology")
    return None


def _by_comment(text: str, phrase: str, table: tuple[_Class, ...]) -> ClassName | None:
    keys = _singulars(fold(phrase))
    hits = [c for c in table if any(fold(n) in keys for n in c.comment_names)]
    if len(hits) == 1:  # a word two comments name says nothing about which
        c = hits[0]
        return ClassName(text, c.iri, "comment", f'ontology: tidy:{c.local_name} is "{c.comment}"')
    return None


def _by_wordnet(text: str, phrase: str, table: tuple[_Class, ...]) -> ClassName | None:
    from reasoner import lexicon

    wn = lexicon._wordnet()
    if wn is None:
        return None
    # A synonym may name any class (telly -> tv); a kind-of only a portable one, by the synset's main
    # (first) lemma: "plate" is also a baseball base, whose synset lists "bag" second.
    any_key: dict[str, _Class] = {}
    portable_key: dict[str, _Class] = {}
    for c in table:
        for n in (*c.names, *c.comment_names):
            any_key.setdefault(fold(n), c)
            if c.portable:
                portable_key.setdefault(fold(n), c)
    senses: list[int] = []
    for form in _singulars("_".join(phrase.split())):
        senses += [s for s in wn.senses(form) if s not in senses]
    # (score, depth, class, chain): score = sense rank + depth, so a common sense a step further beats a
    # rare one (hammer the sports equipment is its 5th sense: past WORDNET_SENSES, not considered).
    best: tuple[int, int, _Class, list[str]] | None = None
    for rank, sense in enumerate(senses[:WORDNET_SENSES]):
        frontier: list[tuple[int, list[str]]] = [(sense, [])]
        seen = {sense}
        for depth in range(WORDNET_DEPTH + 1):
            if best is not None and rank + depth >= best[0]:
                break
            nxt: list[tuple[int, list[str]]] = []
            for offset, chain in frontier:
                lemmas, hypernyms = wn.synset(offset)
                hit = next((any_key[fold(l)] for l in lemmas if fold(l) in any_key), None) if depth == 0 \
                    else portable_key.get(fold(lemmas[0]))
                if hit is not None and (best is None or (rank + depth, depth) < best[:2]):
                    name = next(l for l in lemmas if fold(l) in any_key) if depth == 0 else lemmas[0]
                    best = (rank + depth, depth, hit, chain + [name.replace("_", " ")])
                first = lemmas[0].replace("_", " ")
                nxt += [(h, chain + [first] if depth else chain) for h in hypernyms if h not in seen]
                seen.update(hypernyms)
            frontier = nxt
    if best is None:
        return None
    _, depth, c, chain = best
    if depth == 0:
        reason = f"WordNet: {phrase} is a synonym of {chain[-1]}"
    else:
        path = [n for n in chain if fold(n) != fold(phrase)]
        reason = f"WordNet: {phrase} is a " + ", a ".join(path)
    return ClassName(text, c.iri, "wordnet", reason)


def _name_texts(table: tuple[_Class, ...], portable_only: bool) -> list[tuple[str, _Class]]:
    out = []
    for c in table:
        if portable_only and not c.portable:
            continue
        for n in dict.fromkeys([" ".join(_words(n)) for n in (*c.names, *c.comment_names)]):
            out.append((n, c))
    return out


def _by_embedding(text: str, table: tuple[_Class, ...]) -> ClassName | None:
    from reasoner import lexicon

    if not lexicon.has_embeddings():
        return None
    names = _name_texts(table, portable_only=True)
    if not names:
        return None
    sims = lexicon.cosine(lexicon.embed([lexicon.normalise(text)]), lexicon.embed([n for n, _ in names]))
    best: dict[str, tuple[float, str]] = {}
    for (n, c), s in zip(names, sims[0]):
        if s > best.get(c.iri, (-1.0, ""))[0]:
            best[c.iri] = (float(s), n)
    ranked = sorted(best.items(), key=lambda kv: -kv[1][0])
    (iri, (top, name)) = ranked[0]
    second = ranked[1][1][0] if len(ranked) > 1 else -1.0
    if top >= EMBEDDING_MIN and top - second >= EMBEDDING_MARGIN:
        return ClassName(text, iri, "embedding", f"MiniLM: closest to {name!r}, cosine {top:.2f}")
    return None


def _nearest(text: str, table: tuple[_Class, ...], n: int = 3) -> list[str]:
    """The nearest class names, for the refusal: by embedding when the model is there, else by spelling."""
    from reasoner import lexicon

    names = _name_texts(table, portable_only=False)
    if lexicon.has_embeddings():
        sims = lexicon.cosine(lexicon.embed([lexicon.normalise(text) or text]), lexicon.embed([m for m, _ in names]))[0]
        out: list[str] = []
        for j in sims.argsort()[::-1]:
            label = names[int(j)][0]
            if label not in out:
                out.append(label)
            if len(out) == n:
                break
        return out
    return get_close_matches(text.lower(), [m for m, _ in names], n=n, cutoff=0.0)


__all__ = ["ClassName", "resolve_class_name", "classes", "comment_names", "fold", "WORDNET_DEPTH",
           "WORDNET_SENSES", "EMBEDDING_MIN", "EMBEDDING_MARGIN"]
