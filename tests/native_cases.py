"""Child-process helpers for tests/test_native.py (they load FMUs)."""

from __future__ import annotations

import time


def lean_loop(beam_path: str, ctrl_path: str, n: int, ts: float):
    """The closed loop with fmpy, in the order of docs/design.md §3, exchanging only y, b and the
    impulse (as tests/c_host/pdo_host.c does), on fmpy's bound FMI functions with
    preallocated arrays; returns the C host's summary."""
    from ctypes import c_double, c_int

    from pdo_fmu.fmi.instance import LoadedFMU, vr_array
    from pdo_fmu.fmi.loop2 import fmi_calls

    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize({})
        ctrl.initialize({})
        (bf, bc), (cf, cc) = fmi_calls(beam), fmi_calls(ctrl)
        bgr, bsr, bds = bf["fmi2GetReal"], bf["fmi2SetReal"], bf["fmi2DoStep"]
        cgr, csr, cgi, cds = cf["fmi2GetReal"], cf["fmi2SetReal"], cf["fmi2GetInteger"], cf[
            "fmi2DoStep"]
        vy, vi = vr_array(beam.vr["y"]), vr_array(beam.vr["impulse"])
        cy, ci, cb = vr_array(ctrl.vr["y"]), vr_array(ctrl.vr["impulse"]), vr_array(ctrl.vr["b"])
        y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int * 1)()
        ones, h = 0, 1469598103934665603
        t0 = time.perf_counter()
        for j in range(n + 1):
            st = (bgr(bc, vy, 1, y) | csr(cc, cy, 1, y) | cgi(cc, cb, 1, bit)
                  | cgr(cc, ci, 1, imp) | bsr(bc, vi, 1, imp))
            up = bit[0] > 0
            ones += up
            h = ((h ^ up) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
            if j < n:
                t = j * ts
                st |= bds(bc, t, ts, 1) | cds(cc, t, ts, 1)
            if st > 1:
                raise RuntimeError(f"an FMI call failed at step {j} (status {st})")
        us = (time.perf_counter() - t0) / n * 1e6
        x1, x2 = beam.fmu.getReal([beam.vr["x[1]"], beam.vr["x[2]"]])
    return {"ones": int(ones), "hash": h, "x1": x1.hex(), "x2": x2.hex(), "us_per_step": us}


def cosim_both(py_beam, py_ctrl, nat_beam, nat_ctrl, kwargs: dict, n: int, k: int):
    """The same loop through both backends with our master."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    p = PDOParams(**kwargs)
    a = cosimulate(p, n, py_beam, py_ctrl, substeps=k)
    b = cosimulate(p, n, nat_beam, nat_ctrl, substeps=k)
    return a, b


# ---------------------------------------------------------------- tests/test_native_glue.py
def _attempt(fmu, label, fn, log):
    """Call fn; record (label, status or None) and the instance's new log lines."""
    from fmpy.fmi1 import FMICallException

    before = len(fmu.messages())
    try:
        value = fn()
        status = None
    except FMICallException as err:
        value, status = None, err.status
    shown = value if isinstance(value, (bool, int, float, str, list, type(None))) else repr(value)
    log.append((label, status, [m[2] for m in fmu.messages()[before:]], shown))
    return value


def call_sequence(path: str, steps: list[tuple]):
    """Run FMI calls by name on one instance (fmpy's FMU2Slave); for each call: its status
    (None = fmi2OK), the lines it logged and its value. Afterwards fmi2Reset and a normal
    initialise + doStep + getReal must still work (the instance never breaks)."""
    from pdo_fmu.fmi.instance import LoadedFMU

    log: list[tuple] = []
    with LoadedFMU(path) as fmu:
        vr = fmu.vr
        f = fmu.fmu
        for step in steps:
            name, *args = step
            if name in ("setReal", "setInteger", "getReal", "getInteger"):
                args = [[vr[a] for a in args[0]], *args[1:]]
            _attempt(fmu, name, lambda name=name, args=args: getattr(f, name)(*args), log)
        _attempt(fmu, "reset", f.reset, log)
        _attempt(fmu, "init", lambda: fmu.initialize({}), log)
        _attempt(fmu, "doStep", lambda: f.doStep(0.0, 0.1), log)
        first = next(iter(vr))
        _attempt(fmu, "getReal", lambda: f.getReal([vr[first]]), log)
    return log


def _step_size(fmu) -> float:
    """A communication step that fits the controller's sampling grid: Ts/4 (0.1 for the beam)."""
    return fmu.fmu.getReal([fmu.vr["Ts"]])[0] / 4 if "Ts" in fmu.vr else 0.1


def state_bytes(path: str, n_steps: int = 5) -> bytes:
    """A serialised FMU state after n_steps doSteps (default parameters)."""
    from pdo_fmu.fmi.instance import LoadedFMU

    with LoadedFMU(path) as fmu:
        fmu.initialize({})
        h = _step_size(fmu)
        for j in range(n_steps):
            fmu.fmu.doStep(j * h, h)
        state = fmu.fmu.getFMUstate()
        blob = fmu.fmu.serializeFMUstate(state)
        fmu.fmu.freeFMUstate(state)
    return blob


def deserialise_into(path: str, blob: bytes):
    """Deserialise ``blob`` into an initialised instance of ``path``: status, log, and whether
    fmi2SetFMUstate with a state taken before still recovers the instance (doStep works)."""
    from pdo_fmu.fmi.instance import LoadedFMU

    log: list[tuple] = []
    with LoadedFMU(path) as fmu:
        fmu.initialize({})
        h = _step_size(fmu)
        good = fmu.fmu.getFMUstate()
        state = _attempt(fmu, "deSerializeFMUstate", lambda: fmu.fmu.deSerializeFMUstate(blob),
                         log)
        if state is not None and log[-1][1] is None:
            _attempt(fmu, "setFMUstate", lambda: fmu.fmu.setFMUstate(state), log)
            _attempt(fmu, "doStep", lambda: fmu.fmu.doStep(0.0, h), log)
            fmu.fmu.freeFMUstate(state)
        _attempt(fmu, "setFMUstate(good)", lambda: fmu.fmu.setFMUstate(good), log)
        _attempt(fmu, "doStep(good)", lambda: fmu.fmu.doStep(0.0, h), log)
        fmu.fmu.freeFMUstate(good)
    return log


def status_queries(path: str, t0: float, h: float, n: int):
    """The FMI 2.0 status queries after n doSteps of h from start time t0."""
    from fmpy.fmi2 import (
        fmi2DoStepStatus,
        fmi2LastSuccessfulTime,
        fmi2PendingStatus,
        fmi2Terminated,
    )

    from pdo_fmu.fmi.instance import LoadedFMU

    log: list[tuple] = []
    with LoadedFMU(path) as fmu:
        f = fmu.fmu
        fmu.initialize({}, start_time=t0)
        for j in range(n):
            f.doStep(t0 + j * h, h)
        _attempt(fmu, "getStatus(DoStepStatus)", lambda: f.getStatus(fmi2DoStepStatus), log)
        _attempt(fmu, "getRealStatus(LastSuccessfulTime)",
                 lambda: f.getRealStatus(fmi2LastSuccessfulTime), log)
        _attempt(fmu, "getBooleanStatus(Terminated)", lambda: f.getBooleanStatus(fmi2Terminated),
                 log)
        _attempt(fmu, "getRealStatus(Terminated)", lambda: f.getRealStatus(fmi2Terminated), log)
        _attempt(fmu, "getStatus(PendingStatus)", lambda: f.getStatus(fmi2PendingStatus), log)
        _attempt(fmu, "getIntegerStatus(DoStepStatus)",
                 lambda: f.getIntegerStatus(fmi2DoStepStatus), log)
        _attempt(fmu, "getBooleanStatus(DoStepStatus)",
                 lambda: f.getBooleanStatus(fmi2DoStepStatus), log)
        _attempt(fmu, "getStringStatus(PendingStatus)",
                 lambda: f.getStringStatus(fmi2PendingStatus), log)
        # the instance is not failed: it steps on, and the time follows
        _attempt(fmu, "doStep", lambda: f.doStep(t0 + n * h, h), log)
        _attempt(fmu, "getRealStatus(LastSuccessfulTime)",
                 lambda: f.getRealStatus(fmi2LastSuccessfulTime), log)
        # after a discarded step: still the time of the last successful one
        _attempt(fmu, "doStep(h = 0)", lambda: f.doStep(t0 + (n + 1) * h, 0.0), log)
        _attempt(fmu, "getRealStatus(LastSuccessfulTime)",
                 lambda: f.getRealStatus(fmi2LastSuccessfulTime), log)
    return log


def null_pointers(unzipped: str, model: str, guid: str, resources: str | None = None):
    """FMI calls with NULL pointers on the bare shared library (ctypes): status or pointer
    answers and the logged lines; a crash would end the child process. ``resources``: the
    resource URI of the instance that is made (the pythonfmu FMUs need one)."""
    import ctypes
    from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_uint, c_void_p

    from fmpy.fmi2 import (  # type: ignore[attr-defined]
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )
    from fmpy.logging import addLoggerProxy

    lines: list[str] = []

    def logger(_env, _name, _status, _category, message):
        lines.append((message or b"").decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    lib = ctypes.CDLL(f"{unzipped}/binaries/linux64/{model}.so")
    inst = lib.fmi2Instantiate
    inst.restype = c_void_p
    inst.argtypes = [ctypes.c_char_p, c_int, ctypes.c_char_p, ctypes.c_char_p, c_void_p, c_int,
                     c_int]
    out: dict[str, object] = {}

    def record(label, value):
        out[label] = (value, list(lines))
        lines.clear()

    g = guid.encode()
    record("callbacks NULL", inst(b"a", 1, g, None, None, 0, 0))
    record("name NULL", inst(None, 1, g, None, ctypes.addressof(cb), 0, 0))
    record("guid NULL", inst(b"a", 1, None, None, ctypes.addressof(cb), 0, 0))
    record("guid wrong", inst(b"a", 1, b"{not-this-fmu}", None, ctypes.addressof(cb), 0, 0))
    record("model exchange", inst(b"a", 0, g, None, ctypes.addressof(cb), 0, 0))
    c = inst(b"a", 1, g, resources.encode() if resources else None, ctypes.addressof(cb), 0, 1)
    record("instantiate", c is not None)
    for fn in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
               "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetFMUstate",
               "fmi2DeSerializeFMUstate", "fmi2GetRealStatus", "fmi2Terminate", "fmi2Reset"):
        getattr(lib, fn).restype = c_int
    lib.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
    lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
    lib.fmi2GetReal.argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
    lib.fmi2SetReal.argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
    lib.fmi2GetRealStatus.argtypes = [c_void_p, c_int, POINTER(c_double)]
    lib.fmi2GetFMUstate.argtypes = [c_void_p, c_void_p]
    lib.fmi2DeSerializeFMUstate.argtypes = [c_void_p, c_void_p, c_size_t, c_void_p]
    for fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
               "fmi2Reset"):
        getattr(lib, fn).argtypes = [c_void_p]
    lib.fmi2FreeInstance.argtypes = [c_void_p]
    lib.fmi2FreeInstance.restype = None
    record("instance NULL: doStep", lib.fmi2DoStep(None, 0.0, 0.1, 1))
    record("instance NULL: getReal", lib.fmi2GetReal(None, None, 1, None))
    record("instance NULL: freeInstance", lib.fmi2FreeInstance(None))
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    one = (c_uint * 1)(0)
    value = (c_double * 1)()
    record("getReal vr NULL", lib.fmi2GetReal(c, None, 1, value))
    lib.fmi2Reset(c)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    record("getReal value NULL", lib.fmi2GetReal(c, one, 1, None))
    lib.fmi2Reset(c)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    record("getFMUstate NULL", lib.fmi2GetFMUstate(c, None))
    lib.fmi2Reset(c)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    state = c_void_p()
    record("deSerialize bytes NULL", lib.fmi2DeSerializeFMUstate(c, None, 100, byref(state)))
    lib.fmi2Reset(c)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    record("getRealStatus value NULL", lib.fmi2GetRealStatus(c, 2, None))
    lib.fmi2Reset(c)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    record("after reset: doStep", lib.fmi2DoStep(c, 0.0, 0.1, 1))
    lib.fmi2Terminate(c)
    lib.fmi2FreeInstance(c)
    record("freed", True)
    return out


def init_message(path: str, name: str, value: float | int):
    """Set one parameter, initialise: the status and the log of fmi2ExitInitializationMode."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu.fmi.instance import LoadedFMU

    with LoadedFMU(path) as fmu:
        try:
            fmu.initialize({name: value})
            status = None
        except FMICallException as err:
            status = err.status
        return status, [m[2] for m in fmu.messages()]


# ------------------------------------------------------- tests/test_native_adversarial.py
_DEFAULT = object()


class RawFMU:
    """The bare shared library of an unpacked FMU through ctypes (no fmpy wrapper): every call
    returns its status; the log lines land in ``lines``. ``resources`` is the resource URI
    instantiate passes unless given one (the native FMUs need none; the pythonfmu FMUs' glue
    needs the resources folder, tests/test_pythonfmu_glue.py)."""

    def __init__(self, unzipped: str, model: str, guid: str, resources: str | None = None):
        import ctypes
        from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

        from fmpy.fmi2 import (  # type: ignore[attr-defined]
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )
        from fmpy.logging import addLoggerProxy

        self.lines: list[str] = []

        def logger(_env, _name, _status, _category, message):
            self.lines.append((message or b"").decode(errors="replace"))

        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.cb))
        self.guid = guid.encode()
        self.resources = resources.encode() if resources is not None else None
        lib = self.lib = ctypes.CDLL(f"{unzipped}/binaries/linux64/{model}.so")
        sig = {
            "fmi2Instantiate": (c_void_p, [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int,
                                           c_int]),
            "fmi2FreeInstance": (None, [c_void_p]),
            "fmi2SetDebugLogging": (c_int, [c_void_p, c_int, c_size_t, c_void_p]),
            "fmi2SetupExperiment": (c_int, [c_void_p, c_int, c_double, c_double, c_int,
                                            c_double]),
            "fmi2EnterInitializationMode": (c_int, [c_void_p]),
            "fmi2ExitInitializationMode": (c_int, [c_void_p]),
            "fmi2DoStep": (c_int, [c_void_p, c_double, c_double, c_int]),
            "fmi2GetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
            "fmi2SetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
            "fmi2GetFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
            "fmi2SetFMUstate": (c_int, [c_void_p, c_void_p]),
            "fmi2FreeFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
            "fmi2SerializedFMUstateSize": (c_int, [c_void_p, c_void_p, POINTER(c_size_t)]),
            "fmi2SerializeFMUstate": (c_int, [c_void_p, c_void_p, c_char_p, c_size_t]),
            "fmi2DeSerializeFMUstate": (c_int, [c_void_p, c_char_p, c_size_t,
                                                POINTER(c_void_p)]),
            "fmi2Reset": (c_int, [c_void_p]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args

    def instantiate(self, name=b"raw", resources=_DEFAULT, logging=0):
        if resources is _DEFAULT:
            resources = self.resources
        return self.lib.fmi2Instantiate(name, 1, self.guid, resources,
                                        __import__("ctypes").addressof(self.cb), 0, logging)

    def initialise(self, c):
        lib = self.lib
        return (lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
                | lib.fmi2EnterInitializationMode(c) | lib.fmi2ExitInitializationMode(c))


def _vm_rss_kb() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("VmRSS = None: allowed a Linux /proc/self/status")


def resource_uris(unzipped: str, model: str, guid: str, uris: list, step: float = 1e-3):
    """fmi2Instantiate with each resource location: (instance made?, status of a normal
    initialise + doStep, the log lines; with logging switched on the decoded path is logged)."""
    raw = RawFMU(unzipped, model, guid)
    out = []
    for uri in uris:
        raw.lines.clear()
        c = raw.instantiate(b"uri", None if uri is None else uri.encode(), 1)
        status = None
        if c:
            raw.lib.fmi2SetDebugLogging(c, 1, 0, None)
            status = raw.initialise(c) | raw.lib.fmi2DoStep(c, 0.0, step, 1)
            raw.lib.fmi2FreeInstance(c)
        out.append((bool(c), status, list(raw.lines)))
    return out


def instance_names(unzipped: str, model: str, guid: str):
    """fmi2Instantiate with a NULL and an empty instance name: the pointer and the log."""
    raw = RawFMU(unzipped, model, guid)
    out = {}
    for label, name in (("NULL", None), ("empty", b"")):
        raw.lines.clear()
        c = raw.instantiate(name, None)
        out[label] = (c, list(raw.lines))
    return out


def fmpy_in_folder(folder: str, model: str, guid: str):
    """fmpy's FMU2Slave on an FMU unpacked in ``folder`` (fmpy makes the resource URI with
    pathlib's as_uri, percent-encoded): the decoded path the FMU logs, and a step's result."""
    from ctypes import byref

    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    lines = []

    def logger(_env, _name, _status, _category, message):
        lines.append(message.decode(errors="surrogateescape"))  # a folder name in any bytes

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    addLoggerProxy(byref(cb))
    fmu = FMU2Slave(guid=guid, unzipDirectory=folder, modelIdentifier=model, instanceName="u")
    fmu.instantiate(callbacks=cb, loggingOn=True)
    fmu.setDebugLogging(True, [])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    value = fmu.getReal([0])[0]
    fmu.terminate()
    fmu.freeInstance()
    return lines, value


def number_cases(path: str, sets: dict, steps: list, params: dict | None = None):
    """Initialise (with ``params``), setReal ``sets`` one by one, then doStep each h: for every
    call its status and log lines, and every Real output before and after it."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    from pdo_fmu.fmi.instance import LoadedFMU

    log = []
    with LoadedFMU(path) as fmu:
        f = fmu.fmu
        names = [n for n in fmu.vr if n not in ("n_modes", "b", "L", "sigma", "b_pre")]

        def values():
            return dict(zip(names, f.getReal([fmu.vr[n] for n in names]), strict=True))

        def attempt(label, fn):
            before, n = values(), len(fmu.messages())
            try:
                fn()
                status = None
            except FMICallException as err:
                status = err.status
            log.append((label, status, [m[2] for m in fmu.messages()[n:]], before, values()))
            return status

        try:
            fmu.initialize(params or {})
        except FMICallException as err:
            return {"init": err.status, "messages": [m[2] for m in fmu.messages()]}
        for name, value in sets.items():
            attempt(f"setReal {name}", lambda name=name, value=value: f.setReal(
                [fmu.vr[name]], [value]))
        t = 0.0
        for h in steps:
            if attempt(f"doStep {h!r}", lambda t=t, h=h: f.doStep(t, h)) is not None:
                break
            t += h
        after = {}
        if log and log[-1][1] == 2:  # a discarded step: what fmpy's simulate_fmu asks
            after = {"terminated": bool(f.getBooleanStatus(fmi2Terminated)),
                     "last_time": f.getRealStatus(fmi2LastSuccessfulTime)}
    return {"init": None, "log": log, "after": after}


def state_of(path: str, n_steps: int, instance_name: str):
    """Serialised state after n_steps, with fmpy's FMU2Slave under ``instance_name``, and the
    GUID and Real outputs at that point."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    folder = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    h = fmu.getReal([vr["Ts"]])[0] / 4 if "Ts" in vr else 0.1
    for j in range(n_steps):
        fmu.doStep(j * h, h)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()
    return blob, md.guid


def tampered_state(path: str, blob: bytes):
    """Deserialise ``blob`` into an instance that has stepped: status, log, and whether the
    instance is unchanged (every Real output equal, and it steps on)."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu.fmi.instance import LoadedFMU

    with LoadedFMU(path) as fmu:
        f = fmu.fmu
        fmu.initialize({})
        h = _step_size(fmu)
        for j in range(3):
            f.doStep(j * h, h)
        names = [n for n in fmu.vr if n not in ("n_modes", "b", "L", "sigma", "b_pre")]
        before = f.getReal([fmu.vr[n] for n in names])
        good = f.getFMUstate()
        n = len(fmu.messages())
        try:
            state = f.deSerializeFMUstate(blob)
            status = None
            f.setFMUstate(state)
        except FMICallException as err:
            status = err.status
        lines = [m[2] for m in fmu.messages()[n:]]
        after = f.getReal([fmu.vr[n] for n in names])
        f.setFMUstate(good)
        f.doStep(3 * h, h)
        f.freeFMUstate(good)
    return {"status": status, "lines": lines, "unchanged": before == after}


def memory_loops(unzipped: str, model: str, guid: str, n_state: int, n_instances: int,
                 resources: str | None = None):
    """RSS growth (kB) over n_state state get (into one handle)/set loops, n_state get/set/
    free loops, n_state serialise/deserialise (into one handle) loops, and n_instances
    instantiate/free cycles (each leaving one FMU state for fmi2FreeInstance); each measured
    after a warm-up of a tenth of its loops."""
    import ctypes
    from ctypes import byref, c_size_t, c_void_p

    raw = RawFMU(unzipped, model, guid, resources)
    lib = raw.lib
    c = raw.instantiate()
    raw.initialise(c)
    growth, bad = {}, []

    def measure(label, loop, n):
        loop(n // 10)
        before = _vm_rss_kb()
        loop(n)
        growth[label] = _vm_rss_kb() - before

    handle = c_void_p()

    def get_into_one(n):
        for _ in range(n):
            first = handle.value
            s = lib.fmi2GetFMUstate(c, byref(handle)) | lib.fmi2SetFMUstate(c, handle)
            if s or (first is not None and handle.value != first):
                bad.append(("get into one", s, first, handle.value))
                return

    def get_set_free(n):
        for _ in range(n):
            st = c_void_p()
            s = (lib.fmi2GetFMUstate(c, byref(st)) | lib.fmi2SetFMUstate(c, st)
                 | lib.fmi2FreeFMUstate(c, byref(st)))
            if s or st.value is not None:
                bad.append(("get/set/free", s))
                return

    size = c_size_t()
    lib.fmi2GetFMUstate(c, byref(handle))
    lib.fmi2SerializedFMUstateSize(c, handle, byref(size))
    buf = ctypes.create_string_buffer(size.value)
    target = c_void_p()

    def serialise(n):
        for _ in range(n):
            first = target.value
            s = (lib.fmi2SerializeFMUstate(c, handle, buf, size.value)
                 | lib.fmi2DeSerializeFMUstate(c, buf, size.value, byref(target)))
            if s or (first is not None and target.value != first):
                bad.append(("serialise", s))
                return

    def cycles(n):
        for k in range(n):
            ck = raw.instantiate(b"cycle%d" % k)
            st = c_void_p()
            s = raw.initialise(ck) | lib.fmi2GetFMUstate(ck, byref(st))
            lib.fmi2FreeInstance(ck)  # frees the state left over
            if s or not ck:
                bad.append(("cycle", s))
                return

    measure("get into one handle", get_into_one, n_state)
    measure("get/set/free", get_set_free, n_state)
    measure("serialise/deserialise", serialise, n_state)
    measure("instantiate/free", cycles, n_instances)
    lib.fmi2FreeInstance(c)
    return {"growth_kb": growth, "bad": bad, "lines": raw.lines[:5]}


def foreign_handles(unzipped: str, model: str, guid: str, resources: str | None = None):
    """FMU-state calls with handles this instance did not make (a state of another instance,
    a freed one, a pointer to garbage): statuses and log lines, never a read through them."""
    import ctypes
    from ctypes import byref, c_size_t, c_void_p

    raw = RawFMU(unzipped, model, guid, resources)
    lib = raw.lib
    a, b = raw.instantiate(b"a"), raw.instantiate(b"b")
    raw.initialise(a)
    raw.initialise(b)
    of_b = c_void_p()
    lib.fmi2GetFMUstate(b, byref(of_b))
    freed = c_void_p()
    lib.fmi2GetFMUstate(a, byref(freed))
    stale = freed.value
    lib.fmi2FreeFMUstate(a, byref(freed))
    garbage = ctypes.create_string_buffer(b"\xff" * 4096)
    out = {}
    for label, ptr in (("another instance's", of_b.value), ("freed", stale),
                       ("garbage", ctypes.addressof(garbage))):
        for call in ("set", "free", "get into", "serialise"):
            raw.lines.clear()
            h = c_void_p(ptr)
            if call == "set":
                s = lib.fmi2SetFMUstate(a, h)
            elif call == "free":
                s = lib.fmi2FreeFMUstate(a, byref(h))
            elif call == "get into":
                s = lib.fmi2GetFMUstate(a, byref(h))
            else:
                buf = ctypes.create_string_buffer(1 << 16)
                s = lib.fmi2SerializeFMUstate(a, h, buf, 1 << 16)
            lib.fmi2Reset(a)
            raw.initialise(a)
            out[f"{call} {label}"] = (s, list(raw.lines))
    size = c_size_t()
    out["size of b's state in b"] = (lib.fmi2SerializedFMUstateSize(b, of_b, byref(size)), [])
    lib.fmi2FreeFMUstate(b, byref(of_b))
    lib.fmi2FreeInstance(a)
    lib.fmi2FreeInstance(b)
    return out


def simulate(path: str, **kwargs):
    """fmpy.simulate_fmu: the last time, the rows and the log lines."""
    from fmpy import simulate_fmu

    lines = []
    result = simulate_fmu(path, logger=lambda *args: lines.append(args[-1].decode()), **kwargs)
    return {"last_time": float(result["time"][-1]), "rows": len(result), "lines": lines}


# ------------------------------------------- instances after free, re-entrant loggers
def after_free(unzipped: str, model: str, guid: str, resources: str | None = None):
    """Use after free on the bare library: an instance is initialised, stepped and freed, then
    freed again and called; a pointer that was never an instance is called too. Every call:
    its status (fmi2FreeInstance: None) and the lines logged. Afterwards a new instance must
    still work (status of initialise + doStep)."""
    import ctypes
    from ctypes import byref, c_double, c_size_t, c_uint, c_void_p

    raw = RawFMU(unzipped, model, guid, resources)
    lib = raw.lib
    for name, args in (("fmi2GetRealStatus", [c_void_p, ctypes.c_int, ctypes.POINTER(c_double)]),
                       ("fmi2Terminate", [c_void_p]), ("fmi2CancelStep", [c_void_p])):
        getattr(lib, name).restype, getattr(lib, name).argtypes = ctypes.c_int, args
    step = 1e-3
    c = raw.instantiate()
    first = raw.initialise(c) | lib.fmi2DoStep(c, 0.0, step, 1)
    lib.fmi2FreeInstance(c)
    raw.lines.clear()
    vr, value = (c_uint * 1)(0), (c_double * 1)(1.0)
    state, size, t = c_void_p(), c_size_t(), c_double()
    garbage = ctypes.create_string_buffer(4096)  # zeros: not an instance
    out: dict[str, object] = {"first": first}
    for label, comp in (("freed", c), ("garbage", ctypes.addressof(garbage))):
        calls = {
            "fmi2FreeInstance": lambda comp=comp: lib.fmi2FreeInstance(comp),
            "fmi2SetDebugLogging": lambda comp=comp: lib.fmi2SetDebugLogging(comp, 1, 0, None),
            "fmi2DoStep": lambda comp=comp: lib.fmi2DoStep(comp, 0.0, step, 1),
            "fmi2GetReal": lambda comp=comp: lib.fmi2GetReal(comp, vr, 1, value),
            "fmi2SetReal": lambda comp=comp: lib.fmi2SetReal(comp, vr, 1, value),
            "fmi2GetFMUstate": lambda comp=comp: lib.fmi2GetFMUstate(comp, byref(state)),
            "fmi2SerializedFMUstateSize": lambda comp=comp: lib.fmi2SerializedFMUstateSize(
                comp, None, byref(size)),
            "fmi2GetRealStatus": lambda comp=comp: lib.fmi2GetRealStatus(comp, 2, byref(t)),
            "fmi2Terminate": lambda comp=comp: lib.fmi2Terminate(comp),
            "fmi2CancelStep": lambda comp=comp: lib.fmi2CancelStep(comp),
            "fmi2Reset": lambda comp=comp: lib.fmi2Reset(comp),
            "fmi2FreeInstance again": lambda comp=comp: lib.fmi2FreeInstance(comp),
        }
        for name, call in calls.items():
            out[f"{label}: {name}"] = (call(), list(raw.lines))
            raw.lines.clear()
    c2 = raw.instantiate()
    out["new instance"] = raw.initialise(c2) | lib.fmi2DoStep(c2, 0.0, step, 1)
    lib.fmi2FreeInstance(c2)
    return out


def reentrant_logger(unzipped: str, model: str, guid: str, resources: str | None = None,
                     slave_messages: int = 0, free_inside: bool = True):
    """A logger that calls back into the instance it logs for: on its first message it calls
    fmi2GetReal on the same component and (with ``free_inside``) fmi2FreeInstance on it, both
    from inside the callback. The message that triggers it: a refused fmi2SetReal (impulse =
    NaN), or, with ``slave_messages`` > 0 (pythonfmu), that many messages the slave logs itself
    (through pythonfmu's Fmi2Slave.log, on the slave object of this process) forwarded after a
    valid fmi2GetReal. Returns the logged messages, the statuses and values of the calls made
    from inside the callback, and what works afterwards."""
    import gc
    from ctypes import c_double, c_uint

    raw = RawFMU(unzipped, model, guid, resources)
    lib = raw.lib
    got: list[tuple] = []
    comp: list[int] = []
    messages: list[str] = []

    def logger(_env, _name, _status, _category, message):
        messages.append((message or b"").decode(errors="replace"))
        if comp and not got:  # the first message only (and never recursively)
            got.append(("inside",))
            vr, v = (c_uint * 1)(_impulse_vr(model)), (c_double * 1)(float("nan"))
            got.append(("fmi2GetReal", lib.fmi2GetReal(comp[0], vr, 1, v), v[0]))
            if free_inside:
                lib.fmi2FreeInstance(comp[0])
                got.append(("fmi2FreeInstance",))

    from ctypes import byref

    from fmpy.fmi2 import fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    raw.cb.logger = fmi2CallbackLoggerTYPE(logger)
    addLoggerProxy(byref(raw.cb))  # fmpy formats the printf-like message
    c = raw.instantiate()
    out: dict[str, object] = {"initialise": raw.initialise(c)}
    comp.append(c)
    impulse = (c_uint * 1)(_impulse_vr(model))
    if slave_messages:
        from pythonfmu import Fmi2Slave
        from pythonfmu.enums import Fmi2Status

        slaves = [o for o in gc.get_objects() if isinstance(o, Fmi2Slave)]
        for k in range(slave_messages):
            slaves[0].log(f"message {k + 1} of the slave", Fmi2Status.error)
        out["trigger"] = lib.fmi2GetReal(c, impulse, 1, (c_double * 1)())
    else:
        out["trigger"] = lib.fmi2SetReal(c, impulse, 1, (c_double * 1)(float("nan")))
    out["got"] = got
    out["messages"] = messages
    comp.clear()
    out["reset"] = lib.fmi2Reset(c)
    out["after"] = raw.initialise(c) | lib.fmi2DoStep(c, 0.0, 1e-3, 1)
    lib.fmi2FreeInstance(c)
    out["after free"] = lib.fmi2DoStep(c, 0.0, 1e-3, 1)
    return out


def _impulse_vr(model: str, m: int = 2) -> int:
    from pdo_fmu.core.interface import expand

    return [v.name for v in expand(model, m)].index("impulse")


def many_live(unzipped: str, model: str, guid: str, resources: str | None = None,
              n: int = 150):
    """``n`` instances alive at once (more than one chunk of the live-instance registry of
    runtime.c), each initialised and stepped; every second one freed, the rest stepped
    again, then all freed: the statuses, and those of a doStep on every freed instance."""
    raw = RawFMU(unzipped, model, guid, resources)
    lib = raw.lib
    comps = [raw.instantiate(f"i{k}".encode()) for k in range(n)]
    made = sum(c is not None for c in comps)
    first = [raw.initialise(c) | lib.fmi2DoStep(c, 0.0, 1e-3, 1) for c in comps]
    for c in comps[::2]:
        lib.fmi2FreeInstance(c)
    again = [lib.fmi2DoStep(c, 1e-3, 1e-3, 1) for c in comps[1::2]]
    freed_half = [lib.fmi2DoStep(c, 1e-3, 1e-3, 1) for c in comps[::2]]
    for c in comps[1::2]:
        lib.fmi2FreeInstance(c)
    freed_all = [lib.fmi2DoStep(c, 0.0, 1e-3, 1) for c in comps]
    return {"made": made, "first": set(first), "again": set(again),
            "freed half": set(freed_half), "freed all": set(freed_all), "lines": raw.lines[:5]}
