"""A remote SPARQL 1.1 endpoint: query and update protocols, plus the graph store protocol for loads.

``http://host:port`` with no path is taken to be an Oxigraph server (``/query``, ``/update``, ``/store``).
A URL with a path (Virtuoso's ``/sparql``, Fuseki's ``/ds``) is used for both query and update, and loads
go through chunked ``INSERT DATA``. Results are always requested as SPARQL JSON: Virtuoso answers RDF/XML
otherwise.

Such a generic endpoint gets its queries and updates as HTML-form posts (``query=`` / ``update=``, the
form of the SPARQL protocol every server takes): Virtuoso 7.2 never answers a query sent as a direct
``application/sparql-query`` body. ``INSERT DATA`` requests carry about ``_CHUNK`` triples: Virtuoso 7.2
compiles each into SQL and refuses a request whose SQL passes 10,000 lines ("SP031 ... The length of generated
SQL text has exceeded 10000 lines of code"), at about 1,400 triples of an episodic log (fewer in an
``INSERT`` template, which blank nodes need); larger data stops its parser ("SP030 ... memory exhausted").
500 triples stay well below that and load fastest there (10,000 triples of a log: 1.6-2.6 s in requests of
250-500, 4.1 s in requests of 1,000); a request refused for its size all the same is split in two and
retried, and the smaller size kept for the store's next requests. Virtuoso needs the ``SPARQL_UPDATE``
role for its ``SPARQL`` user to accept updates on
``/sparql`` (``GRANT SPARQL_UPDATE TO "SPARQL";`` in ``isql``); see benchmarks/server.py.
"""
from __future__ import annotations

import re
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from email.message import Message

from pyoxigraph import (BlankNode, Literal, NamedNode, Quad, QueryBoolean, QueryResultsFormat, QuerySolutions,
                        RdfFormat, Triple, parse, parse_query_results, serialize)

from kb import graphs
from kb.backends import virtuoso
from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store

_RESULTS_JSON = "application/sparql-results+json"
_VIRTUOSO_BNODE = re.compile(rb'("type"\s*:\s*"bnode"\s*,\s*"value"\s*:\s*")nodeID://')
# The header with which Virtuoso says that it cut a result at its ResultSetMaxRows (also when it holds exactly
# that many rows: the two cannot be told apart).
_MAX_ROWS = "X-SPARQL-MaxRows"
# The headers with which Virtuoso says that it stopped a query at its time limit (MaxQueryExecutionTime, or the
# request's timeout) and answered the rows it had: "S1TAT", "Returning incomplete results ...", with HTTP 200.
_SQL_STATE, _SQL_MESSAGE = "X-SQL-State", "X-SQL-Message"
# A query that may be paged where the server cuts its result: "#! page-by: ?var" in its text, ?var a projected
# variable (unordered queries only: the pages come in ?var order).
_PAGE_BY = "#! page-by:"
_PAGE_KEY = "tidykbPageKey"
_CHUNK = 500  # triples per INSERT DATA request when no graph store endpoint is known (see above)
# Virtuoso's errors for a request too large to compile (see above): split it and retry.
_TOO_LARGE = re.compile(r"\bSP031\b.*generated SQL text|\bSP030\b.*memory exhausted")


class ResultTruncated(StoreError):
    """The server answered only the first ``limit`` rows of a result (Virtuoso's ResultSetMaxRows)."""

    def __init__(self, message: str, limit: int) -> None:
        super().__init__(message)
        self.limit = limit


class ResultIncomplete(StoreError):
    """The server stopped a query at its time limit and answered the part it had (Virtuoso's anytime
    queries: HTTP 200 with ``X-SQL-State: S1TAT``), which may be no rows at all."""


class SparqlEndpointStore(Store):
    backend = "sparql-endpoint"
    journals_staging = True  # other clients may be writing: a killed one's staging graphs are found by age

    def __init__(self, url: str, timeout: float = 60.0, server_timeout_ms: int | None = None) -> None:
        """``timeout``: seconds to wait for an answer. ``server_timeout_ms``: ask the server to stop a query
        after this long (Virtuoso's ``timeout`` parameter; by default its MaxQueryExecutionTime holds); a
        query it stops is refused (`ResultIncomplete`), never taken for the whole answer."""
        self.location = url.rstrip("/")
        parts = urllib.parse.urlsplit(self.location)
        if parts.path in ("", "/"):
            self.query_url = self.location + "/query"
            self.update_url = self.location + "/update"
            self.store_url: str | None = self.location + "/store"
            self.form_posts = False
        else:
            self.query_url = self.update_url = self.location
            self.store_url = None
            self.form_posts = True
        self.timeout = timeout
        self.server_timeout_ms = server_timeout_ms
        self.chunk = _CHUNK  # triples per INSERT DATA request; halved where the server refuses one as too large
        self.virtuoso: bool | None = None  # known from the first answer's Server header
        self._doubles: dict[str, set[str]] = {}  # query text -> the variables Virtuoso answered doubles in

    # -- HTTP ----------------------------------------------------------------------------------------------
    def _request(self, url: str, body: bytes, content_type: str, accept: str | None = None,
                 method: str = "POST") -> tuple[bytes, Message]:
        headers = {"Content-Type": content_type}
        if accept:
            headers["Accept"] = accept
        req = urllib.request.Request(url, data=body, headers=headers, method=method)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                data = resp.read()
                if self.virtuoso is None:
                    self.virtuoso = resp.headers.get("Server", "").startswith("Virtuoso")
                return data, resp.headers
        except urllib.error.HTTPError as err:
            detail = err.read().decode("utf-8", "replace").strip().splitlines()
            message = f"{self.location} answered {err.code}: {detail[0] if detail else err.reason}"
            if err.code == 400:
                raise UsageError(message) from None
            raise StoreError(message) from None
        except (urllib.error.URLError, OSError) as err:
            reason = getattr(err, "reason", err)
            raise StoreError(f"cannot reach SPARQL endpoint {self.location}: {reason}") from None

    # -- primitives ----------------------------------------------------------------------------------------
    def _post(self, url: str, field: str, sparql: str, media_type: str,
              accept: str | None = None) -> tuple[bytes, Message]:
        if self.form_posts:
            form = {field: sparql}
            if self.server_timeout_ms is not None and field == "query":
                form["timeout"] = str(int(self.server_timeout_ms))
            return self._request(url, urllib.parse.urlencode(form).encode(),
                                 "application/x-www-form-urlencoded", accept=accept)
        return self._request(url, sparql.encode(), media_type, accept=accept)

    def query(self, sparql: str) -> QueryResult:
        if self.virtuoso is None:
            self._query("ASK {}")  # which server this is, from the answer's Server header
        try:
            return self._query_whole(sparql)
        except ResultTruncated as cut:
            key = _page_key(sparql)
            if key is None:
                raise
            return self._paged(sparql, key, cut.limit)

    def _query_whole(self, sparql: str) -> QueryResult:
        if self.virtuoso:
            sparql = virtuoso.for_virtuoso(sparql)
        exact: dict[str, str] = {}
        asked = sparql
        if self.virtuoso and sparql in self._doubles:
            asked, exact = virtuoso.exact_numbers(sparql, self._doubles[sparql])
        result, headers = self._query(asked)
        if isinstance(result, (SelectResult, list)):
            self._check_complete(len(result), headers)
        if isinstance(result, SelectResult) and self.virtuoso and not exact:
            found = virtuoso.doubles(result)
            if found:
                # Asked again with exact numbers (see kb/backends/virtuoso.py); remembered for this text.
                if len(self._doubles) >= 512:
                    self._doubles.clear()
                self._doubles[sparql] = found
                asked, exact = virtuoso.exact_numbers(sparql, found)
                if exact:
                    result, headers = self._query(asked)
                    self._check_complete(len(result), headers)  # type: ignore[arg-type]
        if isinstance(result, SelectResult):
            result = virtuoso.restore_exact_numbers(result, exact)
        return result

    def _paged(self, sparql: str, key: str, limit: int) -> SelectResult:
        """The rows of an unordered SELECT that the server cut at ``limit`` rows, asked again in pages ordered
        by ``?key`` (each page below the limit, so none is cut), each page after the last value of the one
        before: every row once, in ``?key`` order. The rows of the last value of a full page come again with
        the next, so a value may hold several rows (a subject's triples), though not a whole page of them."""
        found = virtuoso.projection(sparql)
        if found is None or key not in [v for v, _ in found[1]]:
            raise UsageError(f"cannot page a query by ?{key}: it must project ?{key} (and not with SELECT *)")
        select = virtuoso.top_select(sparql)
        variables = [v for v, _ in found[1]]
        page, after, rows = limit - 1, None, []
        while True:
            condition = f"FILTER(STR(?{key}) > {Literal(after)})" if after is not None else ""
            text = (f"{sparql[:select]}SELECT {' '.join('?' + v for v in variables)} (STR(?{key}) AS ?{_PAGE_KEY})\n"
                    f"WHERE {{ {{ {sparql[select:]} }} {condition} }}\nORDER BY ?{_PAGE_KEY}\nLIMIT {page}")
            part = self._query_whole(text)
            assert isinstance(part, SelectResult)
            if len(part.rows) < page:
                rows += part.rows
                break
            last = part.rows[-1][_PAGE_KEY]
            complete = [r for r in part.rows if r[_PAGE_KEY] != last]
            if not complete:
                raise ResultTruncated(f"{self.location}: more than {page:,} rows share one ?{key}, which a page of "
                                      f"its row limit ({limit:,}) cannot hold", limit=limit)
            rows += complete
            after = complete[-1][_PAGE_KEY].value  # type: ignore[union-attr]
        return SelectResult(variables, [{v: r.get(v) for v in variables} for r in rows])

    def _query(self, sparql: str) -> tuple[QueryResult, Message]:
        body, headers = self._post(self.query_url, "query", sparql, "application/sparql-query",
                                   accept=f"{_RESULTS_JSON}, application/n-triples;q=0.9, text/turtle;q=0.8")
        ctype = headers.get("Content-Type", "").split(";")[0].strip()
        if ctype in (_RESULTS_JSON, "application/json"):
            if b'"nodeID://' in body:
                # Virtuoso labels blank nodes "nodeID://b10006", which is no blank node label.
                body = _VIRTUOSO_BNODE.sub(rb"\1", body)
            result = parse_query_results(body, format=QueryResultsFormat.JSON)
            if isinstance(result, QuerySolutions):
                return SelectResult.from_solutions(result), headers
            assert isinstance(result, QueryBoolean)
            return bool(result), headers
        fmt = RdfFormat.from_media_type(ctype)
        if fmt is None:
            raise StoreError(f"{self.location} answered an unexpected content type {ctype!r}")
        return [q.triple for q in parse(body, format=fmt)], headers

    def _check_complete(self, n: int, headers: Message) -> None:
        """Raise :class:`ResultIncomplete` where the server says it stopped the query at its time limit,
        :class:`ResultTruncated` where it cut the result at its row limit."""
        state = headers.get(_SQL_STATE)
        if state is not None:
            said = " ".join((headers.get(_SQL_MESSAGE) or "").split())[:120]
            raise ResultIncomplete(
                f"{self.location} stopped the query at its time limit and answered only part of it ({state.strip()}: "
                f"{said}); the answer would be incomplete: raise MaxQueryExecutionTime in the [SPARQL] section of "
                "virtuoso.ini, or ask a narrower question")
        cap = headers.get(_MAX_ROWS)
        if cap is not None and cap.strip().isdigit() and n >= int(cap):
            raise ResultTruncated(
                f"{self.location} cut the result at its limit of {int(cap):,} rows ({_MAX_ROWS}; Virtuoso's "
                "ResultSetMaxRows in the [SPARQL] section of virtuoso.ini), so the answer would be incomplete; "
                "raise that limit (and MaxSortedTopRows in [Parameters]) or ask a narrower question",
                limit=int(cap))

    def update(self, sparql: str) -> None:
        self._post(self.update_url, "update", sparql, "application/sparql-update")

    def quads(self, graph: NamedNode | None = None) -> Iterator[Quad]:
        # One SELECT rather than a CONSTRUCT per graph: blank node labels are only consistent within one
        # response, and a blank node may be shared by several graphs. Where the server cuts that result
        # (Virtuoso's ResultSetMaxRows), graph by graph, each paged by subject if it must be: Virtuoso's
        # blank node labels (nodeID://b10006) are the same in every response.
        if graph is not None:
            sparql = f"{_PAGE_BY} ?s\nSELECT ?s ?p ?o WHERE {{ GRAPH {graph} {{ ?s ?p ?o }} }}"
        else:
            sparql = ("SELECT ?g ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } "
                      f'FILTER(!STRSTARTS(STR(?g), "{graphs.STAGING_PREFIX}")) }}')
        try:
            result = self.query(sparql)
        except ResultTruncated:
            if graph is not None:
                raise
            return (q for g in self.graphs() for q in self.quads(g))
        assert isinstance(result, SelectResult)
        return (Quad(row["s"], row["p"], row["o"], graph if graph is not None else row["g"])  # type: ignore[arg-type]
                for row in result.rows)

    def graphs(self) -> list[NamedNode]:
        found = super().graphs()
        return [g for g in found if not virtuoso.is_system_graph(g.value)] if self.virtuoso else found

    def _stage_many(self, staged: dict[NamedNode, list[Triple]]) -> None:
        if self.store_url is not None:
            # One N-Quads POST for every graph: the server scopes blank node labels to one request.
            quads = [Quad(t.subject, t.predicate, t.object, g) for g, triples in staged.items() for t in triples]
            body = serialize(quads, format=RdfFormat.N_QUADS) or b""
            self._request(self.store_url, body, "application/n-quads", method="POST")
            return
        # Without a graph store endpoint: chunked INSERT DATA per graph (a blank node shared by two graphs
        # becomes two nodes there; our own data never shares blank nodes across graphs).
        super()._stage_many(staged)

    def _stage(self, staging: NamedNode, triples: list[Triple]) -> None:
        if self.store_url is not None:
            body = serialize(triples, format=RdfFormat.N_TRIPLES) or b""
            url = self.store_url + "?" + urllib.parse.urlencode({"graph": staging.value})
            self._request(url, body, "application/n-triples", method="PUT")
            return
        for chunk, has_blank in _chunks(triples, self.chunk):
            self._insert(staging, chunk, has_blank)

    def _insert(self, staging: NamedNode, chunk: list[Triple], has_blank: bool) -> None:
        text = (serialize(chunk, format=RdfFormat.N_TRIPLES) or b"").decode()
        try:
            if has_blank:
                # Virtuoso refuses blank nodes in INSERT DATA (SP031 "not allowed in a constant clause"); in
                # an INSERT template they are fresh nodes for the request, which is what INSERT DATA means.
                self.update(f"INSERT {{ GRAPH {staging} {{ {text} }} }} WHERE {{}}")
            else:
                self.update(f"INSERT DATA {{ GRAPH {staging} {{ {text} }} }}")
        except UsageError as err:
            # Refused before it ran (a compile error): nothing of it was written. Triples that share a blank
            # node stay together, so a chunk of one such group cannot be split.
            parts = list(_chunks(chunk, len(chunk) // 2)) if len(chunk) > 1 and _TOO_LARGE.search(str(err)) else []
            if len(parts) < 2:
                raise
            self.chunk = min(self.chunk, max(1, len(chunk) // 2))
            for part, blank in parts:
                self._insert(staging, part, blank)


def _page_key(sparql: str) -> str | None:
    m = re.search(r"^\s*#!\s*page-by:\s*[?$](\w+)", sparql, re.MULTILINE)
    return m.group(1) if m else None


def _chunks(triples: list[Triple], size: int) -> Iterator[tuple[list[Triple], bool]]:
    """Triples in requests of about ``size``; the triples that share a blank node (an OWL restriction, an
    RDF list) always travel in the same request, since a blank node label means one node per request."""
    parent: dict[BlankNode, BlankNode] = {}

    def find(b: BlankNode) -> BlankNode:
        while parent.setdefault(b, b) != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        return b

    plain: list[Triple] = []
    with_blank: list[tuple[Triple, list[BlankNode]]] = []
    for t in triples:
        blanks = [x for x in (t.subject, t.object) if isinstance(x, BlankNode)]
        if not blanks:
            plain.append(t)
            continue
        with_blank.append((t, blanks))
        if len(blanks) == 2:
            a, b = find(blanks[0]), find(blanks[1])
            if a != b:
                parent[a] = b
    for start in range(0, len(plain), size):
        yield plain[start:start + size], False
    groups: dict[BlankNode, list[Triple]] = {}
    for t, blanks in with_blank:
        groups.setdefault(find(blanks[0]), []).append(t)
    chunk: list[Triple] = []
    for group in groups.values():
        if chunk and len(chunk) + len(group) > size:
            yield chunk, True
            chunk = []
        chunk += group
    if chunk:
        yield chunk, True
