# Set-up and test entry points (see README.md).
VENV ?= .venv
PY := $(VENV)/bin/python

.PHONY: run test build venv lint

## Build everything (Rust binary, Python package) and run the main job: the experiment in
## miniature (5 generated 140 m maps, 4 agents, classical and learned rows, a short table), then one
## PCDP episode drawn as pcdp_run.gif.
run: build venv
	$(VENV)/bin/pcdp-eval --generate 5 --size-m 140 --agents 4 --seed 0 --quiet --brief \
		--methods nearest,tare,dare-rerank,pcdp-rerank,pcdpteam2-teamtour-tare --out pcdp_run
	$(VENV)/bin/pcdp-explore --generate 0 --size-m 140 --agents 4 --gif pcdp_run.gif > pcdp_run/explore.json
	@echo "one pcdp-gain episode on map 0 drawn to pcdp_run.gif; the folder pcdp_run/ holds the table and results"

build:
	cargo build --release --bin pcdp

## The project's virtual environment: torch, the test tools and the pcdp wheel (built by maturin).
venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml Cargo.lock $(shell find crates python -name '*.rs' -o -name '*.py' -o -name Cargo.toml 2>/dev/null)
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "maturin>=1.16,<2"
	$(PY) -m pip install -q ".[train,test,ray]"
	touch $@

## The whole test suite: Rust and Python.
test: venv
	cargo test --workspace
	$(PY) -m pytest -q

lint: venv
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(PY) -m ruff check python tests benches examples fuzz
	$(PY) -m ruff format --check python tests benches examples fuzz

## The docs site (mkdocs.yml, docs/): installs mkdocs-material and mkdocstrings into .docs-venv
## on first use, then builds site/ with `mkdocs build --strict` (offline: the Python API pages
## are read from the sources by griffe, nothing is imported). The Rust API: cargo doc.
.PHONY: docs
docs:
	test -x .docs-venv/bin/mkdocs || { python3 -m venv .docs-venv && .docs-venv/bin/python -m pip install -q "mkdocs-material>=9.8,<10" "mkdocstrings-python>=2.0,<3"; }
	NO_MKDOCS_2_WARNING=1 .docs-venv/bin/mkdocs build --strict
