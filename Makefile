# tfs-kin: two commands on a fresh machine (Python, pip, make, apt):
#   make demo   -- set up .venv, run the main job on the shipped synthetic default, print where results are
#   make test   -- set up .venv with the test extras and Debian tools, run ruff, the docs build and the tests
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
PIP     = $(PY) -m pip
OUT    ?= results
PYTEST_WORKERS ?= 2

.PHONY: demo test lint docs bench clean system-deps

$(VENV)/.runtime: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.testdeps: pyproject.toml $(VENV)/.runtime
	$(PIP) install --quiet -e ".[test,bench,dist,docs]"
	touch $@

# Debian tools the tests use: check_urdf (liburdfdom-tools) and headless Chromium for the MeshCat page test.
system-deps:
	@if ! command -v check_urdf >/dev/null 2>&1 || ! command -v chromium >/dev/null 2>&1; then \
	  if command -v apt-get >/dev/null 2>&1; then \
	    SUDO=$$( [ "$$(id -u)" = 0 ] && echo "" || echo "sudo" ); \
	    $$SUDO apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends \
	      liburdfdom-tools chromium fonts-dejavu-core >/dev/null; \
	  else echo "apt-get not found: install liburdfdom-tools and chromium by hand"; exit 1; fi; \
	fi

demo: $(VENV)/.runtime
	$(VENV)/bin/tfs-kin demo --out $(OUT)

lint: $(VENV)/.testdeps
	$(VENV)/bin/ruff check .

docs: $(VENV)/.testdeps
	$(VENV)/bin/mkdocs build --strict --quiet --site-dir build/site

test: $(VENV)/.testdeps system-deps lint docs
	$(VENV)/bin/python -m pytest -n $(PYTEST_WORKERS) -q

bench: $(VENV)/.testdeps
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(PY) $$f || exit 1; done

clean:
	rm -rf $(VENV) build site .pytest_cache .ruff_cache .hypothesis $(OUT)
