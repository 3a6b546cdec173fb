#!/usr/bin/env bash
# Set up a fresh machine for tidykb: Debian packages it needs (a Java runtime for the HermiT OWL
# reasoner, Graphviz for state-machine drawings, Mesa EGL for MuJoCo's headless rendering, Virtuoso for the
# server benchmark; TIDYKB_NO_VIRTUOSO=1 leaves it out), then a
# virtual environment in .venv with tidykb and its test tools. Safe to rerun: it installs only what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

need=()
command -v java >/dev/null 2>&1 || need+=(default-jre-headless)
command -v dot >/dev/null 2>&1 || need+=(graphviz)
# WordNet's noun hierarchy: lexical knowledge for resolving free-text object names.
[ -f /usr/share/wordnet/data.noun ] || need+=(wordnet-base)
# Virtuoso: the second SPARQL server of benchmarks/server.py (`make bench`) and of tests/kb/test_virtuoso*.py
# (which skip without it). Its package also enables a system service on ports 1111/8890; the benchmark and
# the tests start their own instance on free ports, with the package's own virtuoso.ini
# (/usr/share/virtuoso-opensource-7/virtuoso.ini) and only its ports and files moved, so that they meet
# what a user gets (ResultSetMaxRows 10000, MaxMemPoolSize, the SPARQL compiler's limits).
[ "${TIDYKB_NO_VIRTUOSO:-}" = 1 ] || command -v virtuoso-t >/dev/null 2>&1 || need+=(virtuoso-opensource)
ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || need+=(libegl1)
ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa' || need+=(libegl-mesa0 libgl1-mesa-dri)
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${need[*]}" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >&2
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV" >&2
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip >&2
# torch is pinned in pyproject.toml to the CPU build (a bare requirement pulls a multi-GB CUDA build).
"$VENV/bin/python" -m pip install -q -e ".[test]" >&2
echo "setup: ready ($VENV)" >&2
