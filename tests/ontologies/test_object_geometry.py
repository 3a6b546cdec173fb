"""The typical geometry block of tidy.ttl: generated from the sim's kinds, complete, up to date."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

from kb.bootstrap import ensure_ontology
from kb.queries import select
from kb.store import open_store

ROOT = Path(__file__).resolve().parents[2]


def test_generated_block_is_up_to_date() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_object_geometry.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_every_kind_of_the_home_has_a_shape_and_size() -> None:
    store = open_store("memory:")
    ensure_ontology(store)
    rows = select(store, "class_geometry").python_rows()
    kinds = yaml.safe_load((ROOT / "sim" / "scenes" / "object_kinds.yaml").read_text())["kinds"]
    assert len(rows) == len(kinds) == 29
    for r in rows:
        assert r["shape"] in ("box", "cylinder", "sphere")
        assert r["sx"] >= r["sy"] > 0 and r["sz"] > 0
    cup = next(r for r in rows if r["class"].endswith("#Cup"))
    assert (cup["shape"], cup["sx"], cup["sz"]) == ("cylinder", 0.08, 0.1)
