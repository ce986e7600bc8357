"""The co-simulation master on fmpy: ModalBeam + PulseController in a closed loop.

:func:`cosimulate` reads the FMI version of both FMUs from their modelDescription
and runs the FMI 2.0 loop below or, for FMI 3.0 FMUs (plain or clocked), the loop
of :mod:`pdo_fmu.fmi.master3`; recording (:class:`CoSimResult`), instance handling
(:class:`LoadedFMU`, both versions) and log routing are written once, here.

FMI 2.0 loop. Each communication point tⱼ (docs/design.md §3): read beam ``y`` (on a recorded
point, with the other beam outputs in the same fmi2GetReal call); set controller
``y``; read controller ``b`` and ``impulse``; set beam ``impulse``; doStep both by
h = Ts/k. The last point is recorded without a step.

fmpy API: only fmpy's public ``FMU2Slave`` interface is used — the high-level
methods (``instantiate``, ``setupExperiment``, ``getInteger``, ``doStep``, …)
and, in the hot loop, the bound FMI 2.0 functions ``fmi2GetReal(component, vr,
nvr, value)`` etc. with preallocated ctypes arrays. Those check every returned
status and raise :class:`fmpy.fmi1.FMICallException` above fmi2Warning; the loop
adds the communication point to the error.

Logging (per instance): fmpy routes FMI 2.0 log messages through one C proxy per
process, so a single callback structure stays alive for the whole process; an
FMI 3.0 instance gets its own fmi3LogMessageCallback (it carries no instance
name), bound to its name. Both file each message under its instance name, but only for a live
:class:`LoadedFMU` (registered from instantiation until it is freed); the
instance owns its list (:meth:`LoadedFMU.messages`). When an instance is freed,
or a message names no live instance, the messages go to a bounded list of the
last :data:`RECENT_MESSAGES` (so an error report after the instances are closed
still shows why), and nothing grows with the number of instances.

Process exit: a process that loaded an FMU with pythonfmu 0.7's own binary
(not ours: our pythonfmu FMUs carry our binary) can abort at exit
(docs/design.md §2). Callers that must report an exit status (the CLI, tests)
end their process with ``os._exit`` after flushing, or run the master in a
child process, whatever FMUs it loaded.
"""

from __future__ import annotations

import csv
import itertools
import tempfile
from collections import deque
from collections.abc import Callable
from ctypes import byref, c_double, c_int
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.validation import check_int
from ..physics.params import PDOParams
from .interface import beam_parameters, controller_parameters

__all__ = ["CoSimResult", "LoadedFMU", "cosimulate", "fmu_messages", "clear_messages",
           "beam_parameters", "controller_parameters", "RECENT_MESSAGES", "fmu_variant",
           "FMUVariant"]

Array = NDArray[np.float64]
Message = tuple[int, str, str]

#: How many messages of freed (or unknown) instances are kept, newest last.
RECENT_MESSAGES = 200

_LIVE: dict[str, list[Message]] = {}  # instance name → the log owned by that live instance
_RECENT: deque[tuple[str, int, str, str]] = deque(maxlen=RECENT_MESSAGES)
_CALLBACKS = None
_INSTANCE_COUNTER = itertools.count(1)


def _decode(raw: bytes | None) -> str:
    return (raw or b"").decode("utf-8", "replace")


def _log(_env: object, instance: bytes | None, status: int, category: bytes | None,
         message: bytes | None) -> None:
    """The process-wide fmi2CallbackLogger (after fmpy's C proxy has formatted the text)."""
    _file(_decode(instance), status, category, message)


def _file(name: str, status: int, category: bytes | None, message: bytes | None) -> None:
    """File one log message under the instance ``name`` (FMI 2.0 and 3.0 loggers)."""
    msg = (int(status), _decode(category), _decode(message))
    log = _LIVE.get(name)
    if log is not None:
        log.append(msg)
    else:  # an instance we do not (or no longer) hold: keep it bounded
        _RECENT.append((name, *msg))


def _callbacks():
    """The process-wide fmi2CallbackFunctions with our logger (created once)."""
    global _CALLBACKS
    if _CALLBACKS is None:
        from fmpy.fmi2 import (  # type: ignore[attr-defined]
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(_log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        _CALLBACKS = cb
    return _CALLBACKS


def fmu_messages(instance: str | None = None) -> list[Message]:
    """Logged (status, category, message): of one instance, or of all.

    A live instance's own log, else (freed or unknown instances) what the bounded
    list of the last :data:`RECENT_MESSAGES` still holds; for ``instance=None``
    the recent messages first, then those of the live instances.
    """
    if instance is not None:
        if instance in _LIVE:
            return list(_LIVE[instance])
        return [m[1:] for m in _RECENT if m[0] == instance]
    return [m[1:] for m in _RECENT] + [m for log in _LIVE.values() for m in log]


def clear_messages() -> None:
    """Forget the messages logged so far (of live instances, and the recent list)."""
    for log in _LIVE.values():
        log.clear()
    _RECENT.clear()


def live_instances() -> list[str]:
    """Names of the instances whose messages are filed now (those not yet freed)."""
    return list(_LIVE)


def _model_names(md: object) -> set[str]:
    names = {getattr(md, "modelName", None)}
    cs = getattr(md, "coSimulation", None)
    if cs is not None:
        names.add(cs.modelIdentifier)
    return {n for n in names if n}


def _read_description(path: str | Path, model: str | None, argument: str):
    """fmpy's ModelDescription of a co-simulation FMU of ``model``, read without extracting.

    Raises
    ------
    ValueError
        If the file is missing, not an FMU, not a co-simulation FMU or not ``model``.
    """
    from fmpy import read_model_description

    bad = f"{argument} = {str(path)!r} is invalid: allowed"
    if not Path(path).is_file():
        raise ValueError(f"{bad} an existing .fmu file")
    try:
        md = read_model_description(str(path))
    except Exception as err:  # fmpy raises several kinds for a bad file
        raise ValueError(f"{bad} an FMU file ({err})") from err
    found = _model_names(md)
    wanted = f"a {model} FMU" if model else "a co-simulation FMU"
    if md.coSimulation is None:
        raise ValueError(f"{bad} {wanted} (it has no CoSimulation interface)")
    if model is not None and found != {model}:
        raise ValueError(f"{bad} {wanted} (it is a {' / '.join(sorted(found))} FMU)")
    if md.fmiVersion not in ("2.0", "3.0"):
        raise ValueError(f"{bad} an FMI 2.0 or 3.0 FMU (it is FMI {md.fmiVersion})")
    return md


@dataclass(frozen=True)
class FMUVariant:
    """FMI version of an FMU and whether it is the clocked FMI 3.0 variant.

    ``clocked``: a ``<Clock>`` variable and ``hasEventMode="true"`` (``pdo-fmu build
    --fmi 3 --clocks``); the plain FMI 3.0 variant runs in Step Mode only.
    """

    fmi_version: str  #: "2.0" or "3.0"
    clocked: bool = False

    def __str__(self) -> str:
        if self.fmi_version == "2.0":
            return "FMI 2.0"
        return "FMI 3.0 (clocked)" if self.clocked else "FMI 3.0 (plain)"


def _variant_of(md: object) -> FMUVariant:
    clock = any(v.type == "Clock" for v in md.modelVariables)  # type: ignore[attr-defined]
    event_mode = bool(getattr(md.coSimulation, "hasEventMode", False))  # type: ignore[attr-defined]
    return FMUVariant(md.fmiVersion, clock or event_mode)  # type: ignore[attr-defined]


def fmu_variant(path: str | Path, *, model: str | None = None,
                argument: str = "fmu") -> FMUVariant:
    """The FMI version and variant of an FMU file (from its modelDescription only).

    Raises
    ------
    ValueError
        As :class:`LoadedFMU` for a missing or wrong file.
    """
    return _variant_of(_read_description(path, model, argument))


class LoadedFMU:
    """One instantiated co-simulation FMU (fmpy ``FMU2Slave``) with names → value references.

    Use as a context manager: the instance is terminated and freed and the
    extracted files are removed on exit, also after an error.

    FMI 2.0 files get an fmpy ``FMU2Slave``, FMI 3.0 files an ``FMU3Slave``
    instantiated with ``eventModeUsed`` for the clocked variant (:attr:`variant`);
    :meth:`set` and :meth:`initialize` take the FMI 2.0 names of
    :func:`~pdo_fmu.fmi.interface.parameter_values` for both (``x0[1]`` … are
    collected into the FMI 3.0 array ``x0``).

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    instance_name : str, optional
        Must not be the name of another live instance (default: model identifier
        and a process-wide counter).
    model : str, optional
        The model the file must hold (modelName and CoSimulation modelIdentifier,
        e.g. ``"ModalBeam"``); checked before anything is extracted.
    argument : str
        The name of the file in error messages (e.g. ``"beam_fmu"``).

    Raises
    ------
    ValueError
        If the file is missing, not an FMU, not a co-simulation FMU, not the
        expected model, or the instance name is taken.
    """

    def __init__(self, path: str | Path, instance_name: str | None = None, *,
                 model: str | None = None, argument: str = "fmu") -> None:
        from fmpy import extract

        self.path = Path(path)
        self._log: list[Message] = []
        self._registered = False
        self._instantiated = False
        self._initialized = False
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.md = _read_description(self.path, model, argument)
        self.variant = _variant_of(self.md)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.instance_name = instance_name or (
            f"{self.md.coSimulation.modelIdentifier}_{next(_INSTANCE_COUNTER)}")
        if self.instance_name in _LIVE:
            raise ValueError(f"instance_name = {self.instance_name!r} is invalid: allowed a "
                             "name no live instance has")
        self._tmp = tempfile.TemporaryDirectory(prefix="pdo_fmu_")
        try:
            unzipped = extract(str(self.path), self._tmp.name)
            if self.variant.fmi_version == "3.0":
                from fmpy.fmi3 import FMU3Slave as Slave
            else:
                from fmpy.fmi2 import FMU2Slave as Slave
            self.fmu = Slave(guid=self.md.guid, unzipDirectory=unzipped,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=self.instance_name)
            _LIVE[self.instance_name] = self._log  # before instantiate: it may log
            self._registered = True
            if self.variant.fmi_version == "3.0":
                name = self.instance_name  # fmi3 log callbacks carry no instance name

                def log3(_env: object, status: int, category: bytes | None,
                         message: bytes | None) -> None:
                    _file(name, status, category, message)

                self.fmu.instantiate(loggingOn=True, eventModeUsed=self.variant.clocked,
                                     logMessage=log3)
            else:
                self.fmu.instantiate(callbacks=_callbacks(), loggingOn=True)
            self._instantiated = True
        except BaseException:
            self.close()
            raise

    def messages(self) -> list[Message]:
        """What this instance logged (kept after :meth:`close`, freed with the object)."""
        return list(self._log)

    def set(self, values: dict[str, float | int]) -> None:
        """Set Real and Integer variables by name (FMI 2.0 names, or FMI 3.0 array names
        with a sequence of values)."""
        if self.variant.fmi_version == "3.0":
            self._set3(values)
            return
        types = {v.name: v.type for v in self.md.modelVariables}
        for name, value in values.items():
            if types[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def _set3(self, values: dict[str, object]) -> None:
        """FMI 3.0: element values ``x0[k]`` collected into their array, one call per variable."""
        by_name = {v.name: v for v in self.md.modelVariables}
        arrays: dict[str, list[object]] = {}
        for name, value in values.items():
            base, _, index = name.partition("[")
            if name in by_name:
                arrays[name] = list(value) if isinstance(value, (list, tuple, np.ndarray)) \
                    else [value]
            elif index.endswith("]") and base in by_name and by_name[base].shape:
                arrays.setdefault(base, []).append(value)
                if int(index[:-1]) != len(arrays[base]):
                    raise ValueError(f"{name} is invalid: allowed the elements of {base} in "
                                     "order, from 1")
            else:
                raise ValueError(f"variable = {name!r} is invalid: allowed a variable of "
                                 f"{self.path.name}")
        for name, vals in arrays.items():
            var = by_name[name]
            if var.type == "Float64":
                self.fmu.setFloat64([var.valueReference], [float(v) for v in vals])
            elif var.type == "Int32":
                self.fmu.setInt32([var.valueReference], [int(v) for v in vals])
            elif var.type == "UInt64":
                self.fmu.setUInt64([var.valueReference], [int(v) for v in vals])
            else:
                raise ValueError(f"variable = {name!r} is invalid: allowed a Float64, Int32 or "
                                 f"UInt64 variable (it is {var.type})")

    def initialize(self, values: dict[str, float | int], start_time: float = 0.0) -> None:
        """Parameters and initialisation mode.

        FMI 2.0: setupExperiment, parameters, enter/exit initialisation mode. FMI 3.0:
        enterInitializationMode(startTime), parameters, exitInitializationMode (the
        clocked variant is then in Event Mode, the plain one in Step Mode).
        """
        if self.variant.fmi_version == "3.0":
            self.fmu.enterInitializationMode(startTime=start_time)
            self.set(values)
            self.fmu.exitInitializationMode()
            self._initialized = True
            return
        self.fmu.setupExperiment(startTime=start_time)
        self.set(values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self._initialized = True

    def close(self) -> None:
        """Terminate (if initialised) and free the instance; remove the extracted files.

        A terminate that fails (the instance may already be in an error state, where
        FMI 2.0 allows only fmi2FreeInstance) does not keep the instance from being
        freed and raises nothing. Afterwards the instance is no longer registered:
        its messages stay in :meth:`messages`, and a copy goes to the bounded
        recent list of :func:`fmu_messages`.
        """
        from fmpy.fmi1 import FMICallException

        try:
            if self._instantiated:
                if self._initialized:
                    try:
                        self.fmu.terminate()
                    except FMICallException:
                        pass  # an instance in error: free it all the same
                self.fmu.freeInstance()
        finally:
            self._instantiated = False
            self._initialized = False
            if self._registered:
                _LIVE.pop(self.instance_name, None)
                _RECENT.extend((self.instance_name, *m) for m in self._log)
                self._registered = False
            if self._tmp is not None:
                self._tmp.cleanup()

    def __enter__(self) -> LoadedFMU:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # an error is in flight: cleanup problems must not replace it
            self.close()
        except Exception:
            pass


def _vrs(*refs: int):
    from fmpy.fmi2 import fmi2ValueReference

    return (fmi2ValueReference * len(refs))(*refs)


# The FMI 2.0 functions the master loop calls.
_LOOP_CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2DoStep")


def fmi_calls(fmu: LoadedFMU) -> tuple[dict[str, Callable[..., int]], object]:
    """The bound FMI 2.0 functions of an instance (fmpy's public ``FMU2Slave`` API) and its
    component pointer, for hot loops with preallocated ctypes arrays.

    ``f["fmi2GetReal"](component, vr, nvr, values)`` calls the FMU's function;
    fmpy checks its status and raises :class:`fmpy.fmi1.FMICallException` above
    fmi2Warning, else returns it (fmpy's list-based ``getReal`` etc. allocate on
    every call, these do not).
    """
    return {name: getattr(fmu.fmu, name) for name in _LOOP_CALLS}, fmu.fmu.component


@dataclass
class CoSimResult:
    """The recorded co-simulation, one row per communication point tⱼ = j·Ts/k.

    Beam outputs (``y``, ``x``, ``xdot``, ``v``, ``u_tip``, ``energy``, …) are
    taken **before** the impulse at tⱼ; ``impulse`` is the value passed to the
    beam at tⱼ and ``b`` the controller's bit output.
    """

    params: PDOParams
    substeps: int
    t: Array
    y: Array
    b: NDArray[np.int8]
    impulse: Array
    x: Array
    xdot: Array
    v: Array
    u_tip: Array
    energy: Array
    energy_injected: Array
    energy_dissipated: Array
    messages: list[tuple[str, int, str, str]] = field(default_factory=list)
    record_every: int = 1

    def samples(self) -> slice:
        """Rows at the sampling instants τₙ (every k/r-th row for r = ``record_every``).

        Raises
        ------
        ValueError
            If the recorded rows do not contain every sampling instant.
        """
        if self.substeps % self.record_every:
            raise ValueError(
                f"record_every = {self.record_every} is invalid for sample rows: allowed a "
                f"divisor of substeps = {self.substeps}")
        return slice(None, None, self.substeps // self.record_every)

    def to_csv(self, path: str | Path) -> Path:
        """Write every recorded row (17 significant digits, round-trips doubles)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        m = self.params.n_modes
        names = (["t", "y", "b", "impulse"] + [f"x[{i + 1}]" for i in range(m)]
                 + [f"xdot[{i + 1}]" for i in range(m)] + [f"v[{i + 1}]" for i in range(m)]
                 + ["u_tip", "energy", "energy_injected", "energy_dissipated"])
        cols = [self.t, self.y, self.b, self.impulse, *self.x.T, *self.xdot.T, *self.v.T,
                self.u_tip, self.energy, self.energy_injected, self.energy_dissipated]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*cols, strict=True):
                w.writerow([repr(float(c)) if not isinstance(c, np.integer) else int(c)
                            for c in row])
        return path


def record_names(n_modes: int) -> list[str]:
    """Names of the recorded beam outputs for M = ``n_modes`` (y, x[i], xdot[i], v[i], …).

    FMI 2.0 names, arrays element by element; y first: the loops read y and the
    record in one call.
    """
    m = n_modes
    return (["y"] + [f"x[{i + 1}]" for i in range(m)] + [f"xdot[{i + 1}]" for i in range(m)]
            + [f"v[{i + 1}]" for i in range(m)]
            + ["u_tip", "energy", "energy_injected", "energy_dissipated"])


#: The beam outputs of :func:`record_names` as FMI 3.0 (array) variables, same order.
RECORD_VARIABLES = ("y", "x", "xdot", "v", "u_tip", "energy", "energy_injected",
                    "energy_dissipated")


class Recording:
    """Preallocated rows of a run: beam outputs, controller bit and impulse per row.

    ``rows`` is one array of ``n_rec`` × len(:func:`record_names`), written row by
    row by the loops of both FMI versions; :meth:`result` makes the
    :class:`CoSimResult`.
    """

    def __init__(self, params: PDOParams, n_samples: int, substeps: int,
                 record_every: int) -> None:
        self.params = params
        self.n = check_int("n_samples", n_samples, 0, 10**9)
        self.k = check_int("substeps", substeps, 1, 10**6)
        self.every = check_int("record_every", record_every, 1, 10**9)
        self.h = params.Ts / self.k
        self.total = self.n * self.k
        n_rec = self.total // self.every + 1
        self.names = record_names(params.n_modes)
        self.rows = np.empty((n_rec, len(self.names)))
        self.b = np.empty(n_rec, dtype=np.int8)
        self.impulse = np.empty(n_rec)

    def result(self, messages: list[tuple[str, int, str, str]]) -> CoSimResult:
        m, rec = self.params.n_modes, self.rows
        col = {name: rec[:, 1 + 3 * m + i].copy()
               for i, name in enumerate(self.names[1 + 3 * m:])}
        return CoSimResult(params=self.params, substeps=self.k,
                           t=np.arange(len(rec)) * self.every * self.h,
                           y=rec[:, 0].copy(), b=self.b, impulse=self.impulse,
                           x=rec[:, 1:1 + m].copy(), xdot=rec[:, 1 + m:1 + 2 * m].copy(),
                           v=rec[:, 1 + 2 * m:1 + 3 * m].copy(), messages=messages,
                           record_every=self.every, **col)


def loop_error(err: Exception, j: int, h: float) -> Exception:
    """fmpy's FMICallException of a loop call, with the communication point added."""
    from fmpy.fmi1 import FMICallException

    return FMICallException(function=f"{err.function} at communication point {j} "  # type: ignore[attr-defined]
                            f"(t = {j * h!r})", status=err.status)  # type: ignore[attr-defined]


def check_pair(beam_fmu: str | Path, controller_fmu: str | Path) -> FMUVariant:
    """The common variant of the two FMU files (:func:`fmu_variant`).

    Raises
    ------
    ValueError
        If a file is wrong (as :class:`LoadedFMU`) or the two differ in FMI version or
        variant (naming both files and what each is).
    """
    vb = fmu_variant(beam_fmu, model="ModalBeam", argument="beam_fmu")
    vc = fmu_variant(controller_fmu, model="PulseController", argument="controller_fmu")
    if vb != vc:
        raise ValueError(
            f"beam_fmu = {str(beam_fmu)!r} ({vb}) and controller_fmu = "
            f"{str(controller_fmu)!r} ({vc}) are invalid together: allowed two FMUs of the "
            "same FMI version and variant (one pdo-fmu build)")
    return vb


def cosimulate(
    params: PDOParams,
    n_samples: int,
    beam_fmu: str | Path,
    controller_fmu: str | Path,
    *,
    substeps: int = 1,
    record_every: int = 1,
) -> CoSimResult:
    """Run the closed loop over ``n_samples`` sampling periods with fmpy.

    The FMI version (2.0, or 3.0 plain or clocked) is read from both files; FMI 3.0
    FMUs run in the loop of :func:`pdo_fmu.fmi.master3.cosimulate3`.

    Parameters
    ----------
    params : PDOParams
        The loop; its ``n_modes`` must equal the beam FMU's ``n_modes``.
    n_samples : int
        Number of sampling periods N (N·k communication steps).
    beam_fmu, controller_fmu : path
        The FMUs built by ``pdo-fmu build``.
    substeps : int
        k ≥ 1: communication step h = Ts/k, to record the motion between pulses.
    record_every : int
        Keep every r-th communication point (1 = all; for long runs).

    Raises
    ------
    ValueError
        For bad arguments, an FMU/parameter mismatch or FMUs of different FMI versions
        or variants.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    """
    from fmpy.fmi1 import FMICallException

    rec = Recording(params, n_samples, substeps, record_every)
    if check_pair(beam_fmu, controller_fmu).fmi_version == "3.0":
        from .master3 import cosimulate3

        return cosimulate3(rec, beam_fmu, controller_fmu)
    every, h, total, m = rec.every, rec.h, rec.total, params.n_modes
    rec_imp, rec_b, rec_all, names = rec.impulse, rec.b, rec.rows, rec.names
    n_names = len(names)
    with LoadedFMU(beam_fmu, model="ModalBeam", argument="beam_fmu") as beam, \
            LoadedFMU(controller_fmu, model="PulseController", argument="controller_fmu") as ctrl:
        # from the modelDescription: FMI 2.0 allows no fmi2GetInteger before initialisation
        n_fmu = sum(1 for v in beam.md.modelVariables if v.name.startswith("x0["))
        if n_fmu != m:
            raise ValueError(
                f"n_modes = {m} is invalid for {beam.path.name}: allowed {n_fmu} (the beam FMU "
                f"was built with --modes {n_fmu})")
        beam.initialize(beam_parameters(params))
        ctrl.initialize(controller_parameters(params))
        bvr, cvr = beam.vr, ctrl.vr
        # fmpy's bound FMI functions on preallocated ctypes arrays (its list-based getters
        # allocate on every call); fmpy checks every status and raises FMICallException.
        (bf, bc), (cf, cc) = fmi_calls(beam), fmi_calls(ctrl)
        bgr, bsr, bds = bf["fmi2GetReal"], bf["fmi2SetReal"], bf["fmi2DoStep"]
        cgr, csr, cgi, cds = (cf["fmi2GetReal"], cf["fmi2SetReal"], cf["fmi2GetInteger"],
                              cf["fmi2DoStep"])
        vr_y, vr_imp = _vrs(bvr["y"]), _vrs(bvr["impulse"])
        vr_cy, vr_cimp, vr_b = _vrs(cvr["y"]), _vrs(cvr["impulse"]), _vrs(cvr["b"])
        vr_rec = _vrs(*(bvr[n] for n in names))  # y first: one call reads y and the record
        vals = (c_double * n_names)()
        vals_np = np.ctypeslib.as_array(vals)
        y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int * 1)()
        row = 0
        j = 0
        try:
            for j in range(total + 1):
                if j % every == 0:
                    bgr(bc, vr_rec, n_names, vals)
                    csr(cc, vr_cy, 1, vals)  # vals[0] is y
                    cgi(cc, vr_b, 1, bit)
                    cgr(cc, vr_cimp, 1, imp)
                    bsr(bc, vr_imp, 1, imp)
                    rec_all[row] = vals_np
                    rec_b[row] = bit[0]
                    rec_imp[row] = imp[0]
                    row += 1
                else:
                    bgr(bc, vr_y, 1, y)
                    csr(cc, vr_cy, 1, y)
                    cgi(cc, vr_b, 1, bit)
                    cgr(cc, vr_cimp, 1, imp)
                    bsr(bc, vr_imp, 1, imp)
                if j < total:
                    t = j * h
                    bds(bc, t, h, 1)
                    cds(cc, t, h, 1)
        except FMICallException as err:  # say where in the loop it failed
            raise loop_error(err, j, h) from err
        messages = [(inst.instance_name, *msg) for inst in (beam, ctrl) for msg in inst.messages()]
    return rec.result(messages)
