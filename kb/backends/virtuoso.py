"""What the remote backend does differently for Virtuoso 7 (found by its ``Server: Virtuoso/...`` header).

Exact numbers. Virtuoso 7.2 writes every xsd:double and xsd:float of a result (SPARQL JSON, XML, CSV and
N-Triples alike) with six significant digits: a cluster weight 0.3667726535179225 comes back as 0.366773, a
position 7.815001 as 7.815. The stored value is exact, and its SQL function ``sprintf`` prints it exactly.
So a SELECT whose answer from Virtuoso holds doubles is asked again with one more column per variable that
held one, ``bif:sprintf("%.17g", ?v)`` where the value is a double (the empty string otherwise), and the
backend puts the exact numbers in place of the short ones (:func:`exact_numbers`,
:func:`restore_exact_numbers`); the same query text is then asked that way at once. A value computed in the
projection (``(AVG(?w) AS ?m)``) and an xsd:float keep Virtuoso's six digits: no shipped query projects
either, and the compiler of Virtuoso 7.2.5 fails on the longer forms that would cover them.
"""
from __future__ import annotations

import math
import re

from pyoxigraph import Literal, NamedNode

from kb.queries import _tokens
from kb.store import SelectResult

_XSD = "http://www.w3.org/2001/XMLSchema#"
DOUBLE = NamedNode(_XSD + "double")
EXACT_PREFIX = "tidykbExact"
ORDER_PRAGMA = 'define sql:select-option "order"'
WRITTEN_ORDER = "#! virtuoso: written-order"
# GRAPH ?g {} (every named graph): Virtuoso 7.2 matches no graph at all. Outside strings, as the shipped
# queries write it.
_EMPTY_GRAPH = re.compile(r"(?i)\bGRAPH\s+(?P<var>[?$]\w+)\s*\{\s*\}")
_EVERY_TRIPLE = re.compile(r"(?i)\bGRAPH\s+(?P<var>[?$]\w+)\s*\{\s*[?$]\w+\s+[?$]\w+\s+[?$]\w+\s*\.?\s*\}")
# The graphs a fresh Virtuoso database holds for itself: its quad-map schema, the LDP vocabulary, and the
# service description and DAV graphs of its default host (localhost:8890 as packaged).
SYSTEM_GRAPHS = ("http://www.openlinksw.com/schemas/virtrdf#", "http://www.w3.org/ns/ldp#")
SYSTEM_GRAPH_PATTERN = r"^http://localhost(:[0-9]+)?/(DAV/|sparql)$"
_ALIAS = re.compile(r"(?is)^(?P<expr>.*)\bAS\s+[?$](?P<var>\w+)\s*$")


def for_virtuoso(text: str) -> str:
    """The query as Virtuoso answers it as the SPARQL means it (see the module doc): every ``GRAPH ?g {}``
    as the distinct graphs of ``?g``'s triples; Virtuoso's own graphs left out where a query reads every
    graph's every triple (``GRAPH ?g { ?s ?p ?o }``: graphs.rq, export, counts) or lists the graphs; and the
    pragma to join in the order written where the query asks for it (a ``#! virtuoso: written-order`` line)."""
    text = _EMPTY_GRAPH.sub(lambda m: "{ SELECT DISTINCT %s WHERE { GRAPH %s { ?tidykbAnyS ?tidykbAnyP "
                                      "?tidykbAnyO } } }" % (m["var"], m["var"]), text)
    text = _EVERY_TRIPLE.sub(lambda m: f"{m.group(0)} {not_system_graph(m['var'])}", text)
    return f"{ORDER_PRAGMA}\n{text}" if WRITTEN_ORDER in text else text


def not_system_graph(var: str) -> str:
    """A FILTER that leaves out Virtuoso's own graphs (see ``SYSTEM_GRAPHS``) as values of ``var``."""
    names = ", ".join(f'"{g}"' for g in SYSTEM_GRAPHS)
    return f'FILTER(STR({var}) NOT IN ({names}) && !REGEX(STR({var}), "{SYSTEM_GRAPH_PATTERN}"))'


def is_system_graph(iri: str) -> bool:
    return iri in SYSTEM_GRAPHS or re.match(SYSTEM_GRAPH_PATTERN, iri) is not None


def top_select(text: str) -> int:
    """The offset of the top-level SELECT keyword (after the prologue)."""
    return next(m.start() for kind, m in _tokens(text) if kind == "word" and m.group(0).upper() == "SELECT")


def projection(text: str) -> tuple[int, list[tuple[str, str]]] | None:
    """Where the top-level SELECT's projection ends (the offset of its WHERE, FROM or ``{``) and its items
    as (variable, expression); None for ``SELECT *`` or a query that is no SELECT."""
    tokens = [(kind, m) for kind, m in _tokens(text) if kind != "comment"]
    start = next((i for i, (kind, m) in enumerate(tokens) if kind == "word" and m.group(0).upper() == "SELECT"),
                 None)
    if start is None or any(kind == "open" for kind, _ in tokens[:start]):
        return None
    items: list[tuple[str, str]] = []
    depth, opened, previous = 0, 0, tokens[start][1].end()
    for kind, m in tokens[start + 1:]:
        for offset, ch in enumerate(text[previous:m.start()]):
            at = previous + offset
            if ch == "(":
                opened = at if depth == 0 else opened
                depth += 1
            elif ch == ")":
                depth -= 1
                if depth == 0:
                    alias = _ALIAS.match(text[opened + 1:at])
                    if alias is None:
                        return None
                    items.append((alias["var"], alias["expr"].strip()))
            elif ch == "*" and depth == 0:
                return None
        if depth == 0:
            if kind == "open" or kind == "word" and m.group(0).upper() in ("WHERE", "FROM"):
                return m.start(), items
            if kind == "var":
                items.append((m.group(0)[1:], m.group(0)))
        previous = m.end()
    return None


def exact_numbers(text: str, variables: set[str]) -> tuple[str, dict[str, str]]:
    """The SELECT ``text`` with an exact-number column for each of the projected ``variables``, and
    {variable: its exact column}; the text unchanged and {} where the projection cannot be read
    (``SELECT *``)."""
    found = projection(text)
    if found is None:
        return text, {}
    end, items = found
    columns: dict[str, str] = {}
    extra = []
    for n, (var, expr) in enumerate(items):
        # Plain variables only, one IF each: an IF over an aggregate, or nested IFs, make Virtuoso 7.2's
        # compiler fail ("SQ156 ... unplace dfe without dt as super").
        if var not in variables or expr != f"?{var}":
            continue
        column = f"{EXACT_PREFIX}{n}"
        columns[var] = column
        extra.append(f'(IF(DATATYPE({expr}) = {DOUBLE}, bif:sprintf("%.17g", {expr}), "") AS ?{column})')
    if not columns:
        return text, {}
    return text[:end] + " " + " ".join(extra) + "\n" + text[end:], columns


def restore_exact_numbers(result: SelectResult, columns: dict[str, str]) -> SelectResult:
    """``result`` with each double or float replaced by its exact value, and the exact columns dropped."""
    if not columns:
        return result
    dropped = set(columns.values())
    rows = []
    for row in result.rows:
        for var, column in columns.items():
            exact, value = row.get(column), row.get(var)
            if isinstance(value, Literal) and isinstance(exact, Literal) and exact.value and value.datatype == DOUBLE:
                row[var] = Literal(_lexical(exact.value), datatype=DOUBLE)
        rows.append({k: v for k, v in row.items() if k not in dropped})
    return SelectResult([v for v in result.variables if v not in dropped], rows)


def doubles(result: SelectResult) -> set[str]:
    """The variables that hold an xsd:double in some row of ``result``."""
    return {var for row in result.rows for var, value in row.items()
            if isinstance(value, Literal) and value.datatype == DOUBLE}


def _lexical(printed: str) -> str:
    """The canonical xsd:double lexical form of a number printed by C's ``%.17g``."""
    number = float(printed)
    if math.isnan(number):
        return "NaN"
    if math.isinf(number):
        return "INF" if number > 0 else "-INF"
    return repr(number)
