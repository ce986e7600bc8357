"""The Modelica package models/PDO, checked with rumoca (compiler and simulator).

References: the closed-form map (pdo_fmu.physics.pdo_map) and the FMU co-simulation
(pdo_fmu.fmi.master, in a child process) for the closed loops; the beam core stepped in
Python and the ModalBeam FMU for the open-loop beam; pdo_fmu.core.modes for the functions.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.core.beam import BeamModel
from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from tests.harness.isolated import run_isolated

rumoca = pytest.importorskip("rumoca")

MODELS = Path(__file__).resolve().parents[2] / "models"
FILES = sorted(MODELS.rglob("*.mo"))
SIM = dict(solver="rk-like", rtol=1e-9, atol=1e-12)
N = 400  # samples compared (at least 300)

# example → the same loop as PDOParams (closed loops) or None (open loop)
EXAMPLES = {
    "PaperFig4": dict(n_modes=2, gamma=0.005, f1=0.19, x0=[0.0, 0.0]),
    "PaperFig5": dict(n_modes=2, gamma=0.005, f1=0.024, x0=[0.0, 0.0]),
    "OffTipThreeModes": dict(n_modes=3, gamma=0.005, f1=0.11, xi_s=0.7, xi_a=0.45, L=1,
                             sigma=-1, b_pre=1, x0=[1e-3, -2e-4, 1e-4]),
    "OpenLoopBeam": None,
}


def class_name(path: Path) -> str:
    rel = path.relative_to(MODELS).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "package":
        parts.pop()
    return ".".join(parts)


def test_every_file_is_valid_modelica():
    assert len(FILES) >= 15
    for path in FILES:
        assert rumoca.validate(str(path)) == [], path


@pytest.mark.parametrize("path", [f for f in FILES if "Functions" not in f.parts
                                  and f.stem != "package" and "Interfaces" not in f.parts],
                         ids=lambda p: class_name(p))
def test_every_model_loads_in_a_fresh_session(path):
    # rumoca 0.10.2: a second load in one session fails, so each load gets its own
    model = rumoca.Session(roots=[str(MODELS)]).load(str(path), model=class_name(path))
    assert model.structure().is_balanced


def test_package_conventions():
    for path in FILES:
        text = path.read_text()
        first = text.lstrip().splitlines()[0]
        parent = class_name(path).rpartition(".")[0]
        assert first == (f"within {parent};" if parent else "within;"), (path, first)
        assert "Documentation(info=" in text, path
        for decl in re.findall(r"\bparameter\b[^;]*;", text, flags=re.S):
            assert '"' in decl, (path, decl)  # every parameter has a description string
        name = path.stem if path.stem != "package" else path.parent.name
        header = re.search(rf"(model|package|function|connector) {name}\b(.*)", text)
        assert header and '"' in header.group(2), (path, "class description string")
    for folder in [MODELS / "PDO", *[p for p in (MODELS / "PDO").iterdir() if p.is_dir()]]:
        order = (folder / "package.order").read_text().split()
        present = sorted([p.stem for p in folder.glob("*.mo") if p.stem != "package"]
                         + [p.name for p in folder.iterdir() if p.is_dir()])
        assert sorted(order) == present, folder
    for name in EXAMPLES:
        text = (MODELS / "PDO" / "Examples" / f"{name}.mo").read_text()
        assert re.search(r"experiment\(StopTime = [0-9.e+-]+, Interval = [0-9.e+-]+\)", text)
        # component instances are lowerCamel
        for inst in re.findall(r"^\s*PDO\.\w+ (\w+)\(", text, flags=re.M):
            assert inst[0].islower(), (name, inst)
    # UpperCamel classes, lowerCamel functions; the components cite the paper's equations
    for path in FILES:
        text = path.read_text()
        kind, name = re.search(r"^(model|package|function|connector) (\w+)", text,
                               flags=re.M).groups()
        assert name[0].islower() if kind == "function" else name[0].isupper(), (path, name)
        if kind in ("model", "function") and "Examples" not in path.parts:
            assert re.search(r"eq\. \(\d+\)", text), (path, "no equation cited")
    for component in ("ModalBeam", "PulseController"):
        doc = (MODELS / "PDO" / f"{component}.mo").read_text()
        assert "imensionless" in doc or "eq. (3)" in doc, component  # normalisation stated


# an example with one invalid parameter → the assert's message (docs/design.md §1)
INVALID = [
    ("beam(xi_s = 0)", "xi_s = 0 is invalid: allowed 0 < xi_s <= 1"),
    ("beam(xi_a = 1.5)", "xi_a = 1.5 is invalid: allowed 0 < xi_a <= 1"),
    ("beam(gamma = {7.5, 0.005})", "gamma[1] = 7.5 is invalid: allowed 0 <= gamma[i] < "
     "2*Omega_1^2"),
    ("beam(gamma = {0.005, -0.1})", "gamma[2] = -0.1 is invalid"),
    ("beam(pulse_duration = -0.1)", "pulse_duration = -0.1 is invalid: allowed 0 <= "
     "pulse_duration <= 1e6"),
    ("beam(pulse_duration = 0.4)", "pulse_width = 1.178"),  # d = 0.4 > Ts = 0.3395...
    ("controller(offset = 2e150)", "offset = 2e150 is invalid: allowed -1e150 <= offset <= "
     "1e150"),
    ("beam(x0 = {2e150, 0})", "x0[1] = 2e150 is invalid: allowed -1e150 <= x0[i] <= 1e150"),
    ("beam(xdot0 = {0, -2e150})", "xdot0[2] = -2e150 is invalid"),
    # (M = 101 is not run: rumoca needs minutes for 101 modes; its bounds: test_defaults)
    ("controller(sigma = 2)", "sigma = 2 is invalid: allowed one of -1, 1"),
    ("controller(sigma = 0)", "sigma = 0 is invalid"),
    ("controller(F0 = 0)", "F0 = 0 is invalid: allowed 0 < F0 <= 1e100"),
    ("controller(L = 1001)", "L = 1001 is invalid: allowed 0 <= L <= 1000"),
    ("controller(L = -1)", None),  # a delay line of size 0: rumoca refuses it when compiling
    ("controller(b_pre = 2)", "b_pre = 2 is invalid: allowed one of -1, 0, 1"),
    ("controller(Ts = 2e6)", "Ts = 2e6 is invalid: allowed 0 < Ts <= 1e6"),
    ("beam(Ts = 2e6)", "Ts = 2e6 is invalid: allowed 0 < Ts <= 1e6"),
]


def run_example(modification: str, example: str = "PaperFig4") -> None:
    """Compile and briefly simulate ``example`` with one modification (a fresh session)."""
    mod = f"({modification})" if modification else ""
    source = f'model Modified "one parameter changed"\n  extends PDO.Examples.{example}{mod};\n' \
             "end Modified;\n"
    model = rumoca.Session(roots=[str(MODELS)]).loads(source, model="Modified")
    model.simulate(t=(0.0, 2.0), dt=0.25)


@pytest.mark.parametrize("example", [n for n, kw in EXAMPLES.items() if kw is not None])
def test_the_unmodified_examples_pass_their_asserts(example):
    run_example("", example)  # the baseline of test_an_invalid_parameter_stops_the_example
    run_example("beam(xi_s = 1e-9, xi_a = 1), controller(sigma = -1, b_pre = -1, L = 1000)",
                example)  # the edges of the ranges are allowed


@pytest.mark.parametrize(("modification", "message"), INVALID, ids=[m for m, _ in INVALID])
def test_an_invalid_parameter_stops_the_example(modification, message):
    with pytest.raises((rumoca.SimulationError, rumoca.CompileError)) as err:
        run_example(modification)
    if message is not None:  # the assert of the component, not some later failure
        assert err.type is rumoca.SimulationError, err.value
        assert message in str(err.value), err.value


def test_an_invalid_sample_ratio_stops_the_example():
    # samplingPeriod's asserts are not reported by rumoca 0.10.2 (evaluated while
    # compiling); f1 <= 0 still fails, as the sampling period of sample(0, Ts)
    for f1 in ("0", "-0.1"):
        with pytest.raises((rumoca.SimulationError, rumoca.CompileError), match="Ts|interval"):
            run_example(f"f1 = {f1}")


def test_every_dimensionless_real_has_unit_1():
    for path in FILES:
        text = re.sub(r"annotation\s*\(Documentation.*", "", path.read_text(), flags=re.S)
        for decl in re.findall(r"^\s*(?:(?:final|discrete|input|output|parameter)\s+)*"
                               r"(?:Real|Interfaces\.Real\w+)\s[^;]*;", text, flags=re.M):
            assert re.search(r'\bunit = "1"', decl), (path.name, decl.strip())


def test_functions_agree_with_the_python_core():
    source = """
model FunctionCheck "evaluates the package functions"
  parameter Real Omega[5] = PDO.Functions.cantileverRoots(5) "roots";
  parameter Real psi[5] = PDO.Functions.modeShapes(0.37, 5) "shapes at 0.37";
  parameter Real psiTip[5] = PDO.Functions.modeShapes(1.0, 5) "shapes at the tip";
  parameter Real Ts = PDO.Functions.samplingPeriod(0.19, 0.005) "sampling period";
  parameter Real psi30[30] = PDO.Functions.modeShapes(0.95, 30) "30 modes near the tip";
  Real z(start = 0, fixed = true) "clock";
  Real w[46] "copies of the parameters";
equation
  der(z) = 1;
  w = cat(1, Omega, psi, psiTip, {Ts}, psi30);
end FunctionCheck;
"""
    model = rumoca.Session(roots=[str(MODELS)]).loads(source, model="FunctionCheck")
    data = model.simulate(t=(0.0, 1.0), dt=0.5).to_dict()["data"]
    w = np.array([np.asarray(data[f"w[{k}]"])[-1] for k in range(1, 47)])
    assert np.allclose(w[:5], cantilever_roots(5), rtol=1e-14)
    assert np.allclose(w[5:10], mode_shapes(0.37, 5), rtol=1e-12, atol=1e-13)
    assert np.allclose(w[10:15], [2, -2, 2, -2, 2], atol=1e-12)
    assert w[15] == pytest.approx(PDOParams(f1=0.19).Ts, rel=1e-15)
    # the stable form: the printed eq. (5) would have lost every digit by mode 30
    assert np.allclose(w[16:], mode_shapes(0.95, 30), rtol=0, atol=1e-10)


def simulate(name: str, ts: float, source: str | None = None):
    """N samples of PDO.Examples.<name>, or of the model ``name`` in ``source``."""
    session = rumoca.Session(roots=[str(MODELS)])
    if source is None:
        path = MODELS / "PDO" / "Examples" / f"{name}.mo"
        model = session.load(str(path), model=f"PDO.Examples.{name}")
    else:
        model = session.loads(source, model=name)
    res = model.simulate(t=(0.0, N * ts), dt=ts, config=rumoca.SimConfig(**SIM)).to_dict()
    t = np.asarray(res["time"])
    data = {k: np.asarray(v) for k, v in res["data"].items()}
    # one row per instant, after its event (rumoca reports both sides of an event)
    rows = [int(np.flatnonzero(np.abs(t - n * ts) <= 1e-9 * ts)[-1]) for n in range(N + 1)]
    return {k: v[rows] for k, v in data.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n, kw in EXAMPLES.items() if kw is not None])
def test_closed_loop_examples_match_the_map_and_the_fmus(name, fmu_dirs):
    p = PDOParams(**EXAMPLES[name])
    mo = simulate(name, p.Ts)
    traj = iterate_map(p, N)
    assert np.array_equal(mo["controller.impulse"], traj.impulse)  # the same pulses
    x = np.column_stack([mo[f"beam.x[{i + 1}]"] for i in range(p.n_modes)])
    assert np.max(np.abs(x - traj.x)) <= 1e-6 * np.max(np.abs(traj.x))
    assert np.array_equal(mo["controller.b"], traj.bits)  # the bitstream
    built = fmu_dirs(p.n_modes)
    cosim = run_isolated("pdo_fmu.fmi.master:cosimulate", p, N, str(built.beam),
                         str(built.controller))
    assert np.array_equal(mo["controller.impulse"], cosim.impulse)
    assert np.max(np.abs(x - cosim.x)) <= 1e-6 * np.max(np.abs(cosim.x))


def open_loop_fmu(beam_path, impulses, ts):
    """The ModalBeam FMU driven by the same impulse train (child process)."""
    from pdo_fmu.fmi.instance import LoadedFMU

    xs = []
    with LoadedFMU(beam_path) as beam:
        beam.initialize({"x0[1]": 0.0, "xi_a": 0.8})
        vx = [beam.vr["x[1]"], beam.vr["x[2]"]]
        for n, j in enumerate(impulses):
            xs.append(beam.fmu.getReal(vx))
            beam.fmu.setReal([beam.vr["impulse"]], [float(j)])
            beam.fmu.doStep(n * ts, ts)
    return np.array(xs)


@pytest.mark.slow
def test_open_loop_example_matches_the_beam_core_and_the_fmu(fmu_dirs):
    ts = 0.33953365357471865
    mo = simulate("OpenLoopBeam", ts)
    pattern = [1e-3, 1e-3, -1e-3, 0.0, -1e-3]
    impulses = [0.0] + [pattern[(n - 1) % 5] for n in range(1, N + 1)]
    assert np.array_equal(mo["J"], impulses)
    core = BeamModel(2, 0.005, 1.0, 0.8, [0.0, 0.0], [0.0, 0.0])
    ref = []
    for j in impulses:
        ref.append(list(core.x))
        core.step(j, ts)
    ref = np.array(ref)
    x = np.column_stack([mo["beam.x[1]"], mo["beam.x[2]"]])
    assert np.max(np.abs(x - ref)) <= 1e-6 * np.max(np.abs(ref))
    fmu = run_isolated(f"{__name__}:open_loop_fmu", str(fmu_dirs(2).beam), impulses, ts)
    assert np.max(np.abs(x - fmu)) <= 1e-6 * np.max(np.abs(fmu))


# ------------------------------------------------------------------- the read-out block
#: |Modelica − readout| allowed on a demodulating estimate: rumoca evaluates the same IEEE
#: double operations, but a tool may order or fuse them differently (a multiply-add, a
#: reassociated sum); a few ulp on the ~2N/π-sized phasors of a gate move φ by ~1e−16 turns
#: and f by less than that, so 1e−15 (~35 ulp of f ≈ 0.2) is round-off, while a wrong term
#: or coefficient moves f by ≥ 1e−9. (rumoca 0.10.2 gives readout's numbers bit for bit.)
DEMOD_ATOL = 1e-15


def counter_source(estimator: int, gate: int) -> str:
    return (f'model Counter "PaperFig4Counter with estimator = {estimator}, gate = {gate}"\n'
            f"  extends PDO.Examples.PaperFig4Counter(counter(estimator = {estimator}, "
            f"gate = {gate}));\nend Counter;\n")


@pytest.mark.parametrize(("estimator", "gate"), [(0, 50), (1, 50), (1, 45)])
def test_counter_block_gives_readout_on_the_loops_bits(estimator, gate):
    """PDO.Examples.PaperFig4Counter: FrequencyCounter on the controller's bits; at the
    instant of a gate's last bit its f_osc is pdo_fmu.core.readout's estimate of that gate
    (the FMU shows it from the next communication point, docs/fmus.md). Gate 45: the
    acquisition's halves leave the gate's last bit out."""
    from pdo_fmu.core import readout

    ts = PDOParams(**EXAMPLES["PaperFig4"]).Ts
    mo = simulate("Counter", ts, counter_source(estimator, gate))
    bits = mo["controller.b"].astype(int)
    assert np.array_equal(bits, iterate_map(PDOParams(**EXAMPLES["PaperFig4"]), N).bits)
    ends = np.arange(1, N // gate + 1) * gate - 1  # the instant of each gate's last bit
    if estimator == 0:
        assert np.array_equal(mo["counter.f_osc"][ends], readout.count_run(bits[:N], gate))
        assert np.all(mo["counter.valid"][ends] == 1)
    else:
        f, valid = readout.demod_run(bits[:N], gate)
        assert valid.all()  # the loop's bits: acquired in the first gate, never lost
        assert np.allclose(mo["counter.f_osc"][ends], f, rtol=0, atol=DEMOD_ATOL)
        assert np.array_equal(mo["counter.valid"][ends], valid.astype(int))
    assert np.array_equal(mo["counter.gates"][ends], np.arange(1, N // gate + 1))
    assert not mo["counter.valid"][: gate - 1].any()
    assert np.allclose(mo["counter.frequency"], mo["counter.f_osc"] / ts, rtol=1e-14, atol=0)
    # held until the next gate's last bit
    assert np.all(mo["counter.f_osc"][gate - 1:2 * gate - 1] == mo["counter.f_osc"][gate - 1])


SYNTHETIC = """
model Synthetic "the demodulating FrequencyCounter on a bitstream that loses its fundamental"
  parameter Real pi = 3.141592653589793 "pi";
  Real y(unit = "1") "constant, a sinusoid, a sinusoid of another frequency, constant";
  PDO.PulseController quantiser(Ts = 1) "its bits sgn(y)";
  PDO.FrequencyCounter counter(Ts = 1, gate = 16, estimator = 1) "the block";
equation
  y = if time < 15.5 then 1 elseif time < 79.5 then sin(2*pi*0.2113*time + 0.1)
    elseif time < 127.5 then sin(2*pi*0.2937*time + 0.2) else -1;
  quantiser.y = y;
  connect(quantiser.b, counter.b);
end Synthetic;
"""


def test_demodulating_block_acquires_loses_and_reacquires_as_readout():
    """Every branch of readout.demod_gate but X = 0 (test_readout_functions_...): no sign
    change at the acquisition, acquisition, tracking, a jump out of the capture range
    (the advance, aliased into ±½ turn, beyond ¼: invalid; the next gate acquires
    again), no sign change after acquisition (the constant tail: f_ref·16 = 4.758 is within
    ¼ of 5, yet every constant gate is invalid, f = 0)."""
    from pdo_fmu.core import readout

    gate = 16
    mo = simulate("Synthetic", 1.0, SYNTHETIC)
    bits = mo["counter.b"].astype(int)[:N]
    f, valid = readout.demod_run(bits, gate)
    # the reference takes each branch: no sign change (f = 0), out of range (f ≠ 0)
    assert not valid[0] and f[0] == 0.0 and valid[1:5].all()
    assert not valid[5] and abs(f[5] - f[1]) * gate > 0.25 and valid[6]  # f[1] = f_ref
    assert valid[6:8].all() and abs(f[6] - 0.29737396) < 1e-8  # the reference acquired
    assert not valid[8:].any() and not f[8:].any()  # y = −1 from t = 128: constant gates
    ends = np.arange(1, N // gate + 1) * gate - 1
    assert np.allclose(mo["counter.f_osc"][ends], f, rtol=0, atol=DEMOD_ATOL)
    assert np.array_equal(mo["counter.valid"][ends], valid.astype(int))
    assert np.array_equal(mo["counter.gates"][ends], np.arange(1, N // gate + 1))


def modelica_constant(function: str, name: str) -> tuple[float, ...]:
    """The literals of ``constant Real NAME... = ...`` in PDO.Functions.<function>."""
    text = (MODELS / "PDO" / "Functions" / f"{function}.mo").read_text()
    pattern = rf"constant Real {name}\b(?:\[\d+\])?(?:\([^)]*\))?\s*=\s*([^\"]*?)\s*\""
    found = re.search(pattern, text, flags=re.S)
    assert found, (function, name)
    return tuple(float(x) for x in found.group(1).strip("{} \n").split(","))


def test_readout_literals_are_readouts():
    """The polynomials' coefficients, 2/π and the capture margin in PDO.Functions are
    pdo_fmu.core.readout's numbers exactly (decimal literals that round-trip)."""
    from pdo_fmu.core import readout

    assert modelica_constant("sincosTurns", "SIN") == readout._SIN
    assert modelica_constant("sincosTurns", "COS") == readout._COS
    assert modelica_constant("phaseTurns", "ATAN") == readout._ATAN
    assert modelica_constant("phaseTurns", "TWO_OVER_PI") == (readout._TWO_OVER_PI,)
    assert modelica_constant("demodGate", "MARGIN") == (readout._MARGIN,)


def test_readout_functions_agree_with_readout():
    """sincosTurns, phaseTurns and demodGate evaluated by rumoca against readout's (the
    reduction's edges, large turns, every octant and axis; demodGate's X = 0 branch and
    its constant bits after acquisition)."""
    from pdo_fmu.core import readout

    rng = np.random.default_rng(7)
    t = np.concatenate([np.arange(17) / 16, [1e-300, 0.125 - 2**-55, 1 - 2**-53, 5e5 + 0.3],
                        rng.uniform(0, 1, 40), rng.uniform(0, 5e5, 40)])
    yx = np.concatenate([[[0, 0], [0, 1], [0, -1], [1, 0], [-1, 0], [1, 1], [-1, -1], [3, -3],
                          [1e-300, 1], [1, 1e-300]], rng.normal(size=(40, 2))])
    lit = "{" + ", ".join(repr(float(v)) for v in t) + "}"
    # the phase of 16 constant bits at f_ref = 0.29737396 (f_ref·16 within ¼ of 5): with it
    # carried, the phase advance alone would say 5/16, valid
    latched = readout.phase_turns(*readout.gate_phasor(-np.ones(16), 0.29737396)[::-1])
    ys = "{" + ", ".join(repr(float(v)) for v in yx[:, 0]) + "}"
    xs = "{" + ", ".join(repr(float(v)) for v in yx[:, 1]) + "}"
    source = f"""
model ReadoutCheck "evaluates the read-out functions"
  parameter Real t[{len(t)}] = {lit} "turns";
  parameter Real y[{len(yx)}] = {ys} "y";
  parameter Real x[{len(yx)}] = {xs} "x";
  Real z(start = 0, fixed = true) "clock";
  Real c[{len(t)}] "cos";
  Real s[{len(t)}] "sin";
  Real a[{len(yx)}] "phase";
  Real g[5] "demodGate on alternating bits at f_ref = 1/4: X = 0 exactly";
  Real k[5] "demodGate on constant bits after acquisition, in the capture range";
equation
  der(z) = 1;
  c = {{PDO.Functions.sincosTurns(t[k])*{{1, 0}} for k in 1:{len(t)}}};
  s = {{PDO.Functions.sincosTurns(t[k])*{{0, 1}} for k in 1:{len(t)}}};
  a = {{PDO.Functions.phaseTurns(y[k], x[k]) for k in 1:{len(yx)}}};
  g = PDO.Functions.demodGate({{1, -1, 1, -1, 1, -1, 1, -1}}, 0.25, 0.1, 3);
  k = PDO.Functions.demodGate({{{", ".join(["-1"] * 16)}}}, 0.29737396, {latched!r}, 3);
end ReadoutCheck;
"""
    model = rumoca.Session(roots=[str(MODELS)]).loads(source, model="ReadoutCheck")
    data = {k: np.asarray(v)[-1] for k, v in
            model.simulate(t=(0.0, 1.0), dt=0.5).to_dict()["data"].items()}
    cos, sin = readout.sincos_turns(t)
    assert np.allclose([data[f"c[{k}]"] for k in range(1, len(t) + 1)], cos, rtol=0,
                       atol=DEMOD_ATOL)
    assert np.allclose([data[f"s[{k}]"] for k in range(1, len(t) + 1)], sin, rtol=0,
                       atol=DEMOD_ATOL)
    phase = [readout.phase_turns(y, x) for y, x in yx]
    assert np.allclose([data[f"a[{k}]"] for k in range(1, len(yx) + 1)], phase, rtol=0,
                       atol=DEMOD_ATOL)
    alternating = np.tile([1, -1], 4)
    assert readout.gate_phasor(alternating, 0.25) == (0.0, 0.0)
    f, valid, state = readout.demod_gate(alternating, readout.DemodState(0.25, 0.1, 3))
    assert not valid and f == 0.25 and state == readout.DemodState()
    assert [data[f"g[{k}]"] for k in range(1, 6)] == [0.25, 0.0, 0.0, 0.0, 0.0]
    f, valid, state = readout.demod_gate(-np.ones(16),
                                         readout.DemodState(0.29737396, latched, 3))
    assert not valid and f == 0.0 and state == readout.DemodState()
    assert [data[f"k[{k}]"] for k in range(1, 6)] == [0.0, 0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize(("modification", "message"), [
    ("counter(gate = 3)", "gate = 3 is invalid: allowed 4 <= gate <= 1000000"),
    ("counter(estimator = 2)", "estimator = 2 is invalid: allowed one of 0, 1"),
    ("counter(estimator = -1)", "estimator = -1 is invalid: allowed one of 0, 1"),
    ("counter(Ts = 2e6)", "Ts = 2e6 is invalid: allowed 0 < Ts <= 1e6"),
])
def test_an_invalid_counter_parameter_stops_the_example(modification, message):
    with pytest.raises(rumoca.SimulationError) as err:
        run_example(modification, "PaperFig4Counter")
    assert message in str(err.value), err.value
