# Quick start: `make install` (creates .venv), then `make validate` (the validation suite) and `make test`.
# Every target creates or refreshes .venv from the project's files on first use.
# `make sloshval ARGS='run models/scenarios/road-tanker.toml'` runs the command without activating .venv.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SOURCES := pyproject.toml $(wildcard setup.py) $(wildcard native/*.c native/*.h)

.PHONY: validate validate-all test test-slow bench lint install clean docs-numbers docs-liquid wheel-check sloshval

# Clawpack (the liquid engine) is built from source: its Fortran kernels need gfortran. As root (a fresh CI
# machine) the install adds Debian's package; otherwise it stops and says what to install.
FORTRAN_SUDO := $(shell [ "$$(id -u)" = 0 ] && echo yes)
# pip prints each package as it goes: the first install downloads about 100 packages (1.9 GB in .venv)
$(STAMP): $(SOURCES)
	@echo "installing sloshval and its dependencies into $(VENV) (first time: 2 to 5 minutes, 1.9 GB; later: seconds)"
	@command -v gfortran >/dev/null 2>&1 || { \
	  if [ -n "$(FORTRAN_SUDO)" ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "sloshval install: adding Debian's gfortran (Clawpack's Fortran kernels need it)"; \
	    apt-get update -qq && apt-get install -y -qq gfortran >/dev/null; \
	  else \
	    echo "sloshval install: gfortran is missing: install a Fortran compiler (Debian/Ubuntu: apt-get install gfortran), then run make again" >&2; \
	    exit 1; \
	  fi; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

# the command line through .venv: make sloshval ARGS='validate --quick'
ARGS ?= --help
sloshval: $(STAMP)
	$(VENV)/bin/sloshval $(ARGS)

validate: $(STAMP)
	$(VENV)/bin/sloshval validate

# every case, the extended ones too (identification over noise seeds, the hysteresis sweep: an hour or more)
validate-all: $(STAMP)
	$(VENV)/bin/sloshval validate --extended

# one pytest worker per CPU (pytest-xdist): every test is independent of the others' order and process
test: $(STAMP)
	$(PY) -m pytest -q -m "not slow" -n auto

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

# ruff, and the layer contracts of docs/design.md (import-linter, [tool.importlinter] in pyproject.toml): the
# linter reads sloshval/, where sloshval/viz is a link to viz/, so a bare `lint-imports` checks viz too
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache

# the package as a user installs it: a wheel built from the project's files, installed in a fresh venv
# (the dependencies lent by .venv), runs `sloshval validate --quick` outside the repository (tests/test_wheel.py)
wheel-check: $(STAMP)
	$(PY) -m pytest -q -m slow -p no:xdist tests/test_wheel.py

bench: $(STAMP)
	$(VENV)/bin/sloshval bench

# the README's timings: its shell commands run as written, with the machine, the load and the date
docs-numbers: $(STAMP)
	$(PY) -m sloshval.bench.readme

# the pictures of docs/liquid.md, from real runs of the liquid engine
docs-liquid: $(STAMP)
	$(PY) -m sloshval.viz.liquid_figures docs

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache

# The web viewer in a real browser: serves a validation recording with `sloshval view --web`,
# renders it in headless Chromium (Debian's package, installed here if missing), checks the
# screenshot is not blank. Needs apt (root or sudo); not part of `make test`.
.PHONY: browser-check
BROWSER_SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
browser-check: $(STAMP)
	command -v chromium >/dev/null 2>&1 || { $(BROWSER_SUDO) apt-get update && $(BROWSER_SUDO) apt-get install -y chromium; }
	$(PY) tests/browser/check_web_viewer.py --out build/browser-check

# The rig in MuJoCo's own viewer under a virtual X server, wall force active; a frame is saved.
viewer-check: $(STAMP)
	command -v Xvfb >/dev/null || (apt-get update -qq && apt-get install -y -qq xvfb)
	mkdir -p out
	xvfb-run -a -s "-screen 0 1280x800x24" env MUJOCO_GL=glfw $(PY) -m sloshval.engines.mujoco.viewer --check out/viewer-check.png
