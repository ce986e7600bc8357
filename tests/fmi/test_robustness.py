"""One robustness suite over every backend (issue #11 point 4, the guarantees of issue #10):
pythonfmu FMI 2.0 (``pythonfmu2``), native FMI 2.0 (``native2``), native FMI 3.0 plain
(``native3``) and clocked (``native3-clocked``), M = 2.

The cases are written once (tests/robustness_cases.py) on a thin adapter per FMI version
(raw ctypes on the FMU's shared library; the FMI 3.0 signatures read from the
fmi3FunctionTypes.h the FMU ships). Every backend refuses the same bad input with the same
status and the same message, the function names and the state names of its standard aside
(fmi2GetReal ~ fmi3GetFloat64, StepComplete ~ StepMode, StepFailed ~ StepDiscarded). All
cases of one backend run in one child process (tests/isolated.py; the child names each case
on stderr before it runs it, so a crash fails the tests naming the case). Expected texts
come from pdo_fmu.core.limits and from the FMI 2.0/3.0 standards (the state machines), not
from the C code.

Overlap with the FMI 2.0 suites (kept as they are): the parameter, input and step refusals
repeat tests/test_fmu_errors.py and test_native_glue.py::test_initialisation_refusals_...
for native2/pythonfmu2; the state-machine cases test_native_glue.py's SEQUENCES; the
unknown-instance cases test_native_glue.py::test_a_freed_instance_...
"""

from __future__ import annotations

import math
import re
import struct

import pytest

from pdo_fmu.core.interface import expand
from pdo_fmu.core.limits import LIMITS, MAX_DELAY, TS_MAX
from tests.harness.isolated import run_isolated

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
BACKENDS = ["pythonfmu2", "native2", "native3", "native3-clocked"]
FMI3 = ["native3", "native3-clocked"]
MODELS = {"beam": "ModalBeam", "ctrl": "PulseController"}


@pytest.fixture(scope="session")
def fmu_paths(python_fmus, native_fmus, fmi3_fmus):
    """Paths of the two FMUs (M = 2) by backend, each variant built once per session."""

    def get(backend):
        built = {"pythonfmu2": lambda: python_fmus(2), "native2": lambda: native_fmus(2),
                 "native3": lambda: fmi3_fmus(2, False),
                 "native3-clocked": lambda: fmi3_fmus(2, True)}[backend]()
        return {"ModalBeam": str(built.beam), "PulseController": str(built.controller)}

    return get


# --------------------------------------------------------------------- normalisation
_FUNCTIONS = {"GetReal": "GetFloat64", "SetReal": "SetFloat64", "GetInteger": "GetInt32",
              "SetInteger": "SetInt32", "GetFMUstate": "GetFMUState",
              "SetFMUstate": "SetFMUState", "DeSerializeFMUstate": "DeserializeFMUState",
              "SerializeFMUstate": "SerializeFMUState"}
_STATES = {"StepComplete": "StepMode", "StepFailed": "StepDiscarded"}


def normal(line: str) -> str:
    """A log line with FMI 2.0's function and state names written as FMI 3.0's."""
    line = re.sub(r"\bfmi[23](\w+)", lambda m: "fmi3" + _FUNCTIONS.get(m.group(1), m.group(1)),
                  line)
    return re.sub(r"\b(StepComplete|StepFailed)\b", lambda m: _STATES[m.group(1)], line)


def state_part(line: str) -> str:
    """The part of a state-machine refusal both standards share: 'fmi3X is not allowed in
    state S' (the allowed states and hints name the standard's functions)."""
    return normal(line).partition(": allowed in")[0]


def one_refusal(lines: list[str], text: str) -> bool:
    """One refusal starting with ``text``; pythonfmu2 repeats it once more as the slave's
    exception ("fmi2SetReal: ValueError: <the same text>")."""
    return (len(lines) >= 1 and lines[0].startswith(text)
            and all(line.endswith(lines[0]) and "Error: " in line for line in lines[1:])
            and len(lines) <= 2)


# -------------------------------------------------------------------- the case table
def _limit_values():
    """Every parameter row with values outside its limit (pdo_fmu.core.limits)."""
    out = []
    for which, model in MODELS.items():
        for var in expand(model, 2):
            if var.row.causality != "parameter":
                continue
            limit = LIMITS[var.row.limit]
            if limit.choices is not None:
                bad = [max(limit.choices) + 1]
            elif limit.integer:
                bad = [int(limit.lo) - 1, int(limit.hi) + 1]
            else:
                bad = [math.nan, math.inf, -math.inf, limit.hi * 2 if limit.hi else 1.0]
                if limit.lo_open:
                    bad.append(limit.lo)
            out += [(which, var.name, var.row.limit, v) for v in bad]
    return out


INIT = {f"init {which} {name} = {value!r}": (which, name, limit, value)
        for which, name, limit, value in _limit_values()}

INPUTS = {  # (model, input, value, text after the name)
    "impulse nan": ("beam", "impulse", math.nan, "impulse = nan is invalid: allowed a finite "
                    "real number"),
    "impulse -inf": ("beam", "impulse", -math.inf, "impulse = -inf is invalid: allowed a "
                     "finite real number"),
    "impulse 1e101": ("beam", "impulse", 1e101, "impulse = 1e+101 is invalid: allowed "
                      "-1e+100 <= impulse <= 1e+100"),
    "impulse -1e308": ("beam", "impulse", -1e308, "impulse = -1e+308 is invalid: allowed "
                       "-1e+100 <= impulse <= 1e+100"),
    "y inf": ("ctrl", "y", math.inf, "y = inf is invalid: allowed a finite real number"),
    "y nan": ("ctrl", "y", math.nan, "y = nan is invalid: allowed a finite real number"),
}

STEP_TEXT = f"is invalid: allowed 0 < h <= {TS_MAX:g}"
STEPS = {  # (model, h, text)
    "h = 0": ("beam", 0.0, f"communication step size h = 0.0 {STEP_TEXT}"),
    "h < 0": ("ctrl", -0.5, f"communication step size h = -0.5 {STEP_TEXT}"),
    "h = 1.7e308": ("beam", 1.7e308, f"communication step size h = 1.7e+308 {STEP_TEXT}"),
    "h = inf": ("ctrl", math.inf, f"communication step size h = inf {STEP_TEXT}"),
    "h = nan": ("beam", math.nan, f"communication step size h = nan {STEP_TEXT}"),
    "h just above 1e6": ("beam", 1e6 * (1 + 1e-15),
                         f"communication step size h = {1e6 * (1 + 1e-15)!r} {STEP_TEXT}"),
    "h across a sampling instant": ("ctrl", 0.6, "jumps across the next sampling instant"),
}

FIXED = {  # a fixed parameter after initialisation
    "xi_a": ("beam", "xi_a", 0.3, "xi_a = 0.3 is refused: xi_a is a fixed parameter"),
    "x0[2]": ("beam", "x0[2]", 0.5, "x0[2] = 0.5 is refused: x0[2] is a fixed parameter"),
    "L": ("ctrl", "L", 2, "L = 2 is refused: L is a fixed parameter"),
    "sigma": ("ctrl", "sigma", -1, "sigma = -1 is refused: sigma is a fixed parameter"),
}

WRONG_TYPE = {  # (model, name, the setter's type, phase)
    "L with the Real setter": ("ctrl", "L", "Real", "init"),
    "b_pre with the Real setter, after init": ("ctrl", "b_pre", "Real", "step"),
    "xi_s with the Integer setter": ("beam", "xi_s", "Integer", "init"),
    "impulse with the Integer setter": ("beam", "impulse", "Integer", "step"),
}

#: the states a common function is allowed in (FMI 2.0 §4.2.4, FMI 3.0 §4.2, co-simulation),
#: with FMI 3.0's names; every other state of STATES refuses it naming the state
ALLOWED = {
    "DoStep": {"StepMode"},
    "EnterInitializationMode": {"Instantiated"},
    "ExitInitializationMode": {"InitializationMode"},
    "Terminate": {"StepMode", "StepDiscarded", "EventMode"},
    "SetParameter": {"Instantiated", "InitializationMode", "StepMode", "EventMode"},
    "GetFloat64": {"InitializationMode", "StepMode", "StepDiscarded", "Terminated", "Error",
                   "EventMode"},
    "GetFMUState": {"Instantiated", "InitializationMode", "StepMode", "StepDiscarded",
                    "Terminated", "Error", "EventMode"},
}
ALLOWED3 = {  # the FMI 3.0 functions without an FMI 2.0 counterpart
    "EnterStepMode": {"EventMode"},
    "EnterEventMode": {"StepMode"},
    "UpdateDiscreteStates": {"EventMode"},
    "SetClock": {"EventMode"},
    "EnterConfigurationMode": {"Instantiated"},
    "ExitConfigurationMode": set(),
}
STATES = ["Instantiated", "InitializationMode", "StepMode", "StepDiscarded", "Terminated",
          "Error"]


def _order_cases(backend):
    states = STATES + (["EventMode"] if backend == "native3-clocked" else [])
    ops = dict(ALLOWED)
    if backend in FMI3:
        ops.update(ALLOWED3)
    return [(f"order {op} in {state}", model, op, state)
            for op in ops for state in states for model in MODELS.values()
            if not (op in ("SetClock", "UpdateDiscreteStates") and backend == "native3")]


UNKNOWN = ["NULL", "freed", "garbage", "foreign"]


def _cases(backend, paths):
    cases = []
    for label, (which, name, _, value) in INIT.items():
        cases.append((label, MODELS[which], "case_init_param", (name, value)))
    for label, (which, name, value, _) in INPUTS.items():
        cases.append((label, MODELS[which], "case_set_input", (name, value)))
    for label, (which, h, _) in STEPS.items():
        cases.append((label, MODELS[which], "case_bad_step", (h,)))
    for label, (which, name, value, _) in FIXED.items():
        cases.append((f"fixed {label}", MODELS[which], "case_fixed_after_init", (name, value)))
    for label, (which, name, as_type, phase) in WRONG_TYPE.items():
        cases.append((label, MODELS[which], "case_wrong_type", (name, as_type, phase)))
    for label, model, op, state in _order_cases(backend):
        cases.append((f"{label} {model}", model, "case_order", (state, op)))
    # another FMU's live instance: the controller's, handed to the beam's binary
    for kind in UNKNOWN:
        extra = (paths["PulseController"], backend) if kind == "foreign" else ()
        cases.append((f"unknown {kind}", "ModalBeam", "case_unknown_instance", (kind, *extra)))
    return cases


@pytest.fixture(scope="session")
def results(fmu_paths):
    """All cases of a backend, computed in one child process (once per session)."""
    cache = {}

    def get(backend):
        if backend not in cache:
            paths = fmu_paths(backend)
            cache[backend] = run_isolated("tests.cases.robustness_cases:run_cases", backend, paths,
                                          _cases(backend, paths), timeout=300)
        return cache[backend]

    return get


# ------------------------------------------------------------------------- the tests
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(INIT))
def test_a_parameter_outside_its_limit_is_refused_at_initialisation(results, backend, label):
    which, name, limit, value = INIT[label]
    with pytest.raises(ValueError) as err:  # the reference: pdo_fmu.core.limits
        LIMITS[limit].check(name, value)
    r = results(backend)[label]
    assert r["set"] == OK and r["status"] == ERROR, r
    text = f"initialisation refused: {err.value}"
    assert normal(r["lines"][0]) == text, r
    # pythonfmu2 adds the slave's exception: "fmi2ExitInitializationMode: ValueError: <text>"
    assert all(line.endswith(text) for line in r["lines"][1:]), r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(INPUTS))
def test_a_bad_input_is_refused_at_the_set_and_changes_nothing(results, backend, label):
    *_, text = INPUTS[label]
    r = results(backend)[label]
    assert r["status"] == ERROR and r["unchanged"], r
    assert one_refusal(r["lines"], text), r
    assert r["next step"] == ERROR  # the instance is in Error: no step computed


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(STEPS))
def test_a_bad_step_size_is_discarded_and_changes_nothing(results, backend, label):
    *_, text = STEPS[label]
    r = results(backend)[label]
    if label == "h across a sampling instant" and backend == "native3-clocked":
        # with clocks the importer ticks the instants (Event Mode): doStep only advances
        assert (r["first"], r["status"], r["lines"]) == (OK, OK, []), r
        return
    assert r["first"] == OK and r["status"] == DISCARD and r["unchanged"], r
    assert len(r["lines"]) == 1 and text in r["lines"][0], r
    # after a discarded step (StepFailed / StepDiscarded) a step is refused, named
    assert r["next"] == ERROR
    assert state_part(r["next lines"][0]) == "fmi3DoStep is not allowed in state StepDiscarded"


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(FIXED))
def test_a_fixed_parameter_is_refused_after_initialisation(results, backend, label):
    *_, text = FIXED[label]
    r = results(backend)[f"fixed {label}"]
    assert r["status"] == ERROR and r["kept"] == (OK, True), r
    if label == "x0[2]" and backend in FMI3:
        # FMI 3.0 sets the array x0 whole: the refusal names its first element, unchanged
        text = "x0[1] = 0.001 is refused: x0[1] is a fixed parameter"
    assert one_refusal(r["lines"], text), r
    assert r["next step"] == ERROR


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(WRONG_TYPE))
def test_a_setter_of_another_type_is_refused_naming_the_variable(results, backend, label):
    which, name, as_type, _ = WRONG_TYPE[label]
    r = results(backend)[label]
    assert r["status"] == ERROR, r
    assert one_refusal(r["lines"], r["lines"][0][:1]) and name in r["lines"][0], r
    setter = {"Real": "SetFloat64", "Integer": "SetInt32"}[as_type]
    assert f"fmi3{setter}" in normal(r["lines"][0]), r


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_function_in_a_wrong_state_is_refused_naming_function_and_state(results,
                                                                              backend):
    res = results(backend)
    allowed = {**ALLOWED, **ALLOWED3}
    checked = 0
    for label, model, op, state in _order_cases(backend):
        r = res[f"{label} {model}"]
        assert r["way"] == OK, (label, r)
        refusal = [line for line in r["lines"] if "is not allowed in state" in line]
        if state in allowed[op]:
            assert not refusal, (label, model, r)
        else:
            function = f"fmi3{op}" if op not in ("SetParameter",) else "fmi3SetFloat64"
            if op == "SetParameter" and model == "PulseController":
                function = "fmi3SetFloat64"  # Ts
            assert r["status"] == ERROR, (label, model, r)
            if op == "EnterEventMode" and backend == "native3" and state == "StepMode":
                assert any("eventModeUsed = true" in line for line in r["lines"]), r
            else:
                assert [state_part(line) for line in refusal] == [
                    f"{function} is not allowed in state {state}"], (label, model, r)
            checked += 1
        # afterwards fmi3Reset (fmi2Reset), initialisation and a step work
        assert r["recovered"] == OK, (label, model, r)
    assert checked >= 40


@pytest.mark.parametrize("backend", ["pythonfmu2", "native3", "native3-clocked"])
def test_the_refusals_read_as_those_of_the_native_fmi2_fmus(results, backend):
    # the same message, function and state names aside, for every case both backends have
    mine, ref = results(backend), results("native2")
    # where the FMI 3.0 variants differ by design (and the tests above say how)
    differ = {"fixed x0[2]"} if backend in FMI3 else set()
    if backend == "native3-clocked":
        differ.add("h across a sampling instant")
    compared = 0
    for label, r in mine.items():
        if label not in ref or "lines" not in r or label in differ or label in WRONG_TYPE:
            continue  # (WRONG_TYPE: FMI 3.0 names the types of its own, Float64, Int32)

        def first(lines):  # pythonfmu2 repeats a refusal as the slave's exception
            return [state_part(line) if "is not allowed in state" in line else normal(line)
                    for line in lines[:1]]

        mine_, theirs = first(r["lines"]), first(ref[label]["lines"])
        if backend == "pythonfmu2" and mine_ != theirs:
            # its slave does not say when (time, step) an input was set or a step refused,
            # nor list the step sizes that work: the native text holds its text whole
            assert len(mine_) == len(theirs) == 1 and mine_[0].rstrip(")") in theirs[0], (
                label, mine_, theirs)
        else:
            assert mine_ == theirs, (label, r, ref[label])
        assert r.get("status") == ref[label].get("status"), (label, r, ref[label])
        compared += 1
    assert compared > 60


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", UNKNOWN)
def test_an_instance_not_of_this_binary_is_refused_unread(results, backend, kind):
    # NULL, freed, a pointer to zeros, another FMU's live instance: every call fmi*Error,
    # nothing logged (there is no logger of this instance to log through), no crash;
    # afterwards a new instance works, and the other FMU's instance was not touched
    r = results(backend)[f"unknown {kind}"]
    assert set(r["statuses"].values()) == {ERROR}, r
    assert r["lines"] == [] and r["after"] == OK, r
    if kind == "foreign":
        assert r["other after"] == OK, r


# ------------------------------------------------------------- FMI 3.0 only: the API
@pytest.fixture(scope="session")
def fmi3_api(fmu_paths):
    cache = {}

    def get(backend, model, what):
        key = backend, model, what
        if key not in cache:
            cache[key] = run_isolated(f"tests.cases.robustness_cases:{what}", backend,
                                      fmu_paths(backend)[model], timeout=300)
        return cache[key]

    return get


NOT_PROVIDED = [
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3GetOutputDerivatives",
    "fmi3GetIntervalFraction", "fmi3GetShiftFraction", "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction", "fmi3SetShiftDecimal", "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates", "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep",
    "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates",
    "fmi3ActivateModelPartition"]


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_every_fmi3_symbol_called_on_null_and_on_a_live_instance(fmi3_api, backend, which):
    out = fmi3_api(backend, MODELS[which], "every_symbol")
    exported, typed = out.pop("exported"), out.pop("typed")
    assert len(exported) == 75 and sorted(exported) == typed  # every typedef is exported
    assert set(out) == set(exported)
    assert out.pop("fmi3GetVersion")["NULL"] == "3.0"
    for name, r in out.items():
        null, live = r["NULL"], r["live"]
        if name.startswith("fmi3Instantiate"):
            assert null == (False, []) and live == (False, []), (name, r)  # name NULL
            continue
        if name == "fmi3FreeInstance":
            assert null == (None, []) and live == (None, []), r
            continue
        assert null == (ERROR, []), (name, null)  # unknown instance: refused unread
        status, lines = live
        assert status in (OK, ERROR), (name, live)
        if status == ERROR:  # never silently: a line naming the function
            assert len(lines) == 1 and name in lines[0], (name, live)
        if name in NOT_PROVIDED:
            assert status == ERROR and "is invalid: allowed never (" in lines[0], (name, live)
    for name in ("fmi3InstantiateModelExchange", "fmi3InstantiateScheduledExecution"):
        made, lines = out[name]["with logger"]
        assert not made and lines == [f"{name} is invalid: allowed fmi3InstantiateCoSimulation"
                                      " (this FMU is Co-Simulation only)"], (name, lines)


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_every_pointer_argument_null_is_refused_naming_the_parameter(fmi3_api, backend, which):
    out = fmi3_api(backend, MODELS[which], "null_arguments")
    pointers = {k: v for k, v in out.items() if "param" in v}
    want = 19 if backend == "native3" else 27 if which == "beam" else 30
    assert len(pointers) == want, sorted(pointers)
    for label, r in pointers.items():
        function = label.split()[0]
        if label == "fmi3SerializedFMUStateSize FMUState":  # every state has the one size
            assert r["status"] == OK, r
            continue
        assert r["valid"] == OK and r["status"] == ERROR, (label, r)
        # the line names the function and the parameter (FMUState, FMI 3.0's spelling)
        assert len(r["lines"]) == 1, (label, r)
        line = r["lines"][0].lower()
        assert function.lower() in line and f"{r['param'].lower()}" in line, (label, r)
        assert "= null is invalid" in line, (label, r)
    assert out["fmi3InstantiateCoSimulation instanceName"] == {
        "made": False, "lines": ["fmi3InstantiateCoSimulation refused: instanceName = NULL is "
                                 "invalid: allowed a non-empty name"]}
    token = out["fmi3InstantiateCoSimulation instantiationToken"]
    assert not token["made"] and "instantiationToken" in token["lines"][0]
    assert out["fmi3InstantiateCoSimulation token NULL, no logger"] == {"made": False}
    assert out["no logger: a refusal"] == {"status": ERROR, "step": ERROR}


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_fmi3_sizes_types_value_references_and_clocks_are_refused_with_a_message(
        fmi3_api, backend, which):
    from pdo_fmu.core.limits import default_Ts

    out = fmi3_api(backend, MODELS[which], "fmi3_specifics")
    clocked = backend == "native3-clocked"

    def refused(label, *texts):
        status, lines = out[label]
        assert status == ERROR and len(lines) == 1, (label, out[label])
        for text in texts:
            assert text in lines[0], (label, lines)

    if which == "beam":  # arrays: x0 has M = 2 elements, u 11
        for nv in (1, 3, 0):
            size = {1: "too small", 3: "too large", 0: "0"}[nv]
            for fn in ("fmi3GetFloat64", "fmi3SetFloat64"):
                refused(f"{fn} x0 nValues {size}", fn, f"nValues = {nv} is invalid: allowed 2")
        assert out["fmi3GetFloat64 x and u together, nValues = 2 + 11"] == (OK, [])
        for m in (1, 3, 0, 2**63):
            refused(f"fmi3SetUInt64 n_modes = {m}", f"n_modes = {m} is invalid: allowed 2")
        assert out["fmi3SetUInt64 n_modes = 2"] == (OK, [])
        refused("fmi3GetFloat64 n_modes", "n_modes", "fmi3GetFloat64", "UInt64")
        refused("fmi3SetFloat64 x (an output)", "(x) cannot be set")
    from pdo_fmu.core.interface import TABLE

    first = next(row.name for row in TABLE[MODELS[which]] if row.type == "Real")
    refused("fmi3GetInt32 on a Float64", f"({first})", "fmi3GetInt32", "Float64")
    refused("fmi3GetUInt64 on a Float64", f"({first})", "fmi3GetUInt64", "Float64")
    refused("fmi3GetBoolean on a Float64", "fmi3GetBoolean", "no Boolean variables")
    refused("fmi3SetFloat64 time", "(time) cannot be set")
    for vr in (99, 2**32 - 1):
        refused(f"fmi3GetFloat64 vr {vr}", f"value reference {vr} is invalid for "
                "fmi3GetFloat64: allowed 0 ... ")
    assert out["fmi3GetFloat64 time"] == (OK, [])
    # clocks: on the plain variant only refusals; on the clocked one only its own clock
    for vr in (1, 0):
        if clocked:
            refused(f"fmi3SetClock vr {vr}", f"value reference {vr} is invalid for "
                    "fmi3SetClock: allowed ")
        else:
            refused(f"fmi3SetClock vr {vr}", "fmi3SetClock is not allowed in state StepMode")
        refused(f"fmi3GetIntervalDecimal vr {vr}", f"value reference {vr} is invalid for "
                "fmi3GetIntervalDecimal")
        refused(f"fmi3GetClock vr {vr}", "fmi3GetClock")
    if clocked:
        clock = next(k for k in out if k.startswith("fmi3SetClock vr ")
                     and out[k] == (OK, []))
        vr = int(clock.split()[-1])
        refused(f"fmi3GetClock vr {vr}", "allowed only for output clocks")
        if which == "ctrl":  # the fixed interval Ts (shift 0)
            assert out[f"fmi3GetIntervalDecimal vr {vr}"] == (OK, [])
            assert out["interval"] == default_Ts()
        else:  # a triggered clock has no interval
            refused(f"fmi3GetIntervalDecimal vr {vr}", "triggered")
        made, st, lines = out["eventModeUsed other"]
        assert (made, st) == (False, None) and len(lines) == 1, out["eventModeUsed other"]
        assert "eventModeUsed = false is invalid for the clocked" in lines[0]
    else:
        # the plain variant (hasEventMode = false) instantiated with eventModeUsed = true:
        # refused (FMI 3.0, fmi3InstantiateCoSimulation: eventModeUsed may be true only if
        # hasEventMode is), pointing to the clocked variant
        made, st, lines = out["eventModeUsed other"]
        assert (made, st) == (False, None) and len(lines) == 1, out["eventModeUsed other"]
        assert "eventModeUsed = true is invalid for the plain" in lines[0]
        assert "--clocks" in lines[0]


# ---------------------------------------------------------------- FMU states, FMI 3.0
HEADER = struct.Struct("<IIQQQ16sII")  # magic, format, size, checksum, GUID hash, model, counts


def fnv1a(data: bytes) -> int:
    """FNV-1a, 64 bit (the checksum of native_glue.c's state header), written here."""
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _layout3(model, clocked, m=2):
    """The values of an FMI 3.0 state (native_glue.c snapshot): the FMI 2.0 layout with the
    clock after the parameters; the clocked controller also keeps its tick's outputs (the
    impulse J_n and the bit b, held between ticks)."""
    params = [v.name for v in expand(model, m) if v.row.causality == "parameter"]
    if model == "ModalBeam":
        values = (["impulse"] + [f"x[{i}]" for i in range(1, m + 1)]
                  + [f"xdot[{i}]" for i in range(1, m + 1)]
                  + ["energy_injected", "energy_dissipated"]
                  + ["pulse_force", "pulse_left"])  # the finite pulse acting (issue #12)
    else:
        values = ["y", "head", "n", "phase"] + [f"delay[{k}]" for k in range(MAX_DELAY + 1)]
        values += ["impulse", "b"] if clocked else []
    return ["lifecycle", "built", "time", "steps"] + params + ["clock"] + values


def _set_fields(blob, model, changes):
    clocked = len(blob) == HEADER.size + 8 * len(_layout3(model, True)) != HEADER.size + 8 * len(
        _layout3(model, False))
    fields = _layout3(model, clocked)
    out = bytearray(blob)
    for name, value in changes.items():
        struct.pack_into("<d", out, HEADER.size + 8 * fields.index(name), value)
    struct.pack_into("<Q", out, 16, fnv1a(bytes(out[HEADER.size:])))  # a valid checksum
    return bytes(out)


def _header(blob, offset, fmt, value):
    out = bytearray(blob)
    struct.pack_into(fmt, out, offset, value)
    return bytes(out)


STEP_MODE, EVENT_MODE = 8.0, 1024.0  # the lifecycle bits of runtime.h (StepMode, EventMode)
FIELDS = {  # field changes with a valid checksum -> the refusal names the field
    "lifecycle 12345": ("beam", {"lifecycle": 12345.0}, "lifecycle state 12345.0 is invalid"),
    "lifecycle two states": ("ctrl", {"lifecycle": 24.0}, "lifecycle state 24.0 is invalid"),
    "lifecycle ConfigurationMode": ("beam", {"lifecycle": 2048.0},
                                    "lifecycle state 2048.0 is invalid"),
    "clock 1 in Step Mode": ("ctrl", {"clock": 1.0},
                             "clock = 1.0 is invalid in state StepMode: allowed 0"),
    "clock 0.5": ("beam", {"clock": 0.5}, "clock = 0.5 is invalid in state StepMode"),
    "clock nan": ("beam", {"clock": math.nan}, "clock = nan is invalid"),
    "built 0 after initialisation": ("beam", {"built": 0.0}, "built = 0.0 is invalid"),
    "time inf": ("ctrl", {"time": math.inf}, "time = inf is invalid"),
    "steps 0.5": ("beam", {"steps": 0.5}, "step count = 0.5 is invalid"),
    "xi_s nan": ("beam", {"xi_s": math.nan}, "parameter xi_s = nan is invalid"),
    "xi_a 7": ("beam", {"xi_a": 7.0}, "parameter xi_a = 7.0 is invalid"),
    "x0[2] 1e200": ("beam", {"x0[2]": 1e200}, "parameter x0[2] = 1e+200 is invalid"),
    "L 2e9": ("ctrl", {"L": 2e9}, "parameter L = 2000000000 is invalid"),
    "sigma 7": ("ctrl", {"sigma": 7.0}, "parameter sigma = 7 is invalid"),
    "Ts 0": ("ctrl", {"Ts": 0.0}, "parameter Ts = 0.0 is invalid"),
    "x[1] inf": ("beam", {"x[1]": math.inf}, "x[1] = inf is invalid"),
    "xdot[2] nan": ("beam", {"xdot[2]": math.nan}, "xdot[2] = nan is invalid"),
    "impulse 1e101": ("beam", {"impulse": 1e101}, "impulse = 1e+101 is invalid"),
    "energy overflow": ("beam", {"x[2]": 1e300}, "the modal state has no finite energy"),
    "y inf": ("ctrl", {"y": math.inf}, "y = inf is invalid"),
    "phase nan": ("ctrl", {"phase": math.nan}, "phase = nan is invalid"),
    "head 1e8": ("ctrl", {"head": 1e8}, "delay-line head = 100000000.0 is invalid"),
    "bit beyond L": ("ctrl", {"delay[7]": 1.0}, "delay-line bit 7 = 1.0 is invalid"),
}
HEADERS = {  # (model, how, text)
    "magic": ("beam", lambda b: b"XXXX" + b[4:], "not an FMU state of pdo-fmu"),
    "format": ("ctrl", lambda b: _header(b, 4, "<I", 99), "state format 99 is invalid"),
    "size field": ("beam", lambda b: _header(b, 8, "<Q", len(b) + 8),
                   "is invalid: allowed"),
    "checksum": ("ctrl", lambda b: _header(b, 16, "<Q", fnv1a(b[HEADER.size:]) ^ 1),
                 "the state is corrupted"),
    "guid hash": ("beam", lambda b: _header(b, 24, "<Q", fnv1a(b"{another}")),
                  "a state of another FMU"),
    "model name": ("ctrl", lambda b: _header(b, 32, "16s", b"ModalBeam"),
                   "a state of another FMU"),
    "parameter count": ("beam", lambda b: _header(b, 48, "<I", 99), "99 parameters"),
    "value count": ("ctrl", lambda b: _header(b, 52, "<I", 3), "3 values"),
    "payload bit": ("beam", lambda b: b[:-9] + bytes([b[-9] ^ 1]) + b[-8:],
                    "the state is corrupted"),
    "truncated by one byte": ("ctrl", lambda b: b[:-1], "truncated or padded"),
    "truncated to a header fragment": ("beam", lambda b: b[:12], "shorter than a state header"),
    "empty": ("ctrl", lambda b: b"", "shorter than a state header"),
    "padded": ("beam", lambda b: b + b"\0" * 8, "truncated or padded"),
}
FOREIGN = {  # (target model, source backend, source model, text)
    "the other model's": ("beam", None, "PulseController", "a state of another FMU"),
    "the FMI 2.0 build's": ("ctrl", "native2", "PulseController", "a state of another FMU"),
    "the other variant's": ("beam", "other", "ModalBeam", "a state of another FMU"),
}


@pytest.fixture(scope="session")
def state_results(fmu_paths):
    cache = {}

    def get(backend):
        if backend in cache:
            return cache[backend]
        other = "native3" if backend == "native3-clocked" else "native3-clocked"
        blobs = {b: run_isolated("tests.cases.robustness_cases:state_blobs", b, fmu_paths(b))
                 for b in (backend, other, "native2")}
        own = blobs[backend]
        cases = [("as is " + m, m, "case_deserialise", (own[m],)) for m in MODELS.values()]
        for label, (which, changes, _) in FIELDS.items():
            m = MODELS[which]
            cases.append((label, m, "case_deserialise", (_set_fields(own[m], m, changes),)))
        for label, (which, how, _) in HEADERS.items():
            m = MODELS[which]
            cases.append((label, m, "case_deserialise", (how(own[m]),)))
        for label, (which, source, model, _) in FOREIGN.items():
            src = blobs[other if source == "other" else source or backend]
            cases.append((label, MODELS[which], "case_deserialise", (src[model],)))
        if backend == "native3-clocked":
            for m in MODELS.values():  # a state in Event Mode with the clock active
                cases.append((f"event mode {m}", m, "case_deserialise", (own[m, "event"],)))
                cases.append((f"event mode, clock 1, lifecycle StepMode {m}", m,
                              "case_deserialise",
                              (_set_fields(own[m, "event"], m, {"lifecycle": STEP_MODE}),)))
        cases += [(f"round trip {m}", m, "case_state_round_trip", (5, 23))
                  for m in MODELS.values()]
        cache[backend] = (run_isolated("tests.cases.robustness_cases:run_cases", backend,
                                       fmu_paths(backend), cases), own)
        return cache[backend]

    return get


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_fmi3_state_bytes_are_a_header_and_values_only(state_results, backend, which):
    _, blobs = state_results(backend)
    model = MODELS[which]
    blob = blobs[model]
    fields = _layout3(model, backend == "native3-clocked")
    assert len(blob) == HEADER.size + 8 * len(fields)
    magic, fmt, size, checksum, _, name, n_par, n_values = HEADER.unpack_from(blob)
    assert (magic, fmt, size) == (int.from_bytes(b"PDOS", "little"), 2, len(blob))
    assert checksum == fnv1a(blob[HEADER.size:]) and name.rstrip(b"\0") == model.encode()
    assert n_par + n_values + 5 == len(fields)  # + lifecycle, built, time, steps, clock
    values = dict(zip(fields, struct.unpack_from(f"<{len(fields)}d", blob, HEADER.size),
                      strict=True))
    assert values["lifecycle"] == STEP_MODE and values["built"] == 1 and values["steps"] == 5
    assert values["clock"] == 0.0
    if backend == "native3-clocked":
        event = dict(zip(fields, struct.unpack_from(f"<{len(fields)}d", blobs[model, "event"],
                                                    HEADER.size), strict=True))
        assert event["lifecycle"] == EVENT_MODE and event["clock"] == 1.0


@pytest.mark.parametrize("backend", FMI3)
def test_fmi3_rollback_and_serialisation_are_bit_identical(state_results, backend):
    res, _ = state_results(backend)
    for model in MODELS.values():
        r = res[f"round trip {model}"]
        assert r["statuses"] == [OK] * 6, r["statuses"]
        assert len(r["first"]) == 23 and r["first"][0] != r["first"][-1]
        # get state, step, set state, the same steps again: bit for bit (hex of every
        # scalar), and in a second instance from the serialised bytes
        assert r["again"] == r["first"] and r["restored"] == r["first"], model
        assert r["same bytes"], model


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("label", sorted(FIELDS) + sorted(HEADERS) + sorted(FOREIGN))
def test_a_tampered_or_foreign_fmi3_state_is_refused_and_changes_nothing(state_results,
                                                                         backend, label):
    res, _ = state_results(backend)
    for m in MODELS.values():
        assert res[f"as is {m}"]["status"] == OK and res[f"as is {m}"]["set"] == OK
    text = {**{k: v[2] for k, v in FIELDS.items()}, **{k: v[2] for k, v in HEADERS.items()},
            **{k: v[3] for k, v in FOREIGN.items()}}[label]
    r = res[label]
    assert r["status"] == ERROR, r
    assert len(r["lines"]) == 1, r
    assert r["lines"][0].startswith("fmi3DeserializeFMUState: the bytes are refused: "), r
    assert text in r["lines"][0], r
    assert all(r["unchanged"]) and r["recovered"] == OK, r


def test_a_clocked_state_in_event_mode_restores_and_its_clock_flag_is_checked(state_results):
    res, _ = state_results("native3-clocked")
    for m in MODELS.values():
        ok = res[f"event mode {m}"]
        assert (ok["status"], ok["set"], ok["lines"]) == (OK, OK, []), ok
        bad = res[f"event mode, clock 1, lifecycle StepMode {m}"]
        assert bad["status"] == ERROR and all(bad["unchanged"]), bad
        assert "clock = 1.0 is invalid in state StepMode: allowed 0" in bad["lines"][0], bad


def test_an_fmi2_state_claiming_fmi3_event_mode_is_refused(fmu_paths):
    # Event Mode is an FMI 3.0 state: the FMI 2.0 build refuses a state that claims it (the
    # FMI 3.0 build restores it, test above; both decode with native_glue.c)
    paths = fmu_paths("native2")
    blob = run_isolated("tests.cases.robustness_cases:state_blobs", "native2", paths)["ModalBeam"]
    fields = [f for f in _layout3("ModalBeam", False) if f != "clock"]  # FMI 2.0: no clock
    out = bytearray(blob)
    struct.pack_into("<d", out, HEADER.size + 8 * fields.index("lifecycle"), EVENT_MODE)
    struct.pack_into("<Q", out, 16, fnv1a(bytes(out[HEADER.size:])))
    res = run_isolated("tests.cases.robustness_cases:run_cases", "native2", paths,
                       [("as is", "ModalBeam", "case_deserialise", (blob,)),
                        ("event mode", "ModalBeam", "case_deserialise", (bytes(out),))])
    assert res["as is"]["status"] == OK
    r = res["event mode"]
    assert r["status"] == ERROR and all(r["unchanged"]) and r["recovered"] == OK, r
    assert "fmi2DeSerializeFMUstate: the bytes are refused: lifecycle state 1024.0 is invalid" \
        in r["lines"][0], r


# ------------------------------------------------------ random call sequences (FMI 3.0)
def _sequences():
    from hypothesis import strategies as st

    from tests.cases.robustness_cases import ACTIONS

    call = st.tuples(st.sampled_from(ACTIONS), st.integers(0, 60), st.integers(0, 60))
    start = [("EnterInitializationMode", 0, 0), ("ExitInitializationMode", 0, 0)]
    # half of the sequences start from a good initialisation, to reach the later states
    sequence = st.builds(lambda init, calls: (start if init else []) + calls, st.booleans(),
                         st.lists(call, min_size=10, max_size=30))
    return st.lists(sequence, min_size=25, max_size=25)


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_random_call_sequences_never_crash_and_error_is_sticky(fmu_paths, backend, which):
    """Random fmi3 calls with random (also bad) arguments on one instance per sequence, in a
    child process (hypothesis, derandomised by the profile of conftest.py; 4 examples of 25
    sequences of 10 to 32 calls): the process never crashes, every status is OK, Warning,
    Discard or Error, every Discard and Error is logged, and after an Error only the calls
    FMI 3.0 allows then succeed (getters, FMU-state calls, fmi3Reset) until fmi3Reset or an
    fmi3SetFMUState restores the instance."""
    from hypothesis import given, settings

    from tests.cases.robustness_cases import AFTER_ERROR

    path = fmu_paths(backend)[MODELS[which]]
    seen = {"calls": 0, "errors": 0, "ok after error": 0}

    @settings(max_examples=4, database=None)
    @given(_sequences())
    def check(sequences):
        logs = run_isolated("tests.cases.robustness_cases:random_sequences",
                            backend, path, sequences,
                            timeout=120)
        for seq, log in zip(sequences, logs, strict=True):
            failed = False
            for (action, status, logged), call in zip(log, seq, strict=True):
                seen["calls"] += 1
                assert action == call[0]
                assert status in (OK, WARNING, DISCARD, ERROR), (call, status, log)
                if status >= DISCARD:
                    assert logged, (call, status, log)
                if failed and status == OK:
                    assert action in AFTER_ERROR, (call, log)
                    seen["ok after error"] += 1
                if status == ERROR:
                    failed = True
                    seen["errors"] += 1
                elif status == OK and action in ("Reset", "SetFMUState"):
                    failed = False  # (a state taken in Error restores Error: not tracked)

    check()
    assert seen["calls"] > 500 and seen["errors"] > 50 and seen["ok after error"] > 10, seen


def test_fmi3_step_mode_is_refused_while_a_tick_is_not_committed(fmu_paths):
    # FMI 3.0: after fmi3SetClock the importer commits the tick with fmi3UpdateDiscreteStates
    # before fmi3EnterStepMode; entering Step Mode with the clock still active would lose it
    r = run_isolated("tests.cases.robustness_cases:uncommitted_tick",
                     fmu_paths("native3-clocked")["ModalBeam"])
    assert r["enter_step"] == ERROR, r
    assert any("fmi3EnterStepMode is refused: the clock kick is active" in line
               for line in r["lines"]), r
    assert r["after_update"] == OK, r
