"""The closed loop as an SSP 1.0 archive (``PDO.ssp``): both FMUs, both connections, parameters.

The three-component variant (``PDOCounter.ssp``, :data:`COUNTER_SSP`) adds the read-out
``FrequencyCounter`` as a third component ``counter`` fed by the controller's bit
(beam → controller → counter; docs/design.md §3).

Connectors and parameter bindings come from the interface table
(:mod:`pdo_fmu.fmi.interface`); the archive is written by
:func:`~pdo_fmu.fmi.packaging.write_zip` (reproducible bytes). ``tests/fmi/test_ssp.py``
validates the SystemStructure.ssd against the SSP 1.0 schema.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, tostring

from ..physics.params import PDOParams
from .interface import connectors, parameter_values
from .packaging import write_zip

__all__ = ["write_ssp", "PARAMETER_SET", "COUNTER_SSP"]

#: The file name of the three-component SSP (beam → controller → counter).
COUNTER_SSP = "PDOCounter.ssp"

#: Name of the one parameter set of the loop: every component's ParameterBindings carry
#: it, so an engine that applies only a named set (ecos: ``init(parameter_set="PDO")``)
#: binds the parameters of both FMUs.
PARAMETER_SET = "PDO"
_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_COMPONENTS = (("beam", "ModalBeam"), ("controller", "PulseController"))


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


def _component(elements: Element, name: str, model: str, p: PDOParams,
               values: dict[str, float | int] | None = None) -> None:
    comp = SubElement(elements, "ssd:Component", name=name,
                      type="application/x-fmu-sharedlibrary", source=f"resources/{model}.fmu")
    cons = SubElement(comp, "ssd:Connectors")
    for cname, kind, typ in connectors(model, p.n_modes):
        c = SubElement(cons, "ssd:Connector", name=cname, kind=kind)
        SubElement(c, f"ssc:{typ}")
    _parameter_set(SubElement(comp, "ssd:ParameterBindings"), PARAMETER_SET,
                   {**parameter_values(model, p), **(values or {})})


def write_ssp(path: Path, beam: Path, controller: Path, p: PDOParams,
              n_samples: int = 10_000, *, counter: Path | None = None,
              counter_values: dict[str, float | int] | None = None) -> Path:
    """Write the closed loop of ``beam`` and ``controller`` as an SSP 1.0 archive.

    The ParameterValues bind the case ``p`` (default: the paper's Fig. 4 case
    with σ = +1), written with ``repr`` so that every double round-trips; the
    DefaultExperiment covers ``n_samples`` sampling periods. With ``counter`` (a
    FrequencyCounter FMU) the system has a third component ``counter`` whose input ``b``
    is the controller's ``b``, with Ts of ``p`` and the table's starts for the rest, or
    ``counter_values`` by name (e.g. ``{"gate": 100}``).
    """
    root = Element("ssd:SystemStructureDescription", {
        "xmlns:ssc": _SSC, "xmlns:ssd": _SSD, "xmlns:ssv": _SSV, "version": "1.0",
        "name": "PDO"})
    system = SubElement(root, "ssd:System", name="PDO",
                        description="Pulsed Digital Oscillator: MEMS cantilever in a 1-bit loop")
    elements = SubElement(system, "ssd:Elements")
    for name, model in _COMPONENTS:
        _component(elements, name, model, p)
    if counter is not None:
        _component(elements, "counter", "FrequencyCounter", p, counter_values)
    conns = SubElement(system, "ssd:Connections")
    SubElement(conns, "ssd:Connection", startElement="beam", startConnector="y",
               endElement="controller", endConnector="y")
    SubElement(conns, "ssd:Connection", startElement="controller", startConnector="impulse",
               endElement="beam", endConnector="impulse")
    if counter is not None:
        SubElement(conns, "ssd:Connection", startElement="controller", startConnector="b",
                   endElement="counter", endConnector="b")
    SubElement(root, "ssd:DefaultExperiment", startTime="0.0",
               stopTime=repr(n_samples * p.Ts))
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8")
    files = {"SystemStructure.ssd": xml, "resources/ModalBeam.fmu": beam.read_bytes(),
             "resources/PulseController.fmu": controller.read_bytes()}
    if counter is not None:
        files["resources/FrequencyCounter.fmu"] = counter.read_bytes()
    return write_zip(path, files)
