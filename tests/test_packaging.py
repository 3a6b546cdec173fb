"""The wheel ships ontologies/ and queries/, and the installed package works from another directory,
finding its data through importlib.resources rather than the repository."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("kb", "reasoner", "sim", "tidykb", "ontologies", "queries")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # Build from a copy, so that build/ and *.egg-info never appear in (or race on) the working tree.
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE", "setup.cfg", "MANIFEST.in"):
        if (ROOT / name).exists():
            shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for package in PACKAGES:
        if (ROOT / package).is_dir():
            shutil.copytree(ROOT / package, src / package, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                            "--no-index", "-q", "-w", str(out), str(src)],
                           capture_output=True, text=True, timeout=180)
    assert build.returncode == 0, build.stdout + build.stderr
    (found,) = out.glob("tidykb-*.whl")
    return found


def test_wheel_holds_the_data_files(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = [f"{d}/{p.name}" for d in ("ontologies", "queries") for p in sorted((ROOT / d).iterdir())
                if p.suffix in (".ttl", ".rq")]
    assert [n for n in expected if n.startswith("queries/")], "no queries/*.rq in the repository?"
    missing = [n for n in expected if n not in names]
    assert not missing, f"not in the wheel: {missing}"
    assert "kb/py.typed" in names and "tidykb/py.typed" in names
    entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    assert "tidykb = tidykb.cli:main" in zipfile.ZipFile(wheel).read(entry_points).decode()


def test_installed_wheel_works_from_another_directory(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    install = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                              "--target", str(target), str(wheel)], capture_output=True, text=True, timeout=120)
    assert install.returncode == 0, install.stdout + install.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    # The wheel's packages first; third-party dependencies come from the venv's site-packages.
    env = {k: v for k, v in os.environ.items() if k not in ("TIDYKB_STORE", "PYTHONPATH")}
    env["PYTHONPATH"] = str(target)

    def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, *args], cwd=elsewhere, env=env, input=stdin,
                              capture_output=True, text=True, timeout=60)

    where = run("-c", "import kb, tidykb, queries; from importlib import resources; "
                      "print(kb.__file__); print(resources.files('queries').joinpath('graphs.rq'))")
    assert where.returncode == 0, where.stderr
    for line in where.stdout.splitlines():
        assert line.startswith(str(target)), f"{line} does not come from the installed wheel"

    store = str(elsewhere / "store")
    data = elsewhere / "kitchen.ttl"
    data.write_text('@prefix tidy: <https://w3id.org/tidykb/ontology#> .\n'
                    '<https://w3id.org/tidykb/id/cup1> a tidy:Cup ; tidy:label "cup" .\n')
    cli = ("-m", "tidykb.cli", "--store", store)
    load = run(*cli, "load", "kitchen.ttl", "-g", "semantic-map")
    assert load.returncode == 0, load.stderr
    info = run(*cli, "info")
    assert info.returncode == 0 and "semantic-map" in info.stdout, info.stderr
    query = run(*cli, "query", "instances", "-p", "cls=tidy:Cup", "-f", "csv")
    assert query.returncode == 0 and "https://w3id.org/tidykb/id/cup1" in query.stdout, query.stderr
    export = run(*cli, "export", "-g", "semantic-map", "-o", "out.ttl")
    assert export.returncode == 0, export.stderr
    assert "tidy:Cup" in (elsewhere / "out.ttl").read_text()
