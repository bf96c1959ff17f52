# hddbench developer targets.  `make test` is the README's test command; `.ci/run` runs
# `make install test test-slow docs check` on a clean clone.
PYTHON ?= python
HDDBENCH ?= hddbench
PYTEST = $(PYTHON) -m pytest
# pytest-xdist workers: one per core (`make test WORKERS=0` runs in this process alone)
WORKERS ?= auto
XDIST = $(if $(filter 0,$(WORKERS)),,-n $(WORKERS))

.PHONY: install run test test-slow test-all test-fast check bench docs

# An editable install compiles no bytecode; with PYTHONDONTWRITEBYTECODE=1 nothing ever would,
# and every start would compile hddbench from source (about 0.25 s): compile it once here.
install:
	$(PYTHON) -m pip install -e ".[dev]"
	$(PYTHON) -m compileall -q hddbench

# The README's main job: the benchmark example controller on all 30 cases, 1000 revolutions.
run: install
	$(HDDBENCH) simulate configs/experiments/nss-v1-demo.yaml --force

# Every test not marked slow, on every core (pytest-xdist), then ruff and mypy; `make test-slow`
# runs the long studies (marked slow), and .ci/run runs both.  pytest exit code 5 means "no
# tests collected": a broken suite here, so it fails loudly.
test:
	@status=0; $(PYTEST) -q $(XDIST) -m "not slow" || status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: pytest collected no tests (tests/ missing?)" >&2; fi; \
	exit $$status
	$(PYTHON) -m ruff check .
	$(PYTHON) -m mypy hddbench

# The long studies (predictor against 5-seed simulations, tuning end to end, memory peaks...).
test-slow:
	@status=0; $(PYTEST) -q $(XDIST) -m slow || status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test-slow: pytest collected no slow tests" >&2; fi; \
	exit $$status

test-all: test test-slow

# Everything not marked slow, in this process (no workers): quick local runs with -k / -x.
test-fast:
	@status=0; $(PYTEST) -q -m "not slow" || status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test-fast: no fast tests selected"; status=0; fi; \
	exit $$status

# The regression gate: every CI experiment against results/baselines/<name>.json.
check:
	$(HDDBENCH) check --all configs/experiments/ci/

bench:
	@for f in benchmarks/*.py; do \
		[ -e "$$f" ] || { echo "make bench: no benchmarks/*.py"; exit 0; }; \
		echo "== $$f"; $(PYTHON) "$$f" || exit $$?; \
	done

# The docs site (docs/, Sphinx + myst-parser + numpydoc): warnings are errors and every internal
# link, page reference and Python cross-reference must resolve (-n); -E rebuilds from scratch so
# a stale environment cannot hide a broken link, and the API pages are regenerated (a module that
# moved leaves no stale page).  CI has no network: no external link is checked.
# Output: docs/_build/html/index.html.
docs:
	rm -rf docs/reference/generated
	$(PYTHON) -m sphinx.cmd.build -E -W --keep-going -n -q -b html docs docs/_build/html
