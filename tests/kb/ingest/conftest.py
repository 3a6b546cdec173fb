"""Fixtures for ingest tests: stores with the real ontology loaded, and logs written by the real writer."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from pyoxigraph import RdfFormat

from kb import graphs
from kb.ingest.testing import Patrol, Truth, write_patrol_log
from kb.store import Store, open_store

ROOT = Path(__file__).resolve().parents[3]
OBJECTS = [("bottle", (3.0, 0.5, 0.8)), ("cup", (3.5, -0.5, 0.9)), ("wine glass", (4.0, 0.3, 1.0)),
           ("zebra crossing", (4.2, -0.2, 0.5))]  # not a COCO class: an unknown label


def load_ontology(store: Store) -> None:
    store.load((ROOT / "ontologies" / "tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)


@pytest.fixture
def intact():
    """``intact(log)``: the report and the detection IRIs of a clean ingest of ``log`` into a store of its
    own, what a salvage of a damaged copy is compared with (a salvage is not written over a fuller copy)."""
    from kb.ingest import ingest

    def clean_ingest(log: Path, prefix: str = "https://w3id.org/tidykb/id/detection/"):
        store = open_store("memory:")
        load_ontology(store)
        report = ingest(store, log)
        return report, {q.subject.value for q in store.quads() if q.subject.value.startswith(prefix)}

    return clean_ingest


@pytest.fixture
def kb_store(tmp_path: Path) -> Iterator[Store]:
    """An on-disk store holding the ontology."""
    store = open_store(tmp_path / "store")
    load_ontology(store)
    try:
        yield store
    finally:
        store.close()


@pytest.fixture
def objects() -> list:
    return list(OBJECTS)


@pytest.fixture
def fast_log(tmp_path: Path) -> tuple[Path, Truth]:
    path = tmp_path / "day-01.mcap"
    return path, write_patrol_log(path, OBJECTS, mode="3d")


@pytest.fixture
def render_log(tmp_path: Path) -> tuple[Path, Truth]:
    path = tmp_path / "render-01.mcap"
    return path, write_patrol_log(path, OBJECTS[:3], mode="2d", patrol=Patrol(duration_s=6.0))


@pytest.fixture(scope="session")
def sim_log(tmp_path_factory) -> Path:
    """A short recording of the simulated home (one day, one patrol): the sim's own messages."""
    from sim.record import record_days

    out = tmp_path_factory.mktemp("sim")
    record_days(out, days=1, patrols_per_day=1)
    (log,) = sorted(out.glob("*.mcap"))
    return log


@pytest.fixture(scope="session")
def labels():
    """The detector labels of the packaged ontology."""
    from tidykb.cli.ingest import _packaged_labels

    return _packaged_labels()
