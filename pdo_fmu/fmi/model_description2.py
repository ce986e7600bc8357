"""The FMI 2.0 modelDescription.xml of the native FMUs, generated from the interface table.

The variables of :func:`pdo_fmu.core.interface.expand` with value references,
causality, variability, initial and start (Real starts with ``repr``; output starts
are the outputs of the default model of the Python core,
:func:`pdo_fmu.fmi.interface.default_outputs`), the capability flags
(:data:`pdo_fmu.core.slave_support.CAPABILITIES`, as the pythonfmu FMUs), ModelStructure
(:func:`pdo_fmu.core.slave_support.add_model_structure`, also the pythonfmu FMUs': outputs
with ``depends_on``, n_modes as initial unknown), the units, LogCategories,
SourceFiles and the DefaultExperiment of the table
(:data:`pdo_fmu.core.interface.DEFAULT_EXPERIMENT`: 100 sampling periods stepped by the
default Ts, so each FMU runs alone in ``fmpy.simulate_fmu``); docs/design.md §2.
"""

from __future__ import annotations

from xml.etree import ElementTree as ET

from .._version import __version__
from ..core.interface import DEFAULT_EXPERIMENT, MODELS, ScalarVariable, expand, feedthrough
from ..core.slave_support import CAPABILITIES, add_model_structure, add_units
from .interface import default_outputs
from .packaging import c_sources

__all__ = ["LOG_CATEGORIES", "model_description_xml"]

#: Log categories of the native FMUs (FMI 2.0 status names; model_description3 writes the
#: FMI 3.0 ones): the names the C runtime logs under (runtime.c, rt_category).
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
)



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
    for name in c_sources(model, 2):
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
    add_model_structure(root, feedthrough(model))
    ET.indent(root, space="\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root) + b"\n"
