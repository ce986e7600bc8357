"""The FMI platforms of the native FMUs, their cross toolchain and how this machine runs them.

One table, :data:`PLATFORMS` (docs/platforms.md): per FMI 3.0 platform tuple the FMI 2.0
``binaries/`` folder, the shared-library suffix, the ``zig cc`` target (glibc floor 2.17 on
Linux, UCRT on Windows, macOS 11) and the flags. The cross compiler is ``zig cc`` from the
``ziglang`` package on PyPI (the ``platforms`` extra); :func:`compile_for` builds one binary
with it, :func:`compile_binary` one file of an FMU (the FMI 2.0 ``darwin64`` folder holds one
universal dylib of both macOS slices, :func:`pdo_fmu.fmi.binaries.write_universal`), and
:func:`binary_layout` says which files an FMU of a set of platforms holds, and
:func:`binary_problems` checks what a binary needs and exports. :func:`runner` is
how this machine runs a program of a platform (natively, wine, qemu-user), for the tests and
the benchmark. The host build itself stays on the host's C compiler (the native build).
"""

from __future__ import annotations

import importlib.util
import os
import platform as _platform
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from . import binaries
from .binaries import write_universal
from .packaging import PrerequisiteError

__all__ = ["Platform", "PLATFORMS", "PLATFORM_TUPLES", "PrerequisiteError", "GLIBC_FLOOR",
           "MACOS_MIN", "ZIG_VERSION", "COMPILE_FLAGS", "host_platform", "parse_platforms",
           "binary_layout", "zig_command", "compile_for", "compile_binary", "binary_problems",
           "runner", "AARCH64_SYSROOT", "WINEPREFIX", "WINE64"]


#: Highest GLIBC symbol version a Linux binary may need (glibc 2.17, 2012: CentOS 7, the
#: first glibc of aarch64).
GLIBC_FLOOR = (2, 17)
#: The oldest macOS the dylibs load on (Big Sur, the first macOS of Apple silicon).
MACOS_MIN = "11.0"
#: The zig the binaries were checked with (the ``platforms`` extra pins ``ziglang`` to it);
#: the same zig gives the same bytes.
ZIG_VERSION = "0.17.1"
#: Flags of every cross build (those of the host build: C99, -O2, hidden symbols but the FMI
#: functions, no fused multiply-add), ``-s``: no symbol table or debug info, which makes the
#: Windows and macOS builds reproducible byte for byte (no PDB, no time stamp).
COMPILE_FLAGS = ("-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-s")


@dataclass(frozen=True)
class Platform:
    """One row of :data:`PLATFORMS` (docs/platforms.md)."""

    tuple: str                  #: FMI 3.0 platform tuple, also the ``binaries/`` folder of FMI 3.0
    fmi2_folder: str            #: the ``binaries/`` folder of FMI 2.0
    suffix: str                 #: of the shared library
    zig_target: str             #: ``zig cc -target``
    flags: tuple[str, ...]      #: the platform's own compiler flags
    libraries: tuple[str, ...]  #: linked after the sources
    checked: str                #: how the tests check it on a Linux x86-64 machine

    @property
    def system(self) -> str:
        """``linux``, ``windows`` or ``darwin``."""
        return self.tuple.split("-", 1)[1]

    @property
    def arch(self) -> str:
        """``x86_64`` or ``aarch64``."""
        return self.tuple.split("-", 1)[0]


_GLIBC = ".".join(map(str, GLIBC_FLOOR))
#: The platforms, in the order of every FMU's ``binaries/``. FMI 2.0 names
#: folders for x86 only (win64, linux64, darwin64); aarch64 Linux gets the FMI 3.0 tuple as
#: its folder, as FMI 2.0.5 §2.1.13 asks "for any other platform" (docs/platforms.md: which
#: importers look where); both macOS slices go into one universal dylib in darwin64.
PLATFORMS: dict[str, Platform] = {p.tuple: p for p in (
    Platform("x86_64-linux", "linux64", ".so", f"x86_64-linux-gnu.{_GLIBC}", ("-fPIC",),
             ("-lm",), "run natively"),
    Platform("aarch64-linux", "aarch64-linux", ".so", f"aarch64-linux-gnu.{_GLIBC}", ("-fPIC",),
             ("-lm",), "run under qemu-aarch64"),
    Platform("x86_64-windows", "win64", ".dll", "x86_64-windows-gnu", (), (), "run under wine"),
    Platform("x86_64-darwin", "darwin64", ".dylib", f"x86_64-macos.{MACOS_MIN}", ("-fPIC",), (),
             "exports and architecture only"),
    Platform("aarch64-darwin", "darwin64", ".dylib", f"aarch64-macos.{MACOS_MIN}", ("-fPIC",), (),
             "exports and architecture only"),
)}
#: The FMI 3.0 platform tuples of :data:`PLATFORMS`, in order.
PLATFORM_TUPLES = tuple(PLATFORMS)

#: Where Debian's libc6-arm64-cross puts the aarch64 loader and libraries (qemu-aarch64 -L).
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
#: Debian's wine64 (installed without the wine wrapper package it is not on PATH).
WINE64 = Path("/usr/lib/wine/wine64")
#: The wine prefix of the tests (made once by scripts/platforms.sh, or on first use).
WINEPREFIX = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pdo-fmu" / "wine64"

_ARCH = {"x86_64": "x86_64", "amd64": "x86_64", "aarch64": "aarch64", "arm64": "aarch64"}


def host_platform(system: str | None = None, machine: str | None = None) -> str:
    """The FMI 3.0 platform tuple of this machine (of ``system``/``machine``: ``sys.platform``
    and ``platform.machine()`` style names, for tests).

    Raises
    ------
    ValueError
        For a host outside :data:`PLATFORMS` (32-bit, Windows on ARM, ...).
    """
    here = system is None and machine is None
    system = sys.platform if system is None else system
    machine = _platform.machine() if machine is None else machine
    kind = ("linux" if system.startswith("linux") else "windows" if system.startswith("win")
            else "darwin" if system == "darwin" else system)
    arch = _ARCH.get(machine.lower(), machine.lower())
    if here and sys.maxsize <= 2**32:  # a 32-bit Python loads 32-bit libraries only
        arch = f"{arch} (32-bit Python)"
    name = f"{arch}-{kind}"
    if name not in PLATFORMS:
        raise ValueError(f"host platform = {name!r} is not supported: allowed one of "
                         f"{', '.join(PLATFORM_TUPLES)}")
    return name


def parse_platforms(value: str | Sequence[str] | None) -> tuple[str, ...]:
    """The platform tuples of ``--platforms``: a comma-separated list (or a sequence) of
    :data:`PLATFORM_TUPLES` or ``all``; None is the host only. In table order, each once.

    Raises
    ------
    ValueError
        Naming the first unknown tuple and the allowed values.
    """
    if value is None:
        return (host_platform(),)
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [str(item).strip() for item in items]
    chosen: set[str] = set()
    for name in names:
        if name == "all":
            chosen.update(PLATFORM_TUPLES)
        elif name in PLATFORMS:
            chosen.add(name)
        else:
            raise ValueError(f"platforms = {name!r} is invalid: allowed a comma-separated list "
                             f"of {', '.join(PLATFORM_TUPLES)}, or all")
    if not chosen:
        raise ValueError(f"platforms = {value!r} is invalid: allowed a comma-separated list of "
                         f"{', '.join(PLATFORM_TUPLES)}, or all")
    return tuple(name for name in PLATFORM_TUPLES if name in chosen)


def binary_layout(model: str, platforms: Sequence[str], fmi: int) -> dict[str, tuple[str, ...]]:
    """The binaries of an FMU of ``model``: archive name → the platform tuples compiled into
    it. FMI 3.0: one file per tuple; FMI 2.0: one per folder, ``darwin64`` a universal dylib
    of the macOS tuples chosen (one tuple: a plain dylib).

    Raises
    ------
    ValueError
        For ``fmi`` other than 2 or 3, or an unknown tuple.
    """
    if fmi not in (2, 3):
        raise ValueError(f"fmi = {fmi!r} is invalid: allowed 2 or 3 (the FMI major version)")
    out: dict[str, tuple[str, ...]] = {}
    for name in parse_platforms(platforms):
        p = PLATFORMS[name]
        folder = p.tuple if fmi == 3 else p.fmi2_folder
        key = f"binaries/{folder}/{model}{p.suffix}"
        out[key] = (*out.get(key, ()), name)
    return out


def zig_command(for_platform: str = "a cross build") -> list[str]:
    """The command that runs zig: the ``ziglang`` package of this Python, else ``zig`` on PATH.

    Raises
    ------
    PrerequisiteError
        Without either, saying how to install it.
    """
    if importlib.util.find_spec("ziglang") is not None:
        return [sys.executable, "-m", "ziglang"]
    found = shutil.which("zig")
    if found:
        return [found]
    raise PrerequisiteError(
        f"zig = None: allowed the zig C compiler for {for_platform} (install the platforms "
        f"extra, pip install 'pdo-fmu[platforms]', which brings ziglang {ZIG_VERSION} from "
        "PyPI; or put zig on PATH)")


def compile_for(platform: str, sources: Sequence[str | Path], include_dirs: Sequence[str | Path],
                out: str | Path, *, defines: Sequence[str] = (),
                flags: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into the shared library ``out`` for the FMI 3.0 tuple ``platform``
    with ``zig cc`` (:data:`COMPILE_FLAGS`, the platform's flags, then ``flags``; ``defines``
    as ``-D``). Runs in a scratch folder (a Windows build leaves an import library beside its
    DLL), so ``out`` is the only file written. The bytes depend only on the inputs and the
    zig version.

    Raises
    ------
    ValueError
        For an unknown platform.
    PrerequisiteError
        Without zig (:func:`zig_command`).
    RuntimeError
        When zig fails or warns (its messages).
    """
    if platform not in PLATFORMS:
        raise ValueError(f"platform = {platform!r} is invalid: allowed one of "
                         f"{', '.join(PLATFORM_TUPLES)}")
    p = PLATFORMS[platform]
    zig = zig_command(f"--platforms {platform}")
    out = Path(out).resolve()
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_zig_") as tmp:
        # -o a bare name: a dylib records it as its install name (a path would differ per run)
        target = Path(tmp) / out.name
        cmd = [*zig, "cc", "-target", p.zig_target, *COMPILE_FLAGS, *p.flags, *flags,
               *(f"-D{d}" for d in defines), *(f"-I{Path(d).resolve()}" for d in include_dirs),
               "-o", out.name, *(str(Path(s).resolve()) for s in sources), *p.libraries]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0 or proc.stderr.strip() or not target.is_file():
            raise RuntimeError(f"zig cc failed (or warned) for {platform}:\n"
                               f"{proc.stdout}{proc.stderr}")
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(target), out)
    return out


def compile_binary(platforms: Sequence[str], sources: Sequence[str | Path],
                   include_dirs: Sequence[str | Path], out: str | Path, *,
                   defines: Sequence[str] = (), flags: Sequence[str] = ()) -> Path:
    """One binary file of an FMU (a value of :func:`binary_layout`): :func:`compile_for` of the
    one tuple, or for several (the FMI 2.0 darwin64 folder) a universal dylib of their
    slices.

    Raises
    ------
    ValueError
        For no tuple, an unknown one, or several that are not all macOS.
    """
    names = list(platforms)
    if len(names) == 1:
        return compile_for(names[0], sources, include_dirs, out, defines=defines, flags=flags)
    if not names or any(n not in PLATFORMS or PLATFORMS[n].system != "darwin" for n in names):
        raise ValueError(f"platforms = {names!r} are invalid for one binary: allowed one tuple, "
                         "or the macOS tuples of a universal dylib")
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fat_") as tmp:
        slices = [compile_for(n, sources, include_dirs, Path(tmp) / n / out.name,
                              defines=defines, flags=flags) for n in names]
        return write_universal(slices, out)


def runner(platform: str) -> tuple[list[str], dict[str, str]]:
    """How this machine runs a program built for ``platform``: the command prefix and the
    environment additions. Natively for the host; Windows x86-64 under wine (a quiet prefix
    of its own, :data:`WINEPREFIX`); aarch64 Linux under qemu-aarch64 with Debian's aarch64
    libraries (:data:`AARCH64_SYSROOT`). scripts/platforms.sh installs both.

    Raises
    ------
    PrerequisiteError
        When the emulator is missing (saying what to install) or none exists here (macOS).
    """
    host = host_platform()
    if platform == host:
        return [], {}
    if platform == "x86_64-windows" and host == "x86_64-linux":
        wine = (shutil.which("wine64") or shutil.which("wine")
                or (str(WINE64) if WINE64.exists() else None))
        if wine is None:
            raise PrerequisiteError("wine = None: allowed wine64 to run x86_64-windows programs "
                                    "(apt-get install wine64, or sh scripts/platforms.sh)")
        return [wine], {"WINEPREFIX": str(WINEPREFIX), "WINEDEBUG": "-all",
                        "WINEDLLOVERRIDES": "mscoree,mshtml="}
    if platform == "aarch64-linux" and host == "x86_64-linux":
        qemu = shutil.which("qemu-aarch64") or shutil.which("qemu-aarch64-static")
        loader = AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1"
        if qemu is None or not loader.exists():
            raise PrerequisiteError(
                f"qemu-aarch64 = {qemu}, {loader} {'present' if loader.exists() else 'missing'}"
                ": allowed qemu-user and Debian's aarch64 C library to run aarch64-linux "
                "programs (apt-get install qemu-user libc6-arm64-cross, or sh "
                "scripts/platforms.sh)")
        return [qemu, "-L", str(AARCH64_SYSROOT)], {}
    raise PrerequisiteError(f"platform = {platform!r}: this {host} machine cannot run its "
                            "programs (macOS binaries are checked by their exports only)")


def binary_problems(platforms: str | Sequence[str], path: str | Path, fmi: int) -> list[str]:
    """What is wrong with the binary ``path`` of an FMI ``fmi`` FMU built for ``platforms``
    (a tuple, or the tuples of one file of :func:`binary_layout`: both macOS ones for a
    universal dylib), by the rules of docs/platforms.md; empty if nothing.

    Windows: x86-64, imports only KERNEL32 and the C runtime (:data:`binaries.ALLOWED_DLLS`);
    Linux: the architecture, only glibc's libraries (no libpython, no libgcc_s), no GLIBC
    version above :data:`GLIBC_FLOOR`; macOS: exactly the architectures of ``platforms``,
    minimum macOS at most :data:`MACOS_MIN`, only libSystem, arm64 code signed (ad hoc); and
    every fmi2* / fmi3* function of the standard's header exported.

    Raises
    ------
    ValueError
        For an unknown tuple, or tuples of different systems.
    pdo_fmu.fmi.binaries.FormatError
        When the file is not a binary of the platform's format.
    """
    names = [platforms] if isinstance(platforms, str) else list(platforms)
    if not names or any(n not in PLATFORMS for n in names) or len(
            {PLATFORMS[n].system for n in names}) != 1:
        raise ValueError(f"platforms = {platforms!r} is invalid: allowed tuples of one system "
                         f"among {', '.join(PLATFORM_TUPLES)}")
    p = PLATFORMS[names[0]]
    problems: list[str] = []
    if p.system == "windows":
        pe = binaries.read_pe(path)
        if pe.machine != p.arch:
            problems.append(f"machine {pe.machine}, not {p.arch}")
        problems += [f"imports {dll}" for dll in pe.imports
                     if not binaries.ALLOWED_DLLS.fullmatch(dll)]
        exported = pe.exports
    elif p.system == "linux":
        elf = binaries.read_elf(path)
        if elf.machine != p.arch:
            problems.append(f"machine {elf.machine}, not {p.arch}")
        problems += [f"needs {lib}" for lib in elf.needed
                     if not binaries.ALLOWED_SO.fullmatch(lib)]
        if elf.glibc_max() > GLIBC_FLOOR:
            problems.append(f"needs GLIBC_{'.'.join(map(str, elf.glibc_max()))}, above "
                            f"GLIBC_{'.'.join(map(str, GLIBC_FLOOR))}")
        problems += [f"needs symbol version {v}" for v in sorted(elf.versions)
                     if not re.fullmatch(r"GLIBC_\d+(\.\d+)*", v)]
        exported = elf.exports
    else:
        found = binaries.read_macho(path)
        want = sorted(PLATFORMS[n].arch for n in names)
        got = sorted(s.arch for s in found)
        if got != want:
            problems.append(f"architectures {got}, not {want}")
        exported = frozenset.intersection(*(s.exports for s in found))
        floor = tuple(map(int, MACOS_MIN.split(".")))
        for s in found:
            if not s.minos or tuple(map(int, s.minos.split("."))) > floor:
                problems.append(f"{s.arch}: minimum macOS {s.minos or '(none)'}, above "
                                f"{MACOS_MIN}")
            problems += [f"{s.arch}: links {d}" for d in s.dylibs
                         if d != "/usr/lib/libSystem.B.dylib"]
            if s.arch == "aarch64" and not s.signed:
                problems.append("aarch64: no code signature (macOS loads no unsigned arm64 code)")
    missing = sorted(binaries.fmi_functions(fmi) - exported)
    if missing:
        problems.append(f"does not export {', '.join(missing)}")
    return problems


def warm() -> None:
    """Fill zig's cache for every platform (its C runtimes and glibc stubs are built on first
    use: the Windows one takes minutes), by compiling a one-line library for each; for
    scripts/platforms.sh (``python -m pdo_fmu.fmi.platforms warm``)."""
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_warm_") as tmp:
        src = Path(tmp) / "warm.c"
        # one exported function: zig 0.17.1's Mach-O linker crashes on a dylib exporting none
        src.write_text("#include <math.h>\n#include <stdio.h>\n"
                       "__attribute__((visibility(\"default\"))) int pdo_warm(double x)\n"
                       "{ return snprintf(0, 0, \"%g\", sqrt(x)); }\n")
        for name in PLATFORM_TUPLES:
            compile_for(name, [src], [], Path(tmp) / name / f"warm{PLATFORMS[name].suffix}")
            print(f"platforms: zig cc is ready for {name}")


if __name__ == "__main__":
    if sys.argv[1:] != ["warm"]:
        sys.exit("usage: python -m pdo_fmu.fmi.platforms warm")
    warm()
