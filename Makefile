# flexarm: `make run` starts the dashboard, `make test` runs every test. Both set up what they
# need on a fresh machine (a virtual environment in .venv, the frontend's npm packages).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
FRONTEND_STAMP := app/static/index.html
FRONTEND_SRC := $(shell find frontend -path frontend/node_modules -prune -o -type f -print 2>/dev/null)

.PHONY: run test lint unit-frontend bench install frontend clean

run: install frontend
	$(BIN)/flexarm serve

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[dev]'
	touch $@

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
	$(BIN)/python benchmarks/bench_export.py
	$(BIN)/python benchmarks/bench_map.py
	$(BIN)/python benchmarks/bench_dashboard.py
	$(BIN)/python benchmarks/load_class.py

clean:
	rm -rf $(VENV) frontend/node_modules app/static
