"""Named SPARQL queries: ``queries/NAME.rq`` files, loaded by name, with typed parameters bound safely.

A query file declares its parameters in header comments::

    # Where a class of object was last seen.
    # @param cls iri: the object class, e.g. tidy:Bottle
    # @param since datetime = 1970-01-01T00:00:00Z: ignore detections before this time

Parameters are SPARQL variables of the query. Binding never formats user text into the query: each value
becomes an RDF term (escaped by pyoxigraph's serializer) in a ``VALUES`` block placed at the start of the
query's WHERE group, the same mechanism for every backend, so all of them behave identically.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import resources
from pathlib import Path
from typing import Any

from pyoxigraph import Literal, NamedNode

from kb.errors import UsageError
from kb.store import PREFIXES, QueryResult, SelectResult, Store

_XSD = "http://www.w3.org/2001/XMLSchema#"
_PARAM = re.compile(r"^#\s*@param\s+(?P<name>[A-Za-z_]\w*)\s+(?P<type>\w+)"
                    r"(?:\s*=\s*(?P<default>[^:]*?))?\s*(?::\s*(?P<doc>.*))?$")
TYPES = ("iri", "string", "int", "float", "bool", "datetime", "date")


@dataclass(frozen=True)
class Parameter:
    name: str
    type: str
    default: str | None = None
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is None

    def to_term(self, value: Any, query_name: str) -> NamedNode | Literal:
        """Convert a Python value or command-line string to the RDF term of this parameter's type."""
        try:
            return _convert(self.type, value)
        except (ValueError, TypeError) as err:
            raise UsageError(f"query {query_name}: parameter {self.name} expects {self.type}, got {value!r}"
                             f" ({err})") from None


def _convert(kind: str, value: Any) -> NamedNode | Literal:
    if isinstance(value, (NamedNode, Literal)):
        return value
    if kind == "iri":
        return NamedNode(expand_iri(str(value)))
    if kind == "string":
        return Literal(str(value))
    if kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise ValueError("not an integer")
        return Literal(str(int(value)), datatype=NamedNode(_XSD + "integer"))
    if kind == "float":
        return Literal(repr(float(value)), datatype=NamedNode(_XSD + "double"))
    if kind == "bool":
        text = str(value).lower()
        if text not in ("true", "false", "1", "0"):
            raise ValueError("use true or false")
        return Literal("true" if text in ("true", "1") else "false", datatype=NamedNode(_XSD + "boolean"))
    if kind == "datetime":
        stamp = value if isinstance(value, datetime) else datetime.fromisoformat(str(value).replace("Z", "+00:00"))
        if stamp.tzinfo is None:
            stamp = stamp.replace(tzinfo=timezone.utc)
        text = stamp.astimezone(timezone.utc).isoformat().replace("+00:00", "Z")
        return Literal(text, datatype=NamedNode(_XSD + "dateTime"))
    if kind == "date":
        return Literal(str(value)[:10] if not hasattr(value, "isoformat") else value.isoformat()[:10],
                       datatype=NamedNode(_XSD + "date"))
    raise ValueError(f"unknown parameter type {kind}")


def expand_iri(text: str) -> str:
    """A full IRI from ``<iri>``, a known prefixed name (``tidy:Bottle``) or a full IRI."""
    text = text.strip()
    if text.startswith("<") and text.endswith(">"):
        return text[1:-1]
    prefix, sep, local = text.partition(":")
    if sep and prefix in PREFIXES and not local.startswith("//"):
        return PREFIXES[prefix] + local
    if sep and re.match(r"^[A-Za-z][A-Za-z0-9+.-]*$", prefix):
        return text
    raise ValueError(f"not an IRI or known prefixed name (prefixes: {', '.join(sorted(PREFIXES))})")


@dataclass(frozen=True)
class NamedQuery:
    name: str
    text: str
    description: str = ""
    parameters: dict[str, Parameter] = field(default_factory=dict)
    source: str = ""

    @property
    def is_update(self) -> bool:
        return bool(re.search(r"\b(INSERT|DELETE|DROP|CLEAR|LOAD|CREATE|MOVE|COPY|ADD)\b",
                              _strip_comments_and_strings(self.text), re.IGNORECASE)) and not re.search(
            r"^\s*(SELECT|ASK|CONSTRUCT|DESCRIBE)\b", _body_after_prologue(self.text), re.IGNORECASE)

    def bind(self, **params: Any) -> str:
        """The query text with parameters bound (defaults filled in); unknown or missing ones are errors."""
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            known = ", ".join(self.parameters) or "none"
            raise UsageError(f"query {self.name}: unknown parameter {unknown[0]!r} (parameters: {known})")
        terms: dict[str, NamedNode | Literal] = {}
        for p in self.parameters.values():
            if params.get(p.name) is not None:
                terms[p.name] = p.to_term(params[p.name], self.name)
            elif p.default is not None:
                if p.default != "":
                    terms[p.name] = p.to_term(p.default, self.name)
            else:
                raise UsageError(f"query {self.name}: missing parameter {p.name!r} ({p.type}: {p.doc})")
        return inject_values(self.text, terms)

    def run(self, store: Store, **params: Any) -> QueryResult:
        sparql = self.bind(**params)
        if self.is_update:
            store.update(sparql)
            return True
        return store.query(sparql)

    def select(self, store: Store, **params: Any) -> SelectResult:
        result = self.run(store, **params)
        if not isinstance(result, SelectResult):
            raise UsageError(f"query {self.name} is not a SELECT query")
        return result


def parse_query_file(text: str, name: str, source: str = "") -> NamedQuery:
    params: dict[str, Parameter] = {}
    description: list[str] = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped.startswith("#"):
            if stripped:
                break
            continue
        m = _PARAM.match(stripped)
        if m:
            kind = m["type"].lower()
            if kind not in TYPES:
                raise UsageError(f"{source or name}: parameter {m['name']} has unknown type {kind} "
                                 f"(types: {', '.join(TYPES)})")
            default = m["default"].strip() if m["default"] is not None else None
            params[m["name"]] = Parameter(m["name"], kind, default, (m["doc"] or "").strip())
        elif not stripped.startswith("#!"):
            description.append(stripped.lstrip("#").strip())
    return NamedQuery(name, text, " ".join(d for d in description if d), params, source)


def query_names() -> list[str]:
    """Names of the queries that ship with tidykb."""
    return sorted(Path(p.name).stem for p in resources.files("queries").iterdir() if p.name.endswith(".rq"))


def load_query(name_or_path: str) -> NamedQuery:
    """A shipped query by name (``last_seen``) or a ``.rq`` file by path."""
    if name_or_path.endswith(".rq") or "/" in name_or_path:
        path = Path(name_or_path)
        if not path.is_file():
            raise UsageError(f"query file not found: {name_or_path}")
        return parse_query_file(path.read_text(encoding="utf-8"), path.stem, str(path))
    resource = resources.files("queries").joinpath(name_or_path.replace("-", "_") + ".rq")
    if not resource.is_file():
        raise UsageError(f"unknown query {name_or_path!r}; available: {', '.join(query_names())}")
    return parse_query_file(resource.read_text(encoding="utf-8"), Path(resource.name).stem,
                            f"queries/{resource.name}")


def run_query(store: Store, name: str, **params: Any) -> QueryResult:
    return load_query(name).run(store, **params)


def select(store: Store, name: str, **params: Any) -> SelectResult:
    return load_query(name).select(store, **params)


# -- VALUES injection -------------------------------------------------------------------------------------
_TOKEN = re.compile(
    r'(?P<comment>#[^\n]*)|(?P<string>"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'(?:[^\'\\]|\\.|\'(?!\'\'))*\'\'\''
    r'|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\')|(?P<iri><[^<>"{}|^`\\\s]*>)|(?P<open>\{)|(?P<close>\})'
    r'|(?P<word>[A-Za-z_][\w-]*)', re.DOTALL)


def _tokens(text: str):
    for m in _TOKEN.finditer(text):
        yield m.lastgroup, m


def _strip_comments_and_strings(text: str) -> str:
    return "".join(" " if kind in ("comment", "string", "iri") else m.group(0)
                   for kind, m in _tokens(text))


def _body_after_prologue(text: str) -> str:
    body = re.sub(r"#[^\n]*", "", text)
    return re.sub(r"^\s*((PREFIX\s+\S*\s*<[^>]*>|BASE\s*<[^>]*>)\s*)*", "", body, flags=re.IGNORECASE)


def inject_values(text: str, terms: dict[str, NamedNode | Literal]) -> str:
    """Insert ``VALUES (?a ?b) { (t1 t2) }`` right after the opening brace of the top-level WHERE group."""
    if not terms:
        return text
    depth, where_seen, first_open = 0, False, None
    position = None
    for kind, m in _tokens(text):
        if kind == "word" and depth == 0 and m.group(0).upper() == "WHERE":
            where_seen = True
        elif kind == "open":
            if depth == 0:
                if where_seen:
                    position = m.end()
                    break
                if first_open is None:
                    first_open = m.end()
            depth += 1
        elif kind == "close":
            depth -= 1
    if position is None:
        position = first_open
    if position is None:
        raise UsageError("cannot bind parameters: the query has no WHERE group")
    names = " ".join(f"?{n}" for n in terms)
    values = " ".join(str(t) for t in terms.values())
    return f"{text[:position]} VALUES ({names}) {{ ({values}) }} {text[position:]}"
