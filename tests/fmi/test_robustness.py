"""One robustness suite over every backend: pythonfmu FMI 2.0 (``pythonfmu2``), native FMI
2.0 (``native2``), native FMI 3.0 plain (``native3``) and clocked (``native3-clocked``), M = 2
unless a case says otherwise (docs/design.md §2, §6).

The cases are written once (tests/cases/robustness_cases.py) on one raw ctypes adapter for
FMI 2.0 and 3.0 (tests/harness/raw_fmu.py: the FMU's bare shared library, typed from the
function-type header it ships). Every backend refuses the same bad input with the same
status and the same message, the function names and the state names of its standard aside
(fmi2GetReal ~ fmi3GetFloat64, StepComplete ~ StepMode, StepFailed ~ StepDiscarded). The
cases of one backend run in one child process (tests/harness/isolated.py; the child names
each case on stderr before it runs it, so a crash fails the tests naming the case); the
long ones (memory, threads, other builds) in their own. Expected texts come from
pdo_fmu.core.limits and from the FMI 2.0/3.0 standards (the state machines, the status
kinds), not from the C code; the state layout is the one documented in
pdo_fmu/fmi/native/native_glue.c, its checksum and GUID hash (FNV-1a) computed here.

Where a check runs on fewer backends, it says why next to it: FMI 2.0 only what FMI 3.0
does not have (fmi2SetupExperiment, fmi2CancelStep, the status queries, resource URIs);
FMI 3.0 only what FMI 2.0 does not have (arrays, clocks, Event Mode, the 75 symbols); the
native backends only the binary state layout (our pythonfmu FMUs' states are JSON: their
own table below); the native backends' texts say when (time, step) a value was refused,
the pythonfmu slave's do not.
"""

from __future__ import annotations

import math
import re
import struct

import pytest

from pdo_fmu.core.interface import expand
from pdo_fmu.core.limits import F0_MAX, FMU_NOISE_LIMITS, LIMITS, MAX_DELAY, TS_MAX, default_Ts
from pdo_fmu.core.modes import cantilever_roots
from tests.harness.isolated import run_isolated

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
BACKENDS = ["pythonfmu2", "native2", "native3", "native3-clocked"]
FMI2 = ["pythonfmu2", "native2"]
FMI3 = ["native3", "native3-clocked"]
NATIVE = ["native2", "native3", "native3-clocked"]
MODELS = {"beam": "ModalBeam", "ctrl": "PulseController"}
CASES = "tests.cases.robustness_cases"


@pytest.fixture(scope="session")
def fmu_paths(python_fmus, native_fmus, fmi3_fmus):
    """Paths of the two FMUs by backend (M = 2 unless given), each built once per session."""

    def get(backend, n_modes=2):
        built = {"pythonfmu2": lambda: python_fmus(n_modes),
                 "native2": lambda: native_fmus(n_modes),
                 "native3": lambda: fmi3_fmus(n_modes, False),
                 "native3-clocked": lambda: fmi3_fmus(n_modes, True)}[backend]()
        return {"ModalBeam": str(built.beam), "PulseController": str(built.controller)}

    return get


# --------------------------------------------------------------------- normalisation
_FUNCTIONS = {"GetReal": "GetFloat64", "SetReal": "SetFloat64", "GetInteger": "GetInt32",
              "SetInteger": "SetInt32", "GetFMUstate": "GetFMUState",
              "SetFMUstate": "SetFMUState", "DeSerializeFMUstate": "DeserializeFMUState",
              "SerializeFMUstate": "SerializeFMUState", "FreeFMUstate": "FreeFMUState",
              "SerializedFMUstateSize": "SerializedFMUStateSize"}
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


def fmi(backend: str) -> int:
    return 3 if backend in FMI3 else 2


# -------------------------------------------------------------------- the case table
def _limit_values():
    """Every parameter row with values outside its limit (pdo_fmu.core.limits): NaN, ±inf,
    twice the upper bound, an open bound itself, below a finite lower bound; an
    integer one below and above its range; a choice beyond the choices, and 0 if it is not
    one."""
    out = []
    for which, model in MODELS.items():
        for var in expand(model, 2):
            if var.row.causality != "parameter":
                continue
            limit = var.row.allowed  # LIMITS, or the noise's FMU_NOISE_LIMITS
            if limit.choices is not None:
                bad = [max(limit.choices) + 1] + ([0] if 0 not in limit.choices else [])
            elif limit.integer:  # the seed's top 2**31 - 1 is the 32-bit Integer's own
                bad = [int(limit.lo) - 1] + ([int(limit.hi) + 1] if limit.hi < 2**31 - 1
                                             else [])
            else:
                bad = [math.nan, math.inf, -math.inf, limit.hi * 2 if limit.hi else 1.0]
                if limit.lo_open:
                    bad.append(limit.lo)
                if limit.lo is not None and math.isfinite(limit.lo):
                    bad.append(limit.lo - max(0.1, abs(limit.lo)))
                if limit.hi_open:
                    bad.append(limit.hi)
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
    "impulse -1e101": ("beam", "impulse", -1e101, "impulse = -1e+101 is invalid: allowed "
                       "-1e+100 <= impulse <= 1e+100"),
    "impulse 1e154": ("beam", "impulse", 1e154, "impulse = 1e+154 is invalid: allowed "
                      "-1e+100 <= impulse <= 1e+100"),
    "impulse 1e308": ("beam", "impulse", 1e308, "impulse = 1e+308 is invalid: allowed "
                      "-1e+100 <= impulse <= 1e+100"),
    "impulse -1e308": ("beam", "impulse", -1e308, "impulse = -1e+308 is invalid: allowed "
                       "-1e+100 <= impulse <= 1e+100"),
    "impulse max float": ("beam", "impulse", 1.7976931348623157e308, "impulse = "
                          "1.7976931348623157e+308 is invalid: allowed -1e+100 <= impulse"),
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
    "gamma[1]": ("beam", "gamma[1]", 0.3,
                 "gamma[1] = 0.3 is refused: gamma[1] is a fixed parameter"),
    "x0[2]": ("beam", "x0[2]", 0.5, "x0[2] = 0.5 is refused: x0[2] is a fixed parameter"),
    "L": ("ctrl", "L", 2, "L = 2 is refused: L is a fixed parameter"),
    "sigma": ("ctrl", "sigma", -1, "sigma = -1 is refused: sigma is a fixed parameter"),
}

WRONG_TYPE = {  # (model, name, the setter's type, phase)
    "L with the Real setter": ("ctrl", "L", "Real", "init"),
    "L with the Real setter, after init": ("ctrl", "L", "Real", "step"),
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
    "SetInt32": {"Instantiated", "InitializationMode", "StepMode", "EventMode"},  # (ctrl: L)
    "GetFloat64": {"InitializationMode", "StepMode", "StepDiscarded", "Terminated", "Error",
                   "EventMode"},
    "GetFMUState": {"Instantiated", "InitializationMode", "StepMode", "StepDiscarded",
                    "Terminated", "Error", "EventMode"},
}
ALLOWED2 = {  # the FMI 2.0 functions without an FMI 3.0 counterpart
    "SetupExperiment": {"Instantiated"},
    "CancelStep": set(),  # allowed in StepInProgress only: fmi2DoStep never returns pending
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
#: what reach() sets after initialisation to put an instance in state Error
FIRST_ERROR = {"ModalBeam": "xi_s = 0.25 is refused: xi_s is a fixed parameter",
               "PulseController": "Ts = 0.25 is refused: Ts is a fixed parameter"}


def _order_cases(backend):
    states = STATES + (["EventMode"] if backend == "native3-clocked" else [])
    ops = dict(ALLOWED)
    ops.update(ALLOWED3 if backend in FMI3 else ALLOWED2)
    return [(f"order {op} in {state}", model, op, state)
            for op in ops for state in states for model in MODELS.values()
            if not (op in ("SetClock", "UpdateDiscreteStates") and backend == "native3")
            and not (op == "SetInt32" and model == "ModalBeam")]


UNKNOWN = ["NULL", "freed", "garbage", "foreign"]

# extreme but allowed starts: |x0|, |xdot0| <= 1e150, gamma up to its open bound, kicks of
# 1e100, steps from 1e-300 to 1e6 -- every call is either fine with finite outputs, or
# refused with a message and nothing changed (initialisation, set or step)
_GAMMA_TOP = 2 * float(cantilever_roots(1)[0]) ** 2 * (1 - 1e-15)
NUMBERS = {  # (model, parameters, inputs set, steps)
    "largest impulse and steps": ("beam", {}, {"impulse": F0_MAX}, [TS_MAX, 1e-300, 1.0,
                                                                   TS_MAX]),
    "largest finite y": ("ctrl", {}, {"y": 1.7976931348623157e308},
                         [default_Ts(), default_Ts() / 2, default_Ts() / 2, 1.7e308]),
    "a step beyond 1e6 after one of 0.5": ("beam", {}, {"impulse": 1.0}, [0.5, 1.7e308]),
    "extreme start 1": ("beam", {"x0[1]": 1e150, "xdot0[2]": -1e150}, {"impulse": -F0_MAX},
                        [1e-3, 1.0, 1e6]),
    "extreme start 2": ("beam", {"gamma[1]": 0.0, "gamma[2]": 0.0, "x0[2]": 1e150,
                                 "xdot0[1]": 1e150}, {"impulse": -F0_MAX}, [1e6, 1e6, 1e-300]),
    "extreme start 3": ("beam", {"gamma[1]": _GAMMA_TOP, "gamma[2]": _GAMMA_TOP,
                                 "x0[1]": -1e150}, {"impulse": -F0_MAX}, [1e6, 3.0, 1e-9]),
}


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
    for label, (which, params, sets, steps) in NUMBERS.items():
        cases.append((label, MODELS[which], "case_numbers", (params, sets, steps)))
    for model in MODELS.values():
        cases += [(f"many live {model}", model, "case_many_live", ()),
                  (f"re-entrant logger {model}", model, "case_reentrant_logger", ()),
                  (f"instantiate {model}", model, "case_instantiate", ()),
                  (f"repeated refusals {model}", model, "case_repeated_refusals", (5,)),
                  (f"foreign state handles {model}", model, "case_foreign_handles", ())]
        if backend in FMI2:
            cases.append((f"status queries {model}", model, "case_status_queries",
                          (1.5, 0.0625, 3)))
    return cases


@pytest.fixture(scope="session")
def results(fmu_paths):
    """All cases of a backend, computed in one child process (once per session)."""
    cache = {}

    def get(backend):
        if backend not in cache:
            paths = fmu_paths(backend)
            cache[backend] = run_isolated(f"{CASES}:run_cases", backend, paths,
                                          _cases(backend, paths), timeout=600)
        return cache[backend]

    return get


# ----------------------------------------------------------- refusals of bad values
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(INIT))
def test_a_parameter_outside_its_limit_is_refused_at_initialisation(results, backend, label):
    which, name, limit, value = INIT[label]
    with pytest.raises(ValueError) as err:  # the reference: pdo_fmu.core.limits
        (LIMITS[limit] if limit in LIMITS else FMU_NOISE_LIMITS[limit]).check(name, value)
    r = results(backend)[label]
    assert r["set"] == OK and r["status"] == ERROR, r
    text = f"initialisation refused: {err.value}"
    assert normal(r["lines"][0]) == text, r
    # pythonfmu2 adds the slave's exception: "fmi2ExitInitializationMode: ValueError: <text>"
    assert all(line.endswith(text) for line in r["lines"][1:]), r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(INPUTS))
def test_a_bad_input_is_refused_at_the_set_and_changes_nothing(results, backend, label):
    _, _, value, text = INPUTS[label]
    r = results(backend)[label]
    assert r["status"] == ERROR and r["unchanged"], r
    assert one_refusal(r["lines"], text), r
    if backend in NATIVE and math.isfinite(value):  # the native texts say when a number
        # beyond the bound was set
        assert r["lines"][0].endswith("set at t = 0.0, after step 0)"), r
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
    ts = default_Ts()
    h0 = ts / 4  # the good step before (robustness_cases._default_step) ...
    if label == "h across a sampling instant":  # ... leaves Ts - h0 to the next instant
        assert f"allowed h <= {ts - h0!r}" in r["lines"][0], r
        if backend in NATIVE:  # and the native text lists the step sizes that work
            assert normal(r["lines"][0]).startswith(
                f"fmi3DoStep refused step 2 from t = {h0!r} (the state is unchanged): "), r
            assert f"h = {ts!r}, {ts / 2!r}, {ts / 3!r}, ..." in r["lines"][0], r
    elif backend in NATIVE:
        h0 = 0.1 if STEPS[label][0] == "beam" else h0
        assert f"(a finite real number; step 2 from t = {h0!r} refused, the state is " \
               "unchanged)" in r["lines"][0], r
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
    model = MODELS[which]
    row = next(v.row for v in expand(model, 2) if v.name == name)
    if backend in FMI3:  # value reference = table row + 1 (time is 0)
        vr = [v.name for v in expand(model, 2) if v.index in (None, 0)].index(name) + 1
        setter = {"Real": "fmi3SetFloat64", "Integer": "fmi3SetInt32"}[as_type]
        want, has = {"Real": ("Float64", "Int32"), "Integer": ("Int32", "Float64")}[as_type]
        article = "an" if want[0] in "AEIOU" else "a"
        text = (f"value reference {vr} ({name}) is invalid for {setter}: allowed {article} "
                f"{want} variable ({name} is {has})")
    else:
        vr = next(v.value_reference for v in expand(model, 2) if v.name == name)
        value = "1.0" if as_type == "Real" else "1"
        right = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger"}[row.type]
        text = (f"{name} = {value} set with fmi2Set{as_type} is refused: {name} (value "
                f"reference {vr}) is of type {row.type}, allowed only with {right}")
    assert one_refusal(r["lines"], text), (r, text)


# --------------------------------------------------------------- the state machine
@pytest.mark.parametrize("backend", BACKENDS)
def test_every_function_in_a_wrong_state_is_refused_naming_function_and_state(results,
                                                                              backend):
    res = results(backend)
    allowed = {**ALLOWED, **ALLOWED2, **ALLOWED3}
    checked = 0
    for label, model, op, state in _order_cases(backend):
        r = res[f"{label} {model}"]
        assert r["way"] == OK, (label, r)
        refusal = [line for line in r["lines"] if "is not allowed in state" in line]
        if state in allowed[op]:
            assert not refusal, (label, model, r)
        else:
            function = f"fmi3{op}" if op != "SetParameter" else "fmi3SetFloat64"
            assert r["status"] == ERROR, (label, model, r)
            if op == "EnterEventMode" and backend == "native3" and state == "StepMode":
                assert any("eventModeUsed = true" in line for line in r["lines"]), r
            else:
                assert [state_part(line) for line in refusal] == [
                    f"{function} is not allowed in state {state}"], (label, model, r)
            if state == "Error":  # the refusal names the error that failed the instance
                assert "(after an earlier error: " in refusal[0], r
                assert FIRST_ERROR[model] in refusal[0], r
            if op == "DoStep" and state == "Instantiated":
                assert "the instance is not initialised" in refusal[0], r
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
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_repeated_refusals_in_state_error_name_the_first_error(results, backend, which):
    # the first refusal fails the instance; each later call is refused in state Error with
    # one line naming the first error (pythonfmu 0.7's binary over-released its slave at
    # the second refusal: SIGSEGV); the getters still answer, fmi*Reset recovers
    model = MODELS[which]
    r = results(backend)[f"repeated refusals {model}"]
    log = {label: (status, lines) for label, status, lines in r["log"]}
    name = "impulse" if which == "beam" else "y"
    text = f"{name} = nan is invalid: allowed a finite real number"
    assert log["initialise"] == (OK, [])
    status, lines = log["set 1"]
    assert status == ERROR and one_refusal(lines, text), lines
    for j in range(2, 6):
        status, lines = log[f"set {j}"]
        assert status == ERROR and len(lines) == 1, lines
        assert state_part(lines[0]) == "fmi3SetFloat64 is not allowed in state Error", lines
        assert "(after an earlier error: " in lines[0] and text in lines[0], lines
    status, lines = log["step"]
    assert status == ERROR and state_part(lines[0]) == "fmi3DoStep is not allowed in state Error"
    assert log["get"] == (OK, []) and r["value"] == 0.0  # unchanged
    for label in ("reset", "initialise again", "step again", "get again"):
        assert log[label] == (OK, []), (label, log[label])


# ------------------------------------------------------------ instances and loggers
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", UNKNOWN)
def test_an_instance_not_of_this_binary_is_refused_unread(results, backend, kind):
    # NULL, freed, a pointer to zeros, another FMU's live instance: every call fmi*Error,
    # nothing logged (there is no logger of this instance to log through), no crash;
    # afterwards a new instance works, and the other FMU's instance was not touched
    r = results(backend)[f"unknown {kind}"]
    calls = {"DoStep", "Get", "Set", "GetFMUState", "SetFMUState", "SerializedFMUStateSize",
             "SetDebugLogging", "Terminate", "Reset", "ExitInitializationMode"}
    if backend in FMI2:  # the FMI 2.0 functions without an FMI 3.0 counterpart
        calls |= {"GetRealStatus", "CancelStep"}
    assert set(r["statuses"]) == calls, r
    assert set(r["statuses"].values()) == {ERROR}, r
    assert r["lines"] == [] and r["after"] == OK, r
    if kind == "foreign":
        assert r["other after"] == OK, r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_more_live_instances_than_a_registry_chunk_are_told_apart(results, backend, which):
    # 150 instances at once (the registry of runtime.c grows in chunks of 64)
    r = results(backend)[f"many live {MODELS[which]}"]
    assert r["made"] == 150 and r["first"] == {OK} and r["again"] == {OK}, r
    assert r["freed half"] == {ERROR} and r["freed all"] == {ERROR}, r
    assert r["lines"] == [], r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_logger_that_calls_back_into_its_instance_does_not_crash(results, backend, which):
    # the refused set of impulse = NaN logs; the logger gets a value of, and frees, the same
    # instance from inside the callback
    r = results(backend)[f"re-entrant logger {MODELS[which]}"]
    assert r["initialise"] == OK and r["trigger"] == ERROR, r
    inside, (name, status, value), freed = r["got"]
    assert name == "Get" and status == OK and math.isfinite(value), r["got"]
    refused = [m for m in r["messages"] if "FreeInstance is not allowed" in m]
    assert [normal(m) for m in refused] == [
        "fmi3FreeInstance is not allowed from inside the instance's own logger callback: the "
        "instance is not freed (free it after the callback has returned)"], r["messages"]
    # first the refusal that triggered it (the text differs: on ctrl impulse is an output)
    assert len(r["messages"]) >= 2 and r["messages"][0] not in refused, r["messages"]
    # the instance was not freed from inside: it resets, initialises and steps; freed after
    assert (r["reset"], r["after"], r["after free"]) == (OK, OK, ERROR), r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_instantiation_checks_name_token_type_and_resources(results, backend, which,
                                                            fmu_paths):
    from fmpy import read_model_description

    token = read_model_description(fmu_paths(backend)[MODELS[which]]).guid
    out = results(backend)[f"instantiate {MODELS[which]}"]
    assert out.pop("good") == (True, [], OK)
    function = "fmi2Instantiate" if backend in FMI2 else "fmi3InstantiateCoSimulation"
    expected = {
        "name NULL": f"{function} refused: instanceName = NULL is invalid: allowed a "
                     "non-empty name",
        "name empty": f'{function} refused: instanceName = "" is invalid: allowed a '
                      "non-empty name",
    }
    if backend in FMI2:
        assert out.pop("callbacks NULL") == (False, [], None)  # nobody to tell
        expected |= {
            "token NULL": f"{function} refused: instance name a, guid NULL or type 1 is "
                          f"invalid: allowed a name, {token}, fmi2CoSimulation (1)",
            "token wrong": f"{function} refused: instance name a, guid {{not-this-fmu}} or type "
                           f"1 is invalid: allowed a name, {token}, fmi2CoSimulation (1)",
            "model exchange": f"{function} refused: instance name a, guid {token} or type 0 is "
                              f"invalid: allowed a name, {token}, fmi2CoSimulation (1)",
        }
    else:  # (fmi3InstantiateModelExchange: test_every_fmi3_symbol_... below)
        assert out.pop("logger NULL") == (True, [], OK)  # FMI 3.0: logMessage may be NULL
        tail = f"is invalid: allowed {token} (the token of this FMU's modelDescription.xml)"
        expected |= {"token NULL": f"{function} refused: instantiationToken = NULL {tail}",
                     "token wrong": f"{function} refused: instantiationToken = {{not-this-fmu}} "
                                    f"{tail}"}
    if backend == "pythonfmu2":  # its binary loads the slave from the resources folder
        need = ("allowed the file: URI of the FMU's resources folder (the slave's Python "
                "code is there)")
        expected |= {
            "resources NULL": f"{function} refused: fmi2ResourceLocation = NULL is invalid: "
                              f"{need}",
            "resources empty": f'{function} refused: fmi2ResourceLocation = "" is invalid: '
                               f"{need}",
            "resources missing": f"{function} refused: fmi2ResourceLocation = file:///"
                                 "nonexistent/pdo-fmu/resources is invalid: its path "
                                 "/nonexistent/pdo-fmu/resources is not an existing folder: "
                                 "allowed the file: URI of the FMU's resources folder",
        }
    else:  # the native FMUs need no resources
        for label in ("resources NULL", "resources empty", "resources missing"):
            assert out.pop(label) == (True, [], OK), label
    assert set(out) == set(expected), sorted(out)
    for label, text in expected.items():
        assert out[label] == (False, [text], None), (label, out[label])


# ------------------------------------------------------------------------ numbers
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(NUMBERS))
def test_finite_inputs_keep_finite_outputs_or_are_refused(results, backend, label):
    r = results(backend)[label]
    assert r["init"] == OK, r
    statuses = [status for _, status, *_ in r["log"]]
    if label in ("largest impulse and steps", *(k for k in NUMBERS if k.startswith("extreme"))):
        assert statuses == [OK] * len(statuses), r["log"]  # all allowed: all computed
    for call, status, lines, before, after in r["log"]:
        if status == OK:
            assert all(math.isfinite(v) for v in after.values()), (call, after)
        else:  # refused with a message, nothing changed
            assert status in (ERROR, DISCARD) and lines and after == before, (call, lines)
    if label in ("largest finite y", "a step beyond 1e6 after one of 0.5"):
        # the last step, beyond TS_MAX, is discarded naming it; before it everything works
        assert statuses == [OK] * (len(statuses) - 1) + [DISCARD], r["log"]
        assert STEP_TEXT in r["log"][-1][2][0], r["log"][-1]
        if backend in FMI2:  # what fmpy's simulate_fmu then asks: the slave ends, at the
            # last good time (fmi2Terminated, fmi2LastSuccessfulTime)
            steps = NUMBERS[label][3][:-1]
            assert r["after"] == {"Terminated": (OK, 1), "LastSuccessfulTime": (OK, sum(steps))}


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_start_without_finite_energy_is_refused_at_initialisation(fmu_paths, backend):
    # M = 40: Omega_40^2 = 1.54e4, so with x0[40] = 1e150 (allowed: |x0| <= 1e150) the
    # potential term (Omega_40^2 x0)^2 of the energy overflows; with 5e149 it does not
    w = float(cantilever_roots(40)[39])
    assert math.isinf((w * w * 1e150) * (w * w * 1e150))
    assert math.isfinite((w * w * 5e149) * (w * w * 5e149))
    r = run_isolated(f"{CASES}:run_cases", backend, fmu_paths(backend, 40), [
        ("overflow", "ModalBeam", "case_numbers", ({"x0[40]": 1e150}, {}, [0.1])),
        ("5e149", "ModalBeam", "case_numbers", ({"x0[40]": 5e149}, {}, [0.1]))])
    bad, ok = r["overflow"], r["5e149"]
    assert bad["init"] == ERROR
    assert normal(bad["lines"][0]).startswith(
        "initialisation refused: the modal state has no finite energy (energy = inf"), bad
    assert ok["init"] == OK and [status for _, status, *_ in ok["log"]] == [OK], ok
    assert all(math.isfinite(v) for v in ok["log"][0][4].values())


# -------------------------------------------------------- FMI 2.0 only: status queries
@pytest.mark.parametrize("backend", FMI2)  # (FMI 3.0 has no status queries)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_status_queries_answer_what_fmi2_defines(results, backend, which):
    # FMI 2.0 §4.2.4: fmi2GetStatus(fmi2DoStepStatus), fmi2GetRealStatus(
    # fmi2LastSuccessfulTime), fmi2GetBooleanStatus(fmi2Terminated); other kinds Discard
    out = results(backend)[f"status queries {MODELS[which]}"]
    t0, h, n = 1.5, 0.0625, 3
    time = t0
    for _ in range(n):
        time += h  # the time of the last successful step: start + the step sizes
    assert out["init and steps"][0] == OK
    assert out["getStatus(DoStepStatus)"] == (OK, 0, [])  # fmi2OK: never pending
    assert out["getRealStatus(LastSuccessfulTime)"] == (OK, time, [])
    assert out["getBooleanStatus(Terminated)"] == (OK, 0, [])
    for label in ("getRealStatus(Terminated)", "getStatus(PendingStatus)",
                  "getIntegerStatus(DoStepStatus)", "getBooleanStatus(DoStepStatus)",
                  "getStringStatus(PendingStatus)"):  # kinds FMI 2.0 does not define here
        status, _, lines = out[label]
        assert status == DISCARD and len(lines) == 1 and "is not defined: allowed" in lines[0]
    # the discards did not fail the instance: it steps on, time follows
    assert out["doStep"][0] == OK
    assert out["getRealStatus(LastSuccessfulTime) after a step"] == (OK, time + h, [])
    assert out["doStep(h = 0)"][0] == DISCARD
    # after a discarded step: the time of the last good one, and terminated (what fmpy's
    # simulate_fmu asks to stop at the last good time)
    assert out["getRealStatus(LastSuccessfulTime) after a discard"] == (OK, time + h, [])
    assert out["getBooleanStatus(Terminated) after a discard"] == (OK, 1, [])


# ------------------------------------------------------------ resources and folders
#: resource locations FMI 2.0 refuses, and why (RFC 8089 file: URIs, RFC 3986 encoding)
BAD_URIS = {
    "http://example.com/r": "the scheme is not file:",
    "file://otherhost/r": "the host otherhost is not local",
    "file:relative/r": "the path is not absolute",
    "/plain/path": "the scheme is not file:",
    "file:///tmp/%G1": "is not followed by two hex digits",
    "file:///tmp/%4": "is not followed by two hex digits",
    "file:///tmp/a%00b": "it encodes a NUL byte",
    "file:///tmp/a#fragment": "it has a query or fragment ('#'",
    "file:///tmp/a?query": "it has a query or fragment ('?'",
    "file://localhost": "it has no path after the authority",
}
ODD = "unpack ü 100% #1 [x]"  # only percent-decoding gives this folder's name back


@pytest.mark.parametrize("backend", FMI2)  # (FMI 3.0 passes a path: no URI to decode)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_resource_uris_are_decoded_or_refused_with_a_log_line(fmu_paths, backend, which,
                                                              tmp_path):
    folder = tmp_path / ODD
    good = {"file:/path": "file:{resources}", "file:///path": "file://{resources}",
            "file://localhost/path": "file://localhost{resources}"}
    other = {"NULL": None, "empty": "", "percent-encoded ü % #, elsewhere":
             "file:///tmp/a%C3%BCb%25c%23d%20e/"}
    out = run_isolated(f"{CASES}:resource_locations", backend, str(folder),
                       [*good.values(), *other.values(), *BAD_URIS],
                       fmu_paths(backend)[MODELS[which]])
    got = dict(zip([*good, *other, *BAD_URIS], out, strict=True))
    for label in good:  # ü, %, # and spaces in the folder: percent-encoded in the URI
        made, status, lines = got[label]
        assert made and status == OK, (label, lines)
        assert lines == [f"fmi2SetDebugLogging: logging on for instance res (resources at "
                         f"{folder}/resources)"], (label, lines)
    if backend == "native2":  # none needed: NULL and empty are fine, and any folder
        for label, shown in (("NULL", "none: fmi2ResourceLocation was NULL or empty"),
                             ("empty", "none: fmi2ResourceLocation was NULL or empty"),
                             ("percent-encoded ü % #, elsewhere", "/tmp/aüb%c#d e/")):
            made, status, lines = got[label]
            assert made and status == OK and f"(resources at {shown})" in lines[0], lines
    else:  # pythonfmu2 needs the folder (refusals: test_instantiation_checks_...)
        made, _, lines = got["percent-encoded ü % #, elsewhere"]
        assert not made and "its path /tmp/aüb%c#d e/ is not an existing folder" in lines[0]
    for uri, why in BAD_URIS.items():
        made, _, lines = got[uri]
        assert not made, uri
        assert len(lines) == 1 and lines[0].startswith(
            f"fmi2Instantiate refused: fmi2ResourceLocation = {uri} is invalid (") and \
            why in lines[0], (uri, lines)


@pytest.mark.parametrize("backend", FMI3)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_resource_path_is_taken_as_given(fmu_paths, backend, which, tmp_path):
    # FMI 3.0: resourcePath is a native path (no decoding); NULL or empty: none (the native
    # FMUs need none)
    folder = tmp_path / ODD
    elsewhere = "/tmp/a%C3%BCb %25#/resources/"
    out = run_isolated(f"{CASES}:resource_locations", backend, str(folder),
                       [str(folder / "resources") + "/", elsewhere, None, ""],
                       fmu_paths(backend)[MODELS[which]])
    shown = [f"{folder}/resources/", elsewhere] + ["none: resourcePath was NULL or empty"] * 2
    for (made, status, lines), where in zip(out, shown, strict=True):
        assert made and status == OK, lines
        assert lines == [f"fmi3SetDebugLogging: logging on for instance res (resources at "
                         f"{where})"], lines


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
@pytest.mark.parametrize("name", [ODD, b"unpack\xff"], ids=["umlaut-percent-hash", "not-utf8"])
def test_an_fmu_unpacked_in_an_oddly_named_folder_works(fmu_paths, backend, which, name,
                                                        tmp_path):
    # the resource location as fmpy makes it (FMI 2.0: pathlib's as_uri, percent-encoded;
    # FMI 3.0: the path + "/"): the FMU finds its folder back, byte for byte (0xff: no UTF-8)
    import os

    from tests.harness.raw_fmu import unzip

    folder = tmp_path / (os.fsdecode(name) if isinstance(name, bytes) else name)
    unzip(fmu_paths(backend)[MODELS[which]], str(folder))
    r = run_isolated(f"{CASES}:in_folder", backend, str(folder))
    assert r["status"] == OK and math.isfinite(r["value"]), r
    slash = "/" if backend in FMI3 else ""
    assert any(f"(resources at {folder}/resources{slash})" in line for line in r["lines"]), r


# ----------------------------------------------------------- threads and memory
THREAD_CASES = [dict(f1=0.19), dict(f1=0.024, x0=(0.0, 0.0)), dict(f1=0.31, sigma=-1, L=1),
                dict(f1=0.11, xi_s=0.7, b_pre=1)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_closed_loops_in_threads_give_the_maps_bits(fmu_paths, backend):
    # instances of one process stepped concurrently from four threads stay independent
    from pdo_fmu import PDOParams, iterate_map

    n = 400
    got = run_isolated(f"{CASES}:loops_in_threads", backend, fmu_paths(backend),
                       THREAD_CASES, n)
    for case, bits in zip(THREAD_CASES, got, strict=True):
        # the reference: the closed-form map of eq. (13), same parameters
        assert bits == iterate_map(PDOParams(**case), n).bits.tolist(), case


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_memory_stays_flat_over_state_loops_and_instance_cycles(fmu_paths, backend, which):
    # a leak of one state per loop: >= 100000 * 0.2 kB (native beam) or 8 kB (controller),
    # >= 10000 * 1 kB of JSON-able values (pythonfmu: its slave is slower); pythonfmu 0.7's
    # binary grew by 17..50 kB per instance cycle (> 34 MB over 2000)
    n_state, limit_kb = (10_000, 3072) if backend == "pythonfmu2" else (100_000, 1024)
    out = run_isolated(f"{CASES}:memory_loops", backend, fmu_paths(backend)[MODELS[which]],
                       n_state, 2000, timeout=900)
    assert out["bad"] == [], out
    for label, kb in out["growth_kb"].items():
        assert kb < limit_kb, (label, out["growth_kb"])


# --------------------------------------------------- the API: every symbol, NULL pointers
@pytest.fixture(scope="session")
def fmi3_api(fmu_paths):
    cache = {}

    def get(backend, model, what):
        key = backend, model, what
        if key not in cache:
            cache[key] = run_isolated(f"{CASES}:{what}", backend,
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


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_every_pointer_argument_null_is_refused_naming_the_parameter(fmi3_api, backend, which):
    out = fmi3_api(backend, MODELS[which], "null_arguments")
    pointers = {k: v for k, v in out.items() if "param" in v}
    want = {"beam": {"pythonfmu2": 17, "native2": 17, "native3": 26, "native3-clocked": 34},
            "ctrl": {"pythonfmu2": 21, "native2": 21, "native3": 22, "native3-clocked": 33}}
    # (the FMI 2.0 controller: fmi2Get/SetInteger of L; the FMI 3.0 beam: fmi3Get/SetInt32
    # of its Int32 seed)
    want = want[which][backend]
    assert len(pointers) == want, sorted(pointers)
    for label, r in pointers.items():
        function = normal(label.split()[0])
        assert r["valid"] == OK, (label, r)
        if label.endswith("FreeFMUstate FMUstate") or label.endswith("FreeFMUState FMUState"):
            # FMI 2.0 §2.1.8, FMI 3.0 §2.3.6: a NULL state to free is ignored
            assert (r["status"], r["lines"]) == (OK, []), r
            continue
        if function == "fmi3SerializedFMUStateSize" and r["param"] in ("FMUstate", "FMUState") \
                and backend in NATIVE:  # every native state has the one size
            assert (r["status"], r["lines"]) == (OK, []), r
            continue
        assert r["status"] == ERROR, (label, r)
        # the line names the function and the parameter (FMUState, FMI 3.0's spelling)
        assert len(r["lines"]) == 1, (label, r)
        line = normal(r["lines"][0])
        if function == "fmi3SetFMUState":
            assert line == "fmi3SetFMUState is invalid with a null state: allowed a state " \
                           "from fmi3GetFMUState", (label, r)
            continue
        assert line.lower().startswith(function.lower()), (label, r)
        assert f"{r['param'].lower()}" in line.lower(), (label, r)
        assert "= null is invalid" in line.lower(), (label, r)
    if backend in FMI2:  # (FMI 2.0 instantiation: test_instantiation_checks_...)
        return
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


# -------------------------------------------------------------------- FMU states
HEADER = struct.Struct("<IIQQQ16sII")  # magic, format, size, checksum, GUID hash, model, counts


def fnv1a(data: bytes) -> int:
    """FNV-1a, 64 bit (the checksum and GUID hash of native_glue.c's state header), written
    here."""
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _layout(model, backend, m=2):
    """The values of a native FMU state (native_glue.c snapshot): lifecycle, built, time,
    steps, the parameters, FMI 3.0 the clock, then the model's values; the clocked
    controller also keeps its tick's outputs (the impulse J_n and the bit b, held between
    ticks)."""
    params = [v.name for v in expand(model, m) if v.row.causality == "parameter"]
    if model == "ModalBeam":
        values = (["impulse"] + [f"x[{i}]" for i in range(1, m + 1)]
                  + [f"xdot[{i}]" for i in range(1, m + 1)]
                  + ["energy_injected", "energy_dissipated"]
                  + ["pulse_force", "pulse_left"]  # the finite pulse acting (model §10)
                  + ["beam_steps"])  # the beam's own step count: the thermal draws' counter
    else:
        values = ["y", "head", "n", "phase"] + [f"delay[{k}]" for k in range(MAX_DELAY + 1)]
        values += ["impulse", "b"] if backend == "native3-clocked" else []
    clock = ["clock"] if backend in FMI3 else []
    return ["lifecycle", "built", "time", "steps"] + params + clock + values


def _set_fields(blob, model, backend, changes):
    fields = _layout(model, backend)
    out = bytearray(blob)
    for name, value in changes.items():
        struct.pack_into("<d", out, HEADER.size + 8 * fields.index(name), value)
    struct.pack_into("<Q", out, 16, fnv1a(bytes(out[HEADER.size:])))  # a valid checksum
    return bytes(out)


def _header(blob, offset, fmt, value):
    out = bytearray(blob)
    struct.pack_into(fmt, out, offset, value)
    return bytes(out)


# the lifecycle bits of runtime.h (StepMode, StepCanceled, EventMode)
STEP_MODE, STEP_CANCELED, EVENT_MODE = 8.0, 64.0, 1024.0
#: FIELDS that only an FMI 3.0 state refuses (FMI 2.0 has no clock; StepCanceled is its state)
FMI3_ONLY = {"lifecycle StepCanceled", "lifecycle StepCanceled, beam"}
FIELDS = {  # field changes with a valid checksum -> the refusal names the field
    "lifecycle 12345": ("beam", {"lifecycle": 12345.0}, "lifecycle state 12345.0 is invalid"),
    "lifecycle 12345, controller": ("ctrl", {"lifecycle": 12345.0},
                                    "lifecycle state 12345.0 is invalid"),
    "lifecycle two states": ("ctrl", {"lifecycle": 24.0}, "lifecycle state 24.0 is invalid"),
    "lifecycle two states, beam": ("beam", {"lifecycle": 24.0},
                                   "lifecycle state 24.0 is invalid"),
    "lifecycle ConfigurationMode": ("beam", {"lifecycle": 2048.0},
                                    "lifecycle state 2048.0 is invalid"),
    # StepCanceled is a state of FMI 2.0, not of FMI 3.0 (FMI3_ONLY: native2 restores it)
    "lifecycle StepCanceled": ("ctrl", {"lifecycle": STEP_CANCELED},
                               "lifecycle state 64.0 is invalid: allowed one of the FMI 3.0 "
                               "states an FMU state records: Instantiated (2), "
                               "InitializationMode (4), StepMode (8), StepDiscarded (32), "
                               "Terminated (128), Error (256), EventMode (1024)"),
    "lifecycle StepCanceled, beam": ("beam", {"lifecycle": STEP_CANCELED},
                                     "lifecycle state 64.0 is invalid"),
    "clock 1 in Step Mode": ("ctrl", {"clock": 1.0},
                             "clock = 1.0 is invalid in state StepMode: allowed 0"),
    "clock 0.5": ("beam", {"clock": 0.5}, "clock = 0.5 is invalid in state StepMode"),
    "clock nan": ("beam", {"clock": math.nan}, "clock = nan is invalid"),
    "built 0 after initialisation": ("beam", {"built": 0.0}, "built = 0.0 is invalid"),
    "time inf": ("ctrl", {"time": math.inf}, "time = inf is invalid"),
    "time inf, beam": ("beam", {"time": math.inf}, "time = inf is invalid"),
    "steps 0.5": ("beam", {"steps": 0.5}, "step count = 0.5 is invalid"),
    "beam steps -1": ("beam", {"beam_steps": -1.0}, "steps = -1.0 is invalid: allowed an "
                      "integer 0 <= steps <= 2**53"),
    "xi_s nan": ("beam", {"xi_s": math.nan}, "parameter xi_s = nan is invalid"),
    "xi_a 7": ("beam", {"xi_a": 7.0}, "parameter xi_a = 7.0 is invalid"),
    "gamma[2] nan": ("beam", {"gamma[2]": math.nan}, "parameter gamma[2] = nan is invalid"),
    "x0[2] 1e200": ("beam", {"x0[2]": 1e200}, "parameter x0[2] = 1e+200 is invalid"),
    "L 2e9": ("ctrl", {"L": 2e9}, "parameter L = 2000000000 is invalid"),
    "sigma 7": ("ctrl", {"sigma": 7.0}, "parameter sigma = 7 is invalid: allowed one of"),
    "Ts 0": ("ctrl", {"Ts": 0.0}, "parameter Ts = 0.0 is invalid"),
    "x[1] inf": ("beam", {"x[1]": math.inf}, "x[1] = inf is invalid"),
    "xdot[2] nan": ("beam", {"xdot[2]": math.nan}, "xdot[2] = nan is invalid"),
    "impulse 1e101": ("beam", {"impulse": 1e101}, "impulse = 1e+101 is invalid"),
    "impulse nan": ("beam", {"impulse": math.nan}, "impulse = nan is invalid"),
    "energy overflow": ("beam", {"x[2]": 1e300}, "the modal state has no finite energy"),
    "tally -inf": ("beam", {"energy_dissipated": -math.inf},
                   "energy_dissipated = -inf is invalid"),
    "pulse_left beyond the pulse": ("beam", {"pulse_left": 0.5, "pulse_force": 1.0},
                                    "pulse_left = 0.5 is invalid: allowed 0 <= pulse_left "
                                    "<= 0.0"),
    "pulse_force inf": ("beam", {"pulse_force": math.inf}, "pulse_force = inf is invalid"),
    "pulse_force alone": ("beam", {"pulse_force": 1.0},
                          "pulse_force = 1.0, pulse_left = 0.0 is invalid: allowed both 0 "
                          "(no pulse) or neither"),
    "y inf": ("ctrl", {"y": math.inf}, "y = inf is invalid"),
    "phase nan": ("ctrl", {"phase": math.nan}, "phase = nan is invalid"),
    "phase < 0": ("ctrl", {"phase": -1e-3}, "phase = -0.001 is invalid"),
    "n = -1": ("ctrl", {"n": -1.0}, "sampling instant n = -1.0 is invalid"),
    "head 1e8": ("ctrl", {"head": 1e8}, "delay-line head = 100000000.0 is invalid"),
    "bit 2": ("ctrl", {"delay[0]": 2.0}, "delay-line bit 0 = 2.0 is invalid"),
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
    "padded by one byte": ("ctrl", lambda b: b + b"\0", "truncated or padded"),
}
FOREIGN = {  # (target model, source backend: "own", "M = 3" or a backend, source model)
    "the other model's": ("beam", "own", "PulseController"),
    "the other model's, into the controller": ("ctrl", "own", "ModalBeam"),
    "the M = 3 build's": ("beam", "M = 3", "ModalBeam"),  # (the controller has no M)
    **{f"{b}'s": ("beam" if k % 2 else "ctrl", b, MODELS["beam" if k % 2 else "ctrl"])
       for k, b in enumerate(BACKENDS)},
}
#: our pythonfmu FMUs' states: a JSON header line and the JSON of the slave's state
#: (fmu_src/slave.py); (model, [(path of keys, value)], text)
JSON = {
    "gamma nan": ("beam", [(["params", "values", "gamma"], math.nan)], "gamma = nan is invalid"),
    "x nan": ("beam", [(["model", "x"], [math.nan, 0.0])], "x[1] = nan is invalid"),
    "x short": ("beam", [(["model", "x"], [0.0])], "has 1 elements: allowed exactly 2"),
    "impulse huge": ("beam", [(["inputs", "impulse"], 1e308)],
                     "impulse = 1e+308 is invalid: allowed -1e+100 <= impulse <= 1e+100"),
    "time inf": ("beam", [(["time"], math.inf)], "not those of this FMU"),
    "L huge": ("ctrl", [(["params", "values", "L"], 2_000_000_000)],
               "L = 2000000000 is invalid"),
    "sigma seven": ("ctrl", [(["params", "values", "sigma"], 7)], "sigma = 7 is invalid"),
    "delay bit seven": ("ctrl", [(["model", "delay"], [7])], "bits in -1, 0, 1"),
    "delay too long": ("ctrl", [(["model", "delay"], [1] * 5)], "allowed 1 bits"),
    "phase nan": ("ctrl", [(["model", "phase"], math.nan)], "phase = nan is invalid"),
    "count negative": ("ctrl", [(["model", "n"], -1)], "n = -1 is invalid"),
    "y inf": ("ctrl", [(["model", "y"], math.inf)], "y = inf is invalid"),
    "unknown field": ("ctrl", [(["params", "values", "Ts2"], 1.0)], "not those of this FMU"),
    # a new gamma and a missing field: refused whole (it was half applied: gamma read 0.5)
    "initialized missing": ("beam", [(["params", "values", "gamma"], 0.5),
                                     (["params", "initialized"], "<delete>")], "'initialized'"),
    "initialized text": ("beam", [(["params", "initialized"], "yes")], "allowed a bool"),
    # the header: bytes of another model, build or format, or cut short, are refused whole
    "header model": ("beam", [(["header", "model"], "PulseController")],
                     "not a state of this"),
    "header guid": ("ctrl", [(["header", "guid"], "0" * 16)], "not a state of this"),
    "header version": ("beam", [(["header", "version"], 1)], "not a state of this"),
    "header size": ("ctrl", [(["header", "size"], 3)], "not a state of this"),
    "header modes": ("beam", [(["header", "n_modes"], 3)], "not a state of this"),
    "header checksum": ("ctrl", [(["header", "checksum"], "0" * 16)],
                        "the state is corrupted"),
    # the lifecycle state (the binary's, in the values): one of FMI 2.0's, and initialised
    # exactly after initialisation (as the native state's "built")
    "lifecycle EventMode": ("beam", [(["lifecycle"], "EventMode")],
                            "lifecycle = 'EventMode' is invalid: allowed one of the FMI 2.0 "
                            "states an FMU state records"),
    "lifecycle 8": ("ctrl", [(["lifecycle"], 8)], "lifecycle = 8 is invalid"),
    "lifecycle before initialisation": ("beam", [(["lifecycle"], "InitializationMode")],
                                        "initialized = True is invalid in state "
                                        "InitializationMode: allowed False"),
    "lifecycle missing": ("ctrl", [(["lifecycle"], "<delete>")], "not those of this FMU"),
    "an extra field": ("beam", [(["noise"], 0)], "not those of this FMU"),
}


@pytest.fixture(scope="session")
def blobs(fmu_paths):
    """Serialised states by model (robustness_cases.state_blobs) of a backend's build."""
    cache = {}

    def get(backend, n_modes=2):
        if (backend, n_modes) not in cache:
            cache[backend, n_modes] = run_isolated(f"{CASES}:state_blobs", backend,
                                                   fmu_paths(backend, n_modes))
        return cache[backend, n_modes]

    return get


def _foreign(backend):
    return [label for label, (_, source, _) in FOREIGN.items() if source != backend]


@pytest.fixture(scope="session")
def state_results(fmu_paths, blobs):
    cache = {}

    def get(backend):
        if backend in cache:
            return cache[backend]
        own = blobs(backend)
        cases = [("as is " + m, m, "case_deserialise", (own[m],)) for m in MODELS.values()]
        if backend in NATIVE:
            for label, (which, changes, _) in FIELDS.items():
                if ("clock" in changes or label in FMI3_ONLY) and backend not in FMI3:
                    continue  # (an FMI 2.0 state has no clock; StepCanceled is FMI 2.0's)
                m = MODELS[which]
                cases.append((label, m, "case_deserialise",
                              (_set_fields(own[m], m, backend, changes),)))
            for label, (which, how, _) in HEADERS.items():
                m = MODELS[which]
                cases.append((label, m, "case_deserialise", (how(own[m]),)))
        else:
            for label, (which, edits, _) in JSON.items():
                cases.append((label, MODELS[which], "case_json_state", (edits,)))
        for label in _foreign(backend):
            which, source, model = FOREIGN[label]
            src = own if source == "own" else blobs(backend, 3) if source == "M = 3" \
                else blobs(source)
            cases.append((label, MODELS[which], "case_deserialise", (src[model],)))
        if backend == "native3-clocked":
            for m in MODELS.values():  # a state in Event Mode with the clock active
                cases.append((f"event mode {m}", m, "case_deserialise", (own[m, "event"],)))
                cases.append((f"event mode, clock 1, lifecycle StepMode {m}", m,
                              "case_deserialise", (_set_fields(own[m, "event"], m, backend,
                                                               {"lifecycle": STEP_MODE}),)))
        cases += [(f"round trip {m}", m, "case_state_round_trip", (5, 23))
                  for m in MODELS.values()]
        cache[backend] = run_isolated(f"{CASES}:run_cases", backend, fmu_paths(backend),
                                      cases)
        return cache[backend]

    return get


@pytest.mark.parametrize("backend", NATIVE)  # (pythonfmu2's states are JSON: JSON below)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_state_bytes_are_a_header_and_values_only(blobs, fmu_paths, backend, which):
    from fmpy import read_model_description

    from tests.cases.robustness_cases import STATE_INSTANCE

    model = MODELS[which]
    token = read_model_description(fmu_paths(backend)[model]).guid
    blob = blobs(backend)[model]
    fields = _layout(model, backend)
    assert len(blob) == HEADER.size + 8 * len(fields)
    magic, fmt, size, checksum, guid_hash, name, n_par, n_values = HEADER.unpack_from(blob)
    assert (magic, fmt, size) == (int.from_bytes(b"PDOS", "little"), 2, len(blob))
    assert checksum == fnv1a(blob[HEADER.size:]) and guid_hash == fnv1a(token.encode())
    assert name.rstrip(b"\0") == model.encode()
    # + lifecycle, built, time, steps (and FMI 3.0 the clock)
    assert n_par + n_values + (5 if backend in FMI3 else 4) == len(fields)
    assert STATE_INSTANCE not in blob and token.encode() not in blob
    values = dict(zip(fields, struct.unpack_from(f"<{len(fields)}d", blob, HEADER.size),
                      strict=True))
    # values only: no pointer (a user-space address read as a double is subnormal)
    assert all(v == 0.0 or abs(v) >= 2.2250738585072014e-308 for v in values.values())
    assert values["lifecycle"] == STEP_MODE and values["built"] == 1 and values["steps"] == 5
    if which == "ctrl" and backend != "native3-clocked":
        # 5 steps of Ts/4: one sampling instant passed, a quarter period after it
        assert values["n"] == 1 and values["phase"] == pytest.approx(default_Ts() / 4)
    if backend in FMI3:
        assert values["clock"] == 0.0
    if backend == "native3-clocked":
        event = dict(zip(fields, struct.unpack_from(f"<{len(fields)}d", blobs(backend)[
            model, "event"], HEADER.size), strict=True))
        assert event["lifecycle"] == EVENT_MODE and event["clock"] == 1.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_rollback_and_serialisation_are_bit_identical(state_results, backend):
    res = state_results(backend)
    for model in MODELS.values():
        r = res[f"round trip {model}"]
        assert r["statuses"] == [OK] * 6, r["statuses"]
        assert len(r["first"]) == 23 and r["first"][0] != r["first"][-1]
        # get state, step, set state, the same steps again: bit for bit (hex of every
        # scalar), and in a second instance from the serialised bytes
        assert r["again"] == r["first"] and r["restored"] == r["first"], model
        assert r["same bytes"], model


def _refused_state(r, backend, text):
    """A refused state: Error, one line naming the refusal and ``text``; nothing changed,
    and a good state still restores the instance."""
    assert r["status"] == ERROR, r
    if backend == "pythonfmu2":  # the slave's refusal, then the binary's line naming it
        assert r["lines"][0].startswith("fmi2DeSerializeFMUstate: ValueError: "
                                        "fmi2DeSerializeFMUstate refused: "), r
    else:
        assert len(r["lines"]) == 1, r
        assert normal(r["lines"][0]).startswith(
            "fmi3DeserializeFMUState: the bytes are refused: "), r
    assert text in r["lines"][0], r
    assert all(r["unchanged"]) and r["recovered"] == OK, r


@pytest.mark.parametrize("backend", NATIVE)
@pytest.mark.parametrize("label", sorted(FIELDS) + sorted(HEADERS))
def test_a_tampered_state_is_refused_and_changes_nothing(state_results, backend, label):
    if (label.startswith("clock") or label in FMI3_ONLY) and backend not in FMI3:
        return  # (an FMI 2.0 state has no clock, StepCanceled is its: not cases of native2)
    res = state_results(backend)
    for m in MODELS.values():
        assert res[f"as is {m}"]["status"] == OK and res[f"as is {m}"]["set"] == OK
    text = {**{k: v[2] for k, v in FIELDS.items()}, **{k: v[2] for k, v in HEADERS.items()}}
    _refused_state(res[label], backend, text[label])


@pytest.mark.parametrize(("backend", "label"), [(b, label) for b in BACKENDS
                                                for label in _foreign(b)])
def test_a_state_of_another_fmu_is_refused_and_changes_nothing(state_results, backend, label):
    which, source, model = FOREIGN[label]
    if backend == "pythonfmu2":  # its header names model, M and GUID hash
        text = f"are not a state of this {MODELS[which]}"
    elif source == "pythonfmu2":  # a JSON header where the native header should be
        text = "not an FMU state of pdo-fmu"
    else:
        text = "a state of another FMU"
    _refused_state(state_results(backend)[label], backend, text)


@pytest.mark.parametrize("label", sorted(JSON))
def test_a_tampered_pythonfmu_state_is_refused_and_changes_nothing(state_results, label):
    # our pythonfmu FMUs only (their states are JSON); the refusal is fmi2Error with the
    # slave's message (our binary, fmi2_python.c; pythonfmu 0.7's answered fmi2Fatal): at
    # fmi2DeSerializeFMUstate for the header, at fmi2SetFMUstate for the fields
    *_, text = JSON[label]
    r = state_results("pythonfmu2")[label]
    assert (r["status"], r["set"]) in ((ERROR, None), (OK, ERROR)), r
    refused = [line for line in r["lines"] if "refused" in line]
    assert refused and text in refused[0], r
    # nothing changed: every output reads as before, and as in an instance that was never
    # handed the state
    assert r["unchanged"] and r["untouched"], r


def test_a_clocked_state_in_event_mode_restores_and_its_clock_flag_is_checked(state_results):
    res = state_results("native3-clocked")
    for m in MODELS.values():
        ok = res[f"event mode {m}"]
        assert (ok["status"], ok["set"], ok["lines"]) == (OK, OK, []), ok
        bad = res[f"event mode, clock 1, lifecycle StepMode {m}"]
        assert bad["status"] == ERROR and all(bad["unchanged"]), bad
        assert "clock = 1.0 is invalid in state StepMode: allowed 0" in bad["lines"][0], bad


def test_an_fmi2_state_claiming_fmi3_event_mode_is_refused(fmu_paths, blobs):
    # Event Mode is an FMI 3.0 state: the FMI 2.0 build refuses a state that claims it (the
    # FMI 3.0 build restores it, test above; both decode with native_glue.c)
    blob = blobs("native2")["ModalBeam"]
    bad = _set_fields(blob, "ModalBeam", "native2", {"lifecycle": EVENT_MODE})
    res = run_isolated(f"{CASES}:run_cases", "native2", fmu_paths("native2"),
                       [("as is", "ModalBeam", "case_deserialise", (blob,)),
                        ("event mode", "ModalBeam", "case_deserialise", (bad,))])
    assert res["as is"]["status"] == OK
    r = res["event mode"]
    assert r["status"] == ERROR and all(r["unchanged"]) and r["recovered"] == OK, r
    assert "fmi2DeSerializeFMUstate: the bytes are refused: lifecycle state 1024.0 is invalid" \
        in r["lines"][0], r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_state_handles_this_instance_did_not_make_are_refused_unread(results, backend, which):
    # a state of another instance, a freed one, a pointer to garbage: set, free, get into
    # and serialise are refused naming the handle, never read through it
    out = results(backend)[f"foreign state handles {MODELS[which]}"]
    assert out.pop("size of b's state in b") == (OK, [])
    assert len(out) == 12, sorted(out)
    for label, (status, lines) in out.items():
        assert status == ERROR, (label, status)
        assert len(lines) == 1 and "is not an FMU state of this instance" in lines[0], (label,
                                                                                       lines)


# -------------------------------------- FMI 3.0 only: random call sequences, clock ticks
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
        logs = run_isolated(f"{CASES}:random_sequences",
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
    r = run_isolated(f"{CASES}:uncommitted_tick", fmu_paths("native3-clocked")["ModalBeam"])
    assert r["enter_step"] == ERROR, r
    assert any("fmi3EnterStepMode is refused: the clock kick is active" in line
               for line in r["lines"]), r
    assert r["after_update"] == OK, r


# ------------------------------------------ FMU states and modes: what a state promises
def _json_state(blob: bytes, changes: dict) -> bytes:
    """A pythonfmu state with top-level ``changes`` and the header's size and checksum
    recomputed (SHA-256 of the values, 16 hex digits: slave_support.encode_state)."""
    import hashlib
    import json

    head, _, body = blob.partition(b"\n")
    header, state = json.loads(head), {**json.loads(body), **changes}
    new = json.dumps(state).encode()
    header.update(size=len(new), checksum=hashlib.sha256(new).hexdigest()[:16])
    return json.dumps(header).encode() + b"\n" + new


@pytest.fixture(scope="session")
def mode_results(fmu_paths, blobs):
    """The state and mode cases of a backend, in one child process (once per session)."""
    cache = {}

    def get(backend):
        if backend in cache:
            return cache[backend]
        own = blobs(backend)
        cases = []
        for which, model in MODELS.items():
            cases.append((f"flips {which}", model, "case_bit_flips", (5,)))
            cases.append((f"fresh {which}", model, "case_fresh_restore", (5, 11)))
            odd = (_json_state(own[model], {"lifecycle": "StepCanceled"})
                   if backend == "pythonfmu2"
                   else _set_fields(own[model], model, backend, {"lifecycle": STEP_CANCELED}))
            cases.append((f"free {which}", model, "case_free_in_every_state", (odd,)))
        for label, (which, params, inputs, names, _) in FOLLOW.items():
            cases.append((label, MODELS[which], "case_init_follow", (params, inputs, names)))
        for label, (which, name, value, output) in FOLLOW_REFUSED.items():
            if output is None and backend != "native3-clocked":
                continue  # (the interval of a clock: the clocked build only)
            cases.append((label, MODELS[which], "case_init_follow_refused",
                          (name, value, output)))
        cache[backend] = run_isolated(f"{CASES}:run_cases", backend, fmu_paths(backend),
                                      cases, timeout=600)
        return cache[backend]

    return get


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_every_bit_flip_of_a_serialised_state_is_refused_with_a_log_line(mode_results,
                                                                         backend, which):
    # every bit of the state's bytes (after 5 steps) flipped in turn: the header, the
    # checksum and the field checks refuse each flip with Error and a log line; none is
    # accepted, so none can change an output (pythonfmu2: the header is JSON, the values
    # have a SHA-256 checksum; the native states an FNV-1a one)
    r = mode_results(backend)[f"flips {which}"]
    assert r["bits"] >= 8 * 200, r["bits"]
    assert (r["accepted"], r["unlogged"], r["other"], r["changed"]) == ([], [], [], []), r
    assert r["unchanged"] and r["recovered"] == OK, r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_state_restored_into_a_fresh_instance_carries_on_from_it(mode_results, backend,
                                                                   which):
    # a state of a stepped instance set into one that was only instantiated: the lifecycle
    # state comes with it (Step Mode), the outputs read are the state's, the same steps
    # give the same outputs bit for bit -- and initialising after it is refused with a log
    # line (FMI: Enter Initialization Mode only from Instantiated), the state kept
    r = mode_results(backend)[f"fresh {which}"]
    assert r["statuses"] == [OK, OK, OK], r
    assert r["read"] == r["at state"], r
    assert len(r["first"]) == 11 and r["restored"] == r["first"], which
    assert r["init"] == ERROR, r
    assert r["init lines"] and all("is not allowed in state StepMode" in normal(line)
                                   for line in r["init lines"][:1]), r
    assert r["kept"] == r["at state"], r


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_free_instance_frees_in_every_state_even_after_an_odd_state(mode_results, backend,
                                                                    which):
    # FreeInstance is never refused: after it, in whatever state the instance was, the
    # binary no longer knows the instance (a call on it: Error, no log line) -- nothing
    # leaks. The odd state: lifecycle StepCanceled with a valid checksum, a state of FMI
    # 2.0 (restored there) but not of FMI 3.0 (refused there)
    out = mode_results(backend)[f"free {which}"]
    expected = {"Instantiated", "InitializationMode", "StepMode", "StepDiscarded",
                "Terminated", "Error", "odd state"}
    expected |= {"EventMode"} if backend == "native3-clocked" else set()
    expected |= {"ConfigurationMode"} if backend in FMI3 else set()
    assert set(out) == expected
    for state, (status, known, lines) in out.items():
        assert lines == [], (state, lines)
        assert tuple(known) == (ERROR, []), (state, known)
        if state != "odd state":
            assert status == OK, (state, status)
    ready, st_de, st_set = out["odd state"][0]
    assert ready == OK
    if backend in FMI3:
        assert (st_de, st_set) == (ERROR, None), out["odd state"]
    else:
        assert (st_de, st_set) == (OK, OK), out["odd state"]


def _follow_beam():
    """Initialization Mode, beam: x0, xdot0 and xi_s set; x, xdot, the sensor y = Σ ψᵢ(ξ_s)
    xᵢ (model §2) and E = Σ (ẋᵢ² + (βᵢ² xᵢ)²)/2 (βᵢ the cantilever roots) expected."""
    from pdo_fmu.core.modes import mode_shapes

    x, xdot, xi = [2e-3, 5e-4], [0.25, 0.0], 0.5
    psi, beta = mode_shapes(xi, 2), cantilever_roots(2)
    y = float(sum(p * u for p, u in zip(psi, x, strict=True)))
    energy = float(sum(0.5 * (v * v + (b * b * u) ** 2) for u, v, b in zip(x, xdot, beta,
                                                                           strict=True)))
    params = {"xi_s": xi, "x0[1]": x[0], "x0[2]": x[1], "xdot0[1]": xdot[0]}
    return ("beam", params, {}, ["x[1]", "x[2]", "xdot[1]", "y", "energy"],
            [x[0], x[1], xdot[0], y, energy])


FOLLOW = {  # (model, parameters, inputs, names read, values expected after the sets)
    "follow beam": _follow_beam(),
    # b = sgn(y - y0) (direct feedthrough; sgn(0.3 - 0.5) = -1); clocked: b is the bit of
    # the last tick (+1 before the first), the interval of the clock is Ts
    "follow ctrl": ("ctrl", {"Ts": 0.5, "offset": 0.5}, {"y": 0.3}, ["b"], [-1]),
}
FOLLOW_REFUSED = {  # (model, parameter, value outside its limit, output read; None: interval)
    "follow refused beam": ("beam", "gamma[1]", math.nan, "y"),
    "follow refused ctrl": ("ctrl", "Ts", 0.0, "b"),
    "follow refused interval": ("ctrl", "Ts", -1.0, None),
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(FOLLOW))
def test_values_read_in_initialization_mode_follow_the_parameters_set_there(mode_results,
                                                                            backend, label):
    # docs/design.md §6: before initialisation the model is the one built from the
    # parameters as set (and the inputs); what is read there is what initialisation gives
    which, params, inputs, names, want = FOLLOW[label]
    r = mode_results(backend)[label]
    assert r["statuses"] == [OK] * 5 and r["lines"] == [], r
    if which == "ctrl" and backend == "native3-clocked":
        want = [1]  # (clocked: the bit of the last tick; none yet)
        assert r["interval"] == (OK, 0.5), r
    assert r["after"] == pytest.approx(want, rel=1e-12, abs=0.0), r
    assert r["initialised"] == r["after"], r
    if which == "beam":
        assert r["before"][0] == 1e-3  # (the start x0[1]) -- so the sets did change it
    elif backend != "native3-clocked":
        assert r["before"] == [1]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label", sorted(FOLLOW_REFUSED))
def test_a_value_read_after_a_parameter_outside_its_limit_is_refused_naming_it(
        mode_results, backend, label):
    # the model cannot be built from such a parameter: a read of a model value is refused
    # (Error) naming the parameter, its value and range -- the text of pdo_fmu.core.limits,
    # as initialisation would refuse it; the parameter itself reads as set
    which, name, value, output = FOLLOW_REFUSED[label]
    if output is None and backend != "native3-clocked":
        return  # (the interval of a clock: the clocked build only)
    limit = next(v.row.limit for v in expand(MODELS[which], 2) if v.name == name)
    with pytest.raises(ValueError) as err:
        LIMITS[limit].check(name, value)
    r = mode_results(backend)[label]
    status, got = r["parameter"]
    assert r["set"] == OK and status == OK and (got == value or got != got), r
    assert r["output"] == ERROR, r
    function = ("fmi3GetIntervalDecimal" if output is None else "fmi3GetInt32" if output == "b"
                else "fmi3GetFloat64")
    text = (f"{function} is refused: the values read before initialisation follow the "
            f"parameters set, and {err.value}")
    assert one_refusal([normal(line) for line in r["lines"]], text), r
