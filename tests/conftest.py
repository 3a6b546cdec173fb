"""Shared fixtures: the ``store`` fixture runs a test on every backend (memory, on-disk Oxigraph and a live
Oxigraph server on loopback), so the same suite proves that they behave identically."""
from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

# The test tree mirrors the package tree (tests/kb, tests/queries, ...). pytest puts tests/ on sys.path, where
# those directories would shadow the real packages as namespace packages (``queries`` holds no .py files,
# so importlib.resources would find no .rq files). The repository root must come first.
ROOT = Path(__file__).resolve().parent.parent
if sys.path[0] != str(ROOT):
    sys.path.insert(0, str(ROOT))
for _name in ("kb", "queries", "ontologies", "reasoner", "sim", "tidykb"):
    _module = sys.modules.get(_name)
    if _module is not None and getattr(_module, "__file__", None) is None:
        del sys.modules[_name]  # a namespace package picked up from tests/ before this ran

from benchmarks.server import free_port, oxigraph_binary, stop, wait_http  # noqa: E402
from kb.store import Store, open_store  # noqa: E402

BACKENDS = ("memory", "disk", "server")


@pytest.fixture(scope="session")
def oxigraph_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The URL of a real ``oxigraph serve`` on a free loopback port, with a fresh location, for the session."""
    binary = oxigraph_binary()
    if binary is None:
        message = "the oxigraph server binary is missing (pip install oxigraph)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{message}: CI must run the remote-endpoint tests", pytrace=False)
        pytest.skip(message)
    log = tmp_path_factory.mktemp("oxigraph-server") / "server.log"
    for _attempt in range(3):  # the free port may be taken between probing and binding
        location = tmp_path_factory.mktemp("oxigraph-data")
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        with open(log, "ab") as log_file:
            proc = subprocess.Popen([binary, "serve", "--location", str(location), "--bind", f"127.0.0.1:{port}"],
                                    stdout=log_file, stderr=subprocess.STDOUT)
        try:
            wait_http(url + "/query?query=ASK%7B%7D", 20, proc)
            break
        except RuntimeError:
            stop(proc)
    else:
        pytest.fail(f"oxigraph serve did not start; see {log}:\n{Path(log).read_text()[-2000:]}", pytrace=False)
    try:
        yield url
    finally:
        stop(proc)


def _location(backend: str, request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if backend == "memory":
        return "memory:"
    if backend == "disk":
        return str(tmp_path / "store")
    return request.getfixturevalue("oxigraph_server")


@pytest.fixture(params=BACKENDS)
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Store]:
    """An empty store on each backend in turn; the shared server is emptied before every test."""
    s = open_store(_location(request.param, request, tmp_path))
    if request.param == "server":
        s.update("DROP ALL")
    try:
        yield s
    finally:
        s.close()


@pytest.fixture(params=("disk", "server"))
def store_location(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A location that persists between openings (for the CLI, which opens the store on every call)."""
    location = _location(request.param, request, tmp_path)
    if request.param == "server":
        with open_store(location) as s:
            s.update("DROP ALL")
    return location
