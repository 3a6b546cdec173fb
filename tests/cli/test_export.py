"""``tidykb export``: the format from the extension, N-Quads on stdout, one graph or all."""
from __future__ import annotations

from pathlib import Path

import pytest
import rdflib
from rdflib.compare import isomorphic

from kb import graphs
from kb.store import open_store
from pyoxigraph import RdfFormat

# rdflib, used as an independent reader and writer, warns about its own deprecated internals.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:rdflib.*")


@pytest.fixture
def loaded(cli, files: Path, store_location: str) -> str:
    assert cli("--store", store_location, "load", "--no-validate", str(files / "home.trig"), str(files / "kitchen.ttl")).code == 0
    return store_location


def test_stdout_is_nquads(cli, loaded: str) -> None:
    result = cli("--store", loaded, "export")
    assert result.code == 0
    ds = rdflib.Dataset()
    ds.parse(data=result.out, format="nquads")
    assert len(result.out.splitlines()) == 11 and "exported 11 triples" in result.err
    trig = cli("--store", loaded, "export", "--format", "trig")
    assert trig.code == 0 and "<https://w3id.org/tidykb/graph/semantic-map> {" in trig.out


@pytest.mark.parametrize("ext", ["ttl", "nt", "rdf", "jsonld", "trig", "nq"])
def test_one_graph_round_trips_through_a_file(cli, loaded: str, tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"kitchen.{ext}"
    result = cli("--store", loaded, "export", "--graph", "file/kitchen", "-o", str(out))
    assert result.code == 0, result.err
    assert not list(tmp_path.glob(".*.partial"))
    with open_store(loaded) as s:
        original = s.dump(RdfFormat.N_TRIPLES, graphs.resolve("file/kitchen"))
    target = tmp_path / "again"
    assert cli("--store", str(target), "load", "--no-validate", str(out), "-g", "file/kitchen").code == 0
    with open_store(target) as s:
        again = s.dump(RdfFormat.N_TRIPLES, graphs.resolve("file/kitchen"))
        assert s.graphs() == [graphs.resolve("file/kitchen")]
    assert isomorphic(rdflib.Graph().parse(data=original, format="nt"), rdflib.Graph().parse(data=again, format="nt"))


def test_everything_round_trips(cli, loaded: str, tmp_path: Path) -> None:
    for ext in ("trig", "nq", "jsonld"):
        out = tmp_path / f"all.{ext}"
        assert cli("--store", loaded, "export", "-o", str(out)).code == 0
        target = str(tmp_path / f"copy-{ext}")
        assert cli("--store", target, "load", "--no-validate", str(out)).code == 0
        a = rdflib.Dataset()
        a.parse(data=cli("--store", loaded, "export").out, format="nquads")
        b = rdflib.Dataset()
        b.parse(data=cli("--store", target, "export").out, format="nquads")
        names = sorted(str(g.identifier) for g in a.graphs() if len(g))
        assert names == sorted(str(g.identifier) for g in b.graphs() if len(g))
        for name in names:
            assert isomorphic(a.graph(rdflib.URIRef(name)), b.graph(rdflib.URIRef(name))), (ext, name)


def test_usage_errors(cli, loaded: str, tmp_path: Path) -> None:
    single = cli("--store", loaded, "export", "-o", str(tmp_path / "all.ttl"))
    assert single.code == 2 and "--graph" in single.err and not (tmp_path / "all.ttl").exists()
    absent = cli("--store", loaded, "export", "-g", "placement")
    assert absent.code == 2 and "placement is empty or absent" in absent.err and "semantic-map" in absent.err
    no_dir = cli("--store", loaded, "export", "-o", str(tmp_path / "nowhere" / "x.nq"))
    assert no_dir.code == 2 and "does not exist" in no_dir.err
    odd = cli("--store", loaded, "export", "-o", str(tmp_path / "x.txt"))
    assert odd.code == 2 and "--format" in odd.err
