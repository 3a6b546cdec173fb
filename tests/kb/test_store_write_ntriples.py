"""``Store.write_ntriples``, the bulk write path of ingest, on every backend: new and existing graphs,
replace semantics, the general path for text the fast path cannot take, and all-or-nothing on failure."""
from __future__ import annotations

import pytest
from pyoxigraph import NamedNode

from kb.errors import InputError, StoreError
from kb.store import Store

EX = "http://example.org/"
G1, G2 = NamedNode(EX + "g1"), NamedNode(EX + "g2")


def _nt(*pairs: tuple[str, str]) -> bytes:
    return b"".join(f'<{EX}{s}> <{EX}p> "{o}" .\n'.encode() for s, o in pairs)


def _rows(store: Store, graph: NamedNode) -> set[tuple[str, str]]:
    return {(q.subject.value, q.object.value) for q in store.quads(graph)}


@pytest.mark.parametrize("trusted", [True, False])
def test_new_and_existing_graphs_replace(store: Store, trusted: bool) -> None:
    assert store.write_ntriples({G1: _nt(("a", "1"), ("b", "2"))}, trusted=trusted) == {G1: 2}
    assert _rows(store, G1) == {(EX + "a", "1"), (EX + "b", "2")}
    counts = store.write_ntriples({G1: _nt(("c", "3")), G2: _nt(("d", "4"))}, trusted=trusted)
    assert counts == {G1: 1, G2: 1}
    assert _rows(store, G1) == {(EX + "c", "3")} and _rows(store, G2) == {(EX + "d", "4")}
    store.write_ntriples({G2: _nt(("e", "5"))}, replace=False, trusted=trusted)
    assert _rows(store, G2) == {(EX + "d", "4"), (EX + "e", "5")}
    assert store.count() == 3


def test_blank_nodes_and_comments_take_the_general_path(store: Store) -> None:
    data = f"# a comment\n_:b <{EX}p> \"x\" .\n_:b <{EX}q> <{EX}o> .\n".encode()
    store.write_ntriples({G1: data}, trusted=True)
    store.write_ntriples({G2: data}, trusted=True)
    [a], [b] = {q.subject for q in store.quads(G1)}, {q.subject for q in store.quads(G2)}
    assert a != b  # two writes never merge blank nodes
    assert store.count() == 4


def test_bad_text_writes_nothing(store: Store) -> None:
    store.write_ntriples({G1: _nt(("a", "1"))})
    before = sorted(map(str, store.quads()))
    with pytest.raises((InputError, StoreError, SyntaxError, ValueError)):
        store.write_ntriples({G2: _nt(("b", "2")) + b"<broken .\n", G1: _nt(("z", "9"))})
    assert sorted(map(str, store.quads())) == before


def test_failure_after_loading_new_graphs_drops_them(store: Store, monkeypatch: pytest.MonkeyPatch) -> None:
    store.write_ntriples({G1: _nt(("a", "1"))}, trusted=True)
    before = sorted(map(str, store.quads()))

    def fail(*args, **kwargs):
        raise StoreError("disk full")

    monkeypatch.setattr(store, "_publish_many", fail)
    with pytest.raises(StoreError):
        store.write_ntriples({G2: _nt(("b", "2")), G1: _nt(("z", "9"))}, trusted=True)
    assert sorted(map(str, store.quads())) == before
