"""``tidykb query NAME|FILE.rq``: run a named query (or a query file) with bound parameters."""
from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import unicodedata

from pyoxigraph import BlankNode, Literal, NamedNode, RdfFormat, Triple, serialize

from kb.errors import UsageError
from kb.queries import load_query
from kb.store import PREFIXES, SelectResult, Term
from tidykb.cli._common import note, store_from
from tidykb.cli.class_arg import class_arg

HELP = "run a named SPARQL query (see queries/) or a .rq file"
FORMATS = ("table", "csv", "tsv", "json")
_XSD_STRING = "http://www.w3.org/2001/XMLSchema#string"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("query", help=HELP, description=HELP + ". Read-only unless --update.")
    parser.add_argument("query", metavar="NAME|FILE.rq",
                        help="a shipped query by name (an unknown name lists them) or a .rq file")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE",
                        help="bind a parameter declared in the query header (repeatable)")
    parser.add_argument("-f", "--format", choices=FORMATS, default="table",
                        help="table (aligned, IRIs shortened), csv or tsv (SPARQL 1.1 CSV/TSV), "
                             "json (SPARQL 1.1 JSON results); default: table")
    parser.add_argument("--update", action="store_true", help="allow an update query to change the store")
    parser.set_defaults(func=run)


def parse_params(pairs: list[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--param {pair!r}: write NAME=VALUE")
        if name in params:
            raise UsageError(f"--param {name} given twice")
        params[name] = value
    return params


def run(args: argparse.Namespace) -> int:
    query = load_query(args.query)
    params = parse_params(args.param)
    cls = query.parameters.get("cls")
    value = params.get("cls", "")
    if cls is not None and cls.type == "iri" and value.strip() and not any(c in value for c in ":<"):
        params["cls"] = class_arg(args, value)  # a free-text class name ("mug"); IRIs are checked by bind
    sparql = query.bind(**params)  # unknown or missing parameters fail here, before the store is opened
    if query.is_update and not args.update:
        raise UsageError(f"query {query.name} is an update ({query.form}); pass --update to change the store")
    with store_from(args, read_only=not query.is_update) as store:
        try:
            if query.is_update:
                store.update(sparql)
                note(args, f"query {query.name}: update applied")
                return 0
            result = store.query(sparql)
        except UsageError as err:  # a syntax error, or a server refusing the query: say which file
            raise UsageError(f"{query.source or query.name}: {err}") from None
    out = sys.stdout
    if isinstance(result, SelectResult):
        out.write(format_select(result, args.format))
        note(args, f"{len(result)} row{'s' if len(result) != 1 else ''}")
    elif isinstance(result, bool):
        out.write(json.dumps({"head": {}, "boolean": result}) + "\n" if args.format == "json"
                  else ("true" if result else "false") + "\n")
    else:
        fmt = RdfFormat.JSON_LD if args.format == "json" else RdfFormat.TURTLE if args.format == "table" \
            else RdfFormat.N_TRIPLES
        data = serialize(result, format=fmt, prefixes=PREFIXES if fmt == RdfFormat.TURTLE else None) or b""
        out.write(data.decode("utf-8"))
        note(args, f"{len(result)} triple{'s' if len(result) != 1 else ''}")
    out.flush()
    return 0


def format_select(result: SelectResult, fmt: str) -> str:
    if fmt == "json":
        return json.dumps(sparql_json(result), ensure_ascii=False, indent=1) + "\n"
    if fmt == "csv":
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\r\n")
        writer.writerow(result.variables)
        for row in result.rows:
            writer.writerow([_csv_value(row.get(v)) for v in result.variables])
        return buffer.getvalue()
    if fmt == "tsv":
        lines = ["\t".join(f"?{v}" for v in result.variables)]
        lines += ["\t".join("" if row.get(v) is None else str(row[v]) for v in result.variables)
                  for row in result.rows]
        return "\n".join(lines) + "\n"
    return table(result)


def sparql_json(result: SelectResult) -> dict:
    """SPARQL 1.1 Query Results JSON."""
    return {"head": {"vars": result.variables},
            "results": {"bindings": [{v: _json_term(t) for v, t in row.items() if t is not None}
                                     for row in result.rows]}}


def _json_term(term: Term) -> dict:
    if isinstance(term, NamedNode):
        return {"type": "uri", "value": term.value}
    if isinstance(term, BlankNode):
        return {"type": "bnode", "value": term.value}
    if isinstance(term, Literal):
        out: dict = {"type": "literal", "value": term.value}
        if term.language:
            out["xml:lang"] = term.language
        elif term.datatype.value != _XSD_STRING:
            out["datatype"] = term.datatype.value
        return out
    if isinstance(term, Triple):
        return {"type": "triple", "value": {"subject": _json_term(term.subject),
                                            "predicate": _json_term(term.predicate),
                                            "object": _json_term(term.object)}}
    raise TypeError(f"unexpected term {term!r}")


def _csv_value(term: Term | None) -> str:
    if term is None:
        return ""
    if isinstance(term, BlankNode):
        return f"_:{term.value}"
    if isinstance(term, (NamedNode, Literal)):
        return term.value
    return str(term)


def shorten(iri: str) -> str:
    """``tidy:Bottle`` for a full IRI under a known prefix (the longest namespace wins)."""
    best = ""
    for prefix, namespace in PREFIXES.items():
        if iri.startswith(namespace) and len(namespace) > len(PREFIXES.get(best, "")):
            local = iri[len(namespace):]
            # "/" too: individuals are paths under tidyid: (tidyid:detection/<log>/...); a table is for
            # reading, not for parsing back as Turtle.
            if local and all(c.isalnum() or c in "_-./" for c in local):
                best = prefix
    return f"{best}:{iri[len(PREFIXES[best]):]}" if best else f"<{iri}>"


def _cell(term: Term | None) -> str:
    if term is None:
        return ""
    if isinstance(term, NamedNode):
        return shorten(term.value)
    if isinstance(term, BlankNode):
        return f"_:{term.value}"
    if isinstance(term, Literal):
        text = term.value.replace("\n", "\\n").replace("\t", "\\t")
        return f"{text}@{term.language}" if term.language else text
    return str(term)


def _width(text: str) -> int:
    """Columns on a terminal: wide (CJK) characters take two, combining marks none."""
    return sum(0 if unicodedata.combining(c) else 2 if unicodedata.east_asian_width(c) in "WF" else 1
               for c in text)


def _pad(text: str, width: int) -> str:
    return text + " " * (width - _width(text))


def table(result: SelectResult) -> str:
    header = list(result.variables)
    cells = [[_cell(row.get(v)) for v in header] for row in result.rows]
    widths = [max([_width(h)] + [_width(r[i]) for r in cells]) for i, h in enumerate(header)]
    lines = ["  ".join(_pad(h, w) for h, w in zip(header, widths)).rstrip(),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(_pad(c, w) for c, w in zip(r, widths)).rstrip() for r in cells]
    return "\n".join(lines) + "\n"
