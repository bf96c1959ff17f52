# hddbench developer targets.  `make test` is the README's test command; `.ci/run` runs
# `make install test check` on a clean clone.
PYTHON ?= python
HDDBENCH ?= hddbench
PYTEST = $(PYTHON) -m pytest

.PHONY: install run test test-fast check bench docs

# An editable install compiles no bytecode; with PYTHONDONTWRITEBYTECODE=1 nothing ever would,
# and every start would compile hddbench from source (about 0.25 s): compile it once here.
install:
	$(PYTHON) -m pip install -e ".[dev]"
	$(PYTHON) -m compileall -q hddbench

# The README's main job: the benchmark example controller on all 30 cases, 1000 revolutions.
run: install
	$(HDDBENCH) simulate configs/experiments/nss-v1-demo.yaml --force

# pytest exit code 5 means "no tests collected": a broken suite here, so it fails loudly.
test:
	@status=0; $(PYTEST) -q || status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: pytest collected no tests (tests/ missing?)" >&2; fi; \
	exit $$status
	$(PYTHON) -m ruff check .
	$(PYTHON) -m mypy hddbench

# Everything not marked slow; an empty selection (exit code 5) is not an error here.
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
