"""Child-process side of tests/fmi/test_robustness.py: the cases, written once for every
backend (pythonfmu FMI 2.0, native FMI 2.0, native FMI 3.0 plain and clocked), on the raw
ctypes adapter of tests.harness.raw_fmu (one for FMI 2.0 and 3.0, in the scalar names of
pdo_fmu.core.interface.expand). A case returns plain data (statuses, lines, values) that
the test compares across backends.
"""

from __future__ import annotations

import ctypes
import os
import sys
from ctypes import (
    byref,
    c_bool,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint32,
    c_uint64,
    c_void_p,
)

from tests.harness.raw_fmu import DISCARD, ERROR, OK, RawFMU

BACKENDS = {"pythonfmu2": (2, True, False), "native2": (2, False, False),
            "native3": (3, False, False), "native3-clocked": (3, False, True)}


def open_fmu(backend: str, path: str) -> RawFMU:
    """The adapter of ``backend`` (pythonfmu2, native2, native3, native3-clocked) on the FMU
    at ``path``; it checks that the FMU is of that backend."""
    a = RawFMU(path)
    assert (a.fmi, a.python, a.clocked) == BACKENDS[backend], (backend, path)
    return a


# --------------------------------------------------------------------------- helpers
def ready(a, c, params=None):
    """Instantiated -> initialised with ``params`` -> stepping (Step Mode): the status."""
    return a.initialise(c, params)


def outputs(a, model):
    """The scalar names of the Real/Integer model values read back to see a change."""
    return [name for name, s in a.scalars.items() if s.row.causality != "calculatedParameter"]


def _snapshot(a, c, model):
    return a.get(c, outputs(a, model))[1]


def _mark(label):
    print(f"case: {label}", file=sys.stderr, flush=True)  # a crash report names the case


def _default_step(model):
    from pdo_fmu.core.limits import default_Ts

    return default_Ts() / 4 if model == "PulseController" else 0.1


# ------------------------------------------------------------------------------ cases
def case_init_param(a, model, name, value):
    """A parameter set before initialisation; initialisation: status and lines."""
    c = a.new()
    a.lines.clear()
    st_set = a.enter_init(c) | a.set(c, name, value)
    st = a.exit_init(c)
    out = {"set": st_set, "status": st, "lines": list(a.lines)}
    a.free(c)
    return out


def case_set_input(a, model, name, value):
    """An input set after initialisation: status, lines, values unchanged, the next step."""
    c = a.new()
    ready(a, c)
    before = _snapshot(a, c, model)
    a.lines.clear()
    st = a.set(c, name, value)
    lines = list(a.lines)
    after = _snapshot(a, c, model)
    nxt = a.step(c, 0.0, _default_step(model))
    a.free(c)
    return {"status": st, "lines": lines, "unchanged": before == after, "next step": nxt}


def case_bad_step(a, model, h):
    """A step of size h after one good step: status, lines, values unchanged, and what a
    step after it is answered."""
    c = a.new()
    ready(a, c)
    h0 = _default_step(model)
    first = a.step(c, 0.0, h0)
    before = _snapshot(a, c, model)
    a.lines.clear()
    st = a.step(c, h0, h)
    lines = list(a.lines)
    after = _snapshot(a, c, model)
    a.lines.clear()
    nxt = a.step(c, h0, h0)
    out = {"first": first, "status": st, "lines": lines, "unchanged": before == after,
           "next": nxt, "next lines": list(a.lines)}
    a.free(c)
    return out


def case_fixed_after_init(a, model, name, value):
    """A fixed parameter set after initialisation: status, lines, value kept; later step."""
    c = a.new()
    ready(a, c)
    before = a.get(c, [name])[1]
    a.lines.clear()
    st = a.set(c, name, value)
    lines = list(a.lines)
    after = a.get(c, [name])
    nxt = a.step(c, 0.0, _default_step(model))
    a.free(c)
    return {"status": st, "lines": lines, "kept": (after[0], after[1] == before),
            "next step": nxt}


def case_wrong_type(a, model, name, as_type, phase):
    """A variable set with the setter of another type (before or after initialisation)."""
    c = a.new()
    if phase == "init":
        a.enter_init(c)
    else:
        ready(a, c)
    a.lines.clear()
    st = a.set(c, name, 1, as_type=as_type)
    out = {"status": st, "lines": list(a.lines)}
    a.free(c)
    return out


# the abstract states a case can put an instance in, and how
def reach(a, c, state, model):
    """Bring a fresh instance into ``state``; returns the statuses on the way."""
    if state == "Instantiated":
        return OK
    if state == "InitializationMode":
        return a.enter_init(c)
    if state == "EventMode":  # clocked only: right after initialisation
        return a.enter_init(c) | a.exit_init(c)
    st = ready(a, c)
    if state == "StepMode":
        return st
    if state == "StepDiscarded":
        return st | (a.step(c, 0.0, -1.0) ^ DISCARD)
    if state == "Terminated":
        return st | a.terminate(c)
    if state == "Error":
        first = "xi_s" if model == "ModalBeam" else "Ts"
        return st | (a.set(c, first, 0.25) ^ ERROR)
    raise AssertionError(state)


def call_op(a, c, op, model):
    """One abstract call (named by its FMI 3.0 function) through the adapter."""
    h = _default_step(model)
    first = "xi_s" if model == "ModalBeam" else "Ts"
    if op == "DoStep":
        return a.step(c, 0.0, h)
    if op == "EnterInitializationMode":
        return a.enter_init(c) if a.fmi == 3 else a.lib.fmi2EnterInitializationMode(c)
    if op == "ExitInitializationMode":
        return a.exit_init(c)
    if op == "Terminate":
        return a.terminate(c)
    if op == "SetParameter":
        return a.set(c, first, 0.25)
    if op == "GetFloat64":
        return a.get(c, [first])[0]
    if op == "GetFMUState":
        st, handle = a.get_state(c)
        return st
    if op == "SetInt32":  # the controller's Integer parameter L
        return a.set(c, "L", 2)
    if a.fmi == 2:
        if op == "SetupExperiment":
            return a.f["fmi2SetupExperiment"](c, 0, 0.0, 0.0, 0, 0.0)
        if op == "CancelStep":
            return a.f["fmi2CancelStep"](c)
        raise AssertionError(op)
    if op == "EnterStepMode":
        return a.f["fmi3EnterStepMode"](c)
    if op == "EnterEventMode":
        return a.f["fmi3EnterEventMode"](c)
    if op == "UpdateDiscreteStates":
        flags = [c_bool() for _ in range(5)]
        return a.f["fmi3UpdateDiscreteStates"](c, *[byref(x) for x in flags], byref(c_double()))
    if op == "SetClock":
        vr = a.clock_vr if a.clocked else 0
        return a.f["fmi3SetClock"](c, (c_uint32 * 1)(vr), 1, (c_bool * 1)(True))
    if op == "GetIntervalDecimal":
        vr = a.clock_vr if a.clocked else 0
        return a.f["fmi3GetIntervalDecimal"](c, (c_uint32 * 1)(vr), 1, (c_double * 1)(),
                                             (c_int * 1)())
    if op == "EnterConfigurationMode":
        return a.f["fmi3EnterConfigurationMode"](c)
    if op == "ExitConfigurationMode":
        return a.f["fmi3ExitConfigurationMode"](c)
    raise AssertionError(op)


def case_order(a, model, state, op):
    """``op`` called in ``state``: how the state was reached, its status and lines, and
    whether the instance recovers (reset, initialise, step)."""
    c = a.new()
    way = reach(a, c, state, model)
    a.lines.clear()
    st = call_op(a, c, op, model)
    lines = list(a.lines)
    rec = a.reset(c) | ready(a, c) | a.step(c, 0.0, _default_step(model))
    a.free(c)
    return {"way": way, "status": st, "lines": lines, "recovered": rec}


def case_unknown_instance(a, model, kind, other_path=None, other_backend=None):
    """Calls on an instance that is not one of this binary's: NULL, freed, garbage, or a live
    instance of another FMU (``other_path``). Statuses, lines (none: no logger to use);
    afterwards a new instance works, and so does the other FMU's."""
    garbage = ctypes.create_string_buffer(b"\0" * 4096)
    other = None
    if kind == "NULL":
        comp = None
    elif kind == "freed":
        comp = a.new()
        ready(a, comp)
        a.free(comp)
    elif kind == "garbage":
        comp = ctypes.addressof(garbage)
    elif kind == "foreign":
        other = open_fmu(other_backend, other_path)
        comp = other.new(b"other")
        ready(other, comp)
    else:
        raise AssertionError(kind)
    a.lines.clear()
    model_names = outputs(a, model)
    f, v = a.f, a.fmi
    statuses = {
        "DoStep": a.step(comp, 0.0, 0.1),
        "Get": a.get(comp, model_names[:1])[0],
        "Set": a.set(comp, model_names[0], 0.5),
        "GetFMUState": a.get_state(comp)[0],
        "SetFMUState": a.set_state(comp, None),
        "SerializedFMUStateSize": a.state_size(comp, None)[0],
        "SetDebugLogging": f[f"fmi{v}SetDebugLogging"](comp, True, 0, None),
        "Terminate": a.terminate(comp),
        "Reset": a.reset(comp),
        "ExitInitializationMode": a.exit_init(comp),
    }
    if v == 2:  # the FMI 2.0 functions without an FMI 3.0 counterpart
        statuses["GetRealStatus"] = f["fmi2GetRealStatus"](comp, 2, byref(c_double()))
        statuses["CancelStep"] = f["fmi2CancelStep"](comp)
    a.free(comp)  # refused silently
    a.free(comp)
    lines = list(a.lines)
    c = a.new()
    after = ready(a, c) | a.step(c, 0.0, _default_step(model))
    a.free(c)
    other_ok = None
    if other is not None:
        other_ok = other.step(comp, 0.0, _default_step(other.model))
        other.free(comp)
    return {"statuses": statuses, "lines": lines, "after": after, "other after": other_ok}


K_PER_TICK = 4


def _run_steps(a, model, c, start, n):
    """Steps start … start + n - 1 of Ts/4 (clocked: a tick at each Ts), an input change at
    each Ts; every output after each step, as hex (bit for bit)."""
    from pdo_fmu.core.limits import default_Ts

    h = default_Ts() / 4
    names = outputs(a, model)
    rows = []
    for j in range(start, start + n):
        if a.clocked and j % K_PER_TICK == 0:
            st = a.f["fmi3EnterEventMode"](c) if j else OK
            if model == "ModalBeam":
                st |= a.set(c, "impulse", 1e-3 * ((-1) ** (j // K_PER_TICK)))
            else:
                st |= a.set(c, "y", 0.01 * ((-1) ** (j // 7)))
            st |= a.tick(c) | a.f["fmi3EnterStepMode"](c)
            assert st == OK, (j, st, a.lines[-3:])
        elif not a.clocked and j % K_PER_TICK == 0:
            if model == "ModalBeam":
                a.set(c, "impulse", 1e-3 * ((-1) ** (j // K_PER_TICK)))
            else:
                a.set(c, "y", 0.01 * ((-1) ** (j // 7)))
        st = a.step(c, j * h, h)
        assert st == OK, (j, st, a.lines[-3:])
        status, values = a.get(c, names)
        rows.append([float(v).hex() for v in values])
    return rows


def case_state_round_trip(a, model, n_before, n_after):
    """Rollback and serialisation: n_before steps (clocked: a tick at each Ts), get the state,
    n_after steps recorded, set the state, the same steps again; the bytes deserialised into
    a second instance (default parameters, initialised), the same steps again. Every scalar
    as hex, so the comparison is bit for bit."""

    def run(c, start, n):
        return _run_steps(a, model, c, start, n)

    c = a.new(b"first")
    st = a.enter_init(c) | a.exit_init(c)  # (clocked: run ticks at t = 0 from Event Mode)
    rows_before = run(c, 0, n_before)
    if a.clocked and n_before % K_PER_TICK == 0:
        raise AssertionError("n_before must stop between ticks")
    st_get, handle = a.get_state(c)
    st_ser, blob = a.serialize(c, handle)
    first = run(c, n_before, n_after)
    st_set = a.set_state(c, handle)
    again = run(c, n_before, n_after)
    c2 = a.new(b"second")
    ready(a, c2)
    st_de, h2 = a.deserialize(c2, blob)
    st_set2 = a.set_state(c2, h2)
    restored = run(c2, n_before, n_after)
    _, blob2 = a.serialize(c2, h2)
    a.free(c)
    a.free(c2)
    return {"statuses": [st, st_get, st_ser, st_set, st_de, st_set2], "first": first,
            "again": again, "restored": restored, "same bytes": blob == blob2,
            "before": len(rows_before), "lines": list(a.lines)}


def _stepped_state(a, model, name, n_steps):
    """An instance initialised with default parameters, n_steps of :func:`_run_steps`:
    (instance, handle of its state, the serialised bytes)."""
    c = a.new(name)
    st = a.enter_init(c) | a.exit_init(c)
    _run_steps(a, model, c, 0, n_steps)
    st_get, handle = a.get_state(c)
    st_ser, blob = a.serialize(c, handle)
    assert st | st_get | st_ser == OK, a.lines[-3:]
    return c, handle, blob


def case_bit_flips(a, model, n_steps):
    """Every bit of a serialised state (after n_steps) flipped, one at a time, and
    deserialised into the stepped instance; a flip that is accepted is also set and the
    outputs compared. The positions accepted, those refused without a log line or with
    another status than Error, those that changed an output; the outputs after all flips,
    and a good state still restores the instance."""
    c, handle, blob = _stepped_state(a, model, b"flips", n_steps)
    before = _snapshot(a, c, model)
    accepted, unlogged, other, changed = [], [], [], []
    for bit in range(8 * len(blob)):
        flipped = bytearray(blob)
        flipped[bit // 8] ^= 1 << (bit % 8)
        n = len(a.lines)
        st, h2 = a.deserialize(c, bytes(flipped))
        if st == OK:
            accepted.append(bit)
            a.set_state(c, h2)
            if not _same(before, _snapshot(a, c, model)):
                changed.append(bit)
            a.set_state(c, handle)
            a.free_state(c, h2)
        elif st != ERROR:
            other.append((bit, st))
        elif len(a.lines) == n:
            unlogged.append(bit)
        del a.lines[n:]
    after = _snapshot(a, c, model)
    rec = a.set_state(c, handle) | a.step(c, 0.0, _default_step(model))
    a.free(c)
    return {"bits": 8 * len(blob), "accepted": accepted, "unlogged": unlogged, "other": other,
            "changed": changed, "unchanged": _same(before, after), "recovered": rec}


def case_fresh_restore(a, model, n_before, n_after):
    """A state of a stepped instance (n_before steps) restored into a fresh instance that
    was only instantiated: the statuses, the outputs read right after (hex) and those of
    the same n_after steps, against the stepped instance's; then, in another fresh
    instance, initialisation after the restore: its status, lines and the outputs after."""
    names = outputs(a, model)
    c, handle, blob = _stepped_state(a, model, b"stepped", n_before)
    at_state = [float(v).hex() for v in a.get(c, names)[1]]
    first = _run_steps(a, model, c, n_before, n_after)
    fresh = a.new(b"fresh")
    st_de, h2 = a.deserialize(fresh, blob)
    st_set = a.set_state(fresh, h2)
    st_get, values = a.get(fresh, names)
    read = [float(v).hex() for v in values]
    restored = _run_steps(a, model, fresh, n_before, n_after) if st_set == OK else []
    third = a.new(b"third")
    _, h3 = a.deserialize(third, blob)
    a.set_state(third, h3)
    n = len(a.lines)
    st_init = a.enter_init(third)
    init_lines = a.lines[n:]
    kept = [float(v).hex() for v in a.get(third, names)[1]]
    for x in (c, fresh, third):
        a.free(x)
    return {"statuses": [st_de, st_set, st_get], "read": read, "at state": at_state,
            "restored": restored, "first": first, "init": st_init, "init lines": init_lines,
            "kept": kept}


def case_free_in_every_state(a, model, odd_blob):
    """FreeInstance in each lifecycle state an instance can be in (and, FMI 3.0,
    Configuration Mode), and after ``odd_blob`` was deserialised (and, if accepted, set)
    into a stepped instance: by state, (status of the state's way there, whether the
    binary still knows the instance after FreeInstance, the lines of FreeInstance)."""
    states = ["Instantiated", "InitializationMode", "StepMode", "StepDiscarded", "Terminated",
              "Error"] + (["EventMode"] if a.clocked else [])
    out = {}
    for state in states + (["ConfigurationMode"] if a.fmi == 3 else []) + ["odd state"]:
        c = a.new()
        if state == "ConfigurationMode":
            st = a.f["fmi3EnterConfigurationMode"](c)
        elif state == "odd state":
            st = ready(a, c)
            st_de, h2 = a.deserialize(c, odd_blob)
            st = (st, st_de, a.set_state(c, h2) if st_de == OK else None)
        else:
            st = reach(a, c, state, model)
        n = len(a.lines)
        a.free(c)
        lines = a.lines[n:]
        known = a.known(c)
        out[state] = (st, known, lines)
    return out


def case_init_follow(a, model, params, inputs, names):
    """Initialization Mode: the values ``names`` read before and after ``params`` and
    ``inputs`` are set there (the clocked controller: its clock's interval too), and after
    initialisation; statuses and lines."""
    c = a.new()
    a.lines.clear()
    st = a.enter_init(c)
    st_before, before = a.get(c, names)
    for name, value in {**params, **inputs}.items():
        st |= a.set(c, name, value)
    st_after, after = a.get(c, names)
    interval = a.interval(c) if a.clocked and model == "PulseController" else None
    st_exit = a.exit_init(c)
    st_init, initialised = a.get(c, names)
    a.free(c)
    return {"statuses": [st, st_before, st_after, st_exit, st_init], "before": before,
            "after": after, "interval": interval, "initialised": initialised,
            "lines": list(a.lines)}


def case_init_follow_refused(a, model, name, value, output):
    """Initialization Mode: ``name`` = ``value`` (outside its limit) set, then the parameter
    and ``output`` read (clocked controller: the clock's interval instead): statuses, the
    parameter as read, the lines of the refused read."""
    c = a.new()
    st = a.enter_init(c) | a.set(c, name, value)
    st_p, (v,) = a.get(c, [name])
    n = len(a.lines)
    if output is None:
        st_o = a.interval(c)[0]
    else:
        st_o = a.get(c, [output])[0]
    lines = a.lines[n:]
    a.free(c)
    return {"set": st, "parameter": (st_p, v), "output": st_o, "lines": lines}


#: the instance name of the states of state_blob (a state must not carry it)
STATE_INSTANCE = b"instance-name-QZX-7"


def state_blob(a, model, n_steps, event_mode_state=False):
    """The serialised state after n_steps (default parameters) of an instance named
    :data:`STATE_INSTANCE`; with ``event_mode_state`` (clocked) taken in Event Mode with the
    clock active."""
    c = a.new(STATE_INSTANCE)
    ready(a, c)
    h = _default_step(model)
    for j in range(n_steps):
        a.step(c, j * h, h)
    if event_mode_state:
        a.f["fmi3EnterEventMode"](c)
        a.f["fmi3SetClock"](c, (c_uint32 * 1)(a.clock_vr), 1, (c_bool * 1)(True))
    _, handle = a.get_state(c)
    _, blob = a.serialize(c, handle)
    a.free(c)
    return blob


def case_deserialise(a, model, blob: bytes):
    """``blob`` deserialised (and set) into an instance that has stepped: status, lines,
    values unchanged, and a good state still restores it (a step works after it)."""
    c = a.new()
    ready(a, c)
    h = _default_step(model)
    for j in range(3):
        a.step(c, j * h, h)
    _, good = a.get_state(c)
    before = _snapshot(a, c, model)
    a.lines.clear()
    st, handle = a.deserialize(c, blob)
    st_set = a.set_state(c, handle) if st == OK else None
    lines = list(a.lines)
    after = _snapshot(a, c, model)
    rec = a.set_state(c, good) | a.step(c, 3 * h, h)
    a.free(c)
    return {"status": st, "set": st_set, "lines": lines,
            "unchanged": [x == y or (x != x and y != y) for x, y in zip(before, after,
                                                                         strict=True)],
            "recovered": rec}


def run_cases(backend: str, paths: dict, cases: list):
    """Run ``cases`` [(label, model, case function name, args)] on ``backend``; one adapter
    per model, shared by the cases (each case makes its own instances). A result per label."""
    adapters: dict[str, object] = {}
    out = {}
    for label, model, fn, args in cases:
        _mark(label)
        a = adapters.get(model) or adapters.setdefault(model, open_fmu(backend, paths[model]))
        out[label] = globals()[fn](a, model, *args)
    return out


# ---------------------------------------------------------- every FMI 3.0 symbol
def every_symbol(backend: str, path: str):
    """Each function of fmi3Functions.h called once with zero / NULL arguments on NULL and
    once on a fresh, initialised instance (Step Mode; clocked: Event Mode): status (or a
    pointer's truth) and lines. Also each not-provided function with n = 1 arguments."""
    a = open_fmu(backend, path)
    out = {"exported": a.exported, "typed": sorted(a.signatures)}
    model = a.model

    def zero(argtype):
        return None if argtype is c_void_p else argtype(0)

    for name in a.exported:
        _mark(name)
        fn = a.f[name]
        _, argtypes, params = a.signatures[name]
        if name == "fmi3GetVersion":
            out[name] = {"NULL": fn().decode(), "live": None}
            continue
        args = [zero(t) for t in argtypes]
        a.lines.clear()
        r = fn(*args)
        on_null = (r if not name.startswith("fmi3Instantiate") else r is not None, list(a.lines))
        c = a.new()
        reach(a, c, "EventMode" if a.clocked else "StepMode", model)
        a.lines.clear()
        if name.startswith("fmi3Instantiate"):
            r = fn(*args) is not None
        else:
            r = fn(c, *args[1:])
        live = (r, list(a.lines))
        if name != "fmi3FreeInstance":
            a.free(c)
        out[name] = {"NULL": on_null, "live": live, "params": params}
    for name, extra in (("fmi3InstantiateModelExchange", []),
                        ("fmi3InstantiateScheduledExecution", [None, None, None])):
        a.lines.clear()
        made = a.f[name](b"a", a.token, a.resources, False, False, None, a._logger, *extra)
        out[name]["with logger"] = (made is not None, list(a.lines))
    return out


# ------------------------------------------------------------- hypothesis sequences
ACTIONS = ("EnterInitializationMode", "ExitInitializationMode", "EnterStepMode",
           "EnterEventMode", "SetClock", "UpdateDiscreteStates", "DoStep", "SetFloat64",
           "SetInt32", "GetFloat64", "GetInt32", "Terminate", "Reset", "GetFMUState",
           "SetFMUState", "SerializeFMUState", "DeserializeFMUState", "GetIntervalDecimal",
           "EnterConfigurationMode", "ExitConfigurationMode", "SetUInt64", "FreeFMUState")
#: what is allowed after an fmi3Error (FMI 3.0 §2.3.1: only the getters, fmi3GetFMUState,
#: fmi3SetFMUState, fmi3Reset, fmi3FreeInstance, state handling)
AFTER_ERROR = {"GetFloat64", "GetInt32", "Reset", "GetFMUState", "SetFMUState",
               "SerializeFMUState", "DeserializeFMUState", "FreeFMUState"}


def random_sequences(backend: str, path: str, sequences: list):
    """Run each sequence [(action, number, number)] on a fresh instance: the statuses, and
    for each call after an Error (without a Reset or a successful SetFMUState) its status.
    Bad arguments come from the numbers: value references up to 20, NaN/inf/huge values,
    nValues off by one, wrong sizes of state bytes."""
    import math

    a = open_fmu(backend, path)
    specials = [0.0, 1.0, -1.0, 0.5, math.nan, math.inf, -math.inf, 1e308, 1e-300, 1e101,
                0.33953365357471865 / 4, 7.0, 2e9]
    results = []
    for seq in sequences:
        c = a.new(b"seq")
        states: list = []
        blobs: list = []
        log = []
        for action, i, j in seq:
            x = specials[j % len(specials)]
            vr = i % 21
            n = 1 + (j % 3 == 0) * ((i % 3) - 1)  # mostly 1, sometimes 0 or 2
            a.lines.clear()
            if action == "EnterInitializationMode":
                st = a.enter_init(c)
            elif action == "ExitInitializationMode":
                st = a.exit_init(c)
            elif action in ("EnterStepMode", "EnterEventMode", "Terminate", "Reset",
                            "EnterConfigurationMode", "ExitConfigurationMode"):
                st = a.f[f"fmi3{action}"](c)
            elif action == "SetClock":
                st = a.f["fmi3SetClock"](c, (c_uint32 * 1)(vr), 1, (c_bool * 1)(j % 2 == 0))
            elif action == "UpdateDiscreteStates":
                flags = [c_bool() for _ in range(5)]
                st = a.f["fmi3UpdateDiscreteStates"](c, *[byref(f) for f in flags],
                                                     byref(c_double()))
            elif action == "DoStep":
                st = a.step(c, 0.0, x)
            elif action in ("SetFloat64", "GetFloat64"):
                buf = (c_double * 16)(*([x] * 16))
                st = a.f[f"fmi3{action}"](c, (c_uint32 * 1)(vr), 1, buf, max(n, 0) + (
                    a.vars[vr].count - 1 if vr < len(a.vars) and j % 5 else 0))
            elif action in ("SetInt32", "GetInt32"):
                buf = (ctypes.c_int32 * 16)(*([int(x) if math.isfinite(x) and abs(x) < 2e9
                                               else -1] * 16))
                st = a.f[f"fmi3{action}"](c, (c_uint32 * 1)(vr), 1, buf, n)
            elif action == "SetUInt64":
                st = a.f["fmi3SetUInt64"](c, (c_uint32 * 1)(vr), 1, (c_uint64 * 1)(i % 4), 1)
            elif action == "GetIntervalDecimal":
                st = a.f["fmi3GetIntervalDecimal"](c, (c_uint32 * 1)(vr), 1, (c_double * 1)(),
                                                   (c_int * 1)())
            elif action == "GetFMUState":
                st, h = a.get_state(c)
                if st == OK and h not in states:
                    states.append(h)
            elif action == "SetFMUState":
                st = a.set_state(c, states[i % len(states)] if states else None)
            elif action == "FreeFMUState":
                h = states.pop(i % len(states)) if states else None
                st = a.free_state(c, h)
            elif action == "SerializeFMUState":
                st, blob = a.serialize(c, states[i % len(states)]) if states else (
                    a.f["fmi3SerializeFMUState"](c, None, None, 0), b"")
                if st == OK:
                    blobs.append(blob)
            elif action == "DeserializeFMUState":
                blob = blobs[i % len(blobs)] if blobs else b"\0" * 64
                if j % 4 == 1 and blob:  # a flipped byte
                    k = (i * 7) % len(blob)
                    blob = blob[:k] + bytes([blob[k] ^ 0x10]) + blob[k + 1:]
                elif j % 4 == 2:
                    blob = blob[:-8]
                st, h = a.deserialize(c, blob)
                if st == OK and h not in states:
                    states.append(h)
            else:
                raise AssertionError(action)
            log.append((action, st, bool(a.lines)))
        a.free(c)
        results.append(log)
    return results


# ---------------------------------------------------------------- NULL pointer arguments
def null_arguments(backend: str, path: str):
    """Each pointer argument of the functions that take one, NULL with the others valid, on
    a fresh instance in a state that allows the call: (status, lines, the name of the
    parameter in the function-type header). FMI 3.0: then instantiation with NULL strings
    and without a logger (FMI 2.0's instantiation: case_instantiate)."""
    a = open_fmu(backend, path)
    model = a.model
    dbl = (c_double * 1)()
    t = c_double()
    size = c_size_t()
    buf = ctypes.create_string_buffer(1 << 16)
    if a.fmi == 2:
        real = next(s for s in a.scalars.values() if s.row.type == "Real")
        vr1 = (c_uint32 * 1)(real.value_reference)
        calls = {
            "fmi2GetReal": ("StepMode", [vr1, 1, dbl]),
            "fmi2SetReal": ("InitializationMode", [vr1, 1, dbl]),
            "fmi2GetFMUstate": ("StepMode", [byref(c_void_p())]),
            "fmi2SetFMUstate": ("StepMode", ["STATE"]),
            "fmi2FreeFMUstate": ("StepMode", ["STATE REF"]),
            "fmi2SerializedFMUstateSize": ("StepMode", ["STATE", byref(size)]),
            "fmi2SerializeFMUstate": ("StepMode", ["STATE", buf, 1 << 16]),
            "fmi2DeSerializeFMUstate": ("StepMode", ["BLOB", "SIZE", byref(c_void_p())]),
            "fmi2SetDebugLogging": ("StepMode", [1, 1, (c_char_p * 1)(b"logAll")]),
            "fmi2GetStatus": ("StepMode", [0, byref(c_int())]),
            "fmi2GetRealStatus": ("StepMode", [2, byref(t)]),
            "fmi2GetBooleanStatus": ("StepMode", [3, byref(c_int())]),
        }
        if model == "PulseController":
            vr_l = (c_uint32 * 1)(a.scalars["L"].value_reference)
            calls["fmi2GetInteger"] = ("StepMode", [vr_l, 1, (c_int * 1)()])
            calls["fmi2SetInteger"] = ("InitializationMode", [vr_l, 1, (c_int * 1)(1)])
        return _null_calls(a, model, calls)
    vr1 = (c_uint32 * 1)(next(v.value_reference for v in a.vars if v.kind == "elements"
                              and v.row.type == "Real" and v.count == 1))  # a scalar
    i32 = (ctypes.c_int32 * 1)()
    u64 = (c_uint64 * 1)(2)
    bools = [c_bool() for _ in range(6)]
    int_vr = next((v.value_reference for v in a.vars
                  if v.kind == "elements" and v.row.type == "Integer" and v.count == 1), None)
    n_vr = a.by_name["n_modes"].value_reference if "n_modes" in a.by_name else 1
    clock = (c_uint32 * 1)(a.clock_vr if a.clocked else 0)
    calls = {
        "fmi3GetFloat64": ("StepMode", [vr1, 1, dbl, 1]),
        "fmi3SetFloat64": ("InitializationMode", [vr1, 1, dbl, 1]),
        "fmi3DoStep": ("StepMode", [0.0, 0.1, False, byref(bools[0]), byref(bools[1]),
                                    byref(bools[2]), byref(t)]),
        "fmi3GetFMUState": ("StepMode", [byref(c_void_p())]),
        "fmi3SetFMUState": ("StepMode", ["STATE"]),
        "fmi3FreeFMUState": ("StepMode", ["STATE REF"]),
        "fmi3SerializedFMUStateSize": ("StepMode", ["STATE", byref(size)]),
        "fmi3SerializeFMUState": ("StepMode", ["STATE", buf, 1 << 16]),
        "fmi3DeserializeFMUState": ("StepMode", ["BLOB", "SIZE", byref(c_void_p())]),
        "fmi3SetDebugLogging": ("StepMode", [True, 1, (c_char_p * 1)(b"logAll")]),
        "fmi3EnterInitializationMode": ("Instantiated", [False, 0.0, 0.0, False, 0.0]),
    }
    if int_vr is not None:
        calls["fmi3GetInt32"] = ("StepMode", [(c_uint32 * 1)(int_vr), 1, i32, 1])
        calls["fmi3SetInt32"] = ("InitializationMode", [(c_uint32 * 1)(int_vr), 1, i32, 1])
    if model == "ModalBeam":
        calls["fmi3GetUInt64"] = ("StepMode", [(c_uint32 * 1)(n_vr), 1, u64, 1])
        calls["fmi3SetUInt64"] = ("Instantiated", [(c_uint32 * 1)(n_vr), 1, u64, 1])
    if a.clocked:
        calls["fmi3UpdateDiscreteStates"] = ("EventMode", [byref(b) for b in bools[:5]] + [
            byref(t)])
        calls["fmi3SetClock"] = ("EventMode", [clock, 1, (c_bool * 1)(True)])
        if model == "PulseController":
            calls["fmi3GetIntervalDecimal"] = ("EventMode", [clock, 1, dbl, (c_int * 1)()])
    out = _null_calls(a, model, calls)
    # instantiation with NULL strings and without a logger
    for label, kw in (("instanceName", {"name": None}), ("instantiationToken",
                                                         {"token": None}),):
        a.lines.clear()
        if "name" in kw:
            made = a.new(None)
        else:
            made = a.new(b"a", token=b"")
            made = made or None
        out[f"fmi3InstantiateCoSimulation {label}"] = {"made": made is not None,
                                                       "lines": list(a.lines)}
        if made:
            a.free(made)
    a.lines.clear()
    c = a.f["fmi3InstantiateCoSimulation"](b"a", None, None, False, False, a.clocked, False,
                                           None, 0, None, None, None)
    out["fmi3InstantiateCoSimulation token NULL, no logger"] = {"made": c is not None}
    c = a.new(logger=False)  # no logger: a refusal has nowhere to go, and must not crash
    st = ready(a, c) | a.set(c, "xi_s" if model == "ModalBeam" else "Ts", 0.3)
    out["no logger: a refusal"] = {"status": st, "step": a.step(c, 0.0, 0.1)}
    a.free(c)
    return out


def _null_calls(a, model, calls):
    """null_arguments: each call of ``calls`` {function: (state, valid arguments)} with one
    pointer argument NULL after the same call with all valid ("STATE", "STATE REF",
    "BLOB", "SIZE": a state of the instance, a pointer to it, its bytes and their size)."""
    out = {}
    for name, (state, good) in calls.items():
        _, argtypes, params = a.signatures[name]
        for k, arg in enumerate(good):
            if argtypes[k + 1] is not c_void_p or arg is None:
                continue
            _mark(f"{name} {params[k + 1]} NULL")
            valid = None
            for null in (False, True):  # the valid call first, then with the one NULL
                c = a.new(b"null" if null else b"valid")
                reach(a, c, state, model)
                args = list(good)
                if {"STATE", "STATE REF", "BLOB"} & {x for x in args if isinstance(x, str)}:
                    _, handle = a.get_state(c)
                    _, blob = a.serialize(c, handle)
                    ref = c_void_p(handle)
                    args = [handle if x == "STATE" else byref(ref) if x == "STATE REF" else
                            ctypes.create_string_buffer(blob, len(blob)) if x == "BLOB" else
                            len(blob) if x == "SIZE" else x for x in args]
                if null:
                    args[k] = None
                a.lines.clear()
                st = a.f[name](c, *args)
                if null:
                    out[f"{name} {params[k + 1]}"] = {"status": st, "lines": list(a.lines),
                                                      "param": params[k + 1], "valid": valid}
                else:
                    valid = st
                a.free(c)
    return out


# ------------------------------------------------------- FMI 3.0: arrays, types, clocks
def fmi3_specifics(backend: str, path: str):
    """FMI 3.0 calls with wrong sizes, types, value references and clock use, each on a
    fresh instance in the state named: label -> (status, lines)."""
    a = open_fmu(backend, path)
    model = a.model
    out = {}

    def attempt(label, state, call):
        _mark(label)
        c = a.new()
        reach(a, c, state, model)
        a.lines.clear()
        st = call(c)
        out[label] = (st, list(a.lines))
        a.free(c)

    f = a.f
    first_array = a.by_name.get("x0")  # the beam's array parameter (M = 2 elements)
    real = next(v for v in a.vars if v.kind == "elements" and v.row.type == "Real")
    if first_array is not None:  # the beam: x0 (M = 2), u (11)
        n = first_array.count
        for label, nv in (("nValues too small", n - 1), ("nValues too large", n + 1),
                          ("nValues 0", 0)):
            for fn, state in (("fmi3GetFloat64", "StepMode"),
                              ("fmi3SetFloat64", "InitializationMode")):
                attempt(f"{fn} {first_array.name} {label}", state,
                        lambda c, fn=fn, nv=nv: f[fn](c, (c_uint32 * 1)(
                            first_array.value_reference), 1, (c_double * 16)(), nv))
        u = a.by_name["u"]
        attempt("fmi3GetFloat64 x and u together, nValues = 2 + 11", "StepMode",
                lambda c: f["fmi3GetFloat64"](c, (c_uint32 * 2)(a.by_name["x"].value_reference,
                                                                u.value_reference),
                                              2, (c_double * 16)(), 13))
        n_vr = a.by_name["n_modes"].value_reference
        for m in (1, 3, 0, 2**63):
            attempt(f"fmi3SetUInt64 n_modes = {m}", "Instantiated",
                    lambda c, m=m: f["fmi3SetUInt64"](c, (c_uint32 * 1)(n_vr), 1,
                                                      (c_uint64 * 1)(m), 1))
        attempt("fmi3SetUInt64 n_modes = 2", "Instantiated",
                lambda c: f["fmi3SetUInt64"](c, (c_uint32 * 1)(n_vr), 1, (c_uint64 * 1)(2), 1))
        attempt("fmi3GetFloat64 n_modes", "StepMode",
                lambda c: f["fmi3GetFloat64"](c, (c_uint32 * 1)(n_vr), 1, (c_double * 1)(), 1))
        attempt("fmi3SetFloat64 x (an output)", "StepMode",
                lambda c: f["fmi3SetFloat64"](c, (c_uint32 * 1)(a.by_name["x"].value_reference),
                                              1, (c_double * 2)(), 2))
    attempt("fmi3GetInt32 on a Float64", "StepMode",
            lambda c: f["fmi3GetInt32"](c, (c_uint32 * 1)(real.value_reference), 1,
                                        (ctypes.c_int32 * 1)(), 1))
    attempt("fmi3GetUInt64 on a Float64", "StepMode",
            lambda c: f["fmi3GetUInt64"](c, (c_uint32 * 1)(real.value_reference), 1,
                                         (c_uint64 * 1)(), 1))
    attempt("fmi3GetBoolean on a Float64", "StepMode",
            lambda c: f["fmi3GetBoolean"](c, (c_uint32 * 1)(real.value_reference), 1,
                                          (c_bool * 1)(), 1))
    attempt("fmi3SetFloat64 time", "InitializationMode",
            lambda c: f["fmi3SetFloat64"](c, (c_uint32 * 1)(0), 1, (c_double * 1)(1.0), 1))
    for vr in (len(a.vars), 99, 2**32 - 1):
        attempt(f"fmi3GetFloat64 vr {vr}", "StepMode",
                lambda c, vr=vr: f["fmi3GetFloat64"](c, (c_uint32 * 1)(vr), 1,
                                                     (c_double * 1)(), 1))
    attempt("fmi3GetFloat64 time", "StepMode",
            lambda c: f["fmi3GetFloat64"](c, (c_uint32 * 1)(0), 1, (c_double * 1)(), 1))
    # clocks
    interval = (c_double * 1)()
    qual = (c_int * 1)()
    clock_state = "EventMode" if a.clocked else "StepMode"
    for vr in ((a.clock_vr,) if a.clocked else ()) + (1, 0):
        attempt(f"fmi3SetClock vr {vr}", clock_state,
                lambda c, vr=vr: f["fmi3SetClock"](c, (c_uint32 * 1)(vr), 1,
                                                   (c_bool * 1)(True)))
        attempt(f"fmi3GetIntervalDecimal vr {vr}", clock_state,
                lambda c, vr=vr: f["fmi3GetIntervalDecimal"](c, (c_uint32 * 1)(vr), 1,
                                                             interval, qual))
        attempt(f"fmi3GetClock vr {vr}", clock_state,
                lambda c, vr=vr: f["fmi3GetClock"](c, (c_uint32 * 1)(vr), 1, (c_bool * 1)()))
    out["interval"] = interval[0]
    # instantiation with the other eventModeUsed
    a.lines.clear()
    c = a.new(event_mode=not a.clocked)
    made = c is not None
    st = None
    if made:  # (refused by both variants: never made)
        st = (a.enter_init(c) | a.exit_init(c) | a.f["fmi3EnterStepMode"](c)
              | a.step(c, 0.0, _default_step(model)))
        a.free(c)
    out["eventModeUsed other"] = (made, st, list(a.lines))
    return out


def state_blobs(backend: str, paths: dict):
    """Serialised states (default parameters) by model: after 5 steps of Ts/4 (0.1 for the
    beam), and (clocked) one taken in Event Mode with the clock active."""
    out = {}
    for model, path in paths.items():
        a = open_fmu(backend, path)
        out[model] = state_blob(a, model, 5)
        if a.clocked:
            out[model, "event"] = state_blob(a, model, 4, event_mode_state=True)
    return out


def uncommitted_tick(path: str):
    """Clocked FMI 3.0: fmi3EnterStepMode with the clock set but not committed, then the
    same after fmi3UpdateDiscreteStates (the statuses and the log)."""
    a = open_fmu("native3-clocked", path)
    c = a.new()
    a.enter_init(c)
    a.exit_init(c)  # in Event Mode now (eventModeUsed)
    a.f["fmi3SetClock"](c, (c_uint32 * 1)(a.clock_vr), 1, (c_bool * 1)(True))
    a.lines.clear()
    enter_step = a.f["fmi3EnterStepMode"](c)
    lines = list(a.lines)
    a.free(c)
    c = a.new(b"b")
    a.enter_init(c)
    a.exit_init(c)
    after_update = a.tick(c) | a.f["fmi3EnterStepMode"](c)
    a.free(c)
    return {"enter_step": enter_step, "after_update": after_update, "lines": lines}


# ------------------------------------------------------------- instances and loggers
def case_many_live(a, model, n=150):
    """``n`` instances alive at once (more than one chunk of the live-instance registry of
    runtime.c), each initialised and stepped; every second one freed, the rest stepped
    again, then all freed: the statuses, and those of a step on every freed instance."""
    h = _default_step(model)
    a.lines.clear()
    comps = [a.new(f"i{k}".encode()) for k in range(n)]
    made = sum(c is not None for c in comps)
    first = [ready(a, c) | a.step(c, 0.0, h) for c in comps]
    for c in comps[::2]:
        a.free(c)
    again = [a.step(c, h, h) for c in comps[1::2]]
    freed_half = [a.step(c, h, h) for c in comps[::2]]
    for c in comps[1::2]:
        a.free(c)
    freed_all = [a.step(c, 0.0, h) for c in comps]
    return {"made": made, "first": set(first), "again": set(again),
            "freed half": set(freed_half), "freed all": set(freed_all),
            "lines": list(a.lines)}


def case_reentrant_logger(a, model):
    """A logger that calls back into the instance it logs for: on its first message it gets
    ``impulse`` of the same instance and frees it, both from inside the callback. The
    message that triggers it: the refused set of impulse = NaN (on the controller impulse is
    an output). Returns the messages, what the calls from inside answered, and what works
    afterwards."""
    import math

    from tests.harness.raw_fmu import LINES

    h = _default_step(model)
    got: list[tuple] = []
    comp: list[int] = []
    messages: list[str] = []

    def logger(message):
        messages.append(message)
        if comp and not got:  # the first message only (and never recursively)
            got.append(("inside",))
            st, values = a.get(comp[0], ["impulse"])
            got.append(("Get", st, values[0]))
            a.free(comp[0])
            got.append(("FreeInstance",))

    a.set_logger(logger)
    try:
        c = a.new(b"reentrant")
        out: dict[str, object] = {"initialise": ready(a, c)}
        comp.append(c)
        out["trigger"] = a.set(c, "impulse", math.nan)
        comp.clear()
        out["got"], out["messages"] = got, messages
        out["reset"] = a.reset(c)
        out["after"] = ready(a, c) | a.step(c, 0.0, h)
        a.free(c)
        out["after free"] = a.step(c, 0.0, h)
    finally:
        a.set_logger(LINES.append)
    return out


def case_instantiate(a, model):
    """Instantiation with bad arguments: label -> (instance made?, log lines); an instance
    made is stepped (status) and freed."""
    good = a.resources
    if a.fmi == 2:
        cb = ctypes.addressof(a.cb)
        cases = {  # (name, fmuType, GUID, resource location, callbacks)
            "good": (b"a", 1, a.token, good, cb),
            "callbacks NULL": (b"a", 1, a.token, good, None),
            "name NULL": (None, 1, a.token, good, cb),
            "name empty": (b"", 1, a.token, good, cb),
            "token NULL": (b"a", 1, None, good, cb),
            "token wrong": (b"a", 1, b"{not-this-fmu}", good, cb),
            "model exchange": (b"a", 0, a.token, good, cb),
            "resources NULL": (b"a", 1, a.token, None, cb),
            "resources empty": (b"a", 1, a.token, b"", cb),
            "resources missing": (b"a", 1, a.token, b"file:///nonexistent/pdo-fmu/resources",
                                  cb),
        }

        def make(name, kind, token, res, callbacks):
            return a.f["fmi2Instantiate"](name, kind, token, res, callbacks, 0, 0)
    else:
        cases = {  # (name, token, resource path, logger)
            "good": (b"a", a.token, good, True),
            "logger NULL": (b"a", a.token, good, False),
            "name NULL": (None, a.token, good, True),
            "name empty": (b"", a.token, good, True),
            "token NULL": (b"a", None, good, True),
            "token wrong": (b"a", b"{not-this-fmu}", good, True),
            "resources NULL": (b"a", a.token, None, True),
            "resources empty": (b"a", a.token, b"", True),
            "resources missing": (b"a", a.token, b"/nonexistent/pdo-fmu/resources/", True),
        }

        def make(name, token, res, logger):
            return a.f["fmi3InstantiateCoSimulation"](
                name, token, res, False, False, a.clocked, False, None, 0, None,
                a._logger if logger else None, None)
    out = {}
    for label, args in cases.items():
        _mark(f"instantiate {label}")
        a.lines.clear()
        c = make(*args)
        lines = list(a.lines)
        st = None
        if c:
            st = ready(a, c) | a.step(c, 0.0, _default_step(model))
            a.free(c)
        out[label] = (bool(c), lines, st)
    return out


def resource_locations(backend: str, folder: str, locations: list, fmu: str | None = None):
    """The FMU unpacked in ``folder`` (unpacked there first from ``fmu`` if given),
    instantiated with each resource location (FMI 2.0: a URI; FMI 3.0: a path; None: NULL;
    ``{resources}`` in it: the percent-encoded path of the folder's resources/) and logging
    on: (instance made?, status of initialise + step, the lines; the FMU logs where it
    found its resources)."""
    import urllib.parse

    from tests.harness.raw_fmu import unzip

    if fmu is not None:
        unzip(fmu, folder)
    a = open_fmu(backend, folder)
    quoted = urllib.parse.quote(os.fsencode(os.path.join(folder, "resources")))
    out = []
    for loc in locations:
        _mark(f"resources {loc!r}")
        a.lines.clear()
        c = a.new(b"res", resources=None if loc is None else loc.format(resources=quoted),
                  logging=True)
        st = None
        if c:
            a.f[f"fmi{a.fmi}SetDebugLogging"](c, True, 0, None)
            st = ready(a, c) | a.step(c, 0.0, _default_step(a.model))
            a.free(c)
        out.append((bool(c), st, list(a.lines)))
    return out


def in_folder(backend: str, folder: str):
    """The FMU unpacked in ``folder`` (any name), instantiated with the resource location an
    importer makes of it (fmpy: pathlib's as_uri for FMI 2.0, the plain path + "/" for FMI
    3.0), logging on: the lines, the status of initialise + step and a Real output."""
    from pathlib import Path

    a = open_fmu(backend, folder)
    res = Path(folder, "resources")
    c = a.new(b"u", resources=res.as_uri() if a.fmi == 2 else os.fsdecode(res) + "/",
              logging=True)
    a.f[f"fmi{a.fmi}SetDebugLogging"](c, True, 0, None)
    st = ready(a, c) | a.step(c, 0.0, _default_step(a.model))
    value = a.get(c, [outputs(a, a.model)[0]])[1][0]
    a.free(c)
    return {"lines": list(a.lines), "status": st, "value": value}


# ----------------------------------------------------------------------- numbers
def case_numbers(a, model, params, sets, steps):
    """Initialise with ``params``, set each of ``sets``, then step each h of ``steps`` (from
    t = 0, until one is not OK): for every call its status, lines and every output before
    and after it; FMI 2.0, after a discarded step: what fmpy's simulate_fmu then asks
    (fmi2Terminated, fmi2LastSuccessfulTime)."""
    c = a.new(b"numbers")
    a.lines.clear()
    st = ready(a, c, params)
    if st != OK:
        out = {"init": st, "lines": list(a.lines)}
        a.free(c)
        return out
    names = outputs(a, model)
    log = []

    def attempt(label, call):
        before = dict(zip(names, a.get(c, names)[1], strict=True))
        a.lines.clear()
        status = call()
        lines = list(a.lines)
        log.append((label, status, lines, before, dict(zip(names, a.get(c, names)[1],
                                                         strict=True))))
        return status

    for name, value in sets.items():
        attempt(f"set {name}", lambda name=name, value=value: a.set(c, name, value))
    t = 0.0
    for h in steps:
        if attempt(f"step {h!r}", lambda t=t, h=h: a.step(c, t, h)) != OK:
            break
        t += h
    after = {}
    if a.fmi == 2 and log and log[-1][1] == DISCARD:
        done, last = c_int(), c_double()
        after = {"Terminated": (a.f["fmi2GetBooleanStatus"](c, 3, byref(done)), done.value),
                 "LastSuccessfulTime": (a.f["fmi2GetRealStatus"](c, 2, byref(last)),
                                        last.value)}
    a.free(c)
    return {"init": OK, "log": log, "after": after}


def case_status_queries(a, model, t0, h, n):
    """FMI 2.0's status queries (§4.2.4) after n steps of h from the start time t0: label ->
    (status, value, lines)."""
    c = a.new(b"status")
    st = a.initialise(c, start_time=t0)
    for j in range(n):
        st |= a.step(c, t0 + j * h, h)
    f = a.f
    out: dict[str, tuple] = {"init and steps": (st, None, [])}

    def query(label, fn, kind, ctype):
        value = ctype()
        a.lines.clear()
        status = f[fn](c, kind, byref(value))
        out[label] = (status, value.value, list(a.lines))

    DO_STEP, PENDING, LAST_TIME, TERMINATED = 0, 1, 2, 3  # fmi2StatusKind
    query("getStatus(DoStepStatus)", "fmi2GetStatus", DO_STEP, c_int)
    query("getRealStatus(LastSuccessfulTime)", "fmi2GetRealStatus", LAST_TIME, c_double)
    query("getBooleanStatus(Terminated)", "fmi2GetBooleanStatus", TERMINATED, c_int)
    # kinds FMI 2.0 does not define for the query
    query("getRealStatus(Terminated)", "fmi2GetRealStatus", TERMINATED, c_double)
    query("getStatus(PendingStatus)", "fmi2GetStatus", PENDING, c_int)
    query("getIntegerStatus(DoStepStatus)", "fmi2GetIntegerStatus", DO_STEP, c_int)
    query("getBooleanStatus(DoStepStatus)", "fmi2GetBooleanStatus", DO_STEP, c_int)
    query("getStringStatus(PendingStatus)", "fmi2GetStringStatus", PENDING, c_char_p)
    # the discards did not fail the instance: it steps on, the time follows
    a.lines.clear()
    out["doStep"] = (a.step(c, t0 + n * h, h), None, list(a.lines))
    query("getRealStatus(LastSuccessfulTime) after a step", "fmi2GetRealStatus", LAST_TIME,
          c_double)
    a.lines.clear()
    out["doStep(h = 0)"] = (a.step(c, t0 + (n + 1) * h, 0.0), None, list(a.lines))
    query("getRealStatus(LastSuccessfulTime) after a discard", "fmi2GetRealStatus", LAST_TIME,
          c_double)
    query("getBooleanStatus(Terminated) after a discard", "fmi2GetBooleanStatus", TERMINATED,
          c_int)
    a.free(c)
    return out


def case_repeated_refusals(a, model, k):
    """k refused sets of an input to NaN on one initialised instance (the first fails it,
    the others are refused in state Error), then a step, a get, a reset with a normal
    initialisation and step: every status and the lines of each call."""
    import math

    name = "impulse" if model == "ModalBeam" else "y"
    log = []

    def record(label, status):
        log.append((label, status, list(a.lines)))
        a.lines.clear()

    c = a.new(b"refusals")
    a.lines.clear()
    record("initialise", ready(a, c))
    for j in range(k):
        record(f"set {j + 1}", a.set(c, name, math.nan))
    record("step", a.step(c, 0.0, _default_step(model)))
    st, values = a.get(c, [name])
    record("get", st)
    record("reset", a.reset(c))
    record("initialise again", ready(a, c))
    record("step again", a.step(c, 0.0, _default_step(model)))
    record("get again", a.get(c, [name])[0])
    a.free(c)
    return {"log": log, "value": values[0]}


# --------------------------------------------------------------------- FMU states
def case_foreign_handles(a, model):
    """FMU-state calls with handles this instance did not make (a state of another instance,
    a freed one, a pointer to garbage): statuses and lines, never a read through them."""
    ca, cb = a.new(b"a"), a.new(b"b")
    ready(a, ca)
    ready(a, cb)
    _, of_b = a.get_state(cb)
    _, stale = a.get_state(ca)
    a.free_state(ca, stale)
    garbage = ctypes.create_string_buffer(b"\xff" * 4096)
    out = {}
    for label, ptr in (("another instance's", of_b), ("freed", stale),
                       ("garbage", ctypes.addressof(garbage))):
        for call in ("set", "free", "get into", "serialise"):
            a.lines.clear()
            if call == "set":
                s = a.set_state(ca, ptr)
            elif call == "free":
                s = a.free_state(ca, ptr)
            elif call == "get into":
                s = a.get_state(ca, ptr)[0]
            else:
                buf = ctypes.create_string_buffer(1 << 16)
                s = a._state_fn("SerializeFMUstate")(ca, ptr, buf, 1 << 16)
            out[f"{call} {label}"] = (s, list(a.lines))
            a.reset(ca)
            ready(a, ca)
    out["size of b's state in b"] = (a.state_size(cb, of_b)[0], [])
    a.free_state(cb, of_b)
    a.free(ca)
    a.free(cb)
    return out


def case_json_state(a, model, edits):
    """Our pythonfmu FMUs' state: a one-line JSON header (format, version, model, M, GUID
    hash, size, checksum), then the JSON of the slave's ``_get_fmu_state`` (fmu_src/slave.py). The
    state after one step with ``edits`` [(path of keys, value or "<delete>")] applied (a
    path starting with "header" edits the header; otherwise the header's size and checksum
    follow the body, so that only the field itself is wrong), deserialised and set: the
    statuses, the lines, whether the outputs are unchanged and equal those of an instance
    that was never handed the state."""
    import hashlib
    import json

    h = _default_step(model) * (4 if model == "PulseController" else 1)  # ctrl: one Ts
    c = a.new(b"json")
    ready(a, c)
    a.step(c, 0.0, h)
    before = _snapshot(a, c, model)
    _, handle = a.get_state(c)
    _, blob = a.serialize(c, handle)
    head, _, body = blob.rstrip(b"\0").partition(b"\n")
    header, state = json.loads(head), json.loads(body)
    for where, what in edits:
        node = header if where[0] == "header" else state
        for key in where[1 if where[0] == "header" else 0:-1]:
            node = node[key]
        if what == "<delete>":
            del node[where[-1]]
        else:
            node[where[-1]] = what
    new_body = json.dumps(state).encode()
    if not any("size" in where for where, _ in edits):
        header["size"] = len(new_body)
    if not any("checksum" in where for where, _ in edits):  # SHA-256, 16 hex digits
        header["checksum"] = hashlib.sha256(new_body).hexdigest()[:16]
    a.lines.clear()
    st, h2 = a.deserialize(c, json.dumps(header).encode() + b"\n" + new_body)
    st_set = a.set_state(c, h2) if st == OK else None
    lines = list(a.lines)
    after = _snapshot(a, c, model)
    a.free(c)
    c = a.new(b"untouched")
    ready(a, c)
    a.step(c, 0.0, h)
    untouched = _snapshot(a, c, model)
    a.free(c)
    return {"status": st, "set": st_set, "lines": lines, "unchanged": _same(before, after),
            "untouched": _same(after, untouched)}


def _same(xs, ys) -> bool:
    """Equal value by value (NaN equals NaN)."""
    return all(x == y or (x != x and y != y) for x, y in zip(xs, ys, strict=True))


def memory_loops(backend: str, path: str, n_state: int, n_instances: int):
    """RSS growth (kB) over n_state state get (into one handle)/set loops, n_state get/set/
    free loops, n_state serialise/deserialise (into one handle) loops, and n_instances
    instantiate/free cycles (each leaving one FMU state for FreeInstance); each measured
    after a warm-up of a tenth of its loops."""
    a = open_fmu(backend, path)
    c = a.new()
    ready(a, c)
    growth, bad = {}, []

    def rss_kb() -> int:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        raise RuntimeError("VmRSS = None: allowed a Linux /proc/self/status")

    def measure(label, loop, n):
        loop(n // 10)
        before = rss_kb()
        loop(n)
        growth[label] = rss_kb() - before

    _, handle = a.get_state(c)

    def get_into_one(n):
        for _ in range(n):
            s, again = a.get_state(c, handle)
            s |= a.set_state(c, handle)
            if s or again != handle:
                bad.append(("get into one", s, handle, again))
                return

    def get_set_free(n):
        for _ in range(n):
            s, st = a.get_state(c)
            s |= a.set_state(c, st) | a.free_state(c, st)
            if s:
                bad.append(("get/set/free", s))
                return

    _, blob = a.serialize(c, handle)
    buf = ctypes.create_string_buffer(blob, len(blob))
    target = c_void_p()
    deserialise = a._state_fn("DeserializeFMUstate")

    def serialise(n):
        for _ in range(n):
            first = target.value
            s = (a._state_fn("SerializeFMUstate")(c, handle, buf, len(blob))
                 | deserialise(c, buf, len(blob), byref(target)))
            if s or (first is not None and target.value != first):
                bad.append(("serialise", s))
                return

    def cycles(n):
        for k in range(n):
            ck = a.new(b"cycle%d" % k)
            s = ready(a, ck) | a.get_state(ck)[0]
            a.free(ck)  # frees the state left over
            if s or not ck:
                bad.append(("cycle", s))
                return

    measure("get into one handle", get_into_one, n_state)
    measure("get/set/free", get_set_free, n_state)
    measure("serialise/deserialise", serialise, n_state)
    measure("instantiate/free", cycles, n_instances)
    a.free(c)
    return {"growth_kb": growth, "bad": bad}


# ----------------------------------------------------------------------- threads
def loops_in_threads(backend: str, paths: dict, cases: list[dict], n: int) -> list[list]:
    """One thread per case: a pair of instances (one adapter per model, shared) initialised
    with the case's parameters, then, all threads at once, ``n`` sampling periods of the
    closed loop (design §3; clocked: the ticks in Event Mode); the bits per case."""
    import threading

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    beam, ctrl = open_fmu(backend, paths["ModalBeam"]), open_fmu(backend,
                                                                 paths["PulseController"])
    bits: list[list | BaseException] = [[] for _ in cases]
    start = threading.Barrier(len(cases))

    def run(k: int) -> None:
        try:
            p = PDOParams(**cases[k])
            cb, cc = beam.new(b"b%d" % k), ctrl.new(b"c%d" % k)
            for a, c, params in ((beam, cb, beam_parameters(p)),
                                 (ctrl, cc, controller_parameters(p))):
                st = a.enter_init(c)
                for name, value in params.items():
                    st |= a.set(c, name, value)
                assert st | a.exit_init(c) == OK, a.lines[-3:]
            start.wait()  # every thread steps at the same time
            for j in range(n + 1):
                st, (y,) = beam.get(cb, ["y"])
                st |= ctrl.set(cc, "y", y)
                if ctrl.clocked:
                    st |= ctrl.tick(cc)
                s, (bit, impulse) = ctrl.get(cc, ["b", "impulse"])
                st |= s | beam.set(cb, "impulse", impulse)
                if beam.clocked:
                    st |= beam.tick(cb)
                bits[k].append(bit)
                if j < n:
                    if beam.clocked:
                        st |= beam.f["fmi3EnterStepMode"](cb) | ctrl.f["fmi3EnterStepMode"](cc)
                    st |= beam.step(cb, j * p.Ts, p.Ts) | ctrl.step(cc, j * p.Ts, p.Ts)
                    if beam.clocked:
                        st |= (beam.f["fmi3EnterEventMode"](cb)
                               | ctrl.f["fmi3EnterEventMode"](cc))
                assert st == OK, (k, j, st)
            beam.free(cb)
            ctrl.free(cc)
        except BaseException as err:  # reported to the test, not lost in the thread
            bits[k] = err

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(cases))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for b in bits:
        if isinstance(b, BaseException):
            raise b
    return bits  # type: ignore[return-value]
