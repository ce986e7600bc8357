#!/bin/sh
# Set-up of the cross-platform tests (tests/fmi/test_platforms.py, docs/platforms.md), called by
# scripts/crosstools.sh (so by `make test` and `make bench`); skips what is there.
#
#   (a) Debian's wine64 (runs the x86_64-windows host and DLLs), qemu-user (qemu-aarch64) and
#       libc6-arm64-cross (the aarch64 loader and C library for qemu-aarch64 -L), with
#       apt-get when dpkg-query does not list them as installed (the machines here are root);
#   (b) a quiet wine prefix, made once (pdo_fmu.fmi.platforms.WINEPREFIX:
#       ${XDG_CACHE_HOME:-~/.cache}/pdo-fmu/wine64), so no test waits for wineboot;
#   (c) zig's cache filled for every target (the first Windows build compiles the MinGW C
#       runtime: minutes) when .venv has the ziglang package (the platforms extra).
#
# Run from anywhere: paths are relative to the repository root.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
missing=""
for pkg in wine64 qemu-user libc6-arm64-cross; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $pkg"
  fi
done
if [ -n "$missing" ]; then
  echo "platforms: installing$missing"
  apt-get update -qq >/dev/null
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
prefix=${XDG_CACHE_HOME:-$HOME/.cache}/pdo-fmu/wine64
if [ -f "$prefix/system.reg" ]; then
  echo "platforms: the wine prefix $prefix is there"
else
  wine=$(command -v wine64 || command -v wine || echo /usr/lib/wine/wine64)
  echo "platforms: making the wine prefix $prefix"
  mkdir -p "$(dirname "$prefix")"
  WINEPREFIX=$prefix WINEDEBUG=-all WINEDLLOVERRIDES="mscoree,mshtml=" \
    "$wine" wineboot --init >/dev/null 2>&1
  server=$(command -v wineserver || echo /usr/lib/wine/wineserver64)
  WINEPREFIX=$prefix "$server" -w 2>/dev/null || true
fi
if [ -x .venv/bin/python ] && .venv/bin/python -c "import ziglang" 2>/dev/null; then
  .venv/bin/python -m pdo_fmu.fmi.platforms warm
else
  echo "platforms: no ziglang in .venv (pip install -e '.[platforms]'): zig's cache not filled"
fi
