"""``tidykb map``: export, load (validated, atomic), regions, locate, facts, doors, set-door."""
from __future__ import annotations

from pathlib import Path

from kb import graphs
from kb.store import open_store
from reasoner.semantic.map import semantic_map_triples

EXAMPLE = Path(__file__).resolve().parents[2] / "ontologies" / "examples" / "apartment.ttl"


def test_export_locate_facts_and_doors(cli, tmp_path: Path) -> None:
    location = str(tmp_path / "store")
    result = cli("--store", location, "map", "export")
    assert result.code == 0 and "semantic-map: replaced with" in result.err

    result = cli("--store", location, "map", "locate", "1.3", "5.5", "0.6")
    assert result.code == 0
    rows = [line.split("\t") for line in result.out.splitlines()]
    assert [r[0] for r in rows] == ["relation", "at", "inside", "inside", "inside"]
    assert [r[1] for r in rows[2:]] == ["tidyid:region/fridge_shelf_1", "tidyid:furniture/fridge", "tidyid:room/home"]
    assert cli("--store", location, "map", "locate", "40", "0", "0").code == 1

    facts = {line.split("\t")[1]: line.split("\t") for line in cli("--store", location, "map", "facts").out.splitlines()}
    assert facts["fridge_shelf_1-1"][3:6] == ["yes", "no", "no"]
    assert facts["dining_table_top-1"][3:6] == ["no", "yes", "no"]
    assert cli("--store", location, "map", "set-door", "fridge_door", "open").code == 0
    facts = {line.split("\t")[1]: line.split("\t") for line in cli("--store", location, "map", "facts").out.splitlines()}
    assert facts["fridge_shelf_1-1"][3:6] == ["yes", "yes", "no"]
    assert "\topen\t" in cli("--store", location, "map", "doors").out
    assert cli("--store", location, "map", "set-door", "oven_door", "open").code == 2

    regions = cli("--store", location, "map", "regions").out.splitlines()
    assert any(line.startswith("tidyid:region/sink_basin\t") for line in regions)
    assert not any(line.startswith("tidyid:spot/") for line in regions)


def test_export_to_a_file_round_trips(cli, tmp_path: Path) -> None:
    target = tmp_path / "home.ttl"
    assert cli("map", "export", "-o", str(target)).code == 0
    assert "furniture:fridge a tidy:Refrigerator" in target.read_text()
    location = str(tmp_path / "store")
    result = cli("--store", location, "map", "load", str(target))
    assert result.code == 0, result.err
    with open_store(location) as store:
        assert set(q.triple for q in store.quads(graphs.SEMANTIC_MAP)) == set(semantic_map_triples())


def test_load_rejects_a_bad_map_and_keeps_the_store(cli, tmp_path: Path) -> None:
    location = str(tmp_path / "store")
    assert cli("--store", location, "map", "load", str(EXAMPLE)).code == 0
    with open_store(location) as store:
        before = set(store.quads())
    bad = tmp_path / "bad.ttl"
    bad.write_text(EXAMPLE.read_text().replace("tidy:isOpen false ;", ""))
    result = cli("--store", location, "map", "load", str(bad))
    assert result.code == 1
    assert result.err.count("\n") == 1 and "SHACL violation" in result.err and "tidy:isOpen" in result.err
    broken = tmp_path / "broken.ttl"
    broken.write_text(EXAMPLE.read_text().replace("tidy:x 0.45 ;", "tidy:x 0.45", 1))
    result = cli("--store", location, "map", "load", str(broken))
    assert result.code == 1 and result.err.startswith(f"tidykb: error: {broken}:") and result.err.count("\n") == 1
    with open_store(location) as store:
        assert set(store.quads()) == before
