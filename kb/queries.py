"""Named SPARQL queries: ``queries/NAME.rq`` files, loaded by name, with typed parameters bound safely.

A query file declares its parameters in header comments::

    # Where a class of object was last seen.
    # @param cls iri: the object class, e.g. tidy:Bottle
    # @param since datetime = 1970-01-01T00:00:00Z: ignore detections before this time

Parameters are SPARQL variables of the query. Binding never formats user text into the query: each value
becomes an RDF term (escaped by pyoxigraph's serializer) in a ``VALUES`` block placed at the start of
every WHERE group of the query (subqueries and each operation of an update included), the same mechanism
for every backend, so all of them behave identically. A default is written up to ``: `` (a colon and a
space), so ``= tidy:Bottle`` and ``= 1970-01-01T00:00:00Z`` need no quoting; ``= ""`` (or ``=`` with nothing
after it) makes the parameter optional and leaves its variable unbound when it is not given.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import resources
from pathlib import Path
from typing import Any

from pyoxigraph import Literal, NamedNode

from kb.errors import UsageError
from kb.store import PREFIXES, QueryResult, SelectResult, Store

_XSD = "http://www.w3.org/2001/XMLSchema#"
# The default runs up to the first ": " (or a final ":"), so IRIs and times with colons need no quotes.
_PARAM = re.compile(r"^#\s*@param\s+(?P<name>[A-Za-z_]\w*)\s+(?P<type>\w+)"
                    r"(?:\s*=\s*(?P<default>.*?))?\s*(?::(?:\s+(?P<doc>.*))?)?$")
_HEADER_PARAM = re.compile(r"^#\s*@param\b")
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
        number = float(value)
        # xsd:double spells the special values NaN, INF and -INF (Python: nan, inf, -inf).
        text = "NaN" if number != number else "INF" if number == float("inf") else \
            "-INF" if number == float("-inf") else repr(number)
        return Literal(text, datatype=NamedNode(_XSD + "double"))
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
    # A full IRI needs "://" or a scheme without authority that people use for ids; anything else with a
    # colon is most likely a mistyped prefix (tdy:Cup), which must fail rather than become a new IRI.
    if sep and re.match(r"^[A-Za-z][A-Za-z0-9+.-]*$", prefix) and (
            local.startswith("//") or prefix.lower() in _SCHEMES_WITHOUT_AUTHORITY):
        return text
    raise ValueError(f"not an IRI or known prefixed name (prefixes: {', '.join(sorted(PREFIXES))})")


_SCHEMES_WITHOUT_AUTHORITY = {"urn", "tag", "mailto", "file", "data", "did", "uuid"}


@dataclass(frozen=True)
class NamedQuery:
    name: str
    text: str
    description: str = ""
    parameters: dict[str, Parameter] = field(default_factory=dict)
    source: str = ""

    @property
    def is_update(self) -> bool:
        """Whether this is a SPARQL update (anything but SELECT, ASK, CONSTRUCT or DESCRIBE)."""
        return query_form(self.text) not in ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE")

    @property
    def form(self) -> str:
        """The query form (SELECT, ASK, CONSTRUCT, DESCRIBE) or the first update operation (INSERT...)."""
        return query_form(self.text)

    def bind(self, **params: Any) -> str:
        """The query text with parameters bound (defaults filled in); unknown or missing ones are errors."""
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            raise UsageError(f"query {self.name}: unknown parameter {unknown[0]!r} "
                             f"(parameters: {self.describe_parameters()})")
        terms: dict[str, NamedNode | Literal] = {}
        for p in self.parameters.values():
            if params.get(p.name) is not None:
                terms[p.name] = p.to_term(params[p.name], self.name)
            elif p.default is not None:
                if p.default != "":
                    terms[p.name] = p.to_term(p.default, self.name)
            else:
                raise UsageError(f"query {self.name}: missing parameter {p.name!r} "
                                 f"(parameters: {self.describe_parameters()})")
        return inject_values(self.text, terms)

    def describe_parameters(self) -> str:
        """One line: each parameter with its type, and its default when it has one."""
        if not self.parameters:
            return "none"
        parts = []
        for p in self.parameters.values():
            extra = "" if p.default is None else (", optional" if p.default == "" else f", default {p.default}")
            parts.append(f"{p.name} ({p.type}{extra})")
        return ", ".join(parts)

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
        if m is None and _HEADER_PARAM.match(stripped):
            raise UsageError(f"{source or name}: malformed parameter line {stripped!r} "
                             "(write: # @param NAME TYPE [= DEFAULT]: doc)")
        if m:
            kind = m["type"].lower()
            if kind not in TYPES:
                raise UsageError(f"{source or name}: parameter {m['name']} has unknown type {kind} "
                                 f"(types: {', '.join(TYPES)})")
            default = m["default"].strip() if m["default"] is not None else None
            if default is not None and len(default) >= 2 and default[0] == default[-1] and default[0] in "\"'":
                default = default[1:-1]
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
# Just enough of a SPARQL lexer to find keywords and braces outside comments, strings and IRIs. Variables
# (?where) and prefixed names (ex:where) are tokens of their own, so they are never taken for keywords.
_TOKEN = re.compile(
    r'(?P<comment>#[^\n]*)|(?P<string>"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'(?:[^\'\\]|\\.|\'(?!\'\'))*\'\'\''
    r'|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\')|(?P<iri><[^<>"{}|^`\\\s]*>)|(?P<open>\{)|(?P<close>\})'
    r'|(?P<var>[?$]\w+)|(?P<pname>(?:[A-Za-z_][\w.-]*)?:[\w.%:-]*)|(?P<word>[A-Za-z_][\w-]*)', re.DOTALL)

_QUERY_FORMS = ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE")


def _tokens(text: str):
    for m in _TOKEN.finditer(text):
        yield m.lastgroup, m


def query_form(text: str) -> str:
    """The first keyword after the prologue (PREFIX / BASE): SELECT, ASK, ..., or INSERT, DELETE, ..."""
    for kind, m in _tokens(text):
        if kind == "word" and m.group(0).upper() not in ("PREFIX", "BASE"):
            return m.group(0).upper()
    return ""


def inject_values(text: str, terms: dict[str, NamedNode | Literal]) -> str:
    """Bind ``terms`` with ``VALUES (?a ?b) { (t1 t2) }`` at the start of every WHERE group.

    Every WHERE group means: the query's, each subquery's and each update operation's, so a parameter has
    its value wherever its variable appears. A group whose body is a subquery is left alone (VALUES may not
    precede SELECT there; the subquery's own group gets it). The shorthand forms ``CONSTRUCT WHERE {P}``
    and ``DELETE WHERE {P}`` only allow a template, so they are written out as ``... {P} WHERE {VALUES P}``.
    An IRI is also written in place of its variable wherever that stands in a graph pattern (``GRAPH ?g``, a
    triple, the end of a path), the same match as the VALUES join: Oxigraph does not push a VALUES binding
    into ``GRAPH ?g`` (see below), and Virtuoso 7.2 ignores one at the bound end of a transitive path
    (region_containers.rq for one node gave every container of the map). Not inside a nested group (a
    UNION branch, an OPTIONAL, a GRAPH group) that also uses the variable in an expression: there only the
    pattern binds it, the WHERE group's VALUES being joined outside.

    A SELECT or ASK (sub)query whose text no longer names a parameter's variable (its only use was such a
    ``GRAPH ?g``) gets no VALUES for it, unless it is ``SELECT *``: the binding would change no row, and
    Virtuoso 7.2 answers wrongly with such a VALUES row joined to a subquery (region_containers.rq lost the
    rows of the outermost container).
    """
    if not terms:
        return text

    def block_for(names: list[str]) -> str:
        values = " ".join(str(terms[n]) for n in names)
        return f" VALUES ({' '.join('?' + n for n in names)}) {{ ({values}) }} "

    tokens = [(kind, m) for kind, m in _tokens(text) if kind != "comment"]
    closing: dict[int, int] = {}  # index of an opening brace token -> index of its closing brace token
    enclosing: list[int] = []  # per token: the index of the innermost brace around it (-1: none)
    stack: list[int] = []
    for i, (kind, _) in enumerate(tokens):
        if kind == "close":
            if not stack:
                raise UsageError("cannot bind parameters: unbalanced braces in the query")
            closing[stack.pop()] = i
        enclosing.append(stack[-1] if stack else -1)
        if kind == "open":
            stack.append(i)
    if stack:
        raise UsageError("cannot bind parameters: unbalanced braces in the query")
    where_groups = _where_groups(tokens)  # brace index -> whether it is a shorthand (CONSTRUCT/DELETE WHERE)
    patterns, expressions = _variable_roles(text, tokens)

    def owner_group(i: int) -> tuple[int, int]:
        """The WHERE group around token ``i``, and the outermost group inside it that holds ``i`` (-1: none)."""
        child, b = -1, enclosing[i]
        while b >= 0 and b not in where_groups:
            child, b = b, enclosing[b]
        return b, child

    def writable(i: int) -> bool:
        # Where a pattern inside a nested group (a UNION branch, an OPTIONAL, a GRAPH group) binds the
        # variable for an expression of that group (FILTER(?relative != ?cls) in class_relatives.rq), the
        # pattern keeps it: the WHERE group's VALUES is joined only outside the nested group.
        name = tokens[i][1].group(0)
        if not isinstance(terms.get(name[1:]), NamedNode):
            return False
        _, child = owner_group(i)
        return child < 0 or not any(tokens[k][0] == "var" and tokens[k][1].group(0) == name and k not in patterns
                                    for k in range(child, closing[child]))

    written_in = {i for i in patterns if writable(i)}
    # In an expression of the WHERE group itself (FILTER(?relative != ?cls)), the VALUES row binds the
    # variable for every solution, so its IRI may stand there too: Virtuoso 7.2 then needs no VALUES row,
    # with which it plans class_relatives.rq for minutes. Never in BOUND(?v) or as the target of AS.
    written_in |= {i for i in expressions
                   if isinstance(terms.get(tokens[i][1].group(0)[1:]), NamedNode) and owner_group(i)[1] < 0
                   and enclosing[i] in where_groups}

    def named_in_query(group: int) -> list[str]:
        """The parameters that the (sub)query owning the WHERE group at token ``group`` names."""
        owner = next((k for k in range(group - 1, -1, -1) if enclosing[k] == enclosing[group]
                      and tokens[k][0] == "word" and tokens[k][1].group(0).upper() in _QUERY_FORMS), None)
        if owner is None:  # an update operation
            return list(terms)
        form = tokens[owner][1]
        if form.group(0).upper() in ("CONSTRUCT", "DESCRIBE") or re.match(
                r"(?is)\s*(?:(?:DISTINCT|REDUCED)\s+)?\*", text[form.end():]):
            return list(terms)
        end = closing[enclosing[owner]] if enclosing[owner] >= 0 else len(tokens)
        named = {tokens[k][1].group(0)[1:] for k in range(owner, end) if tokens[k][0] == "var" and k not in written_in}
        return [n for n in terms if n in named]

    edits: list[tuple[int, int, str]] = []  # (start, end, replacement) on the original text
    groups = 0
    for i, (kind, m) in enumerate(tokens):
        if i in written_in:
            # Also written in place: Oxigraph does not push a VALUES binding into GRAPH ?g, so it would
            # match the group's first pattern in every graph (every detection has a tidy:x) and then join:
            # regions.rq took ~1.5 s on a 41-day memory, ~0.02 s with the graph named. Same results.
            edits.append((m.start(), m.end(), str(terms[m.group(0)[1:]])))
        if i not in where_groups:
            continue
        nxt = tokens[i + 1] if i + 1 < len(tokens) else None
        if nxt is not None and nxt[0] == "word" and nxt[1].group(0).upper() == "SELECT":
            continue  # a group holding only a subquery: VALUES may not precede SELECT; the subquery gets it
        groups += 1
        names = named_in_query(i)
        if not names:
            continue
        if where_groups[i]:
            close = tokens[closing[i]][1]
            group = text[m.start():close.end()]
            where = _where_before(text, m.start())
            edits.append((where, close.end(), f"{group} WHERE {{{block_for(names)}{text[m.end():close.start()]}}}"))
        else:
            edits.append((m.end(), m.end(), block_for(names)))
    if not groups:
        raise UsageError("cannot bind parameters: the query has no WHERE group")
    out, last = [], 0
    for start, end, replacement in edits:
        if start < last:  # a shorthand group already rewritten as a whole
            continue
        out += [text[last:start], replacement]
        last = end
    out.append(text[last:])
    return "".join(out)


def _where_groups(tokens: list) -> dict[int, bool]:
    """The opening braces of WHERE groups (the query's, each subquery's and each update operation's), each
    with whether it is the group of a shorthand ``CONSTRUCT WHERE`` / ``DELETE WHERE``."""
    found: dict[int, bool] = {}
    pending, shorthand, previous_word = False, False, ""
    for i, (kind, m) in enumerate(tokens):
        if kind == "word":
            word = m.group(0).upper()
            if word == "WHERE":
                pending, shorthand = True, previous_word in ("CONSTRUCT", "DELETE")
            elif word in ("SELECT", "ASK", "DESCRIBE"):
                pending, shorthand = True, False  # WHERE is optional before their group
            elif word in ("VALUES", "EXISTS"):
                pending = False  # their braces hold data or a filter, not the query's group
            previous_word = word
            continue
        previous_word = ""
        if kind == "open" and pending:
            found[i] = shorthand
            pending = False
    return found


def _variable_roles(text: str, tokens: list) -> tuple[set[int], set[int]]:
    """The indices of the variable tokens that stand in a graph pattern (a triple, a path's ends,
    ``GRAPH ?g``), and of those inside parentheses in a group (FILTER, BIND and other expressions, not the
    argument of BOUND nor the target of AS); neither holds a projection, a solution modifier or VALUES."""
    patterns: set[int] = set()
    expressions: set[int] = set()
    levels = [{"paren": 0, "zone": ""}]  # one per brace level: parentheses open there, and the clause
    previous_end, previous_word = 0, ""
    for i, (kind, m) in enumerate(tokens):
        level = levels[-1]
        gap = text[previous_end:m.start()]
        level["paren"] += gap.count("(") - gap.count(")")
        previous_end = m.end()
        if kind == "open":
            if level["zone"] == "projection":
                level["zone"] = ""  # SELECT ... { : the group starts
            levels.append({"paren": 0, "zone": ""})
        elif kind == "close":
            levels.pop()
        elif kind == "word":
            word = m.group(0).upper()
            if word == "SELECT":
                level["zone"] = "projection"
            elif word == "WHERE" and level["zone"] == "projection":
                level["zone"] = ""
            elif word in ("GROUP", "ORDER", "HAVING", "LIMIT", "OFFSET") and level["paren"] == 0:
                level["zone"] = "modifiers"
        elif kind == "var" and len(levels) > 1 and not level["zone"] and previous_word != "VALUES":
            if level["paren"] == 0:
                patterns.add(i)
            elif previous_word not in ("BOUND", "AS"):
                expressions.add(i)
        previous_word = m.group(0).upper() if kind == "word" else ""
    return patterns, expressions


def _where_before(text: str, position: int) -> int:
    """Start of the WHERE keyword that precedes the brace at ``position``."""
    found = None
    for m in re.finditer(r"(?i)\bWHERE\b", text[:position]):
        found = m.start()
    assert found is not None
    return found


def with_named_graphs(text: str, graphs: Iterable[NamedNode]) -> str:
    """The query restricted to ``graphs``: a ``FROM NAMED`` clause for each, before its top-level WHERE.

    Standard SPARQL (a dataset clause), so every backend honours it: ``GRAPH ?g`` then ranges over these
    graphs alone, and its patterns are looked up per graph rather than in the whole store. A query with no
    FROM clause has an empty default graph then; the shipped queries name a graph for every pattern.
    """
    clause = "".join(f"FROM NAMED {g}\n" for g in graphs)
    depth, previous = 0, ""
    for kind, m in _tokens(text):
        if kind == "comment":
            continue
        if depth == 0 and (kind == "word" and m.group(0).upper() in ("WHERE", "FROM")
                           or kind == "open" and previous != "CONSTRUCT"):  # a WHERE group without the keyword
            return text[:m.start()] + clause + text[m.start():]
        depth += kind == "open"
        depth -= kind == "close"
        previous = m.group(0).upper() if kind == "word" else ""
    raise UsageError("cannot restrict the query to graphs: it has no WHERE group")
