"""Build the two FMUs and the SSP of the closed loop (``pdo-fmu build``).

Bundling (DESIGN.md §2): each FMU carries its own copy of the physics core
under a package name that contains a hash of the core's sources
(``_pdo_core_<hash>``), and its slave module under a name unique to the build
configuration (``modalbeam_m2_<hash>``). All pythonfmu FMUs in a process share
one interpreter and reuse modules already imported, so an M = 3 beam loaded
after an M = 2 beam — or an FMU of another pdo-fmu version — never runs the
other's code. The FMUs need numpy on the host, nothing of pdo_fmu.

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
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, tostring

from . import __version__
from .modes import MAX_MODES
from .params import PDOParams
from .validation import check_int

__all__ = ["BuiltFMUs", "build_fmus", "write_ssp", "CORE_MODULES", "beam_parameters",
           "controller_parameters"]

#: Modules of pdo_fmu bundled into the FMUs (numpy is all they import).
CORE_MODULES = ("validation", "modes", "oscillator", "params", "beam", "controller",
                "fmu_support")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_NAMESPACE = uuid.UUID("6f1c2b4e-3d2a-5b8c-9e0f-1a2b3c4d5e6f")


@dataclass(frozen=True)
class BuiltFMUs:
    """Paths of one build."""

    beam: Path
    controller: Path
    ssp: Path
    n_modes: int


def _core_sources() -> dict[str, str]:
    pkg = importlib.resources.files("pdo_fmu")
    return {name: (pkg / f"{name}.py").read_text() for name in CORE_MODULES}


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
            info = zipfile.ZipInfo(name, _ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            dst.writestr(info, data)
    tmp.replace(path)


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
        (pkg / "__init__.py").write_text(
            f'"""pdo-fmu {__version__} physics core, bundled for the {model} FMU."""\n')
        for name, text in core.items():
            (pkg / f"{name}.py").write_text(text)
        script = stage / f"{module}.py"
        script.write_text(_configure(source, config))
        dest = out / f"{model}.fmu"
        try:
            FmuBuilder.build_FMU(script, dest=dest, project_files=[pkg],
                                 needsExecutionTool=False, canGetAndSetFMUstate=True,
                                 canSerializeFMUstate=True)
        finally:
            _forget(stage, module, core_pkg)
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
    m = check_int("n_modes", n_modes, 1, MAX_MODES)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    core = _core_sources()
    core_pkg = "_pdo_core_" + _digest(__version__, *core.values())[:10]
    beam = _build_one("modal_beam", "ModalBeam", {"N_MODES": m}, core, core_pkg, out)
    controller = _build_one("pulse_controller", "PulseController", {}, core, core_pkg, out)
    ssp = write_ssp(out / "PDO.ssp", beam, controller, PDOParams(n_modes=m))
    return BuiltFMUs(beam=beam, controller=controller, ssp=ssp, n_modes=m)


def beam_parameters(p: PDOParams) -> dict[str, float | int]:
    """ModalBeam parameter values for a PDOParams (the names of DESIGN §2)."""
    values: dict[str, float | int] = {"gamma": p.gamma, "xi_s": p.xi_s, "xi_a": p.xi_a}
    values |= {f"x0[{i + 1}]": v for i, v in enumerate(p.x0)}
    values |= {f"xdot0[{i + 1}]": v for i, v in enumerate(p.xdot0)}
    return values


def controller_parameters(p: PDOParams) -> dict[str, float | int]:
    """PulseController parameter values for a PDOParams (the names of DESIGN §2)."""
    return {"Ts": p.Ts, "L": p.L, "sigma": p.sigma, "F0": p.F0, "b_pre": p.b_pre}


# --------------------------------------------------------------------- SSP
_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def _parameter_set(parent: Element, name: str, values: dict[str, float | int]) -> None:
    binding = SubElement(parent, "ssd:ParameterBinding")
    pv = SubElement(binding, "ssd:ParameterValues")
    ps = SubElement(pv, "ssv:ParameterSet", version="1.0", name=name)
    params = SubElement(ps, "ssv:Parameters")
    for key, value in values.items():
        p = SubElement(params, "ssv:Parameter", name=key)
        if isinstance(value, int):
            SubElement(p, "ssv:Integer", value=str(value))
        else:
            SubElement(p, "ssv:Real", value=repr(float(value)))


def _component(elements: Element, name: str, source: str, connectors: list[tuple[str, str, str]],
               values: dict[str, float | int]) -> None:
    comp = SubElement(elements, "ssd:Component", name=name,
                      type="application/x-fmu-sharedlibrary", source=source)
    cons = SubElement(comp, "ssd:Connectors")
    for cname, kind, typ in connectors:
        c = SubElement(cons, "ssd:Connector", name=cname, kind=kind)
        SubElement(c, f"ssc:{typ}")
    _parameter_set(SubElement(comp, "ssd:ParameterBindings"), name, values)


def write_ssp(path: Path, beam: Path, controller: Path, p: PDOParams,
              n_samples: int = 10_000) -> Path:
    """The closed loop as an SSP 1.0 archive: both FMUs, both connections, parameters.

    The ParameterValues bind the case ``p`` (default: the paper's Fig. 4 case
    with σ = +1), written with ``repr`` so that every double round-trips; the
    DefaultExperiment covers ``n_samples`` sampling periods.
    """
    beam_values = beam_parameters(p)
    ctrl_values = controller_parameters(p)
    root = Element("ssd:SystemStructureDescription", {
        "xmlns:ssc": _SSC, "xmlns:ssd": _SSD, "xmlns:ssv": _SSV, "version": "1.0",
        "name": "PDO"})
    system = SubElement(root, "ssd:System", name="PDO",
                        description="Pulsed Digital Oscillator: MEMS cantilever in a 1-bit loop")
    elements = SubElement(system, "ssd:Elements")
    _component(elements, "beam", "resources/ModalBeam.fmu",
               [("impulse", "input", "Real"), ("y", "output", "Real")]
               + [(k, "parameter", "Real") for k in beam_values], beam_values)
    _component(elements, "controller", "resources/PulseController.fmu",
               [("y", "input", "Real"), ("impulse", "output", "Real"),
                ("b", "output", "Integer")]
               + [(k, "parameter", "Integer" if isinstance(v, int) else "Real")
                  for k, v in ctrl_values.items()], ctrl_values)
    conns = SubElement(system, "ssd:Connections")
    SubElement(conns, "ssd:Connection", startElement="beam", startConnector="y",
               endElement="controller", endConnector="y")
    SubElement(conns, "ssd:Connection", startElement="controller", startConnector="impulse",
               endElement="beam", endConnector="impulse")
    SubElement(root, "ssd:DefaultExperiment", startTime="0.0",
               stopTime=repr(n_samples * p.Ts))
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8")
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in (("SystemStructure.ssd", xml),
                           ("resources/ModalBeam.fmu", beam.read_bytes()),
                           ("resources/PulseController.fmu", controller.read_bytes())):
            info = zipfile.ZipInfo(name, _ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    return path
