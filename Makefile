# `make demo` and `make test` set up a fresh machine themselves (see scripts/setup.sh).
VENV ?= .venv
export MUJOCO_GL ?= egl

.PHONY: setup test demo bench clean
setup: $(VENV)/.tidykb-installed

$(VENV)/.tidykb-installed: pyproject.toml scripts/setup.sh
	VENV=$(VENV) bash scripts/setup.sh
	touch $@

test: setup
	$(VENV)/bin/python -m pytest -q $(PYTEST_ARGS)

demo: setup
	$(VENV)/bin/tidykb --store out/store demo -o out/demo

bench: setup
	$(VENV)/bin/python benchmarks/run.py

clean:
	rm -rf out build dist *.egg-info
