"""A remote SPARQL 1.1 endpoint: query and update protocols, plus the graph store protocol for loads.

``http://host:port`` with no path is taken to be an Oxigraph server (``/query``, ``/update``, ``/store``).
A URL with a path (Virtuoso's ``/sparql``, Fuseki's ``/ds``) is used for both query and update, and loads
go through chunked ``INSERT DATA``. Results are always requested as SPARQL JSON: Virtuoso answers RDF/XML
otherwise.
"""
from __future__ import annotations

import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator

from pyoxigraph import (NamedNode, Quad, QueryBoolean, QueryResultsFormat, QuerySolutions, RdfFormat, Triple,
                        parse, parse_query_results, serialize)

from kb import graphs
from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store

_RESULTS_JSON = "application/sparql-results+json"
_CHUNK = 20_000  # triples per INSERT DATA request when no graph store endpoint is known


class SparqlEndpointStore(Store):
    backend = "sparql-endpoint"

    def __init__(self, url: str, timeout: float = 60.0) -> None:
        self.location = url.rstrip("/")
        parts = urllib.parse.urlsplit(self.location)
        if parts.path in ("", "/"):
            self.query_url = self.location + "/query"
            self.update_url = self.location + "/update"
            self.store_url: str | None = self.location + "/store"
        else:
            self.query_url = self.update_url = self.location
            self.store_url = None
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
    def query(self, sparql: str) -> QueryResult:
        body, ctype = self._request(self.query_url, sparql.encode(), "application/sparql-query",
                                    accept=f"{_RESULTS_JSON}, application/n-triples;q=0.9, text/turtle;q=0.8")
        ctype = ctype.split(";")[0].strip()
        if ctype in (_RESULTS_JSON, "application/json"):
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
        self._request(self.update_url, sparql.encode(), "application/sparql-update")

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
        for start in range(0, len(triples), _CHUNK):
            chunk = serialize(triples[start:start + _CHUNK], format=RdfFormat.N_TRIPLES) or b""
            self.update(f"INSERT DATA {{ GRAPH {staging} {{ {chunk.decode()} }} }}")
