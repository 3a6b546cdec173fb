"""Edit the ontology (TBox) and the semantic map (ABox) through owlready2, checked before anything is written.

Every edit follows the same path (``docs/ontology-editing.md``):

1. a fresh owlready2 ``World`` is loaded with the store's ontology graph, plus the semantic-map graph for
   edits of individuals (never ``owlready2.default_world``; the world is closed afterwards);
2. the edit is made with owlready2's API;
3. HermiT checks OWL consistency (and that a new class is satisfiable);
4. the changed semantic map is validated against the SHACL shapes, with the edited class hierarchy;
5. only then are the affected graphs replaced in the store, in one atomic write.

A rejected edit raises :class:`kb.errors.ValidationError` (or ``UsageError`` for an unknown name or a bad
argument, with the nearest known names) with a one-line reason, and the store is left as it was.

The individuals written have the shape that :mod:`reasoner.semantic.map` writes (same IRIs, plain
``rdfs:label``, ``xsd:double`` numbers, no ``owl:NamedIndividual`` typing); :func:`export` adds the OWL
declarations that Protégé wants.
"""
from __future__ import annotations

import difflib
import io
import math
import os
import re
import shutil
import types
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyoxigraph import BlankNode, Literal, NamedNode, RdfFormat, Triple, parse, serialize

from kb import bootstrap, graphs
from kb.errors import TidyKBError, UsageError, ValidationError
from kb.store import PREFIXES, Store
from kb.vocab import ID_BASE, NAMESPACE as TIDY, tidy
from reasoner.semantic.map import OPEN_ANGLE, door_iri, furniture_iri, region_iri

ONTOLOGY_IRI = "https://w3id.org/tidykb/ontology"
_RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
_RDFS = "http://www.w3.org/2000/01/rdf-schema#"
_OWL = "http://www.w3.org/2002/07/owl#"
_XSD_DOUBLE = "http://www.w3.org/2001/XMLSchema#double"
_SCRATCH = "urn:tidykb:ontology-edit:scratch"  # assumptions made only for the reasoner, never written

#: Prefixes for people (show, messages) and for exported files.
EXPORT_PREFIXES: dict[str, str] = {
    **PREFIXES,
    "dcterms": "http://purl.org/dc/terms/",
    "dul": "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#",
    "soma": "http://www.ease-crc.org/ont/SOMA.owl#",
}
_BY_LENGTH = sorted(EXPORT_PREFIXES.items(), key=lambda item: -len(item[1]))

RELATIONS = {"inside": "isInsideOf", "on_top": "isOnTopOf"}
# As reasoner.semantic.map: a region given no class is a compartment inside, a surface area on top.
_DEFAULT_REGION_CLASS = {"inside": "Compartment", "on_top": "SurfaceArea"}
# A bare NAME given to show / remove: furniture/NAME first (a fridge and its door often share a name).
_LOOKUP_ORDER = ("furniture", "region", "room", "door", "spot")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ID = re.compile(r"^[A-Za-z0-9._-]+(/[A-Za-z0-9._-]+)*$")


@dataclass(frozen=True)
class EditResult:
    """What an accepted edit did: ``message`` is one line for people; ``graphs`` the graphs rewritten."""

    action: str
    iri: str
    message: str
    graphs: tuple[str, ...]
    removed: tuple[str, ...] = ()


@dataclass(frozen=True)
class Description:
    """``show``: a class or an individual, as (field, values) pairs in display order."""

    kind: str  # "class" or "individual"
    iri: str
    fields: tuple[tuple[str, tuple[str, ...]], ...] = field(default_factory=tuple)

    def get(self, name: str) -> tuple[str, ...]:
        return next((values for key, values in self.fields if key == name), ())

    def lines(self) -> list[str]:
        out = [f"{self.kind} {short(self.iri)}"]
        out += [f"  {key}: {', '.join(values) if values else '-'}" for key, values in self.fields]
        return out


# -- names ------------------------------------------------------------------------------------------------
def short(iri: str) -> str:
    """A prefixed name where a known prefix fits (``tidy:Bottle``, ``tidyid:furniture/fridge``), else <IRI>."""
    for prefix, base in _BY_LENGTH:
        if iri.startswith(base) and len(iri) > len(base):
            return f"{prefix}:{iri[len(base):]}"
    return f"<{iri}>"


def _expand(name: str) -> str | None:
    """A full IRI from ``<IRI>``, ``http(s)://...``, ``urn:...`` or ``prefix:local``; None for a bare name."""
    text = name.strip()
    if text.startswith("<") and text.endswith(">"):
        return text[1:-1]
    if text.startswith(("http://", "https://", "urn:")):
        return text
    prefix, sep, local = text.partition(":")
    if sep and prefix in EXPORT_PREFIXES:
        return EXPORT_PREFIXES[prefix] + local
    return None


def _label_words(name: str) -> str:
    """``CoffeeMug`` -> ``coffee mug`` (the ontology's label convention); acronyms kept (``TVStand``)."""
    words = re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z0-9]+|[A-Z]+", name)
    return " ".join(w if w.isupper() and len(w) > 1 else w.lower() for w in words) or name


def _nearest(name: str, candidates: Iterable[str], n: int = 3) -> str:
    pool = sorted(set(candidates))
    lowered = {c.lower(): c for c in pool}
    close = difflib.get_close_matches(name.lower(), list(lowered), n=n, cutoff=0.6)
    return f"; did you mean {', '.join(lowered[c] for c in close)}?" if close else ""


_BOX_PROPERTIES = ("x", "y", "z", "yaw", "halfX", "halfY", "halfZ")


def _box(pose: Sequence[float], extent: Sequence[float]) -> tuple[float, ...]:
    """A pose (x, y, z, yaw) and half extents, checked, as one box for :meth:`_Workspace.set_box`."""
    return _finite(pose, 4, "--pose X Y Z YAW") + _finite(extent, 3, "--extent HX HY HZ")


def _check_id(ident: str, what: str) -> None:
    if not _ID.match(ident):
        raise UsageError(f"{what} id {ident!r}: use letters, digits, '.', '_', '-' (and '/' between parts)")


def _finite(values: Sequence[float], count: int, what: str) -> tuple[float, ...]:
    numbers = tuple(float(v) for v in values)
    if len(numbers) != count or not all(math.isfinite(v) for v in numbers):
        raise UsageError(f"{what}: give {count} finite numbers, not {' '.join(map(str, values))}")
    return numbers


# -- Java and HermiT --------------------------------------------------------------------------------------
def _owlready2() -> Any:
    import owlready2  # imported here: it is slow to import, and only edits, show and export need it

    if not getattr(owlready2, "_tidykb_java_set", False):
        java = os.environ.get("JAVA_EXE") or shutil.which("java") or (
            "/usr/bin/java" if Path("/usr/bin/java").exists() else None)
        if java:
            owlready2.JAVA_EXE = java
        owlready2._tidykb_java_set = True
    return owlready2


# -- the workspace: one fresh World per edit --------------------------------------------------------------
def _ntriples(triples: Iterable[Triple]) -> bytes:
    return serialize(triples, format=RdfFormat.N_TRIPLES) or b""


class _Workspace:
    """A fresh owlready2 World with the store's TBox (and, for individual edits, the semantic map)."""

    def __init__(self, store: Store, *, with_map: bool) -> None:
        self.o = _owlready2()
        self.store = store
        _ensure_ontology(store)
        self.tbox_before = [q.triple for q in store.quads(graphs.ONTOLOGY)]
        self.abox_before = [q.triple for q in store.quads(graphs.SEMANTIC_MAP)] if with_map else []
        self.with_map = with_map
        self.world = self.o.World()
        try:
            self.tbox = self.world.get_ontology(ONTOLOGY_IRI).load(
                fileobj=io.BytesIO(_ntriples(self.tbox_before)), format="ntriples")
            self.abox = self.world.get_ontology(graphs.SEMANTIC_MAP.value)
            if self.abox_before:
                self.abox.load(fileobj=io.BytesIO(_ntriples(self.abox_before)), format="ntriples")
            self.scratch = self.world.get_ontology(_SCRATCH)
        except Exception:
            self.world.close()
            raise
        self.tidy = self.tbox.get_namespace(TIDY)
        self.ids = self.abox.get_namespace(ID_BASE)
        self.xsd_double = self.world._abbreviate(_XSD_DOUBLE)
        self.rdf_type = self.world._abbreviate(_RDF + "type")
        # The map's individuals are typed by their class only (no owl:NamedIndividual, as
        # reasoner.semantic.map writes them); the declarations go to the scratch ontology, so that owlready2
        # and HermiT see individuals, and are never written back.
        named_individual = NamedNode(_OWL + "NamedIndividual")
        self._individual_iris = list(dict.fromkeys(
            t.subject.value for t in self.abox_before
            if t.predicate.value == _RDF + "type" and isinstance(t.subject, NamedNode) and t.object != named_individual))
        declaration = self.world._abbreviate(_OWL + "NamedIndividual")
        for iri in self._individual_iris:
            self.scratch._add_obj_triple_spo(self.world._abbreviate(iri), self.rdf_type, declaration)

    def __enter__(self) -> "_Workspace":
        return self

    def __exit__(self, *exc: object) -> None:
        self.world.close()

    # -- terms ---------------------------------------------------------------------------------------------
    def term(self, local: str) -> Any:
        entity = self.world[TIDY + local]
        if entity is None:
            raise UsageError(f"the store's ontology has no tidy:{local}")
        return entity

    def classes(self) -> list[Any]:
        return [c for c in self.world.classes() if c.iri and not c.iri.startswith(_OWL)]

    def individuals(self) -> list[Any]:
        """The semantic map's individuals (those of the store, then those this edit created)."""
        found = [self.world[iri] for iri in self._individual_iris]
        return [i for i in found if i is not None and isinstance(i, self.o.Thing)]

    def find_class(self, name: str, what: str = "class") -> Any:
        iri = _expand(name)
        classes = self.classes()
        if iri is None:
            iri = TIDY + name
        entity = self.world[iri]
        if entity is not None and isinstance(entity, self.o.ThingClass):
            return entity
        if entity is not None:
            raise UsageError(f"{what} {name!r}: {short(iri)} is not a class")
        # A class by its label or its local name in another case ("refrigerator", "dining table").
        wanted = name.strip().lower()
        hits = [c for c in classes if c.name.lower() == wanted.replace(" ", "")
                or any(str(lbl).lower() == wanted for lbl in c.label)]
        hits = [c for c in hits if c.iri.startswith(TIDY)] or hits  # tidy:Table before soma:Table
        if len(hits) == 1:
            return hits[0]
        names = [short(c.iri) if not c.iri.startswith(TIDY) else c.name for c in classes]
        raise UsageError(f"unknown {what} {name!r}{_nearest(name.removeprefix('tidy:'), names)}")

    def find_individual(self, name: str, what: str = "individual", prefer: Sequence[str] = ()) -> Any:
        """By IRI, ``tidyid:PATH``, ``PATH`` (``furniture/fridge``), ``KIND/NAME`` for each preferred kind,
        the last path segment or the label. Ambiguous or unknown names are usage errors."""
        inds = self.individuals()
        iri = _expand(name)
        candidates = [iri] if iri else [ID_BASE + name] + [ID_BASE + f"{kind}/{name}" for kind in prefer]
        for candidate in candidates:
            entity = self.world[candidate]
            if entity is not None and isinstance(entity, self.o.Thing) and entity in inds:
                return entity
        if iri is None:
            hits = [i for i in inds if i.iri.rsplit("/", 1)[-1] == name or name in map(str, i.label)]
            if prefer:
                preferred = [i for i in hits if _kind(i.iri) in prefer]
                hits = preferred or hits
            if len(hits) == 1:
                return hits[0]
            if len(hits) > 1:
                raise UsageError(f"{what} {name!r} is ambiguous: {', '.join(sorted(short(i.iri) for i in hits))}")
        paths = [i.iri.removeprefix(ID_BASE) for i in inds]
        known = _nearest(name.removeprefix("tidyid:"), paths + [p.rsplit("/", 1)[-1] for p in paths])
        raise UsageError(f"no {what} {name!r} in the semantic map{known}")

    def new_individual_iri(self, ident: str, node: NamedNode) -> str:
        iri = _expand(ident) or node.value
        if self.world[iri] is not None:
            raise ValidationError(f"{short(iri)} already exists; remove it first (tidykb onto remove)")
        return iri

    # -- writing (owlready2's API; numbers through its triple API, see set_double) ------------------------
    def create(self, cls: Any, iri: str) -> Any:
        local = iri.removeprefix(ID_BASE) if iri.startswith(ID_BASE) else re.split(r"[/#]", iri)[-1]
        namespace = self.ids if iri.startswith(ID_BASE) else self.abox.get_namespace(iri[:len(iri) - len(local)])
        with self.abox:
            individual = cls(local, namespace=namespace)
        self._individual_iris.append(individual.iri)
        return individual

    def set_double(self, individual: Any, prop: str, value: float) -> None:
        # owlready2 writes a Python float as xsd:decimal; the shapes (and reasoner.semantic.map) use
        # xsd:double, so the value goes in with its datatype through owlready2's triple-level API.
        # The lexical form is pyoxigraph's, so that a number reads exactly as reasoner.semantic.map writes it.
        lexical = Literal(float(value)).value
        self.abox._set_data_triple_spod(individual.storid, self.term(prop).storid, lexical, self.xsd_double)

    def set_box(self, individual: Any, box: tuple[float, ...]) -> None:
        """The oriented box of a map node: (x, y, z, yaw, halfX, halfY, halfZ), as :func:`_box` checks it."""
        for prop, value in zip(_BOX_PROPERTIES, box):
            self.set_double(individual, prop, value)

    def set_label(self, entity: Any, label: str | None) -> None:
        if label:  # a plain literal, as reasoner.semantic.map writes
            with self.abox:
                entity.label = [label]

    def assume(self, individual: Any, cls: Any) -> None:
        """A type the reasoner must accept for the individual, kept out of what is written."""
        self.scratch._add_obj_triple_spo(individual.storid, self.rdf_type, cls.storid)

    # -- checking --------------------------------------------------------------------------------------
    def reason(self, what: str, *, jointly: Sequence[Any] = ()) -> None:
        """HermiT; an inconsistent result is rejected with the disjointness that explains it, if one does."""
        try:
            # The inferences go to owlready2's own inference ontology in this world, never saved here.
            self.o.sync_reasoner_hermit(self.world, infer_property_values=False, debug=0)
        except self.o.OwlReadyInconsistentOntologyError:
            raise ValidationError(f"{what}: rejected, the ontology would be inconsistent (HermiT)"
                                  + _explain(self, jointly)) from None
        except self.o.OwlReadyJavaError as err:
            raise TidyKBError(f"{what}: HermiT failed: {str(err).strip().splitlines()[-1]}") from None
        except FileNotFoundError:
            raise TidyKBError("no Java runtime for HermiT: install Java 17 or set JAVA_EXE") from None

    def tbox_triples(self) -> list[Triple]:
        return _saved(self.tbox)

    def abox_triples(self) -> list[Triple]:
        before = set(self.abox_before)
        named_individual = NamedNode(_OWL + "NamedIndividual")
        # owlready2 adds an ontology header and owl:NamedIndividual typing: not part of the map's shape.
        return [t for t in _saved(self.abox) if t.subject != graphs.SEMANTIC_MAP
                and (t.object != named_individual or t in before)]

    def validate_map(self, what: str, abox: list[Triple], tbox: list[Triple]) -> None:
        """SHACL on the new semantic map with the new class hierarchy; violations that were there before the
        edit are not this edit's fault and do not reject it."""
        from kb.validation import to_graph, validate

        shapes = to_graph(self.store.quads(graphs.SHAPES)) if self.store.count(graphs.SHAPES) else None
        report = validate(abox, shapes=shapes, ontology=to_graph(tbox))
        if report.conforms:
            return
        old = validate(self.abox_before, shapes=shapes, ontology=to_graph(self.tbox_before)) \
            if self.abox_before else None
        known = {str(v) for v in old.violations} if old else set()
        new = [v for v in report.violations if str(v) not in known]
        if new:
            raise ValidationError(f"{what}: rejected, {len(new)} SHACL violation(s); first: {new[0]}",
                                  violations=[str(v) for v in new])


def _saved(onto: Any) -> list[Triple]:
    buffer = io.BytesIO()
    onto.save(buffer, format="ntriples")
    # Fresh blank nodes: owlready2 numbers them _:1, _:2... in every world, and a store shares blank nodes
    # between its graphs.
    return [q.triple for q in parse(buffer.getvalue(), format=RdfFormat.N_TRIPLES, rename_blank_nodes=True)]


def _kind(iri: str) -> str:
    return iri.removeprefix(ID_BASE).split("/", 1)[0] if "/" in iri.removeprefix(ID_BASE) else ""


def _explain(ws: _Workspace, jointly: Sequence[Any]) -> str:
    """Why classes that must hold together cannot: the first declared disjointness between their ancestors."""
    classes = [c for c in jointly if isinstance(c, ws.o.ThingClass)]
    ancestors = {c: set(c.ancestors()) for c in classes}
    for disjoint in ws.world.disjoint_classes():
        members = [m for m in disjoint.entities if isinstance(m, ws.o.ThingClass)]
        for a in members:
            for b in members:
                if a is b:
                    continue
                for ca in classes:
                    for cb in classes:
                        if ca is not cb and a in ancestors[ca] and b in ancestors[cb]:
                            via = lambda c, m: short(c.iri) if c is m else f"{short(c.iri)} (a {short(m.iri)})"  # noqa: E731
                            return f": {via(ca, a)} and {via(cb, b)} are disjoint"
    return ""


def _ensure_ontology(store: Store) -> None:
    # Only when absent: bootstrap.ensure_ontology also "repairs" an ontology graph that differs from the
    # packaged file, which would undo the edits made here.
    if store.count(graphs.ONTOLOGY) == 0:
        bootstrap.ensure_ontology(store)


def _mark_edited(store: Store, tbox: list[Triple]) -> list[Triple]:
    # The edited ontology is the user's now: the content marker (which would make bootstrap "repair" it
    # back to the packaged file) gives way to tidy:editedFrom, naming the packaged file it started from.
    bookkeeping = {tidy.contentSha256, tidy.editedFrom}
    started_from = next((q.triple.object.value for q in store.quads(graphs.ONTOLOGY)
                         if q.subject == graphs.ONTOLOGY and q.predicate in bookkeeping), bootstrap.ontology().sha256)
    return [t for t in tbox if not (t.subject == graphs.ONTOLOGY and t.predicate in bookkeeping)] + [
        bootstrap.edited_marker(graphs.ONTOLOGY, started_from)]


def _commit(store: Store, changes: dict[NamedNode, list[Triple]]) -> None:
    if graphs.ONTOLOGY in changes:
        changes = {**changes, graphs.ONTOLOGY: _mark_edited(store, changes[graphs.ONTOLOGY])}
    if len(changes) == 1:
        (graph, triples), = changes.items()
        store.replace_graph(graph, triples)
        return
    # Two graphs (a class removed with its individuals) in one transaction. Store has no public
    # "replace several graphs" yet; _publish_many is what replace_graph and load_quads both use.
    store._publish_many(dict(changes), replace=True)  # noqa: SLF001


def _is_sub(ws: _Workspace, cls: Any, local: str) -> bool:
    return ws.term(local) in cls.ancestors()


def _told_kinds(ws: _Workspace, individual: Any, kinds: Sequence[str]) -> list[str]:
    return [k for k in kinds if any(isinstance(t, ws.o.ThingClass) and _is_sub(ws, t, k) for t in individual.is_a)]


def _types(ws: _Workspace, individual: Any) -> str:
    names = [short(t.iri) for t in individual.is_a if isinstance(t, ws.o.ThingClass)]
    return ", ".join(names) or "untyped"


# -- edits ------------------------------------------------------------------------------------------------
def add_class(store: Store, name: str, parents: Sequence[str], *, label: str | None = None,
              comment: str | None = None, portable: bool | None = None) -> EditResult:
    """Add ``tidy:NAME`` under each of ``parents`` (and under PortableObject / NonPortableObject)."""
    if not _NAME.match(name):
        raise UsageError(f"class name {name!r}: a letter, then letters, digits or '_' (CamelCase, e.g. CoffeeMug)")
    if not parents and portable is None:
        raise UsageError("add-class: give at least one --parent")
    what = f"add-class tidy:{name}"
    with _Workspace(store, with_map=True) as ws:
        if ws.world[TIDY + name] is not None:
            raise ValidationError(f"{what}: tidy:{name} already exists")
        # A class that a name or label already means ("cup" is tidy:Cup's label; "wineglass" its name in
        # another case): a second one would make find_class, and so --parent NAME, pick the new class.
        new_label = (label or _label_words(name)).strip().lower()
        taken = [c for c in ws.classes() if c.name.lower() == name.lower()
                 or any(str(lbl).strip().lower() in (new_label, name.lower()) for lbl in c.label)]
        taken = sorted(taken, key=lambda c: not c.iri.startswith(TIDY))  # tidy:Cup before soma:Cup
        if taken:
            raise ValidationError(f"{what}: {short(taken[0].iri)} already has that name or label "
                                  f"({new_label!r}); use it, or give the new class another name or --label")
        bases = [ws.find_class(p, "parent class") for p in parents]
        if portable is not None:
            marker = ws.term("PortableObject" if portable else "NonPortableObject")
            if marker not in bases:
                bases.append(marker)
        with ws.tidy:
            cls = types.new_class(name, tuple(bases))
            cls.label = [ws.o.locstr(label or _label_words(name), "en")]
            cls.comment = [ws.o.locstr(comment or f"Added with tidykb onto add-class under "
                                       f"{', '.join(short(b.iri) for b in bases)}.", "en")]
        ws.reason(what, jointly=bases)
        if cls in set(ws.world.inconsistent_classes()):
            raise ValidationError(f"{what}: rejected, the class would be unsatisfiable (HermiT)"
                                  + _explain(ws, bases))
        tbox = ws.tbox_triples()
        ws.validate_map(what, [q for q in ws.abox_before], tbox)
        _commit(store, {graphs.ONTOLOGY: tbox})
    return EditResult("add-class", TIDY + name,
                      f"added class tidy:{name} under {', '.join(short(b.iri) for b in bases)}",
                      (graphs.ONTOLOGY.value,))


def add_furniture(store: Store, ident: str, cls: str, pose: Sequence[float], extent: Sequence[float], *,
                  label: str | None = None, room: str | None = None,
                  doors: Sequence[str] | None = None) -> EditResult:
    """Add ``tidyid:furniture/ID`` of class ``cls`` with pose (x, y, z, yaw) and half extents.

    An openable container (a fridge, a cupboard) needs a door (shapes.ttl): ``doors`` names them, and by
    default one closed door ``tidyid:door/ID`` is added with it.
    """
    _check_id(ident, "furniture")
    box = _box(pose, extent)
    what = f"add-furniture {ident}"
    with _Workspace(store, with_map=True) as ws:
        iri = ws.new_individual_iri(ident, furniture_iri(ident))
        klass = ws.find_class(cls, "furniture class")
        parent_room = ws.find_individual(room, "room", prefer=("room",)) if room else None
        if parent_room is not None and not _told_kinds(ws, parent_room, ["Room"]):
            raise ValidationError(f"{what}: rejected, {short(parent_room.iri)} is a {_types(ws, parent_room)}, "
                                  "not a tidy:Room")
        node = ws.create(klass, iri)
        ws.set_box(node, box)
        ws.set_label(node, label or ident)
        with ws.abox:
            if parent_room is not None:
                ws.term("isInsideOf")[node].append(parent_room)
        door_ids = list(doors or ([ident] if _is_sub(ws, klass, "OpenableContainer") else []))
        added_doors = []
        for door_id in door_ids:
            _check_id(door_id, "door")
            door = ws.create(ws.term("Door"), ws.new_individual_iri(door_id, door_iri(door_id)))
            ws.set_label(door, door_id)
            with ws.abox:
                door.isOpen = [False]
                ws.term("hasDoor")[node].append(door)
            ws.set_double(door, "openingAngle", 0.0)
            added_doors.append(short(door.iri))
        ws.assume(node, ws.term("Furniture"))  # "a piece of furniture": HermiT must accept it as one
        ws.reason(what, jointly=[klass, ws.term("Furniture")])
        if not _is_sub(ws, klass, "Furniture"):
            raise ValidationError(f"{what}: rejected, {short(klass.iri)} is not a furniture class "
                                  "(not a subclass of tidy:Furniture)")
        abox = ws.abox_triples()
        ws.validate_map(what, abox, ws.tbox_before)
        _commit(store, {graphs.SEMANTIC_MAP: abox})
    with_doors = f" with door {', '.join(added_doors)} (closed)" if added_doors else ""
    return EditResult("add-furniture", iri, f"added {short(iri)} ({short(klass.iri)}){with_doors}",
                      (graphs.SEMANTIC_MAP.value,))


def add_region(store: Store, ident: str, parent: str, relation: str, pose: Sequence[float],
               extent: Sequence[float], *, cls: str | None = None, label: str | None = None) -> EditResult:
    """Add ``tidyid:region/ID`` inside or on top of a piece of furniture (or of another region: a shelf's
    spot, or of a room), with pose (x, y, z, yaw) and half extents."""
    _check_id(ident, "region")
    if relation not in RELATIONS:
        raise UsageError(f"add-region {ident}: relation {relation!r} is not one of {', '.join(RELATIONS)}")
    box = _box(pose, extent)
    what = f"add-region {ident}"
    with _Workspace(store, with_map=True) as ws:
        iri = ws.new_individual_iri(ident, region_iri(ident))
        klass = ws.find_class(cls or _DEFAULT_REGION_CLASS[relation], "region class")
        up = ws.find_individual(parent, "parent", prefer=("furniture", "region", "room"))
        if not _told_kinds(ws, up, ["Furniture", "Region", "Room"]):
            raise ValidationError(f"{what}: rejected, the parent {short(up.iri)} is a {_types(ws, up)}, "
                                  "not furniture (nor a region or a room)")
        node = ws.create(klass, iri)
        ws.set_box(node, box)
        ws.set_label(node, label or ident)
        with ws.abox:
            ws.term(RELATIONS[relation])[node].append(up)
        ws.assume(node, ws.term("Region"))
        ws.reason(what, jointly=[klass, ws.term("Region")])
        if not _is_sub(ws, klass, "Region"):
            raise ValidationError(f"{what}: rejected, {short(klass.iri)} is not a region class "
                                  "(not a subclass of tidy:Region)")
        abox = ws.abox_triples()
        ws.validate_map(what, abox, ws.tbox_before)
        _commit(store, {graphs.SEMANTIC_MAP: abox})
    word = "inside" if relation == "inside" else "on top of"
    return EditResult("add-region", iri, f"added {short(iri)} ({short(klass.iri)}) {word} {short(up.iri)}",
                      (graphs.SEMANTIC_MAP.value,))


def set_door(store: Store, ident: str, container: str, *, is_open: bool | None = None,
             angle: float | None = None) -> EditResult:
    """Create or update ``tidyid:door/ID`` as the door of ``container``, with its state.

    As :func:`reasoner.semantic.map.set_door_state`: an angle alone decides the state (open from
    ``OPEN_ANGLE``); ``open`` alone puts the door at its maximum opening angle (or ``OPEN_ANGLE``) or at 0;
    a new door with neither is closed. A door belongs to one container: set-door moves it.
    """
    what = f"set-door {ident}"
    if angle is not None:
        angle = float(angle)
        if not math.isfinite(angle) or angle < 0:
            raise UsageError(f"{what}: the angle must be a number >= 0 (radians), not {angle}")
        if is_open is not None and is_open != (angle >= OPEN_ANGLE):
            raise UsageError(f"{what}: {angle} rad is not {'open' if is_open else 'closed'} "
                             f"(a door is open from {OPEN_ANGLE} rad)")
    with _Workspace(store, with_map=True) as ws:
        holder = ws.find_individual(container, "container", prefer=("furniture",))
        if not _told_kinds(ws, holder, ["Furniture"]):
            raise ValidationError(f"{what}: rejected, the container {short(holder.iri)} is a {_types(ws, holder)}, "
                                  "not furniture")
        iri = _expand(ident) or door_iri(ident).value
        if _expand(ident) is None:
            _check_id(ident, "door")
        door = ws.world[iri]
        created = door is None
        door_class = ws.term("Door")
        if created:
            door = ws.create(door_class, iri)
            ws.set_label(door, ident)
        elif door_class not in door.is_a:
            with ws.abox:
                door.is_a.append(door_class)
        has_door = ws.term("hasDoor")
        with ws.abox:
            for other in list(has_door.get_relations()):
                if other[1] is door and other[0] is not holder:
                    has_door[other[0]].remove(door)
            if door not in has_door[holder]:
                has_door[holder].append(door)
        max_angle = ws.term("maxOpeningAngle")[door]
        if angle is None and is_open is None:
            current = ws.term("isOpen")[door]
            is_open = bool(current[0]) if current else False
            old_angle = ws.term("openingAngle")[door]
            angle = float(old_angle[0]) if old_angle else (float(max_angle[0]) if is_open and max_angle
                                                           else (OPEN_ANGLE if is_open else 0.0))
        elif angle is None:
            angle = (float(max_angle[0]) if max_angle else OPEN_ANGLE) if is_open else 0.0
        if is_open is None:
            is_open = angle >= OPEN_ANGLE
        with ws.abox:
            door.isOpen = [bool(is_open)]
        ws.set_double(door, "openingAngle", angle)
        ws.reason(what, jointly=[c for c in door.is_a if isinstance(c, ws.o.ThingClass)])
        abox = ws.abox_triples()
        ws.validate_map(what, abox, ws.tbox_before)
        _commit(store, {graphs.SEMANTIC_MAP: abox})
    state = "open" if is_open else "closed"
    verb = "added" if created else "set"
    return EditResult("set-door", iri, f"{verb} {short(iri)} of {short(holder.iri)}: {state}, {angle:g} rad",
                      (graphs.SEMANTIC_MAP.value,))


def remove(store: Store, name: str, *, cascade: bool = False) -> EditResult:
    """Remove a class (refused while it has subclasses or individuals, unless ``cascade``) or an individual
    (refused while regions, spots, doors or furniture depend on it, unless ``cascade``).

    HermiT is not run: OWL is monotonic, so removing axioms cannot make a consistent ontology inconsistent.
    SHACL is (a fridge left without its door is rejected).
    """
    what = f"remove {name}"
    with _Workspace(store, with_map=True) as ws:
        target = _find_any(ws, name)
        doomed_classes: list[Any] = []
        doomed: list[Any] = []
        if isinstance(target, ws.o.ThingClass):
            if not target.iri.startswith(TIDY):
                raise ValidationError(f"{what}: rejected, {short(target.iri)} is not a tidy: class")
            subclasses = [c for c in target.descendants(include_self=False) if c is not ws.o.Nothing]
            members = [i for i in ws.individuals() if any(
                isinstance(t, ws.o.ThingClass) and target in t.ancestors() for t in i.is_a)]
            if (subclasses or members) and not cascade:
                parts = []
                if subclasses:
                    parts.append(f"{len(subclasses)} subclass(es) ({_listing(subclasses)})")
                if members:
                    parts.append(f"{len(members)} individual(s) ({_listing(members)})")
                raise ValidationError(f"{what}: refused, {short(target.iri)} has {' and '.join(parts)}; "
                                      "use --cascade to remove them too")
            doomed_classes = [target, *subclasses]
            doomed = _with_dependants(ws, members)
        else:
            dependants = [d for d in _with_dependants(ws, [target]) if d is not target]
            if dependants and not cascade:
                raise ValidationError(f"{what}: refused, {len(dependants)} depend on {short(target.iri)} "
                                      f"({_listing(dependants)}); use --cascade to remove them too")
            doomed = _with_dependants(ws, [target])
        removed = [e.iri for e in [*doomed_classes, *doomed]]
        for entity in [*doomed, *doomed_classes]:
            ws.o.destroy_entity(entity)
        changes: dict[NamedNode, list[Triple]] = {}
        tbox = ws.tbox_triples() if doomed_classes else ws.tbox_before
        if doomed_classes:
            changes[graphs.ONTOLOGY] = tbox
        abox = ws.abox_triples() if doomed else ws.abox_before
        if doomed:
            changes[graphs.SEMANTIC_MAP] = abox
        ws.validate_map(what, abox, tbox)
        _commit(store, changes)
    extra = f" and {len(removed) - 1} more ({_listing_iris(removed[1:])})" if len(removed) > 1 else ""
    return EditResult("remove", removed[0], f"removed {short(removed[0])}{extra}",
                      tuple(g.value for g in changes), tuple(removed))


def _listing(entities: Sequence[Any], limit: int = 4) -> str:
    return _listing_iris([e.iri for e in entities], limit)


def _listing_iris(iris: Sequence[str], limit: int = 4) -> str:
    names = [short(i) for i in iris]
    return ", ".join(names[:limit]) + (f", ... {len(names) - limit} more" if len(names) > limit else "")


def _with_dependants(ws: _Workspace, roots: Sequence[Any]) -> list[Any]:
    """The roots and, recursively, what is inside or on them (isInsideOf, isOnTopOf) and their doors."""
    inside, on_top, has_door = ws.term("isInsideOf"), ws.term("isOnTopOf"), ws.term("hasDoor")
    links = [(s, o) for prop in (inside, on_top) for s, o in prop.get_relations()]
    doors = list(has_door.get_relations())
    out: list[Any] = []
    todo = list(roots)
    while todo:
        node = todo.pop(0)
        if node in out:
            continue
        out.append(node)
        todo += [s for s, o in links if o is node] + [d for c, d in doors if c is node]
    return out


def _find_any(ws: _Workspace, name: str) -> Any:
    """A class or an individual of the semantic map, by any of the names find_class / find_individual take."""
    iri = _expand(name)
    if iri is not None:
        entity = ws.world[iri]
        if entity is not None and (isinstance(entity, ws.o.ThingClass) or entity in ws.individuals()):
            return entity
    else:
        entity = ws.world[TIDY + name]
        if isinstance(entity, ws.o.ThingClass):
            return entity
        try:
            return ws.find_individual(name, prefer=_LOOKUP_ORDER)
        except UsageError as err:
            if "ambiguous" in str(err):
                raise
        try:  # a class by its label ("dining table") or in another case
            return ws.find_class(name)
        except UsageError:
            pass
    names = [c.name if c.iri.startswith(TIDY) else short(c.iri) for c in ws.classes()]
    names += [i.iri.removeprefix(ID_BASE) for i in ws.individuals()]
    raise UsageError(f"no class or individual {name!r}{_nearest(name.removeprefix('tidy:'), names)}")


# -- reading ------------------------------------------------------------------------------------------------
def show(store: Store, name: str) -> Description:
    """A class (parents, children, annotations, restrictions, disjoint classes, individuals) or an individual
    of the semantic map (types, properties, what points to it)."""
    with _Workspace(store, with_map=True) as ws:
        entity = _find_any(ws, name)
        if isinstance(entity, ws.o.ThingClass):
            return _describe_class(ws, entity)
        return _describe_individual(ws, entity)


def _describe_class(ws: _Workspace, cls: Any) -> Description:
    named = [p for p in cls.is_a if isinstance(p, ws.o.ThingClass)]
    restrictions = [_render(ws, p) for p in cls.is_a if not isinstance(p, ws.o.ThingClass)]
    equivalent = [_render(ws, e) for e in cls.equivalent_to]
    ancestors = set(cls.ancestors())
    portable = ("yes" if ws.term("PortableObject") in ancestors else
                "no" if ws.term("NonPortableObject") in ancestors else "not stated")
    disjoint = sorted({short(m.iri) for d in cls.disjoints() for m in d.entities
                       if m is not cls and isinstance(m, ws.o.ThingClass)})
    members = [i for i in ws.individuals() if any(
        isinstance(t, ws.o.ThingClass) and cls in t.ancestors() for t in i.is_a)]
    fields: list[tuple[str, tuple[str, ...]]] = [
        ("label", tuple(_literal(v) for v in cls.label)),
        ("comment", tuple(_literal(v) for v in cls.comment)),
        ("parents", tuple(sorted(short(p.iri) for p in named))),
        ("children", tuple(sorted(short(c.iri) for c in cls.subclasses() if c is not cls))),
        ("equivalent to", tuple(equivalent)),
        ("restrictions", tuple(restrictions)),
        ("disjoint with", tuple(disjoint)),
        ("portable", (portable,)),
    ]
    for prop in ws.world.annotation_properties():
        if prop.iri in (_RDFS + "label", _RDFS + "comment"):
            continue
        values = prop[cls]
        if values:
            fields.append((short(prop.iri), tuple(_literal(v) for v in values)))
    fields.append(("individuals", tuple(sorted(short(i.iri) for i in members))))
    return Description("class", cls.iri, tuple(fields))


def _describe_individual(ws: _Workspace, ind: Any) -> Description:
    fields: list[tuple[str, tuple[str, ...]]] = [
        ("types", tuple(sorted(short(t.iri) for t in ind.is_a if isinstance(t, ws.o.ThingClass)))),
        ("label", tuple(_literal(v) for v in ind.label)),
    ]
    for prop in sorted(ind.get_properties(), key=lambda p: p.iri):
        if prop.iri == _RDFS + "label":
            continue
        values = prop[ind]
        fields.append((short(prop.iri), tuple(short(v.iri) if hasattr(v, "iri") else _literal(v) for v in values)))
    for prop in sorted(ind.get_inverse_properties(), key=lambda pair: pair[1].iri) \
            if hasattr(ind, "get_inverse_properties") else []:
        subject, p = prop
        fields.append((f"^{short(p.iri)}", (short(subject.iri),)))
    return Description("individual", ind.iri, tuple(_merge(fields)))


def _merge(fields: list[tuple[str, tuple[str, ...]]]) -> Iterator[tuple[str, tuple[str, ...]]]:
    seen: dict[str, list[str]] = {}
    order: list[str] = []
    for key, values in fields:
        if key not in seen:
            seen[key] = []
            order.append(key)
        seen[key] += [v for v in values if v not in seen[key]]
    for key in order:
        yield key, tuple(seen[key])


def _literal(value: object) -> str:
    lang = getattr(value, "lang", None)
    if isinstance(value, bool):
        return "true" if value else "false"
    return f'"{value}"@{lang}' if lang else (f'"{value}"' if isinstance(value, str) else f"{value:g}"
                                             if isinstance(value, float) else str(value))


def _render(ws: _Workspace, construct: Any) -> str:
    """A class expression in Manchester syntax (``tidy:Container and (tidy:hasDoor some tidy:Door)``)."""
    o = ws.o
    if isinstance(construct, o.ThingClass) or hasattr(construct, "iri") and not isinstance(construct, o.Construct):
        return short(construct.iri)
    if isinstance(construct, o.Restriction):
        kinds = {o.SOME: "some", o.ONLY: "only", o.VALUE: "value", o.HAS_SELF: "Self",
                 o.EXACTLY: "exactly", o.MIN: "min", o.MAX: "max"}
        word = kinds.get(construct.type, "?")
        prop = _render(ws, construct.property)
        if construct.type in (o.EXACTLY, o.MIN, o.MAX):
            tail = f" {construct.cardinality}" + (f" {_render(ws, construct.value)}" if construct.value is not None
                                                 else "")
            return f"({prop} {word}{tail})"
        if construct.type == o.HAS_SELF:
            return f"({prop} Self)"
        value = construct.value
        return f"({prop} {word} {_render(ws, value) if hasattr(value, 'iri') or isinstance(value, o.Construct) else value})"
    if isinstance(construct, o.And):
        return " and ".join(_render(ws, c) for c in construct.Classes)
    if isinstance(construct, o.Or):
        return "(" + " or ".join(_render(ws, c) for c in construct.Classes) + ")"
    if isinstance(construct, o.Not):
        return f"not {_render(ws, construct.Class)}"
    if isinstance(construct, o.OneOf):
        return "{" + ", ".join(_render(ws, i) for i in construct.instances) + "}"
    if isinstance(construct, o.Inverse):
        return f"inverse {_render(ws, construct.property)}"
    return str(construct)


# -- export ------------------------------------------------------------------------------------------------
EXPORT_FORMATS = {RdfFormat.TURTLE: "Turtle", RdfFormat.RDF_XML: "RDF/XML"}


def export(store: Store, fmt: RdfFormat, *, include_map: bool = False) -> bytes:
    """The store's ontology (with the semantic map's individuals if ``include_map``) as one OWL document
    that Protégé opens: an ``owl:Ontology`` header, declarations (``owl:NamedIndividual`` for individuals)
    and the usual prefixes. ``fmt`` is Turtle or RDF/XML."""
    if fmt not in EXPORT_FORMATS:
        raise UsageError(f"export writes Turtle (.ttl) or RDF/XML (.owl, .rdf), not {fmt.name}")
    header = NamedNode(ONTOLOGY_IRI)
    rdf_type = NamedNode(_RDF + "type")
    # The bootstrap's content marker is store bookkeeping about the graph, not part of the ontology.
    bookkeeping = {tidy.contentSha256, tidy.editedFrom}
    triples = [q.triple for q in store.quads(graphs.ONTOLOGY)
               if not (q.subject == graphs.ONTOLOGY and q.predicate in bookkeeping)]
    if not triples:  # a store without an ontology yet: the packaged one (reading writes nothing)
        triples = list(bootstrap.ontology().triples)
    if not any(t.predicate == rdf_type and t.object == NamedNode(_OWL + "Ontology") for t in triples):
        triples.insert(0, Triple(header, rdf_type, NamedNode(_OWL + "Ontology")))
    if include_map:
        abox = [q.triple for q in store.quads(graphs.SEMANTIC_MAP)]
        subjects = {t.subject for t in abox if t.predicate == rdf_type and isinstance(t.subject, NamedNode)}
        triples += [Triple(s, rdf_type, NamedNode(_OWL + "NamedIndividual")) for s in sorted(subjects, key=str)]
        triples += abox
    # No tidyid: prefix: individual IRIs hold '/', which Turtle must escape (tidyid:door\/fridge) and which
    # the OWL API's Turtle parser (Protégé's) does not read; they are written as full IRIs.
    prefixes = {k: v for k, v in EXPORT_PREFIXES.items() if k != "tidyid"}
    return serialize(_grouped(_ncname_blank_nodes(triples)), format=fmt, prefixes=prefixes) or b""


def _grouped(triples: list[Triple]) -> list[Triple]:
    """Triples grouped by subject (first appearance order), so each resource is written as one block."""
    by_subject: dict[Any, list[Triple]] = {}
    for t in triples:
        by_subject.setdefault(t.subject, []).append(t)
    return [t for group in by_subject.values() for t in group]


def _ncname_blank_nodes(triples: list[Triple]) -> list[Triple]:
    """Blank nodes relabelled b0, b1...: RDF/XML writes them as rdf:nodeID, which must be an XML NCName
    (a store's labels may start with a digit, which rdflib and the OWL API reject)."""
    labels: dict[BlankNode, BlankNode] = {}

    def label(term: Any) -> Any:
        if isinstance(term, BlankNode):
            return labels.setdefault(term, BlankNode(f"b{len(labels)}"))
        return term

    return [Triple(label(t.subject), t.predicate, label(t.object)) for t in triples]


def export_format(path: str, explicit: str | None = None) -> RdfFormat:
    from kb.store import format_from_path

    fmt = format_from_path(path, explicit)
    if fmt not in EXPORT_FORMATS:
        raise UsageError(f"{path}: export writes Turtle (.ttl) or RDF/XML (.owl, .rdf), not {fmt.name}")
    return fmt


__all__ = ["add_class", "add_furniture", "add_region", "set_door", "remove", "show", "export", "export_format",
           "EditResult", "Description", "short", "RELATIONS", "EXPORT_PREFIXES", "ONTOLOGY_IRI"]
