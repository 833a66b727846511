# Set-up and test entry points (see README.md).
VENV ?= .venv
PY := $(VENV)/bin/python
#: The extras `make test` adds to the venv of `make run`: torch (training and its tests), the test
#: tools, Ray, onnx (pcdp-export-onnx).
TEST_EXTRAS := train test ray export

.PHONY: run test build venv test-venv lint

## Build what the main job uses and run it: the release `pcdp` binary and the venv (the pcdp wheel
## and its runtime dependencies, no torch: the Rust runtime runs the shipped models); the
## experiment in miniature (5 generated 140 m maps, 4 agents, classical and learned rows, a short
## table), then one PCDP episode drawn as pcdp_run.gif.
run: build venv
	$(VENV)/bin/pcdp-eval --generate 5 --size-m 140 --agents 4 --seed 0 --quiet \
		--methods nearest,tare,dare-rerank,pcdp-rerank,pcdpteam2-teamtour-tare --out pcdp_run
	$(VENV)/bin/pcdp-explore --generate 0 --size-m 140 --agents 4 --gif pcdp_run.gif

build:
	cargo build --release --bin pcdp

## The venv of `make run`: the pcdp wheel (built by maturin) and its dependencies, no extras.
venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml Cargo.lock $(shell find crates python -name '*.rs' -o -name '*.py' -o -name Cargo.toml 2>/dev/null)
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q .
	touch $@

## What `make test` and `make lint` add to it: the requirements of the extras $(TEST_EXTRAS)
## (read from pyproject.toml, so the wheel is not built again) and maturin (`maturin develop`).
test-venv: $(VENV)/.test-installed

$(VENV)/.test-installed: pyproject.toml | $(VENV)/.installed
	$(PY) -c 'import sys, tomllib; extras = tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]; print("\n".join(r for e in sys.argv[1:] for r in extras[e]))' $(TEST_EXTRAS) > $(VENV)/test-requirements.txt
	$(PY) -m pip install -q "maturin>=1.16,<2" -r $(VENV)/test-requirements.txt
	touch $@

## The whole test suite: Rust and Python.
test: venv test-venv
	cargo test --workspace
	RUSTFLAGS="" CARGO_TARGET_DIR=target/x86-64 cargo test -q -p pcdp-policy --lib
	$(PY) -m pytest -q

## Lints and the structure check (scripts/check_structure.py: no import circle between the files
## of a crate or of python/pcdp, no .rs or .py file over 500 lines, the short-function lints on).
lint: venv test-venv
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(PY) -m ruff check python tests benches examples fuzz experiments scripts
	$(PY) -m ruff format --check python tests benches examples fuzz experiments scripts
	$(PY) -m mypy -p pcdp
	$(PY) scripts/check_structure.py

## The docs site (mkdocs.yml, docs/): installs mkdocs-material and mkdocstrings into .docs-venv
## on first use, then builds site/ with `mkdocs build --strict` (offline: the Python API pages
## are read from the sources by griffe, nothing is imported). The Rust API: cargo doc.
.PHONY: docs
docs:
	test -x .docs-venv/bin/mkdocs || { python3 -m venv .docs-venv && .docs-venv/bin/python -m pip install -q "mkdocs-material>=9.8,<10" "mkdocstrings-python>=2.0,<3"; }
	NO_MKDOCS_2_WARNING=1 .docs-venv/bin/mkdocs build --strict
