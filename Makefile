# Two commands for a fresh machine: `make test` and `make race`; both set up on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.setup-stamp
SETUP_INPUTS := scripts/setup.sh requirements.txt requirements-lock.txt setup.py setup.cfg package.xml hybrid_planner_ros/nodes/__init__.py \
	msg_defs/package.xml msg_defs/CMakeLists.txt $(wildcard msg_defs/msg/*.msg) \
	$(wildcard msg_defs/compat/*/package.xml msg_defs/compat/*/CMakeLists.txt msg_defs/compat/*/msg/*.msg)
LINT_PATHS := hybrid_planner_ros test scripts launch setup.py

.PHONY: setup lint test race bench clean

$(STAMP): $(SETUP_INPUTS)
	VENV=$(VENV) bash scripts/setup.sh
	touch $@

setup: $(STAMP)

# ruff.toml: pyflakes, syntax errors, lines over 150, deprecated escapes, and the format check (`ruff format` writes
# it); then mypy, the static type check of the package (settings and the files it checks: setup.cfg [mypy]).
# `make test` runs all three first and fails on any.
lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)
	$(VENV)/bin/mypy

test: $(STAMP) lint
	$(PY) -m pytest -q -p no:cacheprovider --durations=15 test

race: $(STAMP)
	$(VENV)/bin/hybrid-race $(RACE_ARGS)

bench: $(STAMP)
	$(VENV)/bin/hybrid-bench track

clean:
	rm -rf build install log
