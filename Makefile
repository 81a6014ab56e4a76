# One-command entry points. Each target builds its own virtual environment first.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Tiny matrices in time loops run slower on a threaded BLAS.
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: install run test bench clean system-deps

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -c "import core; core.warm_up()"  # compile the kernels once
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/axleload serve

# Tests use a real PostgreSQL server (job store), a real Chromium (front end) and podman with
# debootstrap and runc (the Docker image, built on a base made from Debian packages): Debian
# packages, installed once (as root) when missing.
SYSTEM_PACKAGES := postgresql chromium podman debootstrap runc
system-deps:
	@{ ls /usr/lib/postgresql/*/bin/initdb && command -v chromium && command -v podman \
	   && command -v debootstrap && command -v runc; } >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(SYSTEM_PACKAGES) >/dev/null; \
	  else echo "missing some of the Debian packages $(SYSTEM_PACKAGES): install them (as root)" >&2; exit 1; fi; }

test: $(STAMP) system-deps
	$(BIN)/python -m pytest -q

# The "before" column of the speed targets runs this revision's code (the commit before issue 7's
# speed work) beside the current one; BENCH_BEFORE= (empty) leaves it out.
BENCH_BEFORE ?= 6c9946c
bench: $(STAMP)
	BENCH_BEFORE=$(BENCH_BEFORE) $(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) out .pytest_cache
