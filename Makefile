# The two README commands: `make run` and `make test`. Both set up the same way.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
WEB    := clients/web/node_modules/.package-lock.json

.PHONY: setup run test lint pytest bench clean

setup: $(STAMP) $(WEB)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(WEB): clients/web/package.json clients/web/package-lock.json
	cd clients/web && npm ci --no-audit --no-fund --loglevel=error

run: setup
	$(VENV)/bin/sparring serve

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

# Two processes per machine core count (pytest-xdist), whole files to one worker so module
# fixtures are built once; the browser tests after, in a process of their own (Playwright's
# sync API leaves an asyncio loop running in the thread that used it).
pytest: setup
	$(PY) -m pytest -n auto --dist loadfile --ignore=tests/web
	$(PY) -m pytest tests/web

test: lint pytest

bench: setup
	$(VENV)/bin/sparring bench all

clean:
	rm -rf $(VENV) clients/web/node_modules .pytest_cache .mypy_cache .ruff_cache
