"""``tidykb info`` and the command line as a whole: entry points, exit codes, global options."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from kb.store import open_store


def test_info_lists_graphs_with_counts(cli, files: Path, store_location: str) -> None:
    assert cli("--store", store_location, "load", "--no-validate", str(files / "home.trig"), str(files / "kitchen.ttl")).code == 0
    result = cli("--store", store_location, "info")
    assert result.code == 0
    lines = result.out.splitlines()
    assert lines[0].split(None, 1) == ["store", store_location if "://" in store_location
                                       else os.path.abspath(store_location)]
    assert lines[1].startswith("backend")
    assert "embedded Oxigraph" in lines[1] or "SPARQL" in lines[1]
    table = {line.split()[0]: int(line.split()[1]) for line in lines[3:]}
    assert table == {"episodic/log1": 1, "file/kitchen": 8, "semantic-map": 2, "total": 11}
    doc = json.loads(cli("--store", store_location, "info", "--json").out)
    assert doc["total"] == 11 and doc["backend"] in ("oxigraph", "sparql-endpoint")
    assert {"name": "semantic-map", "iri": "https://w3id.org/tidykb/graph/semantic-map", "triples": 2} in doc["graphs"]


def test_info_on_an_empty_memory_store(cli) -> None:
    result = cli("--store", "memory:", "info")
    assert result.code == 0 and "in-memory" in result.out
    assert result.out.splitlines()[-1].split() == ["total", "0"]


def test_no_verb_and_bad_options(cli) -> None:
    assert cli().code == 2
    assert cli("frobnicate").code == 2
    assert cli("--store", "gopher://x", "info").code == 2


def test_unreachable_endpoint_exits_1(cli) -> None:
    result = cli("--store", "http://127.0.0.1:9", "info")
    assert result.code == 1 and result.err.startswith("tidykb: error: cannot reach")


def test_locked_store_exits_1(cli, tmp_path: Path) -> None:
    with open_store(tmp_path / "s"):
        result = cli("--store", str(tmp_path / "s"), "info")
    assert result.code == 1 and "cannot open store" in result.err


def test_console_script_and_module(files: Path, tmp_path: Path) -> None:
    """Once through real processes: the installed ``tidykb`` script and ``python -m tidykb.cli``."""
    script = Path(sys.executable).with_name("tidykb")
    env = {**os.environ, "TIDYKB_STORE": str(tmp_path / "store")}
    load = subprocess.run([str(script), "load", "--no-validate", "--no-validate", str(files / "kitchen.ttl")], env=env, capture_output=True,
                          text=True, timeout=60)
    assert load.returncode == 0, load.stderr
    bad = subprocess.run([str(script), "load", "--no-validate", "--no-validate", str(files / "bad.ttl")], env=env, capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 1 and bad.stderr.startswith(f"tidykb: error: {files / 'bad.ttl'}:5:")
    info = subprocess.run([sys.executable, "-m", "tidykb.cli", "info"], env=env, capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert info.returncode == 0 and "file/kitchen" in info.stdout
    head = subprocess.run(f"{sys.executable} -m tidykb export | head -1", shell=True, env=env,
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert head.returncode == 0 and head.stdout.count("\n") == 1 and "Traceback" not in head.stderr
