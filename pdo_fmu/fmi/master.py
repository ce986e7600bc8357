"""The co-simulation master on fmpy: ModalBeam + PulseController in a closed loop.

Each communication point tⱼ (DESIGN.md §3): read beam ``y``; set controller
``y``; read controller ``b`` and ``impulse``; set beam ``impulse``; record;
doStep both by h = Ts/k. The last point is recorded without a step.

Logging: fmpy routes FMU log messages through one C proxy per process, so this
module keeps a single callback structure alive for the whole process and files
the messages by instance name (:func:`fmu_messages`).

Process exit: a process that loaded a pythonfmu 0.7 FMU can abort at exit
(DESIGN.md §2). Callers that must report an exit status (the CLI, tests)
end such a process with ``os._exit`` after flushing, or run the master in a
child process.
"""

from __future__ import annotations

import csv
import itertools
import tempfile
from collections import defaultdict
from ctypes import byref, c_double, c_int
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.validation import check_int
from ..physics.params import PDOParams
from .interface import beam_parameters, controller_parameters

__all__ = ["CoSimResult", "LoadedFMU", "cosimulate", "fmu_messages", "clear_messages",
           "beam_parameters", "controller_parameters"]

Array = NDArray[np.float64]

_MESSAGES: dict[str, list[tuple[int, str, str]]] = defaultdict(list)
_CALLBACKS = None
_INSTANCE_COUNTER = itertools.count(1)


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

        def log(_env, instance, status, category, message):  # noqa: ANN001
            name = instance.decode("utf-8", "replace") if instance else "?"
            _MESSAGES[name].append((int(status), (category or b"").decode("utf-8", "replace"),
                                    (message or b"").decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        _CALLBACKS = cb
    return _CALLBACKS


def fmu_messages(instance: str | None = None) -> list[tuple[int, str, str]]:
    """Logged (status, category, message) of one instance, or of all instances."""
    if instance is not None:
        return list(_MESSAGES.get(instance, []))
    return [m for msgs in _MESSAGES.values() for m in msgs]


def clear_messages() -> None:
    """Forget the messages logged so far."""
    _MESSAGES.clear()


class LoadedFMU:
    """One instantiated co-simulation FMU (fmpy ``FMU2Slave``) with names → value references.

    Use as a context manager: the instance is terminated and freed and the
    extracted files are removed on exit, also after an error.
    """

    def __init__(self, path: str | Path, instance_name: str | None = None) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.path = Path(path)
        if not self.path.is_file():
            raise ValueError(f"fmu = {str(path)!r} is invalid: allowed an existing .fmu file")
        self._tmp = tempfile.TemporaryDirectory(prefix="pdo_fmu_")
        self._instantiated = False
        self._initialized = False
        try:
            self.md = read_model_description(str(self.path))
            self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
            self.instance_name = instance_name or (
                f"{self.md.coSimulation.modelIdentifier}_{next(_INSTANCE_COUNTER)}")
            unzipped = extract(str(self.path), self._tmp.name)
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped,
                                 modelIdentifier=self.md.coSimulation.modelIdentifier,
                                 instanceName=self.instance_name)
            self.fmu.instantiate(callbacks=_callbacks(), loggingOn=True)
            self._instantiated = True
        except BaseException:
            self.close()
            raise

    def messages(self) -> list[tuple[int, str, str]]:
        """What this instance logged."""
        return fmu_messages(self.instance_name)

    def set(self, values: dict[str, float | int]) -> None:
        """Set Real and Integer variables by name."""
        types = {v.name: v.type for v in self.md.modelVariables}
        for name, value in values.items():
            if types[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def initialize(self, values: dict[str, float | int], start_time: float = 0.0) -> None:
        """setupExperiment, parameters, enter/exit initialisation mode."""
        self.fmu.setupExperiment(startTime=start_time)
        self.set(values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self._initialized = True

    def close(self) -> None:
        """Terminate (if initialised) and free the instance; remove the extracted files.

        A terminate that fails (the instance may already be in an error state, where
        FMI 2.0 allows only fmi2FreeInstance) does not keep the instance from being
        freed and raises nothing.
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
            self._tmp.cleanup()

    def __enter__(self) -> LoadedFMU:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # an error is in flight: cleanup problems must not replace it
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _vrs(*refs: int):
    from fmpy.fmi2 import fmi2ValueReference

    return (fmi2ValueReference * len(refs))(*refs)


def raw_functions(fmu: LoadedFMU) -> tuple[dict[str, object], object]:
    """fmpy's raw ctypes FMI functions of an instance, and its component pointer.

    For hot loops: fmpy's list-based getters allocate on every call; the raw
    functions take preallocated ctypes arrays. Callers check the returned status.
    """
    return fmu.fmu._functions, fmu.fmu.component  # noqa: SLF001 - fmpy's ctypes table


def _failed(where: str, *statuses: int):
    from fmpy.fmi1 import FMICallException

    return FMICallException(function=where, status=max(statuses))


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
        For bad arguments or an FMU/parameter mismatch.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    """
    n = check_int("n_samples", n_samples, 0, 10**9)
    k = check_int("substeps", substeps, 1, 10**6)
    every = check_int("record_every", record_every, 1, 10**9)
    h = params.Ts / k
    total = n * k
    n_rec = total // every + 1
    m = params.n_modes
    rec_y, rec_imp = np.empty(n_rec), np.empty(n_rec)
    rec_b = np.empty(n_rec, dtype=np.int8)
    with LoadedFMU(beam_fmu) as beam, LoadedFMU(controller_fmu) as ctrl:
        n_fmu = beam.fmu.getInteger([beam.vr["n_modes"]])[0]
        if n_fmu != m:
            raise ValueError(
                f"n_modes = {m} is invalid for {beam.path.name}: allowed {n_fmu} (the beam FMU "
                f"was built with --modes {n_fmu})")
        beam.initialize(beam_parameters(params))
        ctrl.initialize(controller_parameters(params))
        bvr, cvr = beam.vr, ctrl.vr
        names = ([f"x[{i + 1}]" for i in range(m)] + [f"xdot[{i + 1}]" for i in range(m)]
                 + [f"v[{i + 1}]" for i in range(m)]
                 + ["u_tip", "energy", "energy_injected", "energy_dissipated"])
        # The loop calls the FMI functions directly with preallocated ctypes arrays
        # (fmpy's list-based getters allocate on every call), checking every status.
        (bfun, bc), (cfun, cc) = raw_functions(beam), raw_functions(ctrl)
        bgr, bsr, bds = bfun["fmi2GetReal"], bfun["fmi2SetReal"], bfun["fmi2DoStep"]
        cgr, csr, cgi, cds = (cfun["fmi2GetReal"], cfun["fmi2SetReal"], cfun["fmi2GetInteger"],
                              cfun["fmi2DoStep"])
        vr_y, vr_imp = _vrs(bvr["y"]), _vrs(bvr["impulse"])
        vr_cy, vr_cimp, vr_b = _vrs(cvr["y"]), _vrs(cvr["impulse"]), _vrs(cvr["b"])
        vr_rec = _vrs(*(bvr[n] for n in names))
        n_names = len(names)
        y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int * 1)()
        vals = (c_double * n_names)()
        vals_np = np.ctypeslib.as_array(vals)
        rec_all = np.empty((n_rec, n_names))
        row = 0
        for j in range(total + 1):
            s1 = bgr(bc, vr_y, 1, y)
            s2 = csr(cc, vr_cy, 1, y)
            s3 = cgi(cc, vr_b, 1, bit)
            s4 = cgr(cc, vr_cimp, 1, imp)
            s5 = bsr(bc, vr_imp, 1, imp)
            if s1 | s2 | s3 | s4 | s5 > 1:  # a status above fmi2Warning
                raise _failed(f"the exchange at communication point {j}", s1, s2, s3, s4, s5)
            if j % every == 0:
                if bgr(bc, vr_rec, n_names, vals) > 1:
                    raise _failed(f"fmi2GetReal (record, point {j})", 3)
                rec_y[row] = y[0]
                rec_b[row] = bit[0]
                rec_imp[row] = imp[0]
                rec_all[row] = vals_np
                row += 1
            if j < total:
                t = j * h
                s1 = bds(bc, t, h, 1)
                s2 = cds(cc, t, h, 1)
                if s1 | s2 > 1:
                    raise _failed(f"fmi2DoStep at t = {t!r}", s1, s2)
        messages = [(inst.instance_name, *msg) for inst in (beam, ctrl) for msg in inst.messages()]
    col = {name: rec_all[:, 3 * m + i].copy() for i, name in enumerate(names[3 * m:])}
    return CoSimResult(params=params, substeps=k, t=np.arange(n_rec) * every * h, y=rec_y,
                       b=rec_b, impulse=rec_imp, x=rec_all[:, :m].copy(),
                       xdot=rec_all[:, m:2 * m].copy(), v=rec_all[:, 2 * m:3 * m].copy(),
                       messages=messages, record_every=every, **col)
