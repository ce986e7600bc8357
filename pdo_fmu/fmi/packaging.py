"""What every FMU build shares: identities, the C sources, the compiler, the archive.

- :data:`NAMESPACE` and :func:`digest`: GUIDs (FMI 3.0: instantiation tokens) are
  ``uuid5(NAMESPACE, …)`` of a digest of what went into the FMU, so a binary never meets
  a description of another build (docs/design.md §2).
- The C sources of every binary, in ``pdo_fmu/fmi/native/`` (:data:`GLUE_SOURCES`,
  :data:`MODEL_SOURCES`, :data:`PYTHON_GLUE`; the FMI headers vendored in ``include/``).
- :func:`compile_shared_library`: the one compiler call of every build (native FMUs and
  the pythonfmu FMUs' own binary), with the flags the results depend on
  (:data:`RESULT_FLAGS`); a missing compiler or header is a :class:`PrerequisiteError`
  that says what to install. The compiler is ``$CC`` if set, else ``gcc``, else ``cc``
  (:func:`find_compiler`, docs/design.md §5).
- :func:`write_zip`: the one writer of the FMU and SSP archives — sorted entries, one
  fixed time stamp (:data:`ZIP_DATE`), mode 0644 — so the same inputs give the same bytes.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import os
import shlex
import shutil
import subprocess
import uuid
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["NAMESPACE", "digest", "ZIP_DATE", "write_zip", "BuiltFMUs", "PrerequisiteError",
           "CFLAGS", "RESULT_FLAGS", "WARNING_FLAGS", "INSTALL_HINT", "find_compiler",
           "check_headers", "compile_shared_library", "check_fmi", "check_counter",
           "MODEL_SOURCES",
           "GLUE_SOURCES", "GLUE_HEADERS", "FMI_HEADERS", "PYTHON_GLUE", "c_sources",
           "native_text", "fmi_header_files"]

#: The namespace of every GUID and instantiation token of pdo-fmu (uuid5).
NAMESPACE = uuid.UUID("6f1c2b4e-3d2a-5b8c-9e0f-1a2b3c4d5e6f")

#: Time stamp of every archive entry (reproducible bytes).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def digest(*parts: str) -> str:
    """sha256 (hex) of the parts, each followed by a NUL byte (so no two splits collide)."""
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def write_zip(path: str | Path, entries: Mapping[str, bytes]) -> Path:
    """Write the archive ``path`` (an FMU or the SSP) with reproducible bytes.

    Entries are written sorted by name, deflated, with the time stamp :data:`ZIP_DATE`
    and mode 0644: the same entries give a byte-identical file.
    """
    path = Path(path)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            dst.writestr(info, entries[name])
    return path


@dataclass(frozen=True)
class BuiltFMUs:
    """Paths of one build (:func:`pdo_fmu.fmi.builds.build`)."""

    beam: Path
    controller: Path
    #: PDO.ssp; None for FMI 3.0 (the SSP binds FMI 2.0 scalar names such as ``x0[1]``)
    ssp: Path | None
    n_modes: int
    #: FrequencyCounter.fmu of a build with ``counter=True``, else None
    counter: Path | None = None
    #: PDOCounter.ssp (beam → controller → counter) of an FMI 2.0 build with the counter
    ssp_counter: Path | None = None


class PrerequisiteError(RuntimeError):
    """A tool the build needs is missing (a C compiler, the Python headers); the message
    says what to install. The CLI reports it as bad input (exit 2), not as a bug."""


#: What to install on Debian/Ubuntu for every build: a C compiler and the Python headers
#: (the pythonfmu FMUs' binary embeds the host's Python).
INSTALL_HINT = "apt-get install gcc python3-dev"

#: The flags the results depend on (no fused multiply-add: the bits of the closed-form map);
#: also the compilerOptions of an FMI 3 FMU's buildDescription.xml.
RESULT_FLAGS = ["-ffp-contract=off"]
#: The flags of every binary: C99, optimised, position-independent shared library whose
#: only exported symbols are the FMI functions; no -ffast-math.
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", *RESULT_FLAGS]
#: Warnings enabled in every build; a build that warns fails (:func:`compile_shared_library`).
WARNING_FLAGS = ["-Wall", "-Wextra"]


def find_compiler() -> list[str]:
    """The C compiler command: ``$CC`` (split like a shell word list) if set and not empty,
    else ``gcc``, else ``cc`` on PATH (docs/design.md §5).

    Raises
    ------
    PrerequisiteError
        If ``$CC`` names no program on PATH, or without ``$CC`` neither gcc nor cc is there.
    """
    cc = os.environ.get("CC", "").strip()
    if cc:
        command = shlex.split(cc)
        if shutil.which(command[0]) is None:
            raise PrerequisiteError(
                f"CC = {cc!r} is invalid: allowed a C compiler command on PATH ({command[0]!r} "
                f"is not found); install it, or unset CC to use gcc or cc (e.g. "
                f"{INSTALL_HINT} on Debian/Ubuntu)")
        return command
    for name in ("gcc", "cc"):
        if shutil.which(name) is not None:
            return [name]
    raise PrerequisiteError(
        "C compiler = None (CC is not set, neither gcc nor cc is on PATH): allowed a C "
        "compiler, which every FMU build needs (docs/design.md §5); install one, e.g. "
        f"{INSTALL_HINT} on Debian/Ubuntu, or set CC to its command")


def check_headers(headers: Mapping[str, str], include_dirs: Sequence[str | Path],
                  what: str) -> None:
    """Refuse a build without one of ``headers`` (file → what to install) in ``include_dirs``.

    Raises
    ------
    PrerequisiteError
        Naming the header, the folders searched and what to install.
    """
    include_dirs = [Path(d) for d in include_dirs]
    for header, install in headers.items():
        if not any((d / header).is_file() for d in include_dirs):
            where = ", ".join(str(d) for d in include_dirs)
            raise PrerequisiteError(f"{header} = None in {where}: allowed {install} for {what}")


def compile_shared_library(sources: Sequence[str | Path], include_dirs: Sequence[str | Path],
                           out: str | Path, *, flags: Sequence[str] = (),
                           compiler: Sequence[str] | None = None,
                           base_flags: Sequence[str] = CFLAGS, libraries: Sequence[str] = ("m",),
                           headers: Mapping[str, str] | None = None,
                           what: str = "a shared library") -> Path:
    """Compile C ``sources`` into the shared library ``out``: the one compiler call of
    every build (docs/design.md §5).

    The command is ``compiler base_flags WARNING_FLAGS flags -I<dir>… -o out sources
    -l<lib>…``; a compiler that fails or prints anything (a warning) fails the build.

    Parameters
    ----------
    sources : sequence of path
        The C files, in the order the compiler gets them.
    include_dirs : sequence of path
        ``-I`` folders, in order.
    out : path
        The library to write.
    flags : sequence of str
        Further flags after the warnings (defines such as ``-DPDO_PIN_GLIBC``, …).
    compiler : sequence of str, optional
        The compiler command (default: :func:`find_compiler`); a cross compiler, for
        instance, with ``base_flags`` for its target.
    base_flags : sequence of str
        The flags of the binary (default :data:`CFLAGS`).
    libraries : sequence of str
        Libraries to link (``-l``), after the sources.
    headers : mapping, optional
        Header file → what to install when no include folder has it (checked first).
    what : str
        What is built, for the messages (``"ModalBeam"``, ``"the ModalBeam glue"``).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    PrerequisiteError
        Without a compiler (:func:`find_compiler`) or without one of ``headers``.
    RuntimeError
        When the compiler fails or warns (its messages included).
    """
    dirs = [Path(d) for d in include_dirs]
    check_headers(headers or {}, dirs, what)
    command = list(compiler) if compiler is not None else find_compiler()
    cmd = [*command, *base_flags, *WARNING_FLAGS, *flags, *(f"-I{d}" for d in dirs),
           "-o", str(out), *(str(s) for s in sources), *(f"-l{lib}" for lib in libraries)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(f"{command[0]} failed (or warned) for {what}:\n{proc.stderr}")
    return Path(out)


# ------------------------------------------------------------------ the C sources
#: The C file of each model of the native FMUs (compiled together with GLUE_SOURCES).
MODEL_SOURCES = {"ModalBeam": "modal_beam.c", "PulseController": "pulse_controller.c",
                 "FrequencyCounter": "frequency_counter.c"}
#: The generic C files of a native FMU, by FMI major version: the version's API glue, the
#: glue common to both versions (native_glue.c), the version-independent runtime and the
#: portable math (pdo_math.c: exp, expm1, sin, cos of musl, the same bits on every platform).
GLUE_SOURCES = {2: ("fmi2_glue.c", "fmi2_runtime.c", "native_glue.c", "runtime.c", "pdo_math.c"),
                3: ("fmi3_glue.c", "native_glue.c", "runtime.c", "pdo_math.c")}
#: The headers of the native C sources (the FMI headers aside), by FMI major version.
GLUE_HEADERS = {2: ("fmi2_runtime.h", "native_glue.h", "runtime.h", "model.h", "quantise.h",
                    "pdo_math.h", "noise.h"),
                3: ("native_glue.h", "runtime.h", "model.h", "quantise.h", "pdo_math.h",
                    "noise.h")}
#: The headers that live in pdo_fmu/core, not in native/: the noise generator the map's kernel
#: and the native FMUs share (docs/model.md §11.1), packed into sources/ like the others.
CORE_HEADERS = ("noise.h",)
#: The FMI headers (vendored in include/, Reference-FMUs v0.0.39), by FMI major version.
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
_LICENSE = {2: "LICENSE-fmi2-headers.txt", 3: "LICENSE-fmi3-headers.txt"}
#: The C files of the pythonfmu FMUs' own binary (the embedding glue on the shared FMI 2.0
#: runtime, docs/design.md §5) and their headers, compiled in this order.
PYTHON_GLUE = ("fmi2_python.c", "fmi2_runtime.c", "runtime.c", "fmi2_runtime.h", "runtime.h")


def check_fmi(fmi: int, clocks: bool = False) -> None:
    """Refuse an FMI major version other than 2 or 3, and clocks without FMI 3.

    Raises
    ------
    ValueError
        Naming ``fmi`` (or ``clocks``), its value and what is allowed.
    """
    if fmi not in GLUE_SOURCES:
        raise ValueError(f"fmi = {fmi!r} is invalid: allowed 2 or 3 (the FMI major version)")
    if clocks and fmi != 3:
        raise ValueError(f"clocks = {clocks!r} with fmi = {fmi!r} is invalid: allowed "
                         "clocks=True only with fmi=3 (FMI 2.0 has no clocks)")


def check_counter(counter: bool, clocks: bool = False) -> None:
    """Refuse the FrequencyCounter in the clocked FMI 3.0 variant (it has no input clock).

    Raises
    ------
    ValueError
        Naming ``counter`` and what is allowed.
    """
    if counter and clocks:
        raise ValueError("counter = True with clocks = True is invalid: allowed the counter "
                         "in the FMI 2.0 and the plain FMI 3.0 builds (it has no clock)")


def c_sources(model: str, fmi: int = 2) -> tuple[str, ...]:
    """The C files compiled into the native binary of ``model`` for FMI major version
    ``fmi``, in the order the compiler gets them: the generic glue and runtime
    (:data:`GLUE_SOURCES`), then the model."""
    check_fmi(fmi)
    return (*GLUE_SOURCES[fmi], MODEL_SOURCES[model])


def native_text(name: str) -> str:
    """The text of ``pdo_fmu/fmi/native/<name>`` (a C source or header; ``include/…`` for
    the FMI headers; :data:`CORE_HEADERS` from ``pdo_fmu/core``)."""
    if name in CORE_HEADERS:
        return (importlib.resources.files("pdo_fmu.core") / name).read_text()
    node = importlib.resources.files("pdo_fmu.fmi") / "native"
    for part in name.split("/"):
        node = node / part
    return node.read_text()


def fmi_header_files(fmi: int) -> dict[str, str]:
    """File name → text of the FMI headers of version ``fmi`` and their licence, as an FMU
    carries them in ``sources/``."""
    files = {name: native_text(f"include/{name}") for name in FMI_HEADERS[fmi]}
    files[_LICENSE[fmi]] = native_text("include/LICENSE.txt")
    return files
