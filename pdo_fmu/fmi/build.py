"""Build the two FMUs and the SSP of the closed loop (``pdo-fmu build``).

Bundling (docs/design.md §2): each FMU carries its own copy of the whole
``pdo_fmu/core`` folder plus the shared slave base ``fmu_src/slave.py``, under
a package name that contains a hash of those sources (``_pdo_core_<hash>``),
and its slave module under a name unique to the build configuration
(``modalbeam_n_modes2_<hash>``). All pythonfmu FMUs in a process share
one interpreter and reuse modules already imported, so an M = 3 beam loaded
after an M = 2 beam — or an FMU of another pdo-fmu version — never runs the
other's code. The FMUs need numpy on the host, nothing of pdo_fmu.

The binary (docs/design.md §2, §5): pythonfmu's builder makes the layout
(modelDescription.xml, resources/ with the slave module, slavemodule.txt and
pythonfmu's Python package); its export binaries (libpythonfmu-export, C++) are then
replaced by our own embedding glue on the shared C runtime —
``pdo_fmu/fmi/native/fmi2_python.c`` + ``fmi2_runtime.c`` + ``runtime.c``, compiled with the
native build's flags (:data:`pdo_fmu.fmi.native_build.CFLAGS`, glibc pinning),
the host's Python headers (``sysconfig.get_paths()["include"]``) and no libpython
(the host provides it, as with pythonfmu) — as ``binaries/linux64/<Model>.so``.
pythonfmu's binaries for other platforms are removed (they would still crash on a
Python exception), so the FMUs are linux64 only; the C sources are in ``sources/``.

Reproducibility: the GUID is a UUID5 of the bundled sources and the
configuration, the optional generationDateAndTime is left out, and the zip
archives are rewritten with sorted entries and a fixed time stamp: the same
inputs give byte-identical files.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.resources
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from ..core.limits import check
from ..physics.params import PDOParams
from .ssp import ZIP_DATE, write_ssp

__all__ = ["BuiltFMUs", "build_fmus", "core_sources", "glue_sources"]

_NAMESPACE = uuid.UUID("6f1c2b4e-3d2a-5b8c-9e0f-1a2b3c4d5e6f")


@dataclass(frozen=True)
class BuiltFMUs:
    """Paths of one build."""

    beam: Path
    controller: Path
    ssp: Path
    n_modes: int


def core_sources() -> dict[str, str]:
    """File name → text of what is bundled: every module of ``pdo_fmu/core`` and the slave base.

    The core is copied as a whole folder (no hand-kept list); ``slave.py`` (from
    ``fmu_src/``) sits beside it because it subclasses pythonfmu's ``Fmi2Slave``,
    which the core must not import.
    """
    core = importlib.resources.files("pdo_fmu.core")
    files = {f.name: f.read_text() for f in sorted(core.iterdir(), key=lambda f: f.name)
             if f.name.endswith(".py")}
    files["slave.py"] = _slave_source("slave")
    return files


def _slave_source(name: str) -> str:
    return (importlib.resources.files("pdo_fmu.fmu_sources") / f"{name}.py").read_text()


def _digest(*parts: str) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _configure(source: str, settings: dict[str, object]) -> str:
    for key, value in settings.items():
        source, count = re.subn(rf"^{key} = .*$", f"{key} = {value!r}", source, count=1,
                                flags=re.MULTILINE)
        if count != 1:
            raise RuntimeError(f"slave source has no configuration line '{key} = …'")
    return source


def _normalise_zip(path: Path) -> None:
    """Rewrite a zip with sorted entries and fixed time stamps (reproducible bytes)."""
    with zipfile.ZipFile(path) as src:
        entries = sorted((info.filename, src.read(info)) for info in src.infolist()
                         if not info.is_dir())
    tmp = path.with_suffix(path.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, data in entries:
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            dst.writestr(info, data)
    tmp.replace(path)


#: the C sources of the pythonfmu FMUs' binary (pdo_fmu/fmi/native), with the FMI 2.0 headers
_PYTHON_GLUE = ("fmi2_python.c", "fmi2_runtime.c", "runtime.c", "fmi2_runtime.h", "runtime.h")
_FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_GLUE_CONFIG = "fmi2_python_config.h"


def glue_sources(model: str, guid: str) -> dict[str, str]:
    """File name → text of the C sources of the pythonfmu FMUs' binary for ``model``.

    ``fmi2_python_config.h`` gives the glue the model name and the GUID that
    fmi2Instantiate must be called with.
    """
    native = importlib.resources.files("pdo_fmu.fmi") / "native"
    files = {name: (native / name).read_text() for name in _PYTHON_GLUE}
    for name in _FMI_HEADERS:
        files[name] = (native / "include" / name).read_text()
    files["LICENSE-fmi2-headers.txt"] = (native / "include" / "LICENSE.txt").read_text()
    files[_GLUE_CONFIG] = (
        "/* generated by pdo_fmu.fmi.build: the FMU the glue (fmi2_python.c) belongs to */\n"
        "#ifndef PDO_FMI2_PYTHON_CONFIG_H\n#define PDO_FMI2_PYTHON_CONFIG_H\n"
        f'#define MODEL_NAME "{model}"\n#define MODEL_GUID "{guid}"\n#endif\n')
    return files


def _compile_glue(model: str, guid: str, tmp: Path) -> tuple[bytes, dict[str, str]]:
    """Our binary for the pythonfmu FMU ``model`` (bytes of the .so) and its sources."""
    from .native_build import CFLAGS

    if shutil.which("gcc") is None:
        raise RuntimeError("gcc = None: allowed a C compiler on PATH (gcc): the pythonfmu FMUs "
                           "carry our own binary (docs/design.md §5)")
    sources = glue_sources(model, guid)
    src = tmp / "glue_sources"
    src.mkdir()
    for name, text in sources.items():
        (src / name).write_text(text)
    lib = tmp / f"{model}.so"
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise RuntimeError(f"Python.h = None in {include}: allowed the C headers of this Python "
                           "(e.g. Debian's python3-dev) for the pythonfmu FMUs' own binary")
    # -DNDEBUG as for Python's own extension modules (no assert() of Python's headers, which
    # would also put the temporary path into the binary); the prefix map keeps it out anyway
    cmd = ["gcc", *CFLAGS, "-Wall", "-Wextra", "-DNDEBUG", "-DPDO_PIN_GLIBC",
           f"-ffile-prefix-map={src}=sources", f"-I{src}", f"-I{include}",
           "-o", str(lib), str(src / "fmi2_python.c"), str(src / "fmi2_runtime.c"),
           str(src / "runtime.c"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(f"gcc failed (or warned) for the {model} glue:\n{proc.stderr}")
    return lib.read_bytes(), sources


def _replace_binaries(path: Path, model: str, binary: bytes, sources: dict[str, str]) -> None:
    """pythonfmu's binaries out, ours in as binaries/linux64/<model>.so, the sources in."""
    with zipfile.ZipFile(path) as src:
        entries = [(info.filename, src.read(info)) for info in src.infolist()
                   if not info.is_dir() and not info.filename.startswith(("binaries/", "sources/"))]
    entries.append((f"binaries/linux64/{model}.so", binary))
    entries.extend((f"sources/{name}", text.encode()) for name, text in sources.items())
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, data in entries:
            dst.writestr(name, data)


def _forget(stage: Path, module: str, core_pkg: str) -> None:
    """Undo the imports pythonfmu's builder made from the (temporary) staging folder.

    The builder imports the slave module, and with it the bundled core, and
    leaves the staging folder on sys.path; a second build in the same process
    would otherwise find the first build's (deleted) modules.
    """
    for name in list(sys.modules):
        if name == module or name == core_pkg or name.startswith(core_pkg + "."):
            del sys.modules[name]
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    importlib.invalidate_caches()


def _build_one(slave: str, model: str, settings: dict[str, object], core: dict[str, str],
               core_pkg: str, out: Path) -> Path:
    from pythonfmu import FmuBuilder

    source = _slave_source(slave)
    tag = _digest(__version__, source, *core.values(), repr(sorted(settings.items())))[:10]
    module = f"{model.lower()}_" + "".join(f"{k.lower()}{v}_" for k, v in settings.items()) + tag
    guid = str(uuid.uuid5(_NAMESPACE, f"{model}:{tag}"))
    config = {**settings, "CORE": core_pkg, "GUID": guid}
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_build_") as tmp:
        stage = Path(tmp)
        pkg = stage / core_pkg
        pkg.mkdir()
        for name, text in core.items():
            (pkg / name).write_text(text)
        script = stage / f"{module}.py"
        script.write_text(_configure(source, config))
        dest = out / f"{model}.fmu"
        try:
            FmuBuilder.build_FMU(script, dest=dest, project_files=[pkg],
                                 needsExecutionTool=False, canGetAndSetFMUstate=True,
                                 canSerializeFMUstate=True)
        finally:
            _forget(stage, module, core_pkg)
        binary, sources = _compile_glue(model, guid, stage)
    _replace_binaries(dest, model, binary, sources)
    _normalise_zip(dest)
    return dest


def build_fmus(out: str | Path = "build", n_modes: int = 2) -> BuiltFMUs:
    """Build ``ModalBeam.fmu``, ``PulseController.fmu`` and ``PDO.ssp`` into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created if missing).
    n_modes : int
        Number of beam modes M fixed in the ModalBeam FMU (1 … 100).
    """
    m = int(check("n_modes", n_modes))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    core = core_sources()
    core_pkg = "_pdo_core_" + _digest(__version__, *core.values())[:10]
    beam = _build_one("modal_beam", "ModalBeam", {"N_MODES": m}, core, core_pkg, out)
    controller = _build_one("pulse_controller", "PulseController", {}, core, core_pkg, out)
    ssp = write_ssp(out / "PDO.ssp", beam, controller, PDOParams(n_modes=m))
    return BuiltFMUs(beam=beam, controller=controller, ssp=ssp, n_modes=m)
