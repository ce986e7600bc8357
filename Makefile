# pdo-fmu: the two set-up commands are `make demo` and `make test`.
# Each creates .venv (python3 -m venv) if missing and installs the package with
# its extras from pyproject.toml before running (again when pyproject.toml, the
# compiled map kernel pdo_fmu/physics/_kernel.c or the noise.h it includes changed:
# pip rebuilds the extension).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench lint clean venv gallery crosstools

venv: $(STAMP)

$(STAMP): pyproject.toml pdo_fmu/physics/_kernel.c pdo_fmu/core/noise.h
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pdo-fmu build --out build
	$(BIN)/pdo-fmu verify --fmu-dir build --steps 10000
	$(BIN)/pdo-fmu demo --out out --fmu-dir build

# The other FMI importers of tests/test_crosstool.py: fmusim built from source into
# build/tools/fmusim (FMUSIM_SRC: the folder of its sources and build.sh, default in the
# script) and Debian's libtbb12 for ecospy; scripts/crosstools.sh skips what is there.
crosstools:
	sh scripts/crosstools.sh

test: $(STAMP) | crosstools
	$(BIN)/ruff check pdo_fmu tests bench fmu_src docs/gallery
	$(BIN)/python -m pytest

bench: $(STAMP) | crosstools
	$(BIN)/python bench/run_bench.py --out bench/results.json

gallery: $(STAMP)
	$(BIN)/python docs/gallery/make_gallery.py

lint: $(STAMP)
	$(BIN)/ruff check pdo_fmu tests bench fmu_src docs/gallery

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache .hypothesis
