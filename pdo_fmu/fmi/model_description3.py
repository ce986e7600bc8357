"""FMI 3.0 modelDescription.xml and buildDescription.xml of the native FMUs (docs/design.md §6).

Everything is generated from the interface table (:data:`pdo_fmu.core.interface.TABLE`,
:func:`~pdo_fmu.core.interface.expand`) and the limits, as the FMI 2.0 description of
:mod:`pdo_fmu.fmi.model_description2`; no variable is listed by hand here. The layout
(docs/design.md §2 and §6, the FMI 3 contract):

- value reference 0: ``time``, the independent variable (FMI 3.0 requires exactly one);
- table row r (0-based) → one FMI 3 variable with value reference r + 1; an array row is
  one array variable (``<Dimension>``), Real → ``<Float64>``, Integer → ``<Int32>``,
  except ModalBeam's ``n_modes``: ``<UInt64 causality="structuralParameter"
  variability="fixed" start="M">`` that the per-mode dimensions refer to;
- with clocks: the clock is the last variable, value reference len(TABLE[model]) + 1
  (:data:`pdo_fmu.core.interface.CLOCKS`): the controller's input clock ``sample``
  (time-based periodic, ``fixed``, interval = Ts) clocks its outputs ``b`` and
  ``impulse``; the beam's input clock ``kick`` (``triggered``) clocks its input ``impulse``.

The same list (:func:`variables3`) gives the ``VARIABLES3[]`` section of the FMI 3
``config.h`` (:func:`pdo_fmu.fmi.build_native.config_header`), so the XML and the C
glue cannot disagree on a value reference. The decisions the contract leaves to the
standard are taken by FMI 3.0.2 (tag v3.0.2 of modelica/fmi-standard) and written next
to the code they shape, with the section (§) of that standard.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from xml.etree import ElementTree as ET

from .._version import __version__
from ..core.interface import (
    CLOCKS,
    DEFAULT_EXPERIMENT,
    MODELS,
    TABLE,
    ScalarVariable,
    Variable,
    expand,
)
from ..core.limits import PROFILE_POINTS
from ..core.slave_support import CAPABILITIES
from .interface import default_outputs
from .model_description2 import LOG_CATEGORIES
from .packaging import RESULT_FLAGS, c_sources

__all__ = ["Variable3", "variables3", "model_description3_xml", "build_description_xml",
           "STRUCTURAL"]

#: The table row that becomes the structural parameter M (FMI 3.0 §2.4.7.2: a Dimension's
#: valueReference must name a UInt64 structural parameter or constant).
STRUCTURAL = "n_modes"


_TIME_DESCRIPTION = "time tau of eq. (3) (dimensionless), the independent variable"


@dataclass(frozen=True)
class Variable3:
    """One FMI 3 variable: ``time``, a table row (scalar or array) or the clock."""

    name: str
    value_reference: int  #: its FMI 3 value reference (= index in :func:`variables3`)
    kind: str  #: "time", "elements", "structural" or "clock" (KIND3_* of model.h)
    first: int  #: FMI-2-style scalar value reference of element 0 (0 for time and clock)
    count: int  #: number of scalar elements (1 for scalars, time and the clock)
    row: Variable | None  #: the table row (None for time and the clock)
    elements: tuple[ScalarVariable, ...]  #: its scalar elements in element order
    clocked: bool = False  #: clocked by the model's clock (clocked variant)


def variables3(model: str, n_modes: int, clocks: bool) -> list[Variable3]:
    """The FMI 3 variables of ``model`` (M = ``n_modes``) in value-reference order.

    Value reference 0 is ``time``, table row r has r + 1, the clock (``clocks`` only)
    len(TABLE[model]) + 1; ``first``/``count`` locate a row's elements in
    :func:`pdo_fmu.core.interface.expand` (so element k is FMI-2-style scalar first + k).
    """
    scalars = expand(model, n_modes)  # raises for an unknown model
    clock = CLOCKS[model] if clocks else None
    out = [Variable3("time", 0, "time", 0, 1, None, ())]
    for row in TABLE[model]:
        elements = tuple(var for var in scalars if var.base == row.name)
        kind = "structural" if row.name == STRUCTURAL else "elements"
        clocked = clock is not None and row.causality == clock.clocked_causality
        out.append(Variable3(row.name, len(out), kind, elements[0].value_reference,
                             len(elements), row, elements, clocked))
    if clock is not None:
        out.append(Variable3(clock.name, len(out), "clock", 0, 1, None, ()))
    return out


def _generic(row: Variable, clocked: bool = False) -> str:
    """The row's description for the whole array: ``{i}`` as i = 1 ... M, ``{xi}`` (any
    format spec) as xi_k at the profile points; the clocked variant's text where it differs."""
    if clocked and row.clocked is not None:
        text = row.clocked
    else:
        text = re.sub(r"\{i\}", "i", row.description)
        text = re.sub(r"\{xi(?::[^}]*)?\}", "xi_k", text)
        if row.shape == "modes":
            text += " (element i = 1 ... M)"
        elif row.shape == "profile":
            points = ", ".join(f"{x:.1f}" for x in PROFILE_POINTS)
            text += f" (element k = 1 ... {len(PROFILE_POINTS)} at xi_k = {points})"
    if row.allowed is not None:
        name = row.name if row.shape == "scalar" else f"{row.name}[i]"
        text += f"; allowed {row.allowed.describe(name)}"
    return text


def _number(row: Variable, value: float | int) -> str:
    return repr(float(value)) if row.type == "Real" else str(int(value))


def _start(var: Variable3, outputs: dict[str, float | int]) -> str | None:
    """The start attribute: parameters and inputs their table start, outputs the values of
    the default model (as the FMI 2.0 build), arrays as a space-separated list."""
    row = var.row
    if row is None or row.name == STRUCTURAL:
        return None
    if row.causality == "output":
        values = [outputs[el.name] for el in var.elements]
    else:
        values = [el.start for el in var.elements]
    if any(v is None for v in values):
        return None
    return " ".join(_number(row, v) for v in values)  # type: ignore[arg-type]


# FMI 2.0 capability flag → its FMI 3.0 name (FMI 3.0 §4.3.1, fmi3CoSimulation); None: the
# flag has no FMI 3.0 counterpart (canInterpolateInputs: FMI 3.0 expresses input
# interpolation with recommendedIntermediateInputSmoothness, whose default 0 we keep).
_FMI3_FLAG = {
    "needsExecutionTool": "needsExecutionTool",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "canInterpolateInputs": None,
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
}


def capabilities3(clocks: bool) -> dict[str, str]:
    """The FMI 3.0 CoSimulation flags: those of both FMI 2.0 backends
    (:data:`pdo_fmu.core.slave_support.CAPABILITIES`, renamed) and the FMI 3.0 ones.

    Raises
    ------
    KeyError
        For an FMI 2.0 flag without a known FMI 3.0 name (add it to ``_FMI3_FLAG``).
    """
    flags = {_FMI3_FLAG[key]: value for key, value in CAPABILITIES.items()
             if _FMI3_FLAG[key] is not None}
    # FMI 3.0 §4.3.1: no intermediate update and no early return (every doStep completes
    # or is refused); Event Mode only where clocks need it (plain: Step Mode only).
    flags.update({
        "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "true" if clocks else "false",
        "providesEvaluateDiscreteStates": "false",
    })
    return flags  # type: ignore[return-value]


def _log_categories() -> tuple[tuple[str, str], ...]:
    """The log categories of the FMI 2.0 native build, the status names of FMI 3.0
    (the shared C runtime logs under the same names in both)."""
    return tuple((name, text.replace("fmi2", "fmi3")) for name, text in LOG_CATEGORIES)


def _add_units3(root: ET.Element, variables: ET.Element, units: dict[str, str]) -> None:
    """UnitDefinitions right after <CoSimulation> (the FMI 3.0 schema's order, as in FMI
    2.0) and ``unit=`` on the Float64 elements themselves: FMI 3.0 has no <Real> child,
    which is why :func:`pdo_fmu.core.slave_support.add_units` (FMI 2.0) does not fit."""
    defs = ET.Element("UnitDefinitions")
    for name in sorted(set(units.values())):
        ET.SubElement(defs, "Unit", name=name)
    cosim = root.find("CoSimulation")
    assert cosim is not None
    root.insert(list(root).index(cosim) + 1, defs)
    for el in variables:
        if el.tag == "Float64" and el.get("name") in units:
            el.set("unit", units[el.get("name", "")])


def model_description3_xml(model: str, n_modes: int, token: str, clocks: bool) -> bytes:
    """The FMI 3.0 modelDescription.xml of the native ``model`` FMU (M = ``n_modes``).

    Parameters
    ----------
    model : str
        ``ModalBeam`` or ``PulseController``.
    n_modes : int
        Number of beam modes M (the start, min and max of the structural parameter).
    token : str
        The instantiationToken (the one in config.h).
    clocks : bool
        The clocked variant (input clock, clocked variables, ``hasEventMode="true"``).
    """
    outputs = default_outputs(model, n_modes)
    table = variables3(model, n_modes, clocks)
    vr = {var.name: var.value_reference for var in table}
    clock = CLOCKS[model] if clocks else None
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model,
        "description": MODELS[model] + (f" {clock.model_note}" if clock else ""),
        "author": "pdo-fmu",
        "generationTool": f"pdo-fmu {__version__} (native C runtime, FMI 3.0)",
        "instantiationToken": token, "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": model, **capabilities3(clocks)})
    cats = ET.SubElement(root, "LogCategories")
    for name, text in _log_categories():
        ET.SubElement(cats, "Category", name=name, description=text)
    # runs alone in fmpy.simulate_fmu with its defaults (docs/design.md §3)
    ET.SubElement(root, "DefaultExperiment",
                  {key: repr(float(value)) for key, value in DEFAULT_EXPERIMENT.items()})
    variables = ET.SubElement(root, "ModelVariables")
    units: dict[str, str] = {}
    # Document order: time, the structural parameter, then the rest by value reference.
    # FMI 3.0 identifies variables by value reference only (the order is free), but fmusim
    # 0.0.39 (the reference importer) resolves a Dimension's valueReference while it is still
    # reading the list and crashes on a variable declared later (as Reference-FMUs'
    # StateSpace, the structural parameters come before the arrays that use them).
    for var in sorted(table, key=lambda v: {"time": 0, "structural": 1}.get(v.kind, 2)):
        row = var.row
        if var.kind == "time":
            # FMI 3.0 §2.4.7.4: causality independent, no initial, no start
            ET.SubElement(variables, "Float64", {
                "name": "time", "valueReference": "0", "description": _TIME_DESCRIPTION,
                "causality": "independent", "variability": "continuous"})
            units["time"] = "1"
            continue
        if var.kind == "clock":
            assert clock is not None
            # FMI 3.0.2 §2.4.7.5 intervalDecimal, as corrected by modelica/fmi-standard#2069:
            # required only for constant clocks, optional for fixed ones. The sampling
            # clock's interval is the parameter Ts, known only once it is set, so it has no
            # intervalDecimal: then the importer "must use fmi3GetInterval and fmi3GetShift to
            # retrieve the Clock interval and shift in InitializationMode because they depend
            # on fixed parameters" (§2.2.9.1, fixed periodic Clock). A triggered clock has
            # no interval. No priority: it is for Scheduled Execution only (§2.4.7.5).
            ET.SubElement(variables, "Clock", {
                "name": clock.name, "valueReference": str(var.value_reference),
                "description": clock.description, "causality": "input",
                "variability": "discrete", "intervalVariability": clock.interval_variability})
            continue
        assert row is not None
        if var.kind == "structural":
            # M is fixed when the FMU is built: min = max = start says so in the XML
            # (§2.4.7.2: changes of dimension sizes are constrained by min/max)
            ET.SubElement(variables, "UInt64", {
                "name": row.name, "valueReference": str(var.value_reference),
                "description": _generic(row), "causality": "structuralParameter",
                "variability": "fixed", "start": str(n_modes), "min": str(n_modes),
                "max": str(n_modes)})
            continue
        attrib = {"name": row.name, "valueReference": str(var.value_reference),
                  "description": _generic(row, var.clocked), "causality": row.causality,
                  "variability": "discrete" if var.clocked else row.variability}
        if var.clocked:
            attrib["clocks"] = str(vr[clock.name])  # type: ignore[union-attr]
        # initial only where FMI 3.0's default (§2.4.7.5, table-definition-initial) is not
        # ours: outputs default to calculated, ours are exact with the default model's
        # values as start (as in FMI 2.0). Clocked outputs too: exact is allowed for
        # discrete outputs, so they are knowns (defined values) before the first tick and
        # not InitialUnknowns (§2.4.9: declaring a clocked variable there is optional).
        if row.causality == "output":
            attrib["initial"] = "exact"
        start = _start(var, outputs)
        if start is not None:
            attrib["start"] = start
        el = ET.SubElement(variables, "Float64" if row.type == "Real" else "Int32", attrib)
        if row.type == "Real":
            units[row.name] = row.unit
        if row.shape == "modes":
            ET.SubElement(el, "Dimension", valueReference=str(vr[STRUCTURAL]))
        elif row.shape == "profile":
            ET.SubElement(el, "Dimension", start=str(var.count))
    _add_units3(root, variables, units)
    structure = ET.SubElement(root, "ModelStructure")
    for var in table:
        if var.row is None or var.row.causality != "output":
            continue
        # FMI 3.0 §2.4.9: every output, dependencies as value references; "all dependencies
        # must be listed, also the dependencies of clocked variables on their clocks". The
        # beam's outputs do not list the kick: it changes the state (in
        # fmi3UpdateDiscreteStates), not the output function. No ClockedState: no clocked
        # variable is exposed with a previous value. No InitialUnknown: every output is
        # initial="exact" and there is no calculatedParameter (M is structural).
        deps = ([vr[clock.name]] if var.clocked and clock else []) + [
            vr[name] for name in var.row.depends_on]
        attrib = {"valueReference": str(var.value_reference),
                  "dependencies": " ".join(str(d) for d in deps)}
        if deps:
            attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
        ET.SubElement(structure, "Output", attrib)
    ET.indent(root, space="\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root) + b"\n"


def build_description_xml(model: str) -> bytes:
    """``sources/buildDescription.xml`` of the native FMI 3 ``model`` FMU (FMI 3.0 §2.4.10).

    One BuildConfiguration without platform (the fallback for every platform), one
    SourceFileSet: the C files compiled together (glue, shared runtime, model), C99, the
    include directory ``.`` (``sources/``, where config.h and the headers are), and as
    compiler options the flags of :data:`pdo_fmu.fmi.packaging.CFLAGS` the bits depend on
    (``-ffp-contract=off``: no fused multiply-add); the C math library as an external
    library. No preprocessor
    definition: ``PDO_PIN_GLIBC`` only pins old glibc symbol versions of our release
    binaries, an importer's rebuild needs none.
    """
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model,
                           description=f"{model}: native C runtime of pdo-fmu {__version__}")
    files = ET.SubElement(config, "SourceFileSet", language="C99",
                          compilerOptions=" ".join(RESULT_FLAGS))
    for name in c_sources(model, fmi=3):
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(files, "IncludeDirectory", name=".")
    ET.SubElement(config, "Library", name="m", external="true",
                  description="the C math library (link with -lm)")
    ET.indent(root, space="\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root) + b"\n"
