# Quick start: `make validate` (the validation suite) and `make test` (the tests).
# Both create or refresh .venv from the project's files on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SOURCES := pyproject.toml $(wildcard setup.py) $(wildcard native/*.c native/*.h)

.PHONY: validate test test-slow bench install clean

$(STAMP): $(SOURCES)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

validate: $(STAMP)
	$(VENV)/bin/sloshval validate

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

bench: $(STAMP)
	$(VENV)/bin/sloshval bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
