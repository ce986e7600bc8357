"""The FMI 3.0 master (pdo_fmu.fmi.loop3 through pdo_fmu.fmi.master.cosimulate).

Both native FMI 3.0 variants (plain: Step Mode only; clocked: Event Mode at the
ticks, docs/design.md §3) against the closed-form map of eq. (13) (bits identical,
states within 1e-12) and against the FMI 2.0 native master (bit for bit). Everything
that loads FMUs runs in child processes (tests/harness/isolated.py).
"""

import re
from ctypes import c_double

import pytest

from tests.harness.isolated import run_isolated

# M = 1, 2, 3, 5; L = 0…3; σ = ±1; off-tip ξs/ξa; b_pre = −1/0/+1; k = 1 and 4.
# A few hundred samples each: the loops are the same at every sample.
CASES = {
    1: [(dict(n_modes=1, f1=0.19, x0=[1e-3]), 300, 1),
        (dict(n_modes=1, f1=0.36, L=1, sigma=-1, x0=[1e-3], b_pre=-1), 200, 4)],
    2: [(dict(n_modes=2, f1=0.19, L=2, xi_s=0.8, xi_a=0.6, b_pre=1), 200, 4),
        (dict(n_modes=2, f1=0.024, x0=[0.0, 0.0]), 300, 1)],
    3: [(dict(n_modes=3, f1=0.11, L=3, xi_s=0.7, xi_a=0.45, x0=[1e-3, -2e-4, 1e-4]), 300, 1),
        (dict(n_modes=3, f1=0.05, sigma=-1, b_pre=1, xi_s=0.55, gamma=0.02), 200, 4)],
    5: [(dict(n_modes=5, f1=0.27, L=3, sigma=-1, xi_s=0.9, xi_a=0.75, b_pre=-1,
              x0=[1e-3, 0, 0, 0, 0]), 200, 4),
        (dict(n_modes=5, f1=0.19, L=1, xi_a=0.8), 300, 1)],
}

VARIANTS = {"plain": False, "clocked": True}


def test_the_cases_cover_the_fmi3_grid():
    kw = [c[0] for cases in CASES.values() for c in cases]
    assert {k.get("L", 0) for k in kw} == {0, 1, 2, 3}
    assert {k.get("sigma", 1) for k in kw} == {-1, 1}
    assert {k.get("b_pre", 0) for k in kw} == {-1, 0, 1}
    assert {c[2] for cases in CASES.values() for c in cases} == {1, 4}
    assert any(k.get("xi_s", 1.0) < 1 for k in kw) and any(k.get("xi_a", 1.0) < 1 for k in kw)


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("n_modes", sorted(CASES))
def test_fmi3_loop_is_the_map_and_the_fmi2_master_bit_for_bit(fmi3_fmus, native_fmus, n_modes,
                                                              variant):
    f3, f2 = fmi3_fmus(n_modes, VARIANTS[variant]), native_fmus(n_modes)
    results = run_isolated("tests.cases.fmu3_cases:versus_map_and_fmi2", CASES[n_modes],
                           (str(f3.beam), str(f3.controller)), (str(f2.beam), str(f2.controller)))
    for (kwargs, n, k), r in zip(CASES[n_modes], results, strict=True):
        v = r["verification"]
        assert r["clocked"] is VARIANTS[variant]
        assert r["rows"] == n * k + 1
        assert v["n_samples"] == n and v["substeps"] == k
        assert v["bit_mismatches"] == 0 and v["impulse_mismatches"] == 0, (kwargs, v)
        assert v["max_rel_dx"] <= 1e-12 and v["max_rel_dv"] <= 1e-12, (kwargs, v)
        assert v["ok"]
        # every recorded array equals the FMI 2.0 master's, bit for bit
        assert all(r["equal"].values()), (kwargs, r["equal"])
        assert r["b_at_ticks"]
        if variant == "plain" or k == 1:  # b = sgn(y) at every communication point
            assert r["b_everywhere"]
        else:  # clocked: b is the clocked output, held from its tick (not re-sampled)
            assert r["b_held"]
        if k % 2 == 0:
            assert r["record_every"]


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_refused_parameter_is_logged_by_its_own_instance(fmi3_fmus, variant):
    built = fmi3_fmus(2, VARIANTS[variant])
    r = run_isolated("tests.cases.fmu3_cases:instance_logs", str(built.beam))
    assert "fmi3ExitInitializationMode" in r["raised"] or "fmi3EnterInitializationMode" in \
        r["raised"] or "fmi3SetFloat64" in r["raised"], r["raised"]
    assert any("gamma" in m[2] for m in r["bad"]), r["bad"]
    assert not any("gamma" in m[2] for m in r["good"])
    assert r["live"] == ["bad_one", "good_one"]
    assert r["after"] == r["bad"] and r["live_after"] == []  # kept after it was freed


def test_plain_fmi3_failing_step_names_the_communication_point(fmi3_fmus):
    built = fmi3_fmus(2, False)
    # the controller's Ts below the step: it refuses the step across its next sampling instant
    with pytest.raises(Exception, match=r"fmi3DoStep at communication point 0 \(t = 0.0\) "
                                        r"failed with status 2"):
        run_isolated("tests.cases.fmu3_cases:cosim_with_controller_ts", str(built.beam),
                     str(built.controller), 0.1)


def test_clocked_master_refuses_a_clock_period_other_than_ts(fmi3_fmus):
    built = fmi3_fmus(2, True)
    with pytest.raises(Exception, match=r"Ts = 0.3395\d* is invalid for PulseController.fmu: "
                                        r"allowed its clock period \(fmi3GetIntervalDecimal "
                                        r"of 'sample': 0.1\)"):
        run_isolated("tests.cases.fmu3_cases:cosim_with_controller_ts", str(built.beam),
                     str(built.controller), 0.1)


def test_master_refuses_a_mode_count_the_fmi3_fmu_was_not_built_for(fmi3_fmus):
    from pdo_fmu import PDOParams

    built = fmi3_fmus(2, False)
    with pytest.raises(Exception, match=r"n_modes = 3 is invalid for ModalBeam.fmu: allowed 2 "
                                        r"\(the beam FMU was built with --modes 2\)"):
        run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(n_modes=3), 10, str(built.beam),
                     str(built.controller))


@pytest.mark.parametrize("pair", ["fmi2 beam, fmi3 controller", "plain beam, clocked controller"])
def test_fmus_of_different_versions_or_variants_are_refused_naming_both(fmi3_fmus, native_fmus,
                                                                        pair):
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    if pair.startswith("fmi2"):
        beam, ctrl = native_fmus(2).beam, fmi3_fmus(2, False).controller
        what = r"\(FMI 2.0\) and controller_fmu = '.*' \(FMI 3.0 \(plain\)\)"
    else:
        beam, ctrl = fmi3_fmus(2, False).beam, fmi3_fmus(2, True).controller
        what = r"\(FMI 3.0 \(plain\)\) and controller_fmu = '.*' \(FMI 3.0 \(clocked\)\)"
    # refused from the modelDescriptions alone, before anything is loaded: no child needed
    expected = (rf"beam_fmu = '{re.escape(str(beam))}' {what} are invalid together: "
                "allowed two FMUs of the same FMI version and variant")
    with pytest.raises(ValueError, match=expected):
        cosimulate(PDOParams(), 10, beam, ctrl)


def test_variant_detection_reads_the_model_description(fmi3_fmus, native_fmus):
    from pdo_fmu.fmi.instance import FMUVariant, fmu_variant

    assert fmu_variant(native_fmus(2).beam) == FMUVariant("2.0", False)
    assert fmu_variant(fmi3_fmus(2, False).controller) == FMUVariant("3.0", False)
    assert fmu_variant(fmi3_fmus(2, True).beam) == FMUVariant("3.0", True)
    assert str(FMUVariant("3.0", True)) == "FMI 3.0 (clocked)"


class _FakeSlave:
    """Answers fmi3GetIntervalDecimal with a given interval and qualifier."""

    def __init__(self, interval, qualifier):
        self.answer = (interval, qualifier)

    def getIntervalDecimal(self, vrs, intervals, qualifiers):
        intervals[0], qualifiers[0] = self.answer


class _FakeFMU:
    def __init__(self, interval, qualifier):
        from pathlib import Path

        self.fmu = _FakeSlave(interval, qualifier)
        self.path = Path("PulseController.fmu")


@pytest.mark.parametrize(("interval", "qualifier", "ok"),
                         [(0.5, 2, True), (0.5, 1, True), (0.5 + 2**-52, 2, False),
                          (0.5, 0, False)])
def test_clock_period_check_needs_the_exact_ts_and_a_known_interval(interval, qualifier, ok):
    from pdo_fmu.fmi.loop3 import _check_interval

    vr = (c_double * 1)()
    if ok:
        _check_interval(_FakeFMU(interval, qualifier), vr, 0.5)
    else:
        with pytest.raises(ValueError, match="Ts = 0.5 is invalid for PulseController.fmu"):
            _check_interval(_FakeFMU(interval, qualifier), vr, 0.5)


# ------------------------------------------------------------------ the loops on fakes
# Python stand-ins for the two FMI 3.0 FMUs (the core models of the pythonfmu FMUs behind
# the fmi3 calls the loops make, in the contract's semantics) that refuse every call made
# in the wrong mode: the calling sequence of docs/design.md §3 is checked without the C
# glue, and the loops' results against the map.
class _Var:
    def __init__(self, name, vr, type_="Float64"):
        self.name, self.valueReference, self.type = name, vr, type_


class _Description:
    def __init__(self, model, names, clock):
        class CoSimulation:
            modelIdentifier = model

        self.coSimulation = CoSimulation
        self.modelVariables = [_Var(n, vr, "Int32" if n == "b" else "Float64")
                               for vr, n in enumerate(names, 1)]
        self.modelVariables.append(_Var(clock, len(names) + 1, "Clock"))


class _FakeInstance:
    """Mode bookkeeping shared by both fakes (clocked: Event Mode after initialisation)."""

    def __init__(self, model, names, clock, clocked):
        from pathlib import Path

        self.md = _Description(model, names, clock)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.path = Path(f"{model}.fmu")
        self.fmu = self
        self.component = object()
        self.clocked = clocked
        self.mode = "event" if clocked else "step"
        self.active = False
        self.calls = []

    def _in(self, *modes):
        assert self.mode in modes, f"{self.calls[-1]} in {self.mode} mode"

    def _log(self, name):
        self.calls.append(name)

    def fmi3GetInt32(self, inst, vrs, nvr, values, nvalues):
        raise AssertionError(f"{self.path.name} has no Int32 variable")

    def fmi3SetInt32(self, inst, vrs, nvr, values, nvalues):  # the counter's input only
        raise AssertionError(f"{self.path.name} has no Int32 input")

    def fmi3SetClock(self, inst, vrs, n, values):
        self._log("setClock")
        self._in("event")
        assert list(vrs) == [self.vr[self.clock]] and values[0]
        self.active = True

    def fmi3EnterStepMode(self, inst):
        self._log("enterStepMode")
        self._in("event")
        assert not self.active, "entered Step Mode with an active clock"
        self.mode = "step"

    def fmi3EnterEventMode(self, inst):
        self._log("enterEventMode")
        self._in("step")
        self.mode = "event"

    def fmi3UpdateDiscreteStates(self, inst, need, term, *rest):
        self._log("updateDiscreteStates")
        self._in("event")
        assert self.active, "updateDiscreteStates without an active clock"
        self.tick()
        self.active = False
        need[0] = term[0] = False

    def fmi3DoStep(self, inst, t, h, noset, event, term, early, last):
        self._log("doStep")
        self._in("step")
        assert abs(t - self.time) <= 1e-12 * max(1.0, t)
        self.step(h)
        self.time += h
        event[0] = term[0] = early[0] = False


class _FakeBeam(_FakeInstance):
    clock = "kick"
    outputs = ("y", "x", "xdot", "v", "u_tip", "energy", "energy_injected",
               "energy_dissipated")

    def __init__(self, p, clocked):
        from pdo_fmu.core.beam import BeamModel

        super().__init__("ModalBeam", (*self.outputs, "impulse"), "kick", clocked)
        self.model = BeamModel(p.n_modes, p.gamma, p.xi_s, p.xi_a, p.x0, p.xdot0)
        self.impulse, self.time = 0.0, 0.0

    def fmi3GetFloat64(self, inst, vrs, nvr, values, nvalues):
        self._log("getFloat64")
        m, b = self.model, self.model
        by_vr = {self.vr["y"]: [b.y], self.vr["x"]: list(m.x), self.vr["xdot"]: list(m.xdot),
                 self.vr["v"]: [m.v(i) for i in range(m.n_modes)], self.vr["u_tip"]: [m.u_tip],
                 self.vr["energy"]: [m.energy], self.vr["energy_injected"]: [m.energy_injected],
                 self.vr["energy_dissipated"]: [m.energy_dissipated]}
        flat = [v for k in range(nvr) for v in by_vr[vrs[k]]]
        assert len(flat) == nvalues
        values[:nvalues] = flat

    def fmi3SetFloat64(self, inst, vrs, nvr, values, nvalues):
        self._log("setFloat64")
        assert list(vrs) == [self.vr["impulse"]] and nvalues == 1
        if self.clocked:  # a clocked input: set at the tick only
            self._in("event")
        self.impulse = values[0]

    def tick(self):
        self.model.kick(self.impulse)

    def step(self, h):
        if self.clocked:
            self.model.advance(h)
        else:
            self.model.step(self.impulse, h)


class _FakeController(_FakeInstance):
    clock = "sample"

    def __init__(self, p, clocked):
        from pdo_fmu.core.controller import PulseControllerModel, quantise

        super().__init__("PulseController", ("y", "impulse", "b"), "sample", clocked)
        self.model = PulseControllerModel(p.Ts, p.L, p.sigma, p.F0, p.b_pre)
        self.quantise, self.time, self.ticks = quantise, 0.0, 0
        self.out_b, self.out_impulse, self.fresh = 0, 0.0, False

    def getIntervalDecimal(self, vrs, intervals, qualifiers):
        self._in("event")
        intervals[0], qualifiers[0] = self.model.Ts, 2

    def fmi3SetFloat64(self, inst, vrs, nvr, values, nvalues):
        self._log("setFloat64")
        assert list(vrs) == [self.vr["y"]] and nvalues == 1
        self.model.y = values[0]

    def fmi3GetFloat64(self, inst, vrs, nvr, values, nvalues):
        self._log("getFloat64")
        assert list(vrs) == [self.vr["impulse"]] and nvalues == 1
        values[0] = self._clocked("impulse") if self.clocked else self.model.impulse

    def fmi3GetInt32(self, inst, vrs, nvr, values, nvalues):
        self._log("getInt32")
        assert list(vrs) == [self.vr["b"]] and nvalues == 1
        values[0] = self._clocked("b") if self.clocked else self.model.b

    def _clocked(self, name):
        self._in("event")
        assert self.fresh, f"clocked output {name} read before this tick's update"
        return self.out_b if name == "b" else self.out_impulse

    def tick(self):  # the sample: J_n = -sigma F0 b_(n-L-1) (J_0 = 0), b_n = sgn(y)
        m = self.model
        self.out_impulse = 0.0 if self.ticks == 0 else -m.sigma * m.F0 * m.delay[0]
        self.out_b = self.quantise(m.y)
        m.delay.append(self.out_b)
        self.ticks += 1
        self.fresh = True

    def fmi3EnterStepMode(self, inst):
        super().fmi3EnterStepMode(inst)
        self.fresh = False

    def step(self, h):
        if not self.clocked:
            assert self.model.check_step(h) is None
            self.model.step(h)


@pytest.mark.parametrize("k", [1, 4])
@pytest.mark.parametrize("clocked", [False, True])
def test_the_loops_follow_the_calling_sequence_and_give_the_map(clocked, k):
    from pdo_fmu import PDOParams, iterate_map
    from pdo_fmu.fmi import loop3
    from pdo_fmu.fmi.recording import Recording
    from pdo_fmu.fmi.verify import compare

    p = PDOParams(n_modes=3, f1=0.11, L=2, sigma=-1, xi_s=0.7, xi_a=0.45, b_pre=1)
    n = 120
    beam, ctrl = _FakeBeam(p, clocked), _FakeController(p, clocked)
    rec = Recording(p, n, k, 1)
    (loop3.run_clocked if clocked else loop3.run_plain)(rec, beam, ctrl)
    v = compare(rec.result([]), iterate_map(p, n), tol=1e-12)
    assert v.ok and v.bit_mismatches == 0 and v.impulse_mismatches == 0, v
    assert beam.calls.count("doStep") == ctrl.calls.count("doStep") == n * k
    if clocked:  # one sample and one kick per tick, n + 1 ticks (the last without steps)
        assert ctrl.ticks == n + 1 and beam.calls.count("updateDiscreteStates") == n + 1
        assert beam.calls.count("enterStepMode") == beam.calls.count("enterEventMode") == n
        assert beam.mode == ctrl.mode == "event"
    else:
        assert "setClock" not in beam.calls + ctrl.calls


def test_the_fakes_refuse_a_kick_after_the_step():
    """The fakes can fail: a clocked input set in Step Mode is refused."""
    from pdo_fmu import PDOParams

    beam = _FakeBeam(PDOParams(), clocked=True)
    beam.fmi3EnterStepMode(None)
    with pytest.raises(AssertionError, match="in step mode"):
        beam.fmi3SetFloat64(None, [beam.vr["impulse"]], 1, [1e-3], 1)
