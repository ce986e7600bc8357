#!/bin/sh
# Set-up of the other FMI importers the tests run our FMUs in (tests/crosstool/test_crosstool.py);
# `make test` and `make bench` call it before pytest, so a fresh clone needs nothing else.
#
#   (a) fmusim, the FMI reference importer (Reference-FMUs v0.0.39, C), built from source
#       into build/tools/fmusim by the build script of its sources (FMUSIM_SRC: the folder
#       holding build.sh; by default the copy vendored in third_party/fmusim, see
#       third_party/README.md); skipped when build/tools/fmusim exists and is newer than
#       this script;
#   (b) Debian's libtbb12, the oneTBB runtime ecospy's libecos links, and Debian's
#       chromium, the headless browser tests/docs/test_docs_site.py opens the documentation
#       site in, with apt-get when dpkg-query does not list them as installed (the
#       machines here are root).
#
# Run from anywhere: paths are relative to the repository root.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
src=${FMUSIM_SRC:-third_party/fmusim}
exe=build/tools/fmusim
if [ -x "$exe" ] && [ "$exe" -nt scripts/crosstools.sh ]; then
  echo "crosstools: $exe is up to date"
else
  if [ ! -f "$src/build.sh" ]; then
    echo "crosstools: no fmusim build script at $src/build.sh (set FMUSIM_SRC)" >&2
    exit 1
  fi
  sh "$src/build.sh" build/tools
fi
missing=""
for pkg in libtbb12 chromium; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $pkg"
  fi
done
if [ -n "$missing" ]; then
  # libtbb12: ecospy's libecos; chromium: the documentation site test
  echo "crosstools: installing$missing"
  apt-get update -qq >/dev/null
  # shellcheck disable=SC2086
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
