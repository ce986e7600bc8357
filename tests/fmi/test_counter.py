"""The read-out FMU FrequencyCounter on every backend, and the three-component system.

References: pdo_fmu.core.readout (count_run, demod_run) applied to the bits of the
closed-form map (pdo_fmu.physics.pdo_map), an implementation independent of the FMUs'
gate bookkeeping; the pair's own co-simulation without the counter. Every backend: pythonfmu
(FMI 2.0), native FMI 2.0 and native FMI 3.0 (plain). The FMUs run in child processes
(tests.harness.isolated); the error cases speak to the bare binary (tests.harness.raw_fmu).
"""

import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree as lxml_etree

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.core import readout
from pdo_fmu.core.counter import FrequencyCounterModel
from pdo_fmu.core.interface import expand
from pdo_fmu.fmi.builds import build
from pdo_fmu.fmi.ssp import COUNTER_SSP
from tests.harness.isolated import run_isolated

#: backend → the build() arguments of its variant
VARIANTS = {"pythonfmu": dict(backend="pythonfmu"), "native": dict(backend="native"),
            "native3": dict(backend="native", fmi=3)}
N, GATE = 3000, 100


@pytest.fixture(scope="module")
def counter_builds(tmp_path_factory):
    """The three variants built with the counter (lazily, once per module)."""
    cache = {}

    def get(variant):
        if variant not in cache:
            cache[variant] = build(tmp_path_factory.mktemp(f"counter_{variant}"), 2,
                                   counter=True, **VARIANTS[variant])
        return cache[variant]

    return get


def reference(bits, gate, estimator):
    """readout's estimate and validity per complete gate of ``bits``."""
    g = len(bits) // gate
    if estimator == 0:
        return readout.count_run(bits[: g * gate], gate), np.ones(g, dtype=bool)
    return readout.demod_run(bits[: g * gate], gate)


# ------------------------------------------------------------------ the core model
@pytest.mark.parametrize("estimator", [0, 1])
def test_core_model_gives_readout_on_the_maps_bits(estimator):
    p = PDOParams()
    bits = np.asarray(iterate_map(p, N).bits)
    model = FrequencyCounterModel(p.Ts, GATE, estimator)
    f, valid, gates = [], [], []
    for n, b in enumerate(bits[:N]):
        model.b = int(b)
        model.step(p.Ts)
        if (n + 1) % GATE == 0:
            f.append(model.f_osc)
            valid.append(bool(model.valid))
            gates.append(model.gates)
    ref_f, ref_valid = reference(bits[:N], GATE, estimator)
    assert np.array_equal(f, ref_f) and np.array_equal(valid, ref_valid)
    assert gates == list(range(1, N // GATE + 1))
    assert model.frequency == model.f_osc / p.Ts
    assert abs(f[-1] - 0.19) < 1e-3  # f1 = 0.19 (pulling of order 1e-4, the facts)


def test_core_model_state_round_trips_mid_gate():
    p = PDOParams()
    bits = np.asarray(iterate_map(p, 1000).bits)
    a = FrequencyCounterModel(p.Ts, 64, 1)
    for b in bits[:450]:
        a.b = int(b)
        a.step(p.Ts)
    saved = a.get_state()
    b_model = FrequencyCounterModel(p.Ts, 64, 1)
    b_model.set_state(saved)
    for m in (a, b_model):
        for b in bits[450:]:
            m.b = int(b)
            m.step(p.Ts)
    assert a.get_state() == b_model.get_state()
    bad = {**saved, "bits": saved["bits"][:-1]}
    with pytest.raises(ValueError, match="bits of length"):
        b_model.set_state(bad)


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(gate=3), "gate = 3 is invalid: allowed 4 <= gate <= 1e+06"),
    (dict(gate=10**6 + 1), "gate = 1000001 is invalid"),
    (dict(estimator=2), "estimator = 2 is invalid: allowed one of 0, +1"),
    (dict(Ts=0.0), "Ts = 0.0 is invalid: allowed 0 < Ts <= 1e+06"),
])
def test_core_model_refuses_bad_parameters(kwargs, message):
    values = dict(Ts=0.5, gate=100, estimator=0) | kwargs
    with pytest.raises(ValueError, match=message.replace("+", r"\+")):
        FrequencyCounterModel(**values)


# ------------------------------------------------------- the three-component loop
def three_components(folder, p, n, substeps, values):
    """Co-simulate the pair with the counter (our master), and the pair alone (child)."""
    from pdo_fmu.fmi.master import cosimulate

    d = Path(folder)
    with_counter = cosimulate(p, n, d / "ModalBeam.fmu", d / "PulseController.fmu",
                              substeps=substeps, counter_fmu=d / "FrequencyCounter.fmu",
                              counter_values=values)
    alone = cosimulate(p, n, d / "ModalBeam.fmu", d / "PulseController.fmu", substeps=substeps)
    return with_counter, alone


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize(("estimator", "substeps"), [(0, 1), (1, 1), (1, 3)])
def test_counter_fmu_equals_readout_on_the_maps_bits(counter_builds, variant, estimator,
                                                     substeps):
    built = counter_builds(variant)
    p = PDOParams()
    res, alone = run_isolated(f"{__name__}:three_components", str(built.beam.parent), p, N,
                              substeps, {"gate": GATE, "estimator": estimator})
    bits = np.asarray(iterate_map(p, N).bits)
    s = res.samples()
    assert np.array_equal(res.b[s], bits)  # the loop's bits are the map's
    assert np.array_equal(res.b, alone.b) and np.array_equal(res.x, alone.x)  # undisturbed
    c = {name: values[s] for name, values in res.counter.items()}
    ref_f, ref_valid = reference(bits, GATE, estimator)
    ends = np.arange(1, N // GATE + 1) * GATE  # gate g is out from instant (g+1)N on
    assert np.array_equal(c["f_osc"][ends], ref_f)  # bit for bit
    assert np.array_equal(c["valid"][ends].astype(bool), ref_valid)
    assert np.array_equal(c["gates"][ends], np.arange(1, N // GATE + 1))
    assert np.array_equal(c["frequency"], c["f_osc"] / p.Ts)
    # before the first gate is complete: nothing valid, nothing counted
    assert not c["valid"][:GATE].any() and not c["gates"][:GATE].any()
    assert not c["f_osc"][:GATE].any()
    # held between gate ends
    assert np.array_equal(c["f_osc"][GATE:2 * GATE], np.full(GATE, ref_f[0]))
    # the CSV has the counter's columns last
    names = [name for name, _ in res.columns()]
    assert names[-4:] == ["f_osc", "frequency", "valid", "gates"]


def test_master_refuses_a_counter_of_another_variant_or_ts(counter_builds):
    py, n3 = counter_builds("pythonfmu"), counter_builds("native3")
    from pdo_fmu.fmi.master import cosimulate

    with pytest.raises(ValueError, match="counter_fmu = .* is invalid with the pair"):
        cosimulate(PDOParams(), 10, py.beam, py.controller, counter_fmu=n3.counter)
    with pytest.raises(ValueError, match=r"counter_values\['Ts'\] = 1.0 is invalid"):
        cosimulate(PDOParams(), 10, py.beam, py.controller, counter_fmu=py.counter,
                   counter_values={"Ts": 1.0})


# --------------------------------------------------------------- bad parameters
BAD = [("gate", 3, "gate = 3 is invalid: allowed 4 <= gate <= 1e+06"),
       ("gate", 2_000_000, "gate = 2000000 is invalid: allowed 4 <= gate <= 1e+06"),
       ("estimator", 2, "estimator = 2 is invalid: allowed one of 0, +1"),
       ("estimator", -1, "estimator = -1 is invalid"),
       ("Ts", -1.0, "Ts = -1.0 is invalid: allowed 0 < Ts <= 1e+06")]


def refusals(fmu):
    """For each bad parameter: the status of ExitInitializationMode and the log lines; then
    a bad input b (the status of the set, the lines)."""
    from tests.harness import raw_fmu

    raw = raw_fmu.RawFMU(fmu)
    out = []
    for name, value, _ in BAD:
        c = raw.new(b"bad")
        raw.enter_init(c)
        set_status = raw.set(c, name, value)
        raw_fmu.LINES.clear()
        status = raw.exit_init(c)
        out.append((set_status, status, list(raw_fmu.LINES)))
        raw.free(c)
    c = raw.new(b"input")
    assert raw.initialise(c) == raw_fmu.OK
    raw_fmu.LINES.clear()
    status = raw.set(c, "b", 2)
    out.append((raw_fmu.OK, status, list(raw_fmu.LINES)))
    raw.free(c)
    return out


@pytest.mark.parametrize("variant", VARIANTS)
def test_bad_parameters_are_refused_with_an_error_naming_them(counter_builds, variant):
    from tests.harness.raw_fmu import ERROR, OK

    got = run_isolated(f"{__name__}:refusals", str(counter_builds(variant).counter))
    for (name, value, message), (set_status, status, lines) in zip(BAD, got[:-1], strict=True):
        assert set_status == OK, (name, value)  # checked at the end of initialisation
        assert status == ERROR, (name, value, lines)
        assert any(message in line for line in lines), (message, lines)
    _, status, lines = got[-1]
    assert status == ERROR
    assert any("b = 2 is invalid: allowed -1 <= b <= 1 (an integer" in line for line in lines), \
        lines


# ------------------------------------------------------------------ FMU states
def rollback(fmu, bits, gate, estimator, ts):
    """Step the counter through ``bits``, save a state mid-gate (and serialise it), go on,
    restore it twice (the handle and the deserialised bytes) and replay: the outputs."""
    from tests.harness import raw_fmu

    raw = raw_fmu.RawFMU(fmu)
    c = raw.new(b"state")
    assert raw.initialise(c, {"Ts": ts, "gate": gate, "estimator": estimator}) == raw_fmu.OK
    names = ["f_osc", "valid", "gates"]

    def run(first, last):
        rows = []
        for n in range(first, last):
            assert raw.set(c, "b", int(bits[n])) == raw_fmu.OK
            assert raw.step(c, n * ts, ts) == raw_fmu.OK
            rows.append(raw.get(c, names)[1])
        return rows

    half = len(bits) // 2 + gate // 3
    run(0, half)
    status, handle = raw.get_state(c)
    assert status == raw_fmu.OK
    status, blob = raw.serialize(c, handle)
    assert status == raw_fmu.OK
    first = run(half, len(bits))
    assert raw.set_state(c, handle) == raw_fmu.OK
    second = run(half, len(bits))
    status, restored = raw.deserialize(c, blob)
    assert status == raw_fmu.OK and raw.set_state(c, restored) == raw_fmu.OK
    third = run(half, len(bits))
    raw.free(c)
    return first, second, third


@pytest.mark.parametrize("variant", VARIANTS)
def test_state_rollback_replays_the_same_estimates(counter_builds, variant):
    p = PDOParams()
    bits = np.asarray(iterate_map(p, 800).bits[:800])
    first, second, third = run_isolated(f"{__name__}:rollback",
                                        str(counter_builds(variant).counter), bits, 64, 1, p.Ts)
    assert first == second == third
    assert first[-1][2] == 800 // 64  # every gate counted
    f_ref, _ = reference(bits, 64, 1)
    assert first[-1][0] == pytest.approx(f_ref[-1], abs=0)


# ------------------------------------------------------------ a latched input
def gate_ends(fmu, bits, gate, estimator, ts):
    """Step the counter through ``bits``: (f_osc, valid, gates) after each gate's last bit."""
    from tests.harness import raw_fmu

    raw = raw_fmu.RawFMU(fmu)
    c = raw.new(b"latched")
    assert raw.initialise(c, {"Ts": ts, "gate": gate, "estimator": estimator}) == raw_fmu.OK
    rows = []
    for n, b in enumerate(bits):
        assert raw.set(c, "b", int(b)) == raw_fmu.OK
        assert raw.step(c, n * ts, ts) == raw_fmu.OK
        if (n + 1) % gate == 0:
            rows.append(raw.get(c, ["f_osc", "valid", "gates"])[1])
    raw.free(c)
    return rows


#: four gates of 16 at f = 0.29737396 (f·16 = 4.758, within ¼ of 5), then the loop latched:
#: the constant bits' phasor repeats, and the phase advance alone would read 5/16 "valid"
LATCHED_GATE = 16
LATCHED_BITS = np.concatenate([
    np.where(np.cos(2 * np.pi * 0.29737396 * np.arange(64) + 0.3) >= 0, 1, -1),
    np.full(10 * LATCHED_GATE, -1)])


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("estimator", [0, 1])
def test_counter_fmu_on_a_latched_input_after_acquisition(counter_builds, variant, estimator):
    rows = run_isolated(f"{__name__}:gate_ends", str(counter_builds(variant).counter),
                        LATCHED_BITS, LATCHED_GATE, estimator, PDOParams().Ts)
    f, valid, gates = (np.array(col) for col in zip(*rows, strict=True))
    ref_f, ref_valid = reference(LATCHED_BITS, LATCHED_GATE, estimator)
    assert np.array_equal(f, ref_f) and np.array_equal(valid.astype(bool), ref_valid)
    assert gates.tolist() == list(range(1, len(LATCHED_BITS) // LATCHED_GATE + 1))
    if estimator == 1:  # demodulating: acquired, then every constant gate invalid, f = 0
        assert valid[:4].all() and not valid[4:].any() and not f[4:].any()
    else:  # counting: the changes are its estimate, within 1/(2·pairs) as always (the
        # first latched gate has one, at its boundary with the carried bit)
        assert valid.all() and f[4] == 1 / 32 and not f[5:].any()


# ------------------------------------------------------------------- the SSP
def _schema(name):
    import pyssp_standard

    xsd = Path(pyssp_standard.__file__).parent / "resources" / name
    return lxml_etree.XMLSchema(lxml_etree.parse(str(xsd)))


def test_three_component_ssp_is_valid_and_connects_the_counter(counter_builds):
    built = counter_builds("native")
    assert built.ssp_counter.name == COUNTER_SSP
    with zipfile.ZipFile(built.ssp_counter) as z:
        names = set(z.namelist())
        doc = lxml_etree.fromstring(z.read("SystemStructure.ssd"))
        assert z.read("resources/FrequencyCounter.fmu") == built.counter.read_bytes()
    assert names == {"SystemStructure.ssd", "resources/ModalBeam.fmu",
                     "resources/PulseController.fmu", "resources/FrequencyCounter.fmu"}
    schema = _schema("SystemStructureDescription.xsd")
    assert schema.validate(doc), schema.error_log
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    comps = {c.get("name"): c for c in doc.findall(".//ssd:Component", ns)}
    assert list(comps) == ["beam", "controller", "counter"]
    counter = comps["counter"]
    assert counter.get("source") == "resources/FrequencyCounter.fmu"
    assert [c.get("name") for c in counter.findall(".//ssd:Connector", ns)] == [
        v.name for v in expand("FrequencyCounter")]
    params = {p.get("name"): p[0].get("value") for p in counter.findall(".//ssv:Parameter", ns)}
    assert params == {"Ts": repr(PDOParams().Ts), "gate": "1000", "estimator": "0"}
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in doc.findall(".//ssd:Connection", ns)}
    assert conns == {("beam", "y", "controller", "y"),
                     ("controller", "impulse", "beam", "impulse"),
                     ("controller", "b", "counter", "b")}
    # the pair's PDO.ssp is the same as a build without the counter
    with zipfile.ZipFile(built.ssp) as z:
        assert "resources/FrequencyCounter.fmu" not in z.namelist()


def test_builds_without_the_counter_are_unchanged_and_clocks_refuse_it(tmp_path):
    with pytest.raises(ValueError, match="counter = True with clocks = True is invalid"):
        build(tmp_path / "x", backend="native", fmi=3, clocks=True, counter=True)
    plain = build(tmp_path / "plain", backend="native")
    assert plain.counter is None and plain.ssp_counter is None
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == [
        "ModalBeam.fmu", "PDO.ssp", "PulseController.fmu"]


def descriptions(fmu):
    """The counter's modelDescription variables (name, type, causality, variability)."""
    from fmpy import read_model_description

    md = read_model_description(fmu)
    return md.fmiVersion, md.modelName, [(v.name, v.type, v.causality, v.variability)
                                         for v in md.modelVariables]


@pytest.mark.parametrize("variant", VARIANTS)
def test_model_description_is_the_table(counter_builds, variant):
    version, name, got = descriptions(str(counter_builds(variant).counter))
    assert name == "FrequencyCounter"
    types = {"Real": "Real", "Integer": "Integer"} if version == "2.0" else {
        "Real": "Float64", "Integer": "Int32"}
    want = [(v.name, types[v.row.type], v.row.causality, v.row.variability)
            for v in expand("FrequencyCounter")]
    if version == "3.0":
        want = [("time", "Float64", "independent", "continuous"), *want]
    assert got == want


@pytest.mark.slow
@pytest.mark.parametrize("flags", [["--native"], ["--fmi", "3"]], ids=["fmi2", "fmi3"])
def test_counter_is_cross_built_for_every_platform(tmp_path, flags):
    """`pdo-fmu build --counter --platforms all`: the counter's binary for every platform,
    each checked for what it needs and exports (docs/platforms.md), its C model in sources/.
    Without zig: skipped (a failure under CI=true)."""
    import subprocess
    import sys

    from pdo_fmu.fmi.packaging import PrerequisiteError
    from pdo_fmu.fmi.platforms import PLATFORMS, binary_layout, binary_problems, zig_command
    from tests.conftest import _unavailable

    try:
        zig_command()
    except PrerequisiteError as err:
        _unavailable(str(err))
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "build", *flags, "--counter",
                        "--platforms", "all", "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=1800)
    assert r.returncode == 0, r.stdout + r.stderr
    fmi = 3 if "3" in flags else 2
    layout = binary_layout("FrequencyCounter", tuple(PLATFORMS), fmi)
    with zipfile.ZipFile(tmp_path / "FrequencyCounter.fmu") as z:
        names = set(z.namelist())
        assert {n for n in names if n.startswith("binaries/")} == set(layout)
        assert "sources/frequency_counter.c" in names and "sources/config.h" in names
        for name, tuples in layout.items():
            lib = tmp_path / Path(name).name
            lib.write_bytes(z.read(name))
            assert binary_problems(tuples, lib, fmi) == [], name
