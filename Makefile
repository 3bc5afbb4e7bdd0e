# The two set-up commands of the README:
#   make paper   install into .venv and reproduce the paper's case (Figs. 4 and 5)
#   make test    install into .venv (with the development tools) and run lint + the whole suite
# and for development: make docs (the documentation site), make dist (sdist and wheel,
# checked in a fresh venv), make test-oldest (the fast tests on the oldest declared versions),
# make test-latest (the suite on the newest releases, unpinned) and make lock (uv.lock anew).
#
# .venv holds exactly the versions of uv.lock (tools/install.py: uv sync --locked, wheels
# only, an extra without a wheel here left out with one line); CI installs the same.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out/paper
UV := .tools/uv/bin/uv
export UV_PYTHON_DOWNLOADS := never

.PHONY: paper test test-fast lint bench install clean explore docs dist test-oldest test-latest lock system-deps mutate

$(VENV)/.installed: pyproject.toml uv.lock
	$(PYTHON) tools/install.py --venv $(VENV) --group dev
	touch $@

$(UV): pyproject.toml
	$(PYTHON) tools/install.py --uv-only > /dev/null

# uv.lock anew: the newest releases within pyproject.toml's ranges (run make test-latest first)
lock: $(UV)
	$(UV) lock --upgrade

install: $(VENV)/.installed

paper: $(VENV)/.installed
	mkdir -p $(dir $(OUT))
	$(VENV)/bin/spatial-pendulum paper --out $(OUT) --force

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check src tests benchmarks docs
	$(VENV)/bin/mypy

# Debian packages the tests drive: chromium (the browser tests, through Playwright;
# never `playwright install`) and pdflatex (the printed LaTeX is compiled). Installed
# with apt-get when missing and this is root (CI is); otherwise a hint, and those
# tests skip outside CI (in CI, CI set, they fail instead).
system-deps:
	@if [ ! -x /usr/bin/chromium ] || ! command -v pdflatex > /dev/null; then \
	    if [ "$$(id -u)" = 0 ] && command -v apt-get > /dev/null; then \
	        DEBIAN_FRONTEND=noninteractive apt-get update -q && \
	        DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium fonts-dejavu-core texlive-latex-base; \
	    else \
	        echo "make test: install chromium and texlive-latex-base (apt-get) for the browser and LaTeX tests"; \
	    fi; \
	fi

# lint, the whole suite (slow tests included), the documentation site, the sdist and
# wheel (the wheel tested in a fresh venv), the fast tests on the oldest versions
test: system-deps lint
	$(PY) -m pytest -q --durations=15
	$(MAKE) docs
	$(MAKE) dist
	$(MAKE) test-oldest

test-fast: $(VENV)/.installed
	$(PY) -m pytest -m "not slow" -q -x

# the browser app on http://127.0.0.1:8765/ (Ctrl-C stops it)
explore: $(VENV)/.installed
	$(VENV)/bin/spatial-pendulum explore --open

# the documentation site into docs/_build/html, the gallery run; warnings are errors
docs: $(VENV)/.installed
	$(PY) docs/make_images.py
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: open docs/_build/html/index.html"

# sdist and wheel into dist/, the wheel installed in a fresh venv and smoke-tested
dist: $(VENV)/.installed
	rm -rf dist
	$(PY) -m build --outdir dist .
	PYTHON=$(PYTHON) bash .ci/check-dist dist

# the fast tests in a separate venv on the oldest versions that pyproject.toml declares
test-oldest:
	PYTHON=$(PYTHON) bash .ci/test-oldest

# the fast tests on the newest releases (what `make lock` would lock next), in a copy of
# the checkout with its own venv; prints each version that differs from uv.lock first.
# Arguments for pytest: make test-latest ARGS='-m "" tests/test_exact.py'
test-latest: $(UV)
	PYTHON=$(PYTHON) UV=$(abspath $(UV)) bash .ci/test-latest $(ARGS)

# hand-written mutants against the fast tests (tools/mutate.py; docs/testing.md): a table of
# killed / survived / stale, out/mutation.md; exit 1 if one survives. Not part of make test.
mutate: $(VENV)/.installed
	$(PY) tools/mutate.py

bench: $(VENV)/.installed
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) .tools out build dist docs/_build docs/auto_examples docs/_generated
