"""A remote SPARQL 1.1 endpoint: query and update protocols, plus the graph store protocol for loads.

``http://host:port`` with no path is taken to be an Oxigraph server (``/query``, ``/update``, ``/store``).
A URL with a path (Virtuoso's ``/sparql``, Fuseki's ``/ds``) is used for both query and update, and loads
go through chunked ``INSERT DATA``. Results are always requested as SPARQL JSON: Virtuoso answers RDF/XML
otherwise.

Such a generic endpoint gets its queries and updates as HTML-form posts (``query=`` / ``update=``, the
form of the SPARQL protocol every server takes): Virtuoso 7.2 never answers a query sent as a direct
``application/sparql-query`` body. ``INSERT DATA`` requests carry at most ``_CHUNK`` triples: Virtuoso's
SPARQL compiler runs out of parser stack ("SP030 ... memory exhausted") at about 4,900 triples in one
request. Virtuoso needs the ``SPARQL_UPDATE`` role for its ``SPARQL`` user to accept updates on
``/sparql`` (``GRANT SPARQL_UPDATE TO "SPARQL";`` in ``isql``); see benchmarks/server.py.
"""
from __future__ import annotations

import re
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator

from pyoxigraph import (BlankNode, NamedNode, Quad, QueryBoolean, QueryResultsFormat, QuerySolutions, RdfFormat,
                        Triple, parse, parse_query_results, serialize)

from kb import graphs
from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store

_RESULTS_JSON = "application/sparql-results+json"
_VIRTUOSO_BNODE = re.compile(rb'("type"\s*:\s*"bnode"\s*,\s*"value"\s*:\s*")nodeID://')
_CHUNK = 2_000  # triples per INSERT DATA request when no graph store endpoint is known (see above)


class SparqlEndpointStore(Store):
    backend = "sparql-endpoint"
    journals_staging = True  # other clients may be writing: a killed one's staging graphs are found by age

    def __init__(self, url: str, timeout: float = 60.0) -> None:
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

    # -- HTTP ----------------------------------------------------------------------------------------------
    def _request(self, url: str, body: bytes, content_type: str, accept: str | None = None,
                 method: str = "POST") -> tuple[bytes, str]:
        headers = {"Content-Type": content_type}
        if accept:
            headers["Accept"] = accept
        req = urllib.request.Request(url, data=body, headers=headers, method=method)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                return resp.read(), resp.headers.get("Content-Type", "")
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
    def _post(self, url: str, field: str, sparql: str, media_type: str, accept: str | None = None) -> tuple[bytes, str]:
        if self.form_posts:
            return self._request(url, urllib.parse.urlencode({field: sparql}).encode(),
                                 "application/x-www-form-urlencoded", accept=accept)
        return self._request(url, sparql.encode(), media_type, accept=accept)

    def query(self, sparql: str) -> QueryResult:
        body, ctype = self._post(self.query_url, "query", sparql, "application/sparql-query",
                                 accept=f"{_RESULTS_JSON}, application/n-triples;q=0.9, text/turtle;q=0.8")
        ctype = ctype.split(";")[0].strip()
        if ctype in (_RESULTS_JSON, "application/json"):
            if b'"nodeID://' in body:
                # Virtuoso labels blank nodes "nodeID://b10006", which is no blank node label.
                body = _VIRTUOSO_BNODE.sub(rb"\1", body)
            result = parse_query_results(body, format=QueryResultsFormat.JSON)
            if isinstance(result, QuerySolutions):
                return SelectResult.from_solutions(result)
            assert isinstance(result, QueryBoolean)
            return bool(result)
        fmt = RdfFormat.from_media_type(ctype)
        if fmt is None:
            raise StoreError(f"{self.location} answered an unexpected content type {ctype!r}")
        return [q.triple for q in parse(body, format=fmt)]

    def update(self, sparql: str) -> None:
        self._post(self.update_url, "update", sparql, "application/sparql-update")

    def quads(self, graph: NamedNode | None = None) -> Iterator[Quad]:
        # One SELECT rather than a CONSTRUCT per graph: blank node labels are only consistent within one
        # response, and a blank node may be shared by several graphs.
        if graph is not None:
            sparql = f"SELECT ?s ?p ?o WHERE {{ GRAPH {graph} {{ ?s ?p ?o }} }}"
        else:
            sparql = ("SELECT ?g ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } "
                      f'FILTER(!STRSTARTS(STR(?g), "{graphs.STAGING_PREFIX}")) }}')
        result = self.query(sparql)
        assert isinstance(result, SelectResult)
        for row in result.rows:
            yield Quad(row["s"], row["p"], row["o"], graph if graph is not None else row["g"])  # type: ignore[arg-type]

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
        for chunk, has_blank in _chunks(triples, _CHUNK):
            text = (serialize(chunk, format=RdfFormat.N_TRIPLES) or b"").decode()
            if has_blank:
                # Virtuoso refuses blank nodes in INSERT DATA (SP031 "not allowed in a constant clause"); in
                # an INSERT template they are fresh nodes for the request, which is what INSERT DATA means.
                self.update(f"INSERT {{ GRAPH {staging} {{ {text} }} }} WHERE {{}}")
            else:
                self.update(f"INSERT DATA {{ GRAPH {staging} {{ {text} }} }}")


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
