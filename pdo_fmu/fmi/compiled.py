"""The compiled co-simulation master: the loops of the fmpy master from C (docs/design.md §5).

:func:`pdo_fmu.fmi.master.cosimulate` runs it for ``master="compiled"`` (the default where
it is available, :data:`DEFAULT_MASTER`). Python does what the fmpy master does before the
loop — reads and checks both modelDescriptions, extracts the files
(:class:`CompiledFMU`, as :class:`~pdo_fmu.fmi.instance.LoadedFMU`), checks M, plans the
parameter calls by the variables' types (Real/Float64, Integer/Int32, UInt64, Boolean)
and reads the value references of the loop — and the extension ``pdo_fmu.fmi._master``
(``_master.c``) loads the binaries, instantiates them with the standard callbacks and a
logger per instance, sets the parameters and runs the loop of docs/design.md §3 (FMI 2.0)
or §6 (FMI 3.0 plain, clocked) into the :class:`~pdo_fmu.fmi.recording.Recording`, with
no Python call per step.

Errors are those of the fmpy master: a call returning more than a warning raises fmpy's
``FMICallException`` with the same function name (and, in the loop, the communication
point, :func:`~pdo_fmu.fmi.instance.loop_error`); a binary that cannot be loaded or
instantiated raises :class:`FMULoadError` with fmpy's text; the instances' logs go where
:class:`~pdo_fmu.fmi.instance.LoadedFMU` files them (the result's ``messages``, then
:func:`~pdo_fmu.fmi.instance.fmu_messages`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
from collections.abc import Iterator
from ctypes import c_bool, c_double, c_int, c_int32, c_uint, c_uint64
from pathlib import Path

import numpy as np

from .instance import (
    Closing,
    FMUVariant,
    check_n_modes,
    file_closed,
    loop_error,
    new_instance_name,
    read_description,
    variant_of,
)
from .loop3 import MAX_EVENT_ITERATIONS, check_interval, clock_vr
from .recording import RECORDED, CoSimResult, Recording

__all__ = ["CompiledFMU", "FMULoadError", "MASTERS", "DEFAULT_MASTER", "MASTER_INFO",
           "available", "run", "parameter_calls", "reuse_extractions", "reusing",
           "described_variant"]

#: The masters of :func:`pdo_fmu.fmi.master.cosimulate`.
MASTERS = ("compiled", "fmpy")


class FMULoadError(Exception):
    """An FMU binary that the compiled master cannot load or instantiate (fmpy's texts)."""


def _load() -> tuple[object | None, str]:
    try:
        from . import _master as ext
    except ImportError as exc:
        return None, (f"the compiled master pdo_fmu.fmi._master is not built ({exc}); "
                      "the fmpy master runs")
    if ext.self_test() != 0:  # type: ignore[attr-defined]
        return None, "the compiled master failed its self-test; the fmpy master runs"
    return ext, f"compiled master {ext.__file__}"


_EXT, MASTER_INFO = _load()
#: The master of :func:`~pdo_fmu.fmi.master.cosimulate` by default: "compiled" where the
#: extension is built and passes its check at import, else "fmpy"; :data:`MASTER_INFO` why.
DEFAULT_MASTER = "compiled" if _EXT is not None else "fmpy"


def available() -> bool:
    """Whether the compiled master can run here (:data:`MASTER_INFO` says why not)."""
    return _EXT is not None


# ------------------------------------------------------------------ parameters
_TYPES2 = {"Real": ("r", c_double, float), "Integer": ("i", c_int, int),
           "Boolean": ("b", c_int, bool)}
_TYPES3 = {"Float64": ("r", c_double, float), "Int32": ("i", c_int32, int),
           "UInt64": ("u", c_uint64, int), "Boolean": ("b", c_bool, bool)}


def _pack(ctype: type, values: list[object]) -> bytes:
    return bytes((ctype * len(values))(*values))  # type: ignore[operator]


def parameter_calls(md: object, fmu_name: str, values: dict[str, float | int]
                    ) -> list[tuple[str, bytes, bytes]]:
    """The setter calls (kind, value references, values as the standard's array type) that
    set ``values`` (FMI 2.0 names, as :meth:`LoadedFMU.set`), in the order of
    :meth:`~pdo_fmu.fmi.instance.LoadedFMU.set`: one call per variable; FMI 3.0 element
    values ``x0[k]`` collected into their array variable. By the variable's type from the
    modelDescription ``md``: kind ``r`` (Real / Float64), ``i`` (Integer / Int32), ``u``
    (UInt64, FMI 3.0), ``b`` (Boolean).

    Raises
    ------
    ValueError
        For a variable the FMU does not have, of another type, or array elements out of
        order.
    """
    by_name = {v.name: v for v in md.modelVariables}  # type: ignore[attr-defined]
    fmi3 = md.fmiVersion == "3.0"  # type: ignore[attr-defined]
    types = _TYPES3 if fmi3 else _TYPES2
    groups: dict[str, list[object]] = {}
    for name, value in values.items():
        base, _, index = name.partition("[")
        if name in by_name:
            groups[name] = (list(value) if isinstance(value, (list, tuple, np.ndarray))
                            else [value])
        elif fmi3 and index.endswith("]") and base in by_name and by_name[base].shape:
            groups.setdefault(base, []).append(value)
            if int(index[:-1]) != len(groups[base]):
                raise ValueError(f"{name} is invalid: allowed the elements of {base} in "
                                 "order, from 1")
        else:
            raise ValueError(f"variable = {name!r} is invalid: allowed a variable of "
                             f"{fmu_name}")
    calls = []
    for name, vals in groups.items():
        var = by_name[name]
        if var.type not in types:
            raise ValueError(f"variable = {name!r} is invalid: allowed a "
                             f"{', '.join(types)} variable (it is {var.type})")
        kind, ctype, convert = types[var.type]
        calls.append((kind, _pack(c_uint, [var.valueReference]),
                      _pack(ctype, [convert(v) for v in vals])))
    return calls


# ------------------------------------------------------------------ extraction
_REUSE = threading.local()  # .files: key -> (modelDescription, extracted folder or None)


@contextlib.contextmanager
def reuse_extractions() -> Iterator[None]:
    """Within the block (on this thread), the compiled master reads each FMU file's
    modelDescription and extracts it once, not once per run (a file is known by its
    path, size and modification time); the folders are removed at the end. For many runs
    of the same FMUs (the study's FMU engine); nested blocks share the outer one's.
    """
    if getattr(_REUSE, "files", None) is not None:
        yield
        return
    _REUSE.files = {}
    try:
        yield
    finally:
        files, _REUSE.files = _REUSE.files, None
        for _md, tmp in files.values():
            if tmp is not None:
                tmp.cleanup()


def reusing() -> bool:
    """Whether this thread is in a :func:`reuse_extractions` block."""
    return getattr(_REUSE, "files", None) is not None


def _key(path: Path, model: str | None, argument: str) -> tuple[object, ...] | None:
    try:
        st = path.stat()
    except OSError:
        return None  # read_description refuses it
    return (str(path.resolve()), st.st_size, st.st_mtime_ns, model, argument)


def _described(path: Path, model: str | None, argument: str) -> object:
    """The modelDescription, from the reuse block's files when there is one."""
    files = getattr(_REUSE, "files", None)
    key = _key(path, model, argument) if files is not None else None
    if key is None:
        return read_description(path, model, argument)
    if key not in files:
        files[key] = (read_description(path, model, argument), None)
    return files[key][0]


def described_variant(path: str | Path, *, model: str | None = None,
                      argument: str = "fmu") -> FMUVariant:
    """:func:`~pdo_fmu.fmi.instance.fmu_variant`, from the reuse block's files when there
    is one (:func:`reuse_extractions`)."""
    return variant_of(_described(Path(path), model, argument))


def _extracted(path: Path, md: object, model: str, argument: str
               ) -> tuple[str, tempfile.TemporaryDirectory[str] | None]:
    """The extracted folder and, outside a reuse block, the temporary folder to remove."""
    from fmpy import extract

    files = getattr(_REUSE, "files", None)
    key = _key(path, model, argument) if files is not None else None
    if key is not None and key in files and files[key][1] is not None:
        return files[key][1].name, None
    tmp = tempfile.TemporaryDirectory(prefix="pdo_fmu_")
    try:
        extract(str(path), tmp.name)
    except BaseException:
        tmp.cleanup()
        raise
    if key is None:
        return tmp.name, tmp
    files[key] = (md, tmp)
    return tmp.name, None


# ------------------------------------------------------------------ instances
class CompiledFMU(Closing):
    """One co-simulation FMU of the compiled master: its modelDescription (read and checked as
    :class:`~pdo_fmu.fmi.instance.LoadedFMU` reads it), the extracted files and one
    instance of ``pdo_fmu.fmi._master``. A context manager: on exit the instance is
    terminated (if initialised) and freed, its log filed
    (:func:`~pdo_fmu.fmi.instance.file_closed`) and the files removed.

    Raises
    ------
    ValueError
        As :class:`~pdo_fmu.fmi.instance.LoadedFMU` for a wrong file.
    FMULoadError
        If the binary is missing, cannot be loaded or does not instantiate.
    """

    def __init__(self, path: str | Path, *, model: str, argument: str) -> None:
        from fmpy import platform, platform_tuple, sharedLibraryExtension

        if _EXT is None:
            raise RuntimeError(f"the compiled master is not available: {MASTER_INFO}")
        self.path = Path(path)
        self._inst: object | None = None
        self._log: list[tuple[int, str, str]] = []
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.md = _described(self.path, model, argument)
        self.variant: FMUVariant = variant_of(self.md)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        ident = self.md.coSimulation.modelIdentifier
        self.instance_name = new_instance_name(ident)
        unzipped, self._tmp = _extracted(self.path, self.md, model, argument)
        try:
            fmi3 = self.variant.fmi_version == "3.0"
            library = os.path.abspath(os.path.join(
                unzipped, "binaries", platform_tuple if fmi3 else platform,
                ident + sharedLibraryExtension))  # where fmpy looks
            if not os.path.isfile(library):
                raise FMULoadError(f"Cannot find shared library {library}.")
            resources = (os.path.join(unzipped, "resources") + os.path.sep if fmi3
                         else Path(unzipped, "resources").as_uri())
            try:
                self._inst = _EXT.Instance(library, 3 if fmi3 else 2, ident,  # type: ignore[attr-defined]
                                           self.instance_name, self.md.guid, resources,
                                           self.variant.clocked)
                self._inst.instantiate()  # type: ignore[attr-defined]
            except _EXT.LoadError as err:  # type: ignore[attr-defined]
                raise FMULoadError(str(err)) from None
        except BaseException:
            self.close()
            raise

    @property
    def instance(self) -> object:
        """The ``pdo_fmu.fmi._master.Instance``."""
        return self._inst

    def messages(self) -> list[tuple[int, str, str]]:
        """What this instance logged (status, category, message), kept after :meth:`close`."""
        if self._inst is None:
            return list(self._log)
        return [(int(st), cat.decode("utf-8", "replace"), msg.decode("utf-8", "replace"))
                for st, cat, msg in self._inst.messages()]  # type: ignore[attr-defined]

    def initialize(self, values: dict[str, float | int], start_time: float = 0.0) -> None:
        """Parameters and initialisation mode, as :meth:`LoadedFMU.initialize`."""
        calls = parameter_calls(self.md, self.path.name, values)
        inst = self._inst
        with _fmpy_errors():
            inst.enter_initialization(start_time)  # type: ignore[attr-defined]
            for kind, vrs, vals in calls:
                inst.set(kind, vrs, vals)  # type: ignore[attr-defined]
            inst.exit_initialization()  # type: ignore[attr-defined]

    def close(self) -> None:
        """Terminate (if initialised) and free the instance, file its log, remove the files."""
        try:
            if self._inst is not None:
                self._inst.close()  # type: ignore[attr-defined]
                self._log = self.messages()
                self._inst = None
                file_closed(self.instance_name, self._log)
        finally:
            if self._tmp is not None:
                self._tmp.cleanup()
                self._tmp = None


class _fmpy_errors:
    """``CallError(function, status, point)`` of the extension as fmpy's FMICallException
    (point ≥ 0: in the loop, :func:`~pdo_fmu.fmi.instance.loop_error` adds it)."""

    def __init__(self, h: float = 0.0) -> None:
        self.h = h

    def __enter__(self) -> None:
        return None

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> bool:
        if exc is None or not isinstance(exc, _EXT.CallError):  # type: ignore[attr-defined]
            return False
        from fmpy.fmi1 import FMICallException

        function, status, point = exc.args
        err = FMICallException(function=function, status=status)
        if point >= 0:
            raise loop_error(err, point, self.h) from None
        raise err from None


# ------------------------------------------------------------------ the run
def run(rec: Recording, variant: FMUVariant, beam_fmu: str | Path, controller_fmu: str | Path,
        beam_values: dict[str, float | int], controller_values: dict[str, float | int]
        ) -> CoSimResult:
    """The closed loop of the two files with the compiled master, recorded into ``rec``.

    As :func:`pdo_fmu.fmi.master.cosimulate` after its checks of the arguments and the pair
    (``variant``, :func:`~pdo_fmu.fmi.master.check_pair`): the instances, M, the
    parameters ``beam_values`` and ``controller_values`` (FMI 2.0 names), the loop of the
    variant (docs/design.md §3, §6).

    Raises
    ------
    ValueError
        An FMU/parameter mismatch, a clock period other than Ts.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    FMULoadError
        When a binary cannot be loaded or instantiated.
    """
    p = rec.params
    with CompiledFMU(beam_fmu, model="ModalBeam", argument="beam_fmu") as beam, \
            CompiledFMU(controller_fmu, model="PulseController",
                        argument="controller_fmu") as ctrl:
        check_n_modes(beam, p.n_modes)  # type: ignore[arg-type]
        beam.initialize(beam_values)
        ctrl.initialize(controller_values)
        bvr, cvr = beam.vr, ctrl.vr
        sample = kick = 0
        if variant.fmi_version == "2.0":
            kind, refs = 0, [bvr[n] for n in rec.names]
        else:
            refs = [bvr[n] for n in RECORDED]  # one fmi3GetFloat64 reads the whole record
            kind = 2 if variant.clocked else 1
            if variant.clocked:
                sample, kick = clock_vr(ctrl), clock_vr(beam)  # type: ignore[arg-type]
                with _fmpy_errors():
                    interval, qualifier = ctrl.instance.interval(sample)  # type: ignore[attr-defined]
                check_interval(ctrl.path.name, p.Ts, interval, qualifier)
        assert rec.outputs is not None
        with _fmpy_errors(rec.h):
            _EXT.run(kind, beam.instance, ctrl.instance,  # type: ignore[attr-defined]
                     bytes((c_uint * len(refs))(*refs)),
                     (bvr["y"], bvr["impulse"], cvr["y"], cvr["impulse"], cvr["b"], sample,
                      kick), rec.n, rec.k, rec.every, rec.h, MAX_EVENT_ITERATIONS,
                     tuple(rec.outputs[name] for name in RECORDED), rec.b, rec.impulse)
        messages = [(inst.instance_name, *msg) for inst in (beam, ctrl)
                    for msg in inst.messages()]
    return rec.result(messages)
