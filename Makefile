# ACSR reproduction study. Every target works from a fresh clone: the project's
# environment (.venv) is built from environment.lock on first use and rebuilt
# whenever the lock or pyproject.toml changes.

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# uv (pinned and hashed in the lock) installs the environment; INSTALLER=pip is the fallback: pip alone, slower.
INSTALLER ?= uv

# Jupyter looks in the environment before the user's folders, so notebooks run
# on this environment's kernel and nothing installed elsewhere is picked up.
export JUPYTER_PREFER_ENV_PATH := 1
export JUPYTER_PLATFORM_DIRS := 1
export PYDEVD_DISABLE_FILE_VALIDATION := 1
# One BLAS thread: the matrices are small (threads only add contention on 2 cores)
# and single-threaded reductions make the results bit-for-bit repeatable.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
# Python writes each module's bytecode when it first imports it, as it does by default, even
# where PYTHONDONTWRITEBYTECODE is set: otherwise every process (Sphinx, each kernel, each
# test) would compile every module it imports anew. The set-up compiles nothing; the first
# build compiles the 2,600 modules it imports, and the 5,400 files of the environment no process
# here imports never are.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: all env book book-clean notebooks test test-fast lint lab lock bench bench-build clean check-browser check-determinism calibrate

all: test book

env: $(STAMP)

# uv's own lines of the lock (the pin and its hashes), for pip to bootstrap it from.
UV_LINES = awk '/^uv==/ {p = 1} p {print} p && !/\\$$/ {exit}' environment.lock

# With uv: pip installs uv from its hashed lines, then uv installs the whole lock,
# every file checked against its hash. uv reads no pip configuration: it uses its
# default index (PyPI) and its own cache. The pip is the machine's (22.3 or newer:
# `pip --python` installs into the environment), so that the environment needs none
# of its own (its creation and compiling took 5 s); where the machine's Python has no
# such pip, the environment gets its own. Nothing is compiled (see PYTHONDONTWRITEBYTECODE).
$(STAMP): environment.lock pyproject.toml
	rm -rf $(VENV)
ifeq ($(INSTALLER),uv)
	if $(PYTHON) -c 'import sys, pip; sys.exit(tuple(map(int, pip.__version__.split(".")[:2])) < (22, 3))' 2>/dev/null; then \
	    $(PYTHON) -m venv --without-pip $(VENV) && PIP="$(PYTHON) -m pip --python $(BIN)/python"; \
	else \
	    $(PYTHON) -m venv $(VENV) && PIP="$(BIN)/python -m pip"; \
	fi && \
	$(UV_LINES) > $(VENV)/uv-requirements.txt && \
	$$PIP install --quiet --require-hashes --no-deps -r $(VENV)/uv-requirements.txt
	$(BIN)/uv pip sync --quiet --python $(BIN)/python --require-hashes environment.lock
	$(BIN)/uv pip install --quiet --python $(BIN)/python --no-deps --no-build-isolation --editable .
	$(BIN)/uv pip check --quiet --python $(BIN)/python
else
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r environment.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation --editable .
	$(BIN)/python -m pip check
endif
	touch $@

# The strict build: `jupyter-book build book --all -W -n --keep-going`, with the
# pages executed BOOK_JOBS at a time and Sphinx reading in BOOK_JOBS processes.
# Incremental: a page runs only when one of its inputs changed (tools/book_cache.py),
# and nothing runs when nothing changed. book-clean: the full build from nothing (the page
# cache in book/_build and the study's shared artefacts in .cache/study deleted first).
BOOK_JOBS ?= 2
export BOOK_JOBS

book: $(STAMP)
	$(BIN)/python tools/build_book.py build book --all -W -n --keep-going
	$(BIN)/python tools/check_offline.py book/_build/html

book-clean: $(STAMP)
	rm -rf book/_build .cache/study
	$(MAKE) book

notebooks: $(STAMP)
	$(BIN)/python tools/run_notebooks.py

# One chapter headless with other parameters, into results/runs/<name>/ (never over the book's results):
#   make chapter NB=05_controller ARGS="sensor_set=II order=20"
.PHONY: chapter
chapter: $(STAMP)
	$(BIN)/python tools/run_chapter.py $(NB) $(ARGS)

# Everything; the notebook tests take each page's executed notebook from the book's cache
# when its inputs match (after make book: no notebook runs again) and run it otherwise.
test: lint
	$(BIN)/python -m pytest

# The unit and property tests only: no notebook, no book build.
test-fast: lint
	$(BIN)/python -m pytest -m "not slow"

# ruff (pyproject.toml: line length, import order, no lambda assignment) on the package, tests, tools and notebooks
lint: $(STAMP)
	$(BIN)/ruff check .

# The built book in headless Chromium (Debian's chromium; apt-get install chromium):
# every page, no failed request, no console error, equations typeset, images loaded.
check-browser: $(STAMP)
	$(BIN)/python tools/check_browser.py book/_build/html

# Two clean builds in temporary folders, and a cached build of the first, give identical results/ and figures.
check-determinism: $(STAMP)
	$(BIN)/python tools/check_determinism.py

# Offline: fit the fuselage frame to the paper's open-loop data (Tables 1-3, the baseline levels and rankings,
# the Effective-Independence facts) and rewrite data/fuselage_frame.json; the book shows the committed fit and
# never reruns it. Seeded and stopped after fixed iteration counts, so it reproduces; at most 10 minutes on 2 cores.
calibrate: $(STAMP)
	nice -n 10 $(BIN)/python tools/calibrate.py

lab: $(STAMP)
	$(BIN)/jupyter-lab notebooks

# Resolve requirements.in into the hashed lock with the lock's own uv, in a throw-away
# environment, from uv's default index. uv keeps every pin the lock already has
# (add --upgrade-package NAME to move one).
lock:
	rm -rf .lockenv
	$(PYTHON) -m venv .lockenv
	$(UV_LINES) > .lockenv/uv-requirements.txt
	.lockenv/bin/python -m pip install --quiet --require-hashes --no-deps -r .lockenv/uv-requirements.txt
	.lockenv/bin/uv pip compile --quiet --python-version 3.11 --generate-hashes --custom-compile-command "make lock" \
	    requirements.in -o environment.lock
	rm -rf .lockenv

bench: $(STAMP)
	$(BIN)/python -m benchmarks

# Set-up, book and tests, timed side by side with main before this work (a temporary
# worktree of BASE), in one run: results/bench_build_speed.csv. Half an hour or more.
BASE ?= $(shell git merge-base HEAD main)
bench-build: $(STAMP)
	$(BIN)/python -m benchmarks.build_speed --base $(BASE)

clean:
	rm -rf $(VENV) .lockenv book/_build results .pytest_cache .hypothesis .jupyter_cache .cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
