"""One FMU's bare shared library through ctypes, FMI 2.0 or 3.0 (no fmpy wrapper).

The tests that call an FMU the way an adversarial importer would (NULL pointers, freed
instances, tampered states, calls out of order) use this adapter, always in a child process
(tests.harness.isolated). The ctypes signatures are read from the function-type header the
FMU ships in ``sources/`` (fmi2FunctionTypes.h or fmi3FunctionTypes.h): every pointer,
array, string, handle and callback is a ``c_void_p``. :class:`RawFMU` speaks the scalar names
of :func:`pdo_fmu.core.interface.expand` (``x0[2]``, ``gamma[1]``): FMI 2.0 sets and gets them
by their scalar value reference, FMI 3.0 through the array variables of the FMI 3 contract
(value reference = table row + 1, arrays whole, docs/design.md §6). Every call returns its status;
the log lines land in :data:`LINES`.
"""

from __future__ import annotations

import ctypes
import functools
import io
import os
import re
import tempfile
import zipfile
from ctypes import byref, c_bool, c_char_p, c_double, c_float, c_int, c_size_t, c_uint32, c_void_p
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4

#: the log lines of every adapter of this process: fmpy's FMI 2.0 logger proxy
#: (addLoggerProxy, which formats the variadic message) is one per process, so the lines of
#: two FMI 2.0 FMUs would land in the last adapter's list anyway; a case clears the list
#: before the call it looks at
LINES: list[str] = []

_SCALARS = {
    "fmi2Real": c_double, "fmi2Integer": c_int, "fmi2Boolean": c_int, "fmi2Type": c_int,
    "fmi2StatusKind": c_int, "fmi2ValueReference": ctypes.c_uint,
    "fmi3Float64": c_double, "fmi3Float32": c_float, "fmi3Boolean": c_bool,
    "fmi3ValueReference": c_uint32, "fmi3Int32": ctypes.c_int32,
    "fmi3DependencyKind": c_int, "fmi3IntervalQualifier": c_int, "size_t": c_size_t,
}
_RETURNS = {"fmi2Status": c_int, "fmi3Status": c_int, "fmi2Component": c_void_p,
            "fmi3Instance": c_void_p, "const char*": c_char_p, "void": None}
#: parameters fmi2FunctionTypes.h (2.0.x) leaves unnamed, by the name the standard gives them
_UNNAMED = {("fmi2SerializeFMUstate", 2): "serializedState"}
_LOG3 = ctypes.CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
_DEFAULT = object()


def signatures(header: str) -> dict[str, tuple]:
    """``name -> (restype, argtypes, parameter names)`` of every ``fmi2...TYPE`` or
    ``fmi3...TYPE`` typedef of a function-type header."""
    text = re.sub(r"/\*.*?\*/", "", header, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    out = {}
    for m in re.finditer(r"typedef\s+([\w\s\*]+?)\s*\b(fmi[23]\w+)TYPE\s*\(([^)]*)\)\s*;", text):
        ret, name, params = " ".join(m.group(1).split()), m.group(2), m.group(3).strip()
        args, names = [], []
        for k, param in enumerate([] if params in ("", "void") else params.split(",")):
            words = param.replace("*", " * ").replace("[]", " [] ").split()
            names.append(_UNNAMED.get((name, k)) or (
                words[-1] if words[-1] not in ("*", "[]") else words[-2]))
            if "*" in words or "[]" in words:
                args.append(c_void_p)
                continue
            kind = [w for w in words if w != "const"][0]
            args.append(_SCALARS.get(kind, c_void_p))  # handles, strings, callbacks
        out[name] = (_RETURNS[ret.replace(" *", "*")], args, names)
    return out


def exported(header: str) -> list[str]:
    """The functions fmi2Functions.h / fmi3Functions.h declares (``FMIx_Export fmixXTYPE
    fmixX;``)."""
    return re.findall(r"FMI[23]_Export\s+fmi[23]\w+TYPE\s+(fmi[23]\w+)\s*;", header)


def unzip(fmu: str, folder: str | None = None) -> str:
    """``fmu`` extracted into ``folder`` (a new temporary folder if None)."""
    folder = folder or tempfile.mkdtemp(prefix="raw_fmu_")
    Path(folder).mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return str(folder)


#: where FMI 2.0 log messages go, and what must outlive every adapter: fmpy's logger proxy
#: calls the Python logger it was last given, whichever instance logs
_SINK: list = [LINES.append]
_ALIVE: list = []
_LOGGER2: list = []  # the one FMI 2.0 logger callback (made on first use: fmpy's type)


def _log2(_env, _name, _status, _category, message):
    _SINK[0]((message or b"").decode(errors="surrogateescape"))


def _callbacks2():
    """fmi2CallbackFunctions with one logger for the whole process, behind fmpy's proxy."""
    from fmpy.fmi2 import (  # type: ignore[attr-defined]
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )
    from fmpy.logging import addLoggerProxy

    if not _LOGGER2:
        _LOGGER2.append(fmi2CallbackLoggerTYPE(_log2))
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER2[0]
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    _ALIVE.append(cb)
    return cb


def _n_modes(md) -> int:
    """M of a beam (its x[i] elements, FMI 3.0: the structural parameter n_modes); 2 for
    the controller, which does not depend on M."""
    for v in md.modelVariables:
        if v.name == "n_modes" and v.start is not None:
            return int(v.start)
    return sum(bool(re.fullmatch(r"x\[\d+\]", v.name)) for v in md.modelVariables) or 2


class RawFMU:
    """The bare shared library of one FMU (FMI 2.0 or 3.0), unpacked.

    ``source`` is an ``.fmu`` file (unpacked into a temporary folder) or a folder it was
    unpacked into. ``resources`` is what instantiation passes unless told otherwise: by
    default the FMI 2.0 file: URI of the resources folder for our pythonfmu FMUs (their
    binary loads the slave from it), none for the native FMI 2.0 FMUs, the resources
    folder's path for FMI 3.0. ``lib`` is the ctypes library (its functions typed), ``f``
    the same functions by name.
    """

    def __init__(self, source: str, resources=_DEFAULT):
        from fmpy import read_model_description

        folder = source if Path(source).is_dir() else unzip(source)
        self.folder = str(folder)
        # (through an in-memory zip: lxml refuses folder names that are not UTF-8)
        xml, mem = Path(self.folder, "modelDescription.xml").read_bytes(), io.BytesIO()
        with zipfile.ZipFile(mem, "w") as z:
            z.writestr("modelDescription.xml", xml)
        md = read_model_description(mem)
        self.fmi = int(md.fmiVersion[0])
        self.model = md.coSimulation.modelIdentifier
        self.token = md.guid.encode()
        self.guid = self.token  # (FMI 2.0's name for it)
        self.n_modes = _n_modes(md)
        self.python = Path(self.folder, "resources", "slavemodule.txt").exists()
        self.clocked = bool(self.fmi == 3 and md.coSimulation.hasEventMode)
        sources = Path(self.folder, "sources")
        v = self.fmi
        self.signatures = signatures((sources / f"fmi{v}FunctionTypes.h").read_text())
        self.exported = exported((sources / f"fmi{v}Functions.h").read_text())
        platform = "linux64" if v == 2 else "x86_64-linux"
        self.lib = ctypes.CDLL(f"{self.folder}/binaries/{platform}/{self.model}.so")
        self.f = {}
        for name, (res, args, _) in self.signatures.items():
            try:
                fn = getattr(self.lib, name)
            except (AttributeError, UnicodeDecodeError):  # not exported (dlerror names the
                continue  # library's path, which need not be UTF-8)
            fn.restype, fn.argtypes = res, args
            self.f[name] = fn
        if resources is _DEFAULT:
            if v == 3:
                resources = str(Path(self.folder, "resources")) + "/"
            else:
                resources = Path(self.folder, "resources").as_uri() if self.python else None
        self.resources = os.fsencode(resources) if isinstance(resources, str) else resources
        self.lines = LINES
        self._pending: dict[tuple[int, int], list[float]] = {}  # FMI 3.0: arrays as set
        self.set_logger(self.lines.append)

    # the variables (read from pdo_fmu's interface table only when a case needs them: a
    # process that only instantiates never imports pdo_fmu)
    @functools.cached_property
    def scalars(self) -> dict:
        """Scalar name -> pdo_fmu.core.interface.ScalarVariable (FMI 2.0 value references)."""
        from pdo_fmu.core.interface import expand

        return {s.name: s for s in expand(self.model, self.n_modes)}

    @functools.cached_property
    def vars(self) -> list:
        """FMI 3.0: the variables in value-reference order (model_description3.Variable3)."""
        from pdo_fmu.fmi.model_description3 import variables3

        return variables3(self.model, self.n_modes, self.clocked)

    @property
    def by_name(self) -> dict:
        return {var.name: var for var in self.vars}

    @property
    def clock_vr(self) -> int | None:
        """FMI 3.0, clocked: the value reference of the input clock."""
        return self.vars[-1].value_reference if self.clocked else None

    @functools.cached_property
    def element(self) -> dict:
        """FMI 3.0: scalar name -> (its array variable, the index in it)."""
        return {e.name: (var, k) for var in self.vars for k, e in enumerate(var.elements)}

    def set_logger(self, log) -> None:
        """Log through ``log(message)`` from now on: FMI 3.0 the instances this adapter makes
        from now on; FMI 2.0 every instance of the process (fmpy's logger proxy, which
        formats the variadic message, is one per process)."""
        if self.fmi == 3:
            def logger3(_env, _status, _category, message):
                log((message or b"").decode(errors="surrogateescape"))

            self._logger = _LOG3(logger3)
            _ALIVE.append(self._logger)  # (an instance may outlive its adapter)
            return
        _SINK[0] = log
        if not hasattr(self, "cb"):
            self.cb = _callbacks2()

    # ------------------------------------------------------------------ the lifecycle
    def new(self, name: bytes | None = b"a", *, resources=_DEFAULT, event_mode=None,
            token=None, logger=True, logging=False):
        """A new Co-Simulation instance (None if refused); ``event_mode``: FMI 3.0's
        eventModeUsed (default: the clocked variant uses it), ``logger`` False: none."""
        res = self.resources if resources is _DEFAULT else resources
        res = os.fsencode(res) if isinstance(res, str) else res
        tok = self.token if token is None else token
        if self.fmi == 2:
            cb = ctypes.addressof(self.cb) if logger else None
            return self.f["fmi2Instantiate"](name, 1, tok, res, cb, 0, int(logging))
        em = self.clocked if event_mode is None else event_mode
        c = self.f["fmi3InstantiateCoSimulation"](
            name, tok, res, False, bool(logging), em, False, None, 0, None,
            self._logger if logger else None, None)
        self._forget(c)  # (a new instance may have a freed one's address)
        return c

    def _forget(self, c) -> None:
        """FMI 3.0: drop the array values set on instance ``c`` (safe with other threads
        setting theirs: one dict, keys popped one by one)."""
        for key in [key for key in list(self._pending) if key[0] == c]:
            self._pending.pop(key, None)

    def enter_init(self, c, start_time: float = 0.0):
        if self.fmi == 2:
            return (self.f["fmi2SetupExperiment"](c, 0, 0.0, start_time, 0, 0.0)
                    | self.f["fmi2EnterInitializationMode"](c))
        return self.f["fmi3EnterInitializationMode"](c, False, 0.0, start_time, False, 0.0)

    def exit_init(self, c):
        return self.f[f"fmi{self.fmi}ExitInitializationMode"](c)

    def step_mode(self, c):
        """Clocked: from the Event Mode after initialisation (tick at t = 0) to Step Mode."""
        if not self.clocked:
            return OK
        return self.tick(c) | self.f["fmi3EnterStepMode"](c)

    def initialise(self, c, params: dict | None = None, start_time: float = 0.0):
        """Instantiated -> initialised with ``params`` -> stepping (Step Mode): the status."""
        st = self.enter_init(c, start_time)
        for name, value in (params or {}).items():
            st |= self.set(c, name, value)
        return st | self.exit_init(c) | self.step_mode(c)

    def tick(self, c):
        """Clocked: activate the input clock and update the discrete states (Event Mode)."""
        flags = [c_bool() for _ in range(5)]
        t = c_double()
        return (self.f["fmi3SetClock"](c, (c_uint32 * 1)(self.clock_vr), 1, (c_bool * 1)(True))
                | self.f["fmi3UpdateDiscreteStates"](c, *[byref(x) for x in flags], byref(t)))

    def terminate(self, c):
        return self.f[f"fmi{self.fmi}Terminate"](c)

    def reset(self, c):
        if self.fmi == 3:
            self._forget(c)
        return self.f[f"fmi{self.fmi}Reset"](c)

    def free(self, c):
        self.f[f"fmi{self.fmi}FreeInstance"](c)

    def known(self, c):
        """(status, log lines) of fmi2/fmi3SetDebugLogging(c, off): a binary answers an
        instance it does not know (freed, or never its own) with Error and no log line."""
        n = len(self.lines)
        st = self.f[f"fmi{self.fmi}SetDebugLogging"](c, False, 0, None)
        return st, self.lines[n:]

    def interval(self, c):
        """Clocked FMI 3.0: (status, interval) of the input clock, fmi3GetIntervalDecimal."""
        out, qualifier = (c_double * 1)(), (c_int * 1)()
        st = self.f["fmi3GetIntervalDecimal"](c, (c_uint32 * 1)(self.clock_vr), 1, out,
                                              qualifier)
        return st, out[0]

    def step(self, c, t, h):
        if self.fmi == 2:
            return self.f["fmi2DoStep"](c, t, h, 1)
        flags = [c_bool() for _ in range(3)]
        last = c_double()
        return self.f["fmi3DoStep"](c, t, h, False, *[byref(x) for x in flags], byref(last))

    # --------------------------------------------------------------------- values
    def is_integer(self, name):
        if self.fmi == 2:
            return self.scalars[name].row.type == "Integer"
        return self.element[name][0].row.type == "Integer"

    def _type3(self, var):
        if var.kind == "structural":
            return "UInt64"
        if var.kind in ("time", "clock"):
            return "Float64" if var.kind == "time" else "Clock"
        return "Int32" if var.row.type == "Integer" else "Float64"

    def set(self, c, name, value, as_type=None):
        """Set one scalar; ``as_type`` ("Real", "Integer", FMI 3.0 also "UInt64") forces the
        setter. FMI 3.0 sets its whole array variable (the other elements as last set, or
        their starts)."""
        if self.fmi == 2:
            integer = (as_type or ("Integer" if self.is_integer(name) else "Real")) == "Integer"
            vr = (c_uint32 * 1)(self.scalars[name].value_reference)
            if integer:
                return self.f["fmi2SetInteger"](c, vr, 1, (c_int * 1)(int(value)))
            return self.f["fmi2SetReal"](c, vr, 1, (c_double * 1)(value))
        var, k = self.element[name]
        kind = as_type or {"Float64": "Real", "Int32": "Integer", "UInt64": "UInt64"}[
            self._type3(var)]
        key = (c, var.value_reference)
        values = list(self._pending.get(key) or [e.start if e.start is not None else 0.0
                                                 for e in var.elements])
        values[k] = value
        vr = (c_uint32 * 1)(var.value_reference)
        n = len(values)
        if kind == "Integer":
            st = self.f["fmi3SetInt32"](c, vr, 1, (ctypes.c_int32 * n)(*map(int, values)), n)
        elif kind == "UInt64":
            st = self.f["fmi3SetUInt64"](c, vr, 1, (ctypes.c_uint64 * n)(*map(int, values)), n)
        else:
            st = self.f["fmi3SetFloat64"](c, vr, 1, (c_double * n)(*values), n)
        if st == OK:
            self._pending[key] = values
        return st

    def get(self, c, names):
        """(status, values) of the getter of each name."""
        out, status = [], OK
        for name in names:
            if self.fmi == 2:
                vr = (c_uint32 * 1)(self.scalars[name].value_reference)
                if self.is_integer(name):
                    v = (c_int * 1)()
                    status |= self.f["fmi2GetInteger"](c, vr, 1, v)
                else:
                    v = (c_double * 1)()
                    status |= self.f["fmi2GetReal"](c, vr, 1, v)
                out.append(v[0])
                continue
            var, k = self.element[name]
            vr = (c_uint32 * 1)(var.value_reference)
            n = var.count
            kind = self._type3(var)
            buf = {"Int32": ctypes.c_int32, "UInt64": ctypes.c_uint64}.get(kind, c_double)
            values = (buf * n)()
            status |= self.f[f"fmi3Get{kind}"](c, vr, 1, values, n)
            out.append(values[k])
        return status, out

    # ----------------------------------------------------------------- FMU states
    def _state_fn(self, what: str):
        """fmi2GetFMUstate / fmi3GetFMUState and the like."""
        if self.fmi == 3:
            return self.f[f"fmi3{what.replace('FMUstate', 'FMUState')}"]
        return self.f[f"fmi2{what.replace('Deserialize', 'DeSerialize')}"]

    def get_state(self, c, handle=None):
        h = c_void_p(handle)
        return self._state_fn("GetFMUstate")(c, byref(h)), h.value

    def set_state(self, c, handle):
        return self._state_fn("SetFMUstate")(c, handle)

    def free_state(self, c, handle):
        h = c_void_p(handle)
        return self._state_fn("FreeFMUstate")(c, byref(h))

    def state_size(self, c, handle):
        size = c_size_t()
        return self._state_fn("SerializedFMUstateSize")(c, handle, byref(size)), size.value

    def serialize(self, c, handle):
        _, size = self.state_size(c, handle)
        buf = ctypes.create_string_buffer(size)
        return self._state_fn("SerializeFMUstate")(c, handle, buf, size), buf.raw

    def deserialize(self, c, blob: bytes):
        h = c_void_p()
        buf = ctypes.create_string_buffer(blob, len(blob))
        return self._state_fn("DeserializeFMUstate")(c, buf, len(blob), byref(h)), h.value
