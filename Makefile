# pdo-fmu: the two set-up commands are `make demo` and `make test`.
# Each creates .venv (python3 -m venv) if missing and installs the package with
# its extras from pyproject.toml before running (again when pyproject.toml, the
# compiled map kernel pdo_fmu/physics/_kernel.c, the noise.h it includes or the compiled
# master pdo_fmu/fmi/_master.c changed: pip rebuilds the extensions).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench lint clean venv gallery crosstools docs

venv: $(STAMP)

# setuptools announces every editable install with an information-only warning (it has no
# other channel through pip, pypa/packaging-problems#558): not shown
$(STAMP): pyproject.toml setup.py pdo_fmu/physics/_kernel.c pdo_fmu/core/noise.h pdo_fmu/fmi/_master.c
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	PYTHONWARNINGS='ignore:Editable installation' \
	  $(BIN)/python -m pip install --quiet -e '.[test,docs,platforms]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pdo-fmu build --out build
	$(BIN)/pdo-fmu verify --fmu-dir build --steps 10000
	$(BIN)/pdo-fmu demo --out out --fmu-dir build

# The other FMI importers of tests/crosstool/test_crosstool.py: fmusim built from source into
# build/tools/fmusim (FMUSIM_SRC: the folder of its sources and build.sh, default in the
# script) and Debian's libtbb12 for ecospy; scripts/crosstools.sh skips what is there.
# The emulators of tests/fmi/test_platforms.py (wine64, qemu-user + the aarch64 C library, a wine
# prefix) and zig's cache: scripts/platforms.sh, which skips what is there too.
crosstools:
	sh scripts/crosstools.sh
	sh scripts/platforms.sh

test: $(STAMP) docs | crosstools
	$(BIN)/ruff check pdo_fmu tests bench fmu_src docs/gallery docs/hooks.py setup.py
	$(BIN)/python -m pytest

# The documentation site (mkdocs.yml: Material + mkdocstrings, from docs/) into site/;
# --strict: a broken link, a missing page or a docstring mkdocstrings cannot render fails
# (NO_MKDOCS_2_WARNING: without the theme's banner about its successor).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

bench: $(STAMP) | crosstools
	$(BIN)/python bench/run_bench.py --out bench/results.json

gallery: $(STAMP)
	$(BIN)/python docs/gallery/make_gallery.py

lint: $(STAMP)
	$(BIN)/ruff check pdo_fmu tests bench fmu_src docs/gallery docs/hooks.py setup.py

clean:
	rm -rf $(VENV) out build site *.egg-info .pytest_cache .hypothesis
