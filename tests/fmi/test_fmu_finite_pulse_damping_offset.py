"""Finite pulse, damping per mode, offset (docs/model.md §10) on the FMUs: every backend
agrees with the map.

For a finite pulse (δ > 0), one damping per mode and a comparator offset y₀ ≠ 0, the
FMUs of every backend — pythonfmu FMI 2.0, native FMI 2.0, native FMI 3.0 plain and
clocked — run in our master (pdo_fmu.fmi.master.cosimulate, in a child process) give the
closed-form map's bits exactly and its states within 1e−9 (pdo_fmu.fmi.verify), with
k = 1 and k = 4 communication steps per sample. The reference, the map of
pdo_fmu.physics.pdo_map, is independent of the FMUs' cores (its own affine form with the
exact P_δ; the cores integrate the force segment by segment). Checks that the features
act: the same runs compared with the map *without* the offset, or with one γ, disagree.
Also: the overlap refusal (Discard, message naming pulse_duration, state unchanged)
and the Modelica example FinitePulse against the map.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.fmi.verify import compare
from tests.harness.isolated import run_isolated

#: the loops of the acceptance: δ > 0, γ per mode, y₀ ≠ 0 (alone and together); each
#: offset changes some of the N bits (the loops grow to amplitudes of 0.002 … 0.2)
CASES = {
    "pulse 0.3": dict(pulse_width=0.3),
    "pulse 0.9, gamma per mode, offset, L = 1": dict(
        pulse_width=0.9, gamma=(0.005, 0.02), offset=1e-3, L=1),
    "pulse 0.5, f1 = 0.7, negative offset": dict(pulse_width=0.5, f1=0.7, offset=-1e-3),
    "gamma per mode": dict(gamma=(0.004, 0.05), x0=(1e-3, 2e-4)),
    "offset": dict(offset=1e-3, sigma=1, b_pre=1),
    "three modes off tip": dict(n_modes=3, pulse_width=0.6, gamma=(0.005, 0.01, 0.03),
                                offset=5e-5, f1=0.11, xi_s=0.7, xi_a=0.45, L=1, sigma=-1,
                                b_pre=1, x0=(1e-3, -2e-4, 1e-4)),
}
N = 300
VARIANTS = ("pythonfmu", "native", "native3", "native3-clocked")


def _built(variant, n_modes, python_fmus, native_fmus, fmi3_fmus):
    if variant == "pythonfmu":
        return python_fmus(n_modes)
    if variant == "native":
        return native_fmus(n_modes)
    return fmi3_fmus(n_modes, variant == "native3-clocked")


def run_cases(beam: str, controller: str, cases: list[tuple[dict, int]]):
    """cosimulate every (PDOParams kwargs, k) in this (child) process."""
    from pdo_fmu.fmi.master import cosimulate

    return [cosimulate(PDOParams(**kw), N, beam, controller, substeps=k) for kw, k in cases]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("m", [2, 3])
def test_every_backend_agrees_with_the_map(variant, m, python_fmus, native_fmus, fmi3_fmus):
    names = [n for n, kw in CASES.items() if kw.get("n_modes", 2) == m]
    built = _built(variant, m, python_fmus, native_fmus, fmi3_fmus)
    cases = [(CASES[n], k) for n in names for k in (1, 4)]
    results = run_isolated(f"{__name__}:run_cases", str(built.beam),
                           str(built.controller), cases)
    for (kw, k), cosim in zip(cases, results, strict=True):
        p = PDOParams(**kw)
        traj = iterate_map(p, N)
        r = compare(cosim, traj)
        assert r.ok, (variant, kw, k, r.report())
        assert r.bit_mismatches == 0 and r.max_rel_dx <= 1e-9 and r.max_rel_dv <= 1e-9
        assert r.n_samples == N
        # the features act: without them the map gives other bits or states
        if p.offset != 0.0:
            assert not compare(cosim, iterate_map(p.replace(offset=0.0), N)).ok, kw
        if p.per_mode_gamma:
            assert not compare(cosim, iterate_map(p.replace(gamma=p.gamma[0]), N)).ok, kw
        if p.pulse_width > 0.0:
            assert not compare(cosim, iterate_map(p.replace(pulse_width=0.0), N)).ok, kw
        if k == 4 and p.pulse_width > 0.0:  # inside the pulses too: the exact energy balance
            e0 = cosim.energy[0]
            balance = cosim.energy - e0 - (cosim.energy_injected - cosim.energy_dissipated)
            assert np.max(np.abs(balance)) <= 1e-12 * np.max(cosim.energy)


def test_python_and_native_records_agree_to_rounding(python_fmus, native_fmus):
    kw = CASES["pulse 0.9, gamma per mode, offset, L = 1"]
    cases = [(kw, 4)]
    py = run_isolated(f"{__name__}:run_cases", str(python_fmus(2).beam),
                      str(python_fmus(2).controller), cases)[0]
    nat = run_isolated(f"{__name__}:run_cases", str(native_fmus(2).beam),
                       str(native_fmus(2).controller), cases)[0]
    assert np.array_equal(py.b, nat.b) and np.array_equal(py.impulse, nat.impulse)
    for name in ("x", "xdot", "v", "energy", "energy_injected", "energy_dissipated"):
        a, b = getattr(py, name), getattr(nat, name)
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b)), name


def overlap_case(beam_path: str, d: float, h: float):
    """Start a pulse of duration d, then another one h later: the second is refused (the
    instance is then in the state after a Discard, where only getters and the like go)."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu.fmi.instance import LoadedFMU

    out = {}
    with LoadedFMU(beam_path) as beam:
        fmi3 = beam.variant.fmi_version == "3.0"
        beam.initialize({"pulse_duration": d})
        f = beam.fmu
        vx, vi = beam.vr["x" if fmi3 else "x[1]"], beam.vr["impulse"]
        get = (lambda: list(f.getFloat64([vx], nValues=2))) if fmi3 else (
            lambda: f.getReal([vx, vx + 1]))
        set_j = (lambda j: f.setFloat64([vi], [j])) if fmi3 else (lambda j: f.setReal([vi], [j]))
        set_j(1e-3)
        f.doStep(0.0, h)
        out["after_first"] = get()
        set_j(-1e-3)
        try:
            f.doStep(h, h)
            out["second"] = "accepted"
        except FMICallException as err:
            out["second"] = err.status
        out["after_refusal"] = get()
        out["log"] = [m[2] for m in beam.messages()]
    return out


@pytest.mark.parametrize("variant", ["pythonfmu", "native", "native3"])
def test_an_impulse_during_a_pulse_is_discarded(variant, python_fmus, native_fmus, fmi3_fmus):
    built = _built(variant, 2, python_fmus, native_fmus, fmi3_fmus)
    d, h = 0.25, 0.1
    r = run_isolated(f"{__name__}:overlap_case", str(built.beam), d, h)
    assert r["second"] == 2  # fmi2Discard / fmi3Discard
    assert r["after_refusal"] == r["after_first"]  # unchanged
    text = " | ".join(r["log"])
    assert ("impulse = -0.001 is refused: the previous pulse (pulse_duration = 0.25) still "
            "acts for 0.15") in text, text


def overlap_case_clocked(beam_path: str, d: float, h: float):
    """The clocked beam: the pulse starts at a tick of ``kick``; a tick while it acts."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu.fmi.instance import LoadedFMU

    out = {}
    with LoadedFMU(beam_path) as beam:
        beam.initialize({"pulse_duration": d})  # now in Event Mode
        f, kick, vi, vx = beam.fmu, beam.vr["kick"], beam.vr["impulse"], beam.vr["x"]
        f.setClock([kick], [True])
        f.setFloat64([vi], [1e-3])
        f.updateDiscreteStates()
        f.enterStepMode()
        f.doStep(0.0, h)
        out["after_first"] = list(f.getFloat64([vx], nValues=2))
        f.enterEventMode()
        f.setClock([kick], [True])
        f.setFloat64([vi], [-1e-3])
        try:
            f.updateDiscreteStates()
            out["second"] = "accepted"
        except FMICallException as err:
            out["second"] = err.status
        out["after_refusal"] = list(f.getFloat64([vx], nValues=2))
        out["log"] = [m[2] for m in beam.messages()]
    return out


def test_a_tick_during_a_pulse_is_refused_by_the_clocked_beam(fmi3_fmus):
    r = run_isolated(f"{__name__}:overlap_case_clocked", str(fmi3_fmus(2, True).beam),
                     0.25, 0.1)
    assert r["second"] == 3  # the glue's refusal of a tick: fmi3Error, state unchanged
    assert r["after_refusal"] == r["after_first"]
    text = " | ".join(r["log"])
    assert ("the tick of clock kick at t = 0.1 is refused (the state is unchanged): impulse = "
            "-0.001 is refused: the previous pulse (pulse_duration = 0.25) still acts for "
            "0.15") in text, text


def test_modelica_finite_pulse_example_matches_the_map():
    """models/PDO/Examples/FinitePulse (rumoca): δ = 0.3, γ = (0.005, 0.02), y₀ = 1e−4."""
    rumoca = pytest.importorskip("rumoca")
    models = Path(__file__).resolve().parents[2] / "models"
    p = PDOParams(gamma=(0.005, 0.02), f1=0.19, pulse_width=0.3, offset=1e-4, x0=(0.0, 0.0))
    n, ts = 400, p.Ts
    model = rumoca.Session(roots=[str(models)]).load(
        str(models / "PDO" / "Examples" / "FinitePulse.mo"), model="PDO.Examples.FinitePulse")
    res = model.simulate(t=(0.0, n * ts), dt=ts, config=rumoca.SimConfig(
        solver="rk-like", rtol=1e-9, atol=1e-12)).to_dict()
    t = np.asarray(res["time"])
    data = {k: np.asarray(v) for k, v in res["data"].items()}
    rows = [int(np.flatnonzero(np.abs(t - j * ts) <= 1e-9 * ts)[-1]) for j in range(n + 1)]
    traj = iterate_map(p, n)
    assert np.array_equal(data["controller.impulse"][rows], traj.impulse)
    assert np.array_equal(data["controller.b"][rows], traj.bits)
    x = np.column_stack([data[f"beam.x[{i}]"][rows] for i in (1, 2)])
    assert np.max(np.abs(x - traj.x)) <= 1e-6 * np.max(np.abs(traj.x))
    # the example's features act: the map without the offset or the pulse differs
    assert not np.array_equal(iterate_map(p.replace(offset=0.0), n).bits, traj.bits)
    kick = iterate_map(p.replace(pulse_width=0.0), n)
    assert np.max(np.abs(kick.x - traj.x)) > 1e-3 * np.max(np.abs(traj.x))
