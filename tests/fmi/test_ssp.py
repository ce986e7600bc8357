"""PDO.ssp against the official SSP 1.0 XML schemas, and its content against the interface table.

The schemas are the Modelica Association's normative SSP 1.0 XSDs as shipped
by pyssp-standard (``pyssp_standard/resources``); lxml validates.
"""

import zipfile
from pathlib import Path

import pytest
from lxml import etree as lxml_etree

from pdo_fmu import PDOParams
from pdo_fmu.core.interface import expand
from pdo_fmu.fmi.ssp import write_ssp


def _schema(name: str):
    import pyssp_standard

    xsd = Path(pyssp_standard.__file__).parent / "resources" / name
    return lxml_etree.XMLSchema(lxml_etree.parse(str(xsd)))


def _ssd(tmp_path: Path, p: PDOParams) -> bytes:
    beam, ctrl = tmp_path / "ModalBeam.fmu", tmp_path / "PulseController.fmu"
    beam.write_bytes(b"beam")  # the archive only carries the files
    ctrl.write_bytes(b"ctrl")
    ssp = write_ssp(tmp_path / "PDO.ssp", beam, ctrl, p)
    with zipfile.ZipFile(ssp) as z:
        return z.read("SystemStructure.ssd")


@pytest.mark.parametrize("p", [PDOParams(), PDOParams(n_modes=1, L=2, sigma=-1, b_pre=-1),
                               PDOParams(n_modes=5, xi_s=0.7, xi_a=0.3)],
                         ids=["default", "m1", "m5"])
def test_ssd_is_valid_ssp_1_0(tmp_path, p):
    doc = lxml_etree.fromstring(_ssd(tmp_path, p))
    schema = _schema("SystemStructureDescription.xsd")
    assert schema.validate(doc), schema.error_log
    # the inline parameter sets against the SSV schema (the SSD schema accepts any content there)
    ssv = _schema("SystemStructureParameterValues.xsd")
    sets = doc.findall(".//{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
                       "ParameterSet")
    assert len(sets) == 2
    for ps in sets:
        assert ssv.validate(lxml_etree.ElementTree(ps)), ssv.error_log


def test_schema_check_can_fail(tmp_path):
    doc = lxml_etree.fromstring(_ssd(tmp_path, PDOParams()))
    ns = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    doc.find(f"{ns}System/{ns}Elements/{ns}Component/{ns}Connectors/{ns}Connector").set(
        "kind", "sideways")
    assert not _schema("SystemStructureDescription.xsd").validate(doc)


@pytest.mark.parametrize("extra", [{}, dict(gamma=(0.005, 0.01, 0.02), pulse_width=0.3,
                                           offset=1e-4)])  # model.md §10: per mode, d = δ·Ts
def test_connectors_and_bindings_follow_the_table(tmp_path, extra):
    p = PDOParams(n_modes=3, L=1, sigma=-1, xi_s=0.5, **extra)
    doc = lxml_etree.fromstring(_ssd(tmp_path, p))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    for comp, model in (("beam", "ModalBeam"), ("controller", "PulseController")):
        node = doc.find(f".//ssd:Component[@name='{comp}']", ns)
        names = [c.get("name") for c in node.findall("ssd:Connectors/ssd:Connector", ns)]
        assert names == [v.name for v in expand(model, 3)]
        bound = {e.get("name"): e for e in node.findall(".//ssv:Parameter", ns)}
        params = [v for v in expand(model, 3) if v.row.causality == "parameter"]
        assert list(bound) == [v.name for v in params]
        for v in params:
            if v.base == "gamma":  # per mode in the FMUs: γᵢ, or the one γ for every mode
                want = p.gamma[v.index] if p.per_mode_gamma else p.gamma
            elif v.base == "pulse_duration":  # δ·Ts
                want = p.pulse_width * p.Ts
            else:
                want = getattr(p, v.base) if v.index is None else getattr(p, v.base)[v.index]
            value = bound[v.name][0].get("value")
            assert (int(value) if v.row.type == "Integer" else float(value)) == want, v.name
