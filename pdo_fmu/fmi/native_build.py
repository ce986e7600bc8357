"""Native FMUs (``pdo-fmu build --native``): the same two FMUs compiled from C.

Everything model-specific that the C runtime and the modelDescription need is
generated here from the interface table (:func:`pdo_fmu.core.interface.expand`)
and the limits (:mod:`pdo_fmu.core.limits`), the same sources the pythonfmu
build registers its variables from, so both builds have the same interface
(docs/design.md §2) without one being built to learn the other:

- ``config.h`` per model: value references (``#define VR_<NAME> n``, array rows
  by their first element), the variable descriptors (type, causality, parameter
  slot, input start) and the parameter descriptors (start, limit: bounds, open
  ends, choices) the generic glue loops over, M and the roots Ωᵢ and the
  profile points as bit-exact hex floats (``float.hex``), the GUID, the default
  Ts, STEP_TOLERANCE, MAX_DELAY and the bounds of issue #10 from
  :mod:`pdo_fmu.core.limits`: STEP_MAX (0 < h ≤ 10⁶), IMPULSE_MAX (|J| ≤ 10¹⁰⁰,
  also each input's bound in its descriptor, from ``INPUT_LIMITS``);
- ``modelDescription.xml``: the variables with value references, causality,
  variability, initial and start (Real starts with ``repr``; output starts are
  the outputs of the default model of the Python core), the capability flags,
  ModelStructure (outputs with ``depends_on``, n_modes as initial unknown),
  LogCategories, SourceFiles and the DefaultExperiment of the table
  (:data:`pdo_fmu.core.interface.DEFAULT_EXPERIMENT`: 100 sampling periods stepped
  by the default Ts, so each FMU runs alone in ``fmpy.simulate_fmu``).

FMI 3.0 (``build_native_fmus(fmi=3, clocks=...)``, issue #11): the same model code and
table; ``config.h`` gets the FMI 3 section (``FMI_MAJOR 3``, ``CLOCKED``,
``VARIABLES3[]``: one entry per FMI 3 variable, arrays as one; with clocks ``VR3_CLOCK``,
``CLOCK_FIXED_INTERVAL``), the modelDescription and ``sources/buildDescription.xml`` come
from :mod:`pdo_fmu.fmi.model_description3`, the binary goes to
``binaries/x86_64-linux/``. Every ``config.h`` says ``FMI_MAJOR`` (2 or 3).

The C sources are in ``pdo_fmu/fmi/native/`` (the files of each FMI version:
:data:`GLUE_SOURCES`, :data:`GLUE_HEADERS`): ``runtime.h``/``.c`` (version-independent
runtime), ``fmi2_runtime.h``/``.c`` and ``fmi2_glue.c`` (FMI 2.0 API), ``fmi3_glue.c``
(FMI 3.0 API), ``native_glue.h``/``.c`` (parameters, inputs, steps, FMU states of both),
``model.h`` (the model contract), ``modal_beam.c`` and ``pulse_controller.c`` (model
code only), ``quantise.h``, and the FMI 2.0 and 3.0 headers of Reference-FMUs v0.0.39
in ``include/``. Those of the FMU's version, with ``config.h``, go into its
``sources/``, so that an importer can rebuild it (``fmpy compile``).

Build: ``gcc -std=c99 -O2 -fPIC -shared -fvisibility=hidden -ffp-contract=off``
(no -ffast-math), ``-lm``; with ``-DPDO_PIN_GLIBC`` the libm symbols that glibc
2.29 re-versioned are bound to their old versions, so the binaries load on
older Linux.
"""

from __future__ import annotations

import importlib.resources
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from .. import __version__
from ..core.interface import DEFAULT_EXPERIMENT, MODELS, ScalarVariable, expand
from ..core.limits import (
    DEFAULTS,
    IMPULSE_LIMIT,
    INPUT_LIMITS,
    MAX_DELAY,
    PROFILE_POINTS,
    STEP_MAX,
    STEP_TOLERANCE,
    check,
    default_Ts,
)
from ..core.modes import cantilever_roots
from ..core.slave_support import CAPABILITIES, add_units
from ..physics.params import PDOParams
from .build import _NAMESPACE, _digest, _normalise_zip
from .ssp import write_ssp

__all__ = ["build_native_fmus", "CFLAGS", "RESULT_FLAGS", "config_header",
           "model_description_xml", "default_outputs", "MODEL_SOURCES", "GLUE_SOURCES",
           "GLUE_HEADERS", "c_sources", "LOG_CATEGORIES"]



def _input_bound(model: str, var: ScalarVariable) -> float:
    """Largest |value| of a Real input beyond finiteness (pdo_fmu.core.limits.INPUT_LIMITS), 0
    if none: the impulse |J| <= IMPULSE_LIMIT keeps every velocity jump, its energy and the
    tallies finite (issue #10)."""
    limit = INPUT_LIMITS.get(var.name)
    if var.row.causality != "input" or limit is None:
        return 0.0
    if limit.lo != -limit.hi or limit.lo_open or limit.hi_open:
        raise ValueError(f"INPUT_LIMITS[{var.name!r}] = {limit!r} is invalid for the native "
                         "build: allowed a closed range -b <= value <= b")
    return float(limit.hi)

#: The flags the results depend on (no fused multiply-add: the bits of the closed-form map);
#: also the compilerOptions of an FMI 3 FMU's buildDescription.xml.
RESULT_FLAGS = ["-ffp-contract=off"]
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", *RESULT_FLAGS]

#: The C file of each model (compiled together with the glue of GLUE_SOURCES).
MODEL_SOURCES = {"ModalBeam": "modal_beam.c", "PulseController": "pulse_controller.c"}

#: The generic C files of a native FMU, by FMI major version: the version's API glue, the
#: glue common to both versions (native_glue.c), the version-independent runtime and the
#: portable math (pdo_math.c: exp, expm1, sin, cos of musl, the same bits on every platform).
GLUE_SOURCES = {2: ("fmi2_glue.c", "fmi2_runtime.c", "native_glue.c", "runtime.c", "pdo_math.c"),
                3: ("fmi3_glue.c", "native_glue.c", "runtime.c", "pdo_math.c")}
#: The headers of the C sources (the FMI headers aside), by FMI major version.
GLUE_HEADERS = {2: ("fmi2_runtime.h", "native_glue.h", "runtime.h", "model.h", "quantise.h",
                    "pdo_math.h"),
                3: ("native_glue.h", "runtime.h", "model.h", "quantise.h", "pdo_math.h")}
#: The FMI headers (vendored in include/, Reference-FMUs v0.0.39), by FMI major version.
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
_LICENSE = {2: "LICENSE-fmi2-headers.txt", 3: "LICENSE-fmi3-headers.txt"}
#: The binaries folder of the FMU, by FMI major version (FMI 3.0: the platform tuple).
_BINARIES = {2: "linux64", 3: "x86_64-linux"}

_CAUSALITY = {"parameter": "CAUSALITY_PARAMETER", "calculatedParameter": "CAUSALITY_CALCULATED",
              "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT"}

#: Log categories of the native FMUs (FMI 2.0 status names; model_description3 writes the
#: FMI 3.0 ones): the names the C runtime logs under (runtime.c, rt_category).
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
)


def _native() -> importlib.resources.abc.Traversable:
    return importlib.resources.files("pdo_fmu.fmi") / "native"


def _check_fmi(fmi: int, clocks: bool = False) -> None:
    if fmi not in GLUE_SOURCES:
        raise ValueError(f"fmi = {fmi!r} is invalid: allowed 2 or 3 (the FMI major version)")
    if clocks and fmi != 3:
        raise ValueError(f"clocks = {clocks!r} with fmi = {fmi!r} is invalid: allowed "
                         "clocks=True only with fmi=3 (FMI 2.0 has no clocks)")


def c_sources(model: str, fmi: int = 2) -> tuple[str, ...]:
    """The C files compiled into the binary of ``model`` for FMI major version ``fmi``, in
    the order gcc gets them: the generic glue and runtime (GLUE_SOURCES), then the model."""
    _check_fmi(fmi)
    return (*GLUE_SOURCES[fmi], MODEL_SOURCES[model])


def _runtime_sources(model: str, fmi: int = 2) -> dict[str, str]:
    """File name → text of the hand-written C sources an FMU of ``model`` carries."""
    native = _native()
    files = {name: (native / name).read_text()
             for name in (*c_sources(model, fmi), *GLUE_HEADERS[fmi])}
    for name in FMI_HEADERS[fmi]:
        files[name] = (native / "include" / name).read_text()
    files[_LICENSE[fmi]] = (native / "include" / "LICENSE.txt").read_text()
    return files


def _c_name(name: str) -> str:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"variable name = {name!r} is invalid: allowed a C identifier")
    return name.upper()


def _hex(value: float) -> str:
    return float(value).hex()


def _c_string(text: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_\[\]. :-]*", text):
        raise ValueError(f"text = {text!r} is invalid: allowed plain ASCII for a C string")
    return f'"{text}"'


def _parameter_desc(var: ScalarVariable) -> str:
    limit = var.row.allowed
    kind = "TYPE_REAL" if var.row.type == "Real" else "TYPE_INTEGER"
    lo = hi = 0.0
    has_lo = has_hi = lo_open = hi_open = 0
    choices: tuple[int, ...] = ()
    if limit is not None:
        if limit.choices is not None:
            choices = limit.choices
        if limit.lo is not None:
            has_lo, lo, lo_open = 1, float(limit.lo), int(limit.lo_open)
        if limit.hi is not None:
            has_hi, hi, hi_open = 1, float(limit.hi), int(limit.hi_open)
    if len(choices) > 4:
        raise ValueError(f"choices of {var.name} = {choices!r} are invalid: allowed at most 4")
    padded = ", ".join(str(c) for c in (choices + (0,) * (4 - len(choices))))
    return (f"    {{{_c_string(var.name)}, {var.value_reference}u, {kind}, {_hex(var.start)}, "
            f"{has_lo}, {has_hi}, {lo_open}, {hi_open}, {_hex(lo)}, {_hex(hi)}, "
            f"{len(choices)}, {{{padded}}}}},")


def config_header(model: str, n_modes: int, guid: str | None = None, *, fmi: int = 2,
                  clocks: bool = False) -> str:
    """The generated ``config.h`` of ``model`` (for M = ``n_modes``).

    Without ``guid`` the GUID line is a placeholder: the GUID (FMI 3.0: the
    instantiationToken) is a hash of this text and the runtime sources (:func:`_one`).
    ``FMI_MAJOR`` is ``fmi``; an FMI 3 header adds the FMI 3 variables (``CLOCKED``,
    ``N_VARIABLES3``, ``VARIABLES3[]``, with ``clocks`` ``VR3_CLOCK`` and
    ``CLOCK_FIXED_INTERVAL``) of :func:`pdo_fmu.fmi.model_description3.variables3`.

    Raises
    ------
    ValueError
        For ``fmi`` other than 2 or 3, or ``clocks`` without ``fmi=3``.
    """
    _check_fmi(fmi, clocks)
    table = expand(model, n_modes)
    rows = {var.row.name: var.row for var in table}
    params = [var for var in table if var.row.causality == "parameter"]
    slot = {var.value_reference: k for k, var in enumerate(params)}
    out = [f"/* config.h of {model}: generated by pdo_fmu.fmi.native_build (pdo-fmu "
           f"{__version__}) from the interface table pdo_fmu.core.interface and "
           "pdo_fmu.core.limits; do not edit (docs/design.md §2) */",
           "#ifndef PDO_CONFIG_H", "#define PDO_CONFIG_H", "",
           f"#define MODEL_NAME {_c_string(model)}",
           f'#define MODEL_GUID "{guid or "(guid)"}"',
           f"#define FMI_MAJOR {fmi}", "",
           "/* constants of pdo_fmu.core.limits (bit-exact hex floats) */",
           f"#define MAX_DELAY {MAX_DELAY}",
           f"#define STEP_TOLERANCE {_hex(STEP_TOLERANCE)} /* {STEP_TOLERANCE!r} */",
           f"#define TS_DEFAULT {_hex(default_Ts())} /* {default_Ts()!r}, f1 = "
           f"{DEFAULTS['f1']!r} */",
           f"#define STEP_MAX {_hex(STEP_MAX)} /* {STEP_MAX!r}: largest step size h */"]
    if model == "ModalBeam":
        out.append(f"#define IMPULSE_MAX {_hex(IMPULSE_LIMIT)} /* {IMPULSE_LIMIT!r}: largest "
                   "|impulse| (also of a restored state) */")
    if any(row.shape == "modes" for row in rows.values()):
        omega = ", ".join(_hex(w) for w in cantilever_roots(n_modes))
        out += [f"#define N_MODES {n_modes}",
                f"static const double OMEGA[N_MODES] = {{{omega}}}; /* roots Omega_i, eq. (5) */"]
    if any(row.shape == "profile" for row in rows.values()):
        points = ", ".join(_hex(x) for x in PROFILE_POINTS)
        out += [f"#define N_PROFILE {len(PROFILE_POINTS)}",
                f"static const double PROFILE_XI[N_PROFILE] = {{{points}}}; /* xi of u[k] */"]
    out += ["", "/* value references: the position in pdo_fmu.core.interface.expand; an "
            "array row by its first element (element k at VR_<ROW> + k - 1) */"]
    for var in table:
        if var.index in (None, 0):
            what = var.name if var.index is None else f"{var.name} ... (row {var.base})"
            out.append(f"#define VR_{_c_name(var.base)} {var.value_reference}u /* {what} */")
    out += ["", "/* parameter slots: index into PARAMETERS and par[] */"]
    for k, var in enumerate(params):
        if var.index in (None, 0):
            out.append(f"#define P_{_c_name(var.base)} {k}")
    out += [f"#define N_PARAMETERS {len(params)}", "",
            "/* every parameter element with its start and limit (pdo_fmu.core.limits.LIMITS):"
            "\n * name, vr, type, start, has_lo, has_hi, lo_open, hi_open, lo, hi, n_choices, "
            "choices */",
            "static const ParameterDesc PARAMETERS[N_PARAMETERS] = {"]
    out += [_parameter_desc(var) for var in params]
    out += ["};", "", f"#define N_VARIABLES {len(table)}",
            "/* every variable by value reference: name, type, causality, parameter slot, "
            "input start, input bound (largest |value|, 0 = any finite value) */",
            "static const VariableDesc VARIABLES[N_VARIABLES] = {"]
    for var in table:
        kind = "TYPE_REAL" if var.row.type == "Real" else "TYPE_INTEGER"
        start = var.start if var.row.causality == "input" else 0.0
        bound = _input_bound(model, var)
        out.append(f"    {{{_c_string(var.name)}, {kind}, {_CAUSALITY[var.row.causality]}, "
                   f"{slot.get(var.value_reference, -1)}, {_hex(start)}, {_hex(bound)}}},")
    out.append("};")
    if fmi == 3:
        out += _config3(model, n_modes, clocks)
    out += ["", "#endif"]
    return "\n".join(out) + "\n"


_KIND3 = {"time": "KIND3_TIME", "elements": "KIND3_ELEMENTS", "structural": "KIND3_STRUCTURAL",
          "clock": "KIND3_CLOCK"}


def _config3(model: str, n_modes: int, clocks: bool) -> list[str]:
    """The FMI 3 section of config.h (the FMI 3 contract of issue #11)."""
    from .model_description3 import CLOCKS, variables3

    table = variables3(model, n_modes, clocks)
    out = ["", "/* FMI 3.0 variables (pdo_fmu.fmi.model_description3.variables3): the FMI 3 value "
           "reference is the index;\n * name, kind, first FMI-2-style scalar value reference "
           "(VARIABLES[first + k] is element k), count */",
           f"#define CLOCKED {int(clocks)}", f"#define N_VARIABLES3 {len(table)}",
           "static const Variable3Desc VARIABLES3[N_VARIABLES3] = {"]
    out += [f"    {{{_c_string(var.name)}, {_KIND3[var.kind]}, {var.first}u, {var.count}u}},"
            for var in table]
    out.append("};")
    if clocks:
        clock = table[-1]
        fixed = CLOCKS[model].interval_variability == "fixed"
        out += [f"#define VR3_CLOCK {clock.value_reference}u /* {clock.name} */",
                f"#define CLOCK_FIXED_INTERVAL {int(fixed)} /* "
                f"{'interval = Ts (fixed)' if fixed else 'triggered'} */"]
    return out


def default_outputs(model: str, n_modes: int) -> dict[str, float | int]:
    """Output values of the default model of the Python core, by FMI name (the output starts).

    The models are built from the table's parameter starts and stepped
    nowhere: the values at the start time (docs/design.md §4).
    """
    from ..core.beam import BeamModel
    from ..core.controller import PulseControllerModel

    table = expand(model, n_modes)
    values: dict[str, list | float | int] = {}
    for var in table:
        if var.row.causality == "parameter":
            if var.index is None:
                values[var.base] = var.start  # type: ignore[assignment]
            else:
                values.setdefault(var.base, []).append(var.start)  # type: ignore[union-attr]
    if model == "ModalBeam":
        core = BeamModel(n_modes, values["gamma"], values["xi_s"], values["xi_a"],
                         values["x0"], values["xdot0"])
        special = {"v": lambda i: core.v(i),
                   "u": lambda k: core.deflection_at(core.psi_profile[k])}
    else:
        core = PulseControllerModel(values["Ts"], values["L"], values["sigma"], values["F0"],
                                    values["b_pre"])
        for var in table:
            if var.row.causality == "input":
                setattr(core, var.base, var.start)
        special = {}
    out: dict[str, float | int] = {}
    for var in table:
        if var.row.causality != "output":
            continue
        if var.base in special:
            value = special[var.base](var.index)
        else:
            value = getattr(core, var.base)
            if var.index is not None:
                value = value[var.index]
        out[var.name] = float(value) if var.row.type == "Real" else int(value)
    return out


def _start_text(var: ScalarVariable, outputs: dict[str, float | int]) -> str | None:
    if var.row.causality == "calculatedParameter":
        return None
    value = outputs[var.name] if var.row.causality == "output" else var.start
    if value is None:
        return None
    return repr(float(value)) if var.row.type == "Real" else str(int(value))


def model_description_xml(model: str, n_modes: int, guid: str) -> bytes:
    """The native FMU's modelDescription.xml, generated from the interface table."""
    table = expand(model, n_modes)
    outputs = default_outputs(model, n_modes)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model, "guid": guid,
        "generationTool": f"pdo-fmu {__version__} (native C runtime)",
        "variableNamingConvention": "structured", "description": MODELS[model],
        "author": "pdo-fmu"})
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model, **CAPABILITIES,
        "canNotUseMemoryManagementFunctions": "true"})
    files = ET.SubElement(cosim, "SourceFiles")
    for name in (*GLUE_SOURCES[2], MODEL_SOURCES[model]):
        ET.SubElement(files, "File", name=name)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    # runs alone in fmpy.simulate_fmu with its defaults: steps of the default Ts fit the
    # controller's sampling grid (docs/design.md §3)
    ET.SubElement(root, "DefaultExperiment",
                  {key: repr(float(value)) for key, value in DEFAULT_EXPERIMENT.items()})
    variables = ET.SubElement(root, "ModelVariables")
    for var in table:
        attrib = {"name": var.name, "valueReference": str(var.value_reference),
                  "description": var.description, "causality": var.row.causality,
                  "variability": var.row.variability}
        if var.row.initial is not None:
            attrib["initial"] = var.row.initial
        sv = ET.SubElement(variables, "ScalarVariable", attrib)
        start = _start_text(var, outputs)
        ET.SubElement(sv, var.row.type, {} if start is None else {"start": start})
    add_units(root, {var.name: var.row.unit for var in table if var.row.type == "Real"})
    index = {var.name: var.value_reference + 1 for var in table}
    structure = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(structure, "Outputs")
    for var in table:
        if var.row.causality == "output":
            deps = list(var.row.depends_on)
            attrib = {"index": str(index[var.name]),
                      "dependencies": " ".join(str(index[d]) for d in deps)}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
            ET.SubElement(out_el, "Unknown", attrib)
    calculated = [var for var in table if var.row.causality == "calculatedParameter"]
    if calculated:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for var in calculated:
            ET.SubElement(initial, "Unknown", {"index": str(index[var.name]), "dependencies": ""})
    ET.indent(root, space="\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root) + b"\n"


def _guid(model: str, n_modes: int, fmi: int = 2, clocks: bool = False) -> str:
    """The GUID (FMI 2.0) or instantiationToken (FMI 3.0, in braces): a uuid5 hash of the
    sources and config.h, so that a binary never meets a description of another build."""
    sources = _runtime_sources(model, fmi)
    body = config_header(model, n_modes, fmi=fmi, clocks=clocks)
    tag = f"native:{model}:" if fmi == 2 else f"native3:{model}:{int(clocks)}:"
    guid = str(uuid.uuid5(_NAMESPACE, tag + _digest(
        body, *(f"{name}\0{text}" for name, text in sorted(sources.items())))))
    return guid if fmi == 2 else "{" + guid + "}"


def _one(model: str, n_modes: int, out: Path, fmi: int = 2, clocks: bool = False) -> Path:
    guid = _guid(model, n_modes, fmi, clocks)
    sources = _runtime_sources(model, fmi)
    sources["config.h"] = config_header(model, n_modes, guid, fmi=fmi, clocks=clocks)
    if fmi == 3:
        from .model_description3 import build_description_xml, model_description3_xml

        sources["buildDescription.xml"] = build_description_xml(model).decode()
        description = model_description3_xml(model, n_modes, guid, clocks)
    else:
        description = model_description_xml(model, n_modes, guid)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_native_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text)
        lib = Path(tmp) / f"{model}.so"
        cmd = ["gcc", *CFLAGS, "-Wall", "-Wextra", "-DPDO_PIN_GLIBC", f"-I{src}", "-o", str(lib),
               *(str(src / name) for name in c_sources(model, fmi)), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or proc.stderr.strip():
            raise RuntimeError(f"gcc failed (or warned) for {model}:\n{proc.stderr}")
        dest = out / f"{model}.fmu"
        with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", description)
            z.write(lib, f"binaries/{_BINARIES[fmi]}/{model}.so")
            for f in sorted(src.iterdir()):
                z.write(f, f"sources/{f.name}")
    _normalise_zip(dest)
    return dest


def build_native_fmus(out: str | Path = "build-native", n_modes: int = 2, *, fmi: int = 2,
                      clocks: bool = False):
    """Build native ``ModalBeam.fmu`` and ``PulseController.fmu`` into ``out`` (FMI 2.0:
    also ``PDO.ssp``).

    Parameters
    ----------
    out : str or Path
        Output folder (created if missing).
    n_modes : int
        Number of beam modes M fixed in the ModalBeam FMU (1 … 100).
    fmi : int
        FMI major version: 2 (FMI 2.0, the default) or 3 (FMI 3.0, issue #11: array
        variables, binaries/x86_64-linux/, sources/buildDescription.xml).
    clocks : bool
        FMI 3.0 only: the clocked variant (the controller's input clock ``sample``, the
        beam's ``kick``, ``hasEventMode="true"``); without, Step Mode with the FMI 2.0
        semantics.

    Returns
    -------
    BuiltFMUs
        The paths; ``ssp`` is None for ``fmi=3`` (PDO.ssp binds FMI 2.0 scalar names such
        as ``x0[1]``, which an FMI 3.0 FMU has not).

    Raises
    ------
    ValueError
        For ``fmi`` other than 2 or 3, or ``clocks`` without ``fmi=3``.
    RuntimeError
        Without gcc on PATH, or when gcc fails or warns.
    """
    from .build import BuiltFMUs

    _check_fmi(fmi, clocks)
    m = int(check("n_modes", n_modes))
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc = None: allowed a C compiler on PATH (gcc) for --native")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    beam = _one("ModalBeam", m, out, fmi, clocks)
    ctrl = _one("PulseController", m, out, fmi, clocks)
    ssp = write_ssp(out / "PDO.ssp", beam, ctrl, PDOParams(n_modes=m)) if fmi == 2 else None
    return BuiltFMUs(beam=beam, controller=ctrl, ssp=ssp, n_modes=m)  # type: ignore[arg-type]
