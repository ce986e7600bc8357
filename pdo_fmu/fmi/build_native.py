"""Native FMUs (``pdo-fmu build --native``): the same FMUs compiled from C (the pair, and
with ``counter=True`` the read-out ``FrequencyCounter``).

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
  Ts, STEP_TOLERANCE, MAX_DELAY and the bounds of docs/design.md §5 (decision 20) from
  :mod:`pdo_fmu.core.limits`: STEP_MAX (0 < h ≤ 10⁶), IMPULSE_MAX (|J| ≤ 10¹⁰⁰,
  also each input's bound in its descriptor, from ``INPUT_LIMITS``);
- ``modelDescription.xml``: :mod:`pdo_fmu.fmi.model_description2`.

FMI 3.0 (``build_native_fmus(fmi=3, clocks=...)``, docs/design.md §6): the same model code and
table; ``config.h`` gets the FMI 3 section (``FMI_MAJOR 3``, ``CLOCKED``,
``VARIABLES3[]``: one entry per FMI 3 variable, arrays as one; with clocks ``VR3_CLOCK``,
``CLOCK_FIXED_INTERVAL``), the modelDescription and ``sources/buildDescription.xml`` come
from :mod:`pdo_fmu.fmi.model_description3`, the binaries go to ``binaries/<tuple>/``
(the host's: ``binaries/x86_64-linux/``). Every ``config.h`` says ``FMI_MAJOR`` (2 or 3).

The C sources are in ``pdo_fmu/fmi/native/`` (the files of each FMI version:
:data:`~pdo_fmu.fmi.packaging.GLUE_SOURCES`, :data:`~pdo_fmu.fmi.packaging.GLUE_HEADERS`):
``runtime.h``/``.c`` (version-independent runtime), ``fmi2_runtime.h``/``.c`` and
``fmi2_glue.c`` (FMI 2.0 API), ``fmi3_glue.c`` (FMI 3.0 API), ``native_glue.h``/``.c``
(parameters, inputs, steps, FMU states of both),
``model.h`` (the model contract), ``modal_beam.c``, ``pulse_controller.c`` and
``frequency_counter.c`` (model code only), ``quantise.h``, and the FMI 2.0 and 3.0
headers of Reference-FMUs v0.0.39 in ``include/``. Those of the FMU's version, with
``config.h``, go into its ``sources/``, so that an importer can rebuild it (``fmpy compile``).

Build: :func:`~pdo_fmu.fmi.packaging.compile_shared_library` (``-std=c99 -O2 -fPIC
-shared -fvisibility=hidden -ffp-contract=off``, no -ffast-math, ``-lm``); with
``-DPDO_PIN_GLIBC`` the libm symbols that glibc 2.29 re-versioned are bound to their
old versions, so the binaries load on older Linux. That is the host platform's binary;
``platforms=`` adds the others (:mod:`pdo_fmu.fmi.platforms`: zig cc from the same
``sources/``, the FMI 2.0 ``darwin64`` one universal dylib), every one checked for what it
needs and exports (docs/platforms.md); the sources, the descriptions and the GUID do not
depend on the platforms.
"""

from __future__ import annotations

import re
import tempfile
import uuid
from collections.abc import Sequence
from pathlib import Path

from .._version import __version__
from ..core import readout
from ..core.interface import CLOCKS, ScalarVariable, expand
from ..core.limits import (
    DEFAULTS,
    IMPULSE_LIMIT,
    INPUT_LIMITS,
    LIMITS,
    MAX_DELAY,
    PROFILE_POINTS,
    STEP_MAX,
    STEP_TOLERANCE,
    check,
    default_Ts,
)
from ..core.modes import cantilever_roots
from ..physics.params import PDOParams
from .model_description2 import model_description_xml
from .model_description3 import build_description_xml, model_description3_xml, variables3
from .packaging import (
    GLUE_HEADERS,
    NAMESPACE,
    WARNING_FLAGS,
    BuiltFMUs,
    c_sources,
    check_counter,
    check_fmi,
    compile_shared_library,
    digest,
    find_compiler,
    fmi_header_files,
    native_text,
    write_zip,
)
from .platforms import (
    binary_layout,
    binary_problems,
    compile_binary,
    host_platform,
    parse_platforms,
    zig_command,
)
from .ssp import COUNTER_SSP, write_ssp

__all__ = ["build_native_fmus", "config_header"]


def _input_bound(model: str, var: ScalarVariable) -> float:
    """Largest |value| of a Real input beyond finiteness (pdo_fmu.core.limits.INPUT_LIMITS), 0
    if none: the impulse |J| <= IMPULSE_LIMIT keeps every velocity jump, its energy and the
    tallies finite (docs/design.md §5, decision 20)."""
    limit = INPUT_LIMITS.get(var.name)
    if var.row.causality != "input" or limit is None:
        return 0.0
    if limit.lo != -limit.hi or limit.lo_open or limit.hi_open:
        raise ValueError(f"INPUT_LIMITS[{var.name!r}] = {limit!r} is invalid for the native "
                         "build: allowed a closed range -b <= value <= b")
    return float(limit.hi)


_CAUSALITY = {"parameter": "CAUSALITY_PARAMETER", "calculatedParameter": "CAUSALITY_CALCULATED",
              "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT"}


def _runtime_sources(model: str, fmi: int = 2) -> dict[str, str]:
    """File name → text of the hand-written C sources an FMU of ``model`` carries."""
    files = {name: native_text(name) for name in (*c_sources(model, fmi), *GLUE_HEADERS[fmi])}
    files.update(fmi_header_files(fmi))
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
    check_fmi(fmi, clocks)
    table = expand(model, n_modes)
    rows = {var.row.name: var.row for var in table}
    params = [var for var in table if var.row.causality == "parameter"]
    slot = {var.value_reference: k for k, var in enumerate(params)}
    out = [f"/* config.h of {model}: generated by pdo_fmu.fmi.build_native (pdo-fmu "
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
    if model == "FrequencyCounter":
        out += _readout_constants()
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


def _readout_constants() -> list[str]:
    """The FrequencyCounter's constants: GATE_MAX and the literals of pdo_fmu.core.readout
    (its polynomials, 2/pi, the capture margin) as bit-exact hex floats, so that the C mirror
    computes with readout's own numbers."""
    out = [f"#define GATE_MAX {int(LIMITS['gate'].hi)} /* largest gate (samples) */"]
    for name, coeffs in (("SIN", readout._SIN), ("COS", readout._COS),
                         ("ATAN", readout._ATAN)):
        values = ", ".join(_hex(c) for c in coeffs)
        out += [f"#define READOUT_N_{name} {len(coeffs)}",
                f"static const double READOUT_{name}[READOUT_N_{name}] = {{{values}}};"]
    out += [f"#define READOUT_TWO_OVER_PI {_hex(readout._TWO_OVER_PI)}",
            f"#define READOUT_MARGIN {_hex(readout._MARGIN)}"]
    return out


_KIND3 = {"time": "KIND3_TIME", "elements": "KIND3_ELEMENTS", "structural": "KIND3_STRUCTURAL",
          "clock": "KIND3_CLOCK"}


def _config3(model: str, n_modes: int, clocks: bool) -> list[str]:
    """The FMI 3 section of config.h (the FMI 3 contract, docs/design.md §6)."""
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


def _guid(model: str, n_modes: int, fmi: int = 2, clocks: bool = False) -> str:
    """The GUID (FMI 2.0) or instantiationToken (FMI 3.0, in braces): a uuid5 hash of the
    sources and config.h, so that a binary never meets a description of another build."""
    sources = _runtime_sources(model, fmi)
    body = config_header(model, n_modes, fmi=fmi, clocks=clocks)
    tag = f"native:{model}:" if fmi == 2 else f"native3:{model}:{int(clocks)}:"
    guid = str(uuid.uuid5(NAMESPACE, tag + digest(
        body, *(f"{name}\0{text}" for name, text in sorted(sources.items())))))
    return guid if fmi == 2 else "{" + guid + "}"


def _binaries(model: str, fmi: int, src: Path, tmp: Path,
              platforms: tuple[str, ...]) -> dict[str, bytes]:
    """Archive name → bytes of every binary of the FMU (:func:`~pdo_fmu.fmi.platforms.
    binary_layout`): the host platform's from the host's C compiler (as every build), the
    others cross-built by zig cc from the same ``sources/``; each checked by
    :func:`~pdo_fmu.fmi.platforms.binary_problems` (docs/platforms.md).

    Raises
    ------
    RuntimeError
        When a compiler fails or warns, or a binary breaks a rule of docs/platforms.md.
    """
    host = host_platform()
    files = [src / name for name in c_sources(model, fmi)]
    out: dict[str, bytes] = {}
    for k, (name, tuples) in enumerate(binary_layout(model, platforms, fmi).items()):
        if tuples == (host,):
            lib = compile_shared_library(files, [src], tmp / Path(name).name,
                                         flags=["-DPDO_PIN_GLIBC"], what=model)
        else:
            lib = compile_binary(tuples, files, [src], tmp / f"cross{k}" / Path(name).name,
                                 flags=WARNING_FLAGS)
        problems = binary_problems(tuples, lib, fmi)
        if problems:
            raise RuntimeError(f"{name} of {model} is invalid: {'; '.join(problems)} (allowed "
                               "what docs/platforms.md lists for its platform)")
        out[name] = lib.read_bytes()
    return out


def _one(model: str, n_modes: int, out: Path, fmi: int = 2, clocks: bool = False,
         platforms: tuple[str, ...] | None = None) -> Path:
    guid = _guid(model, n_modes, fmi, clocks)
    sources = _runtime_sources(model, fmi)
    sources["config.h"] = config_header(model, n_modes, guid, fmi=fmi, clocks=clocks)
    if fmi == 3:
        sources["buildDescription.xml"] = build_description_xml(model).decode()
        description = model_description3_xml(model, n_modes, guid, clocks)
    else:
        description = model_description_xml(model, n_modes, guid)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_native_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text)
        binaries = _binaries(model, fmi, src, Path(tmp), platforms or (host_platform(),))
        entries = {"modelDescription.xml": description, **binaries,
                   **{f"sources/{name}": text.encode() for name, text in sources.items()}}
    return write_zip(out / f"{model}.fmu", entries)


def build_native_fmus(out: str | Path = "build-native", n_modes: int = 2, *, fmi: int = 2,
                      clocks: bool = False,
                      platforms: str | Sequence[str] | None = None,
                      counter: bool = False) -> BuiltFMUs:
    """Build native ``ModalBeam.fmu`` and ``PulseController.fmu`` into ``out`` (FMI 2.0:
    also ``PDO.ssp``); with ``counter`` also ``FrequencyCounter.fmu`` (FMI 2.0: and
    ``PDOCounter.ssp``).

    Parameters
    ----------
    out : str or Path
        Output folder (created if missing).
    n_modes : int
        Number of beam modes M fixed in the ModalBeam FMU (1 … 100).
    fmi : int
        FMI major version: 2 (FMI 2.0, the default) or 3 (FMI 3.0, docs/design.md §6: array
        variables, binaries/x86_64-linux/, sources/buildDescription.xml).
    clocks : bool
        FMI 3.0 only: the clocked variant (the controller's input clock ``sample``, the
        beam's ``kick``, ``hasEventMode="true"``); without, Step Mode with the FMI 2.0
        semantics.
    platforms : str or sequence of str, optional
        The FMI 3.0 platform tuples each FMU gets a binary for, or ``"all"``
        (:func:`~pdo_fmu.fmi.platforms.parse_platforms`; a comma-separated string too);
        default the host's only. The host's is compiled by the host's C compiler, the
        others by zig cc (docs/platforms.md).
    counter : bool
        Also the read-out FMU ``FrequencyCounter`` (not with ``clocks``: it has no clock).

    Returns
    -------
    BuiltFMUs
        The paths; ``ssp`` is None for ``fmi=3`` (PDO.ssp binds FMI 2.0 scalar names such
        as ``x0[1]``, which an FMI 3.0 FMU has not).

    Raises
    ------
    ValueError
        For ``fmi`` other than 2 or 3, ``clocks`` without ``fmi=3``, ``counter`` with
        ``clocks``, or an unknown platform.
    PrerequisiteError
        Without a C compiler (:func:`~pdo_fmu.fmi.packaging.find_compiler`) for the host's
        binary, or without zig (:func:`~pdo_fmu.fmi.platforms.zig_command`) for the others.
    RuntimeError
        When a compiler fails or warns, or a binary breaks a rule of docs/platforms.md.
    """
    check_fmi(fmi, clocks)
    check_counter(counter, clocks)
    m = int(check("n_modes", n_modes))
    chosen = parse_platforms(platforms)
    # the tools before anything is built
    if host_platform() in chosen:
        find_compiler()
    cross = [name for name in chosen if name != host_platform()]
    if cross:
        zig_command(f"--platforms {','.join(cross)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    beam = _one("ModalBeam", m, out, fmi, clocks, chosen)
    ctrl = _one("PulseController", m, out, fmi, clocks, chosen)
    ssp = write_ssp(out / "PDO.ssp", beam, ctrl, PDOParams(n_modes=m)) if fmi == 2 else None
    if not counter:
        return BuiltFMUs(beam=beam, controller=ctrl, ssp=ssp, n_modes=m)
    cnt = _one("FrequencyCounter", m, out, fmi, clocks, chosen)
    ssp3 = write_ssp(out / COUNTER_SSP, beam, ctrl, PDOParams(n_modes=m),
                     counter=cnt) if fmi == 2 else None
    return BuiltFMUs(beam=beam, controller=ctrl, ssp=ssp, n_modes=m, counter=cnt,
                     ssp_counter=ssp3)
