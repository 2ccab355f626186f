# Two commands do everything on a fresh machine: `make figures` and `make test`.
# Both create the virtual environment and install stabmap first if needed.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
CONFIGS := $(wildcard configs/*.yaml)

.PHONY: install figures test bench lint update-reference clean

$(STAMP): pyproject.toml setup.py $(wildcard stabmap/*/*.c)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	# the C kernels are optional extensions: say so when one was not built
	@$(PY) -c "from stabmap.numerics import floquet_kernel as k; k.AVAILABLE or print( \
	  'WARNING: the compiled Floquet kernel was not built (no C compiler?): the numpy route is 5x slower')"
	# byte-compile stabmap as a wheel install does: with PYTHONDONTWRITEBYTECODE
	# set, an editable install compiled its modules again on every run (0.1 s)
	$(PY) -m compileall -q stabmap
	touch $(STAMP)

install: $(STAMP)

# Every case in configs/ draws one paper figure into results/.  Exit code 3
# (finished, some points recorded as failed, e.g. at a resonance) is accepted;
# anything else stops the build.
figures: $(STAMP)
	@set -e; for case in $(CONFIGS); do \
	  $(VENV)/bin/stabmap run $$case --overwrite --quiet || [ $$? -eq 3 ]; \
	  echo "drew $$case"; \
	done

test: $(STAMP)
	$(PY) -m pytest -q

# Benchmarks are scripts, not tests: each prints its figures and ratios.
bench: $(STAMP)
	@set -e; for script in tests/benchmarks/bench_*.py; do \
	  echo "== $$script"; $(PY) $$script; \
	done

lint: $(STAMP)
	$(VENV)/bin/ruff check stabmap tests
	$(VENV)/bin/mypy stabmap

# Regenerate the stored regression maps.  Every update needs its reason in the
# commit message: a stored map changes only when the numbers are meant to.
update-reference: $(STAMP)
	@set -e; for case in tests/regression/cases/*.yaml; do \
	  name=$$(basename $$case .yaml); \
	  $(VENV)/bin/stabmap run $$case -o tests/regression/reference/$$name.h5 \
	    --overwrite --no-plot --quiet || [ $$? -eq 3 ]; \
	  echo "stored tests/regression/reference/$$name.h5"; \
	done

clean:
	rm -rf results/*.h5 results/*.partial .pytest_cache
