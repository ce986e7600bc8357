"""One loaded FMU (fmpy), its variant and the routing of its log messages.

:class:`LoadedFMU` is one instantiated co-simulation FMU of either FMI version (fmpy's
``FMU2Slave`` or ``FMU3Slave``) with names → value references; :func:`fmu_variant` reads
the FMI version and variant of a file from its modelDescription only;
:func:`check_n_modes` is the check that the beam FMU was built for the loop's M. The
loops (:mod:`pdo_fmu.fmi.loop2`, :mod:`pdo_fmu.fmi.loop3`) share :func:`vr_array` and
:func:`loop_error`.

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

import itertools
import tempfile
from collections import deque
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import numpy as np

__all__ = ["Closing", "LoadedFMU", "FMUVariant", "fmu_variant", "fmu_messages", "clear_messages",
           "live_instances", "RECENT_MESSAGES", "check_n_modes", "vr_array", "loop_error",
           "read_description", "variant_of", "new_instance_name", "file_closed"]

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


def new_instance_name(model: str) -> str:
    """The default name of a new instance of ``model``: the model identifier and the
    process-wide counter (the compiled master names its instances as :class:`LoadedFMU`)."""
    return f"{model}_{next(_INSTANCE_COUNTER)}"


def file_closed(name: str, messages: list[Message]) -> None:
    """File the log of a freed instance that was not a :class:`LoadedFMU` (the compiled
    master's) in the bounded recent list, as :meth:`LoadedFMU.close` does."""
    _RECENT.extend((name, *m) for m in messages)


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


read_description = _read_description  # the compiled master reads the files as LoadedFMU
variant_of = _variant_of


def fmu_variant(path: str | Path, *, model: str | None = None,
                argument: str = "fmu") -> FMUVariant:
    """The FMI version and variant of an FMU file (from its modelDescription only).

    Raises
    ------
    ValueError
        As :class:`LoadedFMU` for a missing or wrong file.
    """
    return _variant_of(_read_description(path, model, argument))


class Closing:
    """A context manager that calls ``close()`` on leaving; while an error is in flight,
    a cleanup problem does not replace it (LoadedFMU, and the compiled master's FMUs)."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # an error is in flight: cleanup problems must not replace it
            self.close()
        except Exception:
            pass


class LoadedFMU(Closing):
    """One instantiated co-simulation FMU (FMI 2.0 or 3.0) with names → value references.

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
        self.instance_name = instance_name or new_instance_name(
            self.md.coSimulation.modelIdentifier)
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



def check_n_modes(beam: LoadedFMU, n_modes: int) -> None:
    """Refuse a loop of ``n_modes`` modes with a beam FMU built for another M.

    M of the FMU is read from its modelDescription (FMI 2.0 allows no fmi2GetInteger
    before initialisation): the number of ``x0[i]`` (FMI 2.0), the start of the structural
    parameter ``n_modes`` (FMI 3.0).

    Raises
    ------
    ValueError
        Naming ``n_modes``, the file and the M it was built with.
    """
    if beam.variant.fmi_version == "3.0":
        var = next((v for v in beam.md.modelVariables if v.name == "n_modes"), None)
        if var is None or var.start is None:
            raise ValueError(f"{beam.path.name} is invalid: allowed a ModalBeam FMU with the "
                             "structural parameter n_modes")
        n_fmu = int(var.start)
    else:
        n_fmu = sum(1 for v in beam.md.modelVariables if v.name.startswith("x0["))
    if n_fmu != n_modes:
        raise ValueError(
            f"n_modes = {n_modes} is invalid for {beam.path.name}: allowed {n_fmu} (the beam FMU "
            f"was built with --modes {n_fmu})")


def vr_array(*refs: int):
    """A ctypes array of the value references ``refs`` (FMI 2.0 and 3.0: unsigned int),
    preallocated for the hot loops."""
    from fmpy.fmi2 import fmi2ValueReference

    return (fmi2ValueReference * len(refs))(*refs)


def loop_error(err: Exception, j: int, h: float) -> Exception:
    """fmpy's FMICallException of a loop call, with the communication point added."""
    from fmpy.fmi1 import FMICallException

    return FMICallException(function=f"{err.function} at communication point {j} "  # type: ignore[attr-defined]
                            f"(t = {j * h!r})", status=err.status)  # type: ignore[attr-defined]
