# flexarm: `make run` starts the dashboard, `make test` runs every test. Both set up what they
# need on a fresh machine (a virtual environment in .venv from the hash-locked requirements, the
# frontend's npm packages). `make lock` re-resolves the Python lock files after a dependency
# change in pyproject.toml (needs only PyPI).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements.lock
DEV_LOCK := requirements-dev.lock
FRONTEND_STAMP := app/static/index.html
FRONTEND_SRC := $(shell find frontend -path frontend/node_modules -prune -o -type f -print 2>/dev/null)

# A .venv made by another Python (an upgrade, another machine, PYTHON=...) fails in confusing
# ways: compare its interpreter's version with $(PYTHON)'s and rebuild it when they differ.
PY_VERSION := $(shell $(PYTHON) -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null)
VENV_VERSION := $(shell $(BIN)/python -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null)
ifneq ($(VENV_VERSION),$(PY_VERSION))
STALE_VENV := stale-venv
endif

.PHONY: run test lint unit-frontend bench install frontend lock clean stale-venv

run: install frontend
	$(BIN)/flexarm serve

install: $(STAMP)

stale-venv:

$(STAMP): pyproject.toml $(DEV_LOCK) $(STALE_VENV)
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null || { \
	  echo "flexarm needs Python >= 3.11; '$(PYTHON)' is $(or $(PY_VERSION),missing): run make PYTHON=python3.11 (or newer)" >&2; exit 1; }
	@if [ -d $(VENV) ] && [ "$(VENV_VERSION)" != "$(PY_VERSION)" ]; then \
	  echo "$(VENV) was made by Python $(or $(VENV_VERSION),that is gone); $(PYTHON) is $(PY_VERSION): rebuilding $(VENV)"; \
	  rm -rf $(VENV); fi
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --require-hashes -r $(DEV_LOCK)
	$(BIN)/pip install --no-deps -e .
	touch $@

# The locks: every package pinned with its hashes, for Python 3.11+ on any platform. The runtime
# lock first; the dev lock keeps the runtime pins (-c) and adds the tools. Existing pins are kept
# unless a change in pyproject.toml needs another version (uv's default; UPGRADE=1 re-resolves all).
lock: $(BIN)/uv
	$(BIN)/uv pip compile pyproject.toml --universal --python-version 3.11 --generate-hashes \
	  --custom-compile-command 'make lock' $(if $(UPGRADE),--upgrade) --quiet -o $(LOCK)
	$(BIN)/uv pip compile pyproject.toml --extra dev -c $(LOCK) --universal --python-version 3.11 \
	  --generate-hashes --custom-compile-command 'make lock' $(if $(UPGRADE),--upgrade) --quiet -o $(DEV_LOCK)

$(BIN)/uv:
	$(MAKE) install

frontend: $(FRONTEND_STAMP)

frontend/node_modules/.package-lock.json: frontend/package.json frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund

$(FRONTEND_STAMP): frontend/node_modules/.package-lock.json $(FRONTEND_SRC)
	cd frontend && npm run build

lint: install frontend
	$(BIN)/ruff check flexarm_core app tests benchmarks
	$(BIN)/mypy
	$(BIN)/hadolint Dockerfile
	cd frontend && npm run -s lint && npm run -s typecheck

unit-frontend: frontend
	cd frontend && npm test

test: install frontend lint unit-frontend
	$(BIN)/python -m pytest -q

bench: install frontend
	$(BIN)/python benchmarks/bench_core.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_viewer.py
	$(BIN)/python benchmarks/bench_export.py
	$(BIN)/python benchmarks/bench_map.py
	$(BIN)/python benchmarks/bench_modes.py
	$(BIN)/python benchmarks/bench_dashboard.py
	$(BIN)/python benchmarks/load_class.py

clean:
	rm -rf $(VENV) frontend/node_modules app/static
