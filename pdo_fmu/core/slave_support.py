"""Book-keeping of the pythonfmu slaves (fmu_src/slave.py): parameters, errors, XML.

Bundled into the FMUs with the physics core; it does not import pythonfmu
(the slaves pass their own logging callback in).

The error policy these helpers implement (log, then ``ValueError``, which our
binary turns into fmi2Error; doStep → fmi2Discard) is described once, in
``fmu_src/slave.py`` and docs/design.md §2.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from .limits import INPUT_LIMITS, STEP_MAX, Limit

__all__ = ["ParameterStore", "finish_model_description", "add_model_structure", "add_units",
           "CAPABILITIES", "FMI2_LIFECYCLES", "state_checksum", "encode_state", "decode_state",
           "check_lifecycle"]


class ParameterStore:
    """Parameter values of one slave instance.

    Parameters
    ----------
    defaults : dict
        Name → value (a list for array parameters, 0-based inside, 1-based in
        the FMI names ``x0[1]`` …).
    build : callable
        Makes the physics model from the values; raises ``ValueError`` naming
        the parameter, value and allowed range for a bad one.
    report : callable
        Logs an error message through the importer's callback.
    """

    def __init__(self, defaults: dict[str, Any], build: Callable[[dict[str, Any]], Any],
                 report: Callable[[str], None]) -> None:
        self.values = copy.deepcopy(defaults)
        self.build = build
        self.report = report
        self.initialized = False
        self.failure: str | None = None
        #: a parameter was set before initialisation since the model was last built: the
        #: values read then follow the parameters (docs/design.md §6)
        self.stale = False
        self._typed: dict[type, frozenset[int]] = {}

    def _fail(self, message: str) -> ValueError:
        """Log ``message``; the instance refuses further steps (after the fmi2Error)."""
        self.report(message)
        if self.failure is None:
            self.failure = message
        return ValueError(message)

    def check_types(self, variables: dict[int, Any], vrs: list[int], values: list[Any],
                    kind: type, function: str) -> None:
        """Refuse value references that are unknown or of another type than ``function`` sets."""
        ok = self._typed.get(kind)
        if ok is None:
            ok = self._typed[kind] = frozenset(
                vr for vr, var in variables.items() if isinstance(var, kind))
        if ok.issuperset(vrs):
            return
        for vr, value in zip(vrs, values):  # noqa: B905 - the C layer passes equal lengths
            var = variables.get(vr)
            if var is None:
                raise self._fail(f"value reference {vr} (value {value!r}) is invalid: allowed "
                                 f"0 … {len(variables) - 1}")
            if not isinstance(var, kind):
                other = "fmi2SetInteger" if function == "fmi2SetReal" else "fmi2SetReal"
                raise self._fail(
                    f"{var.name} = {value!r} set with {function} is refused: {var.name} "
                    f"(value reference {vr}) is of type {type(var).__name__}, allowed only "
                    f"with {other}")

    def getter(self, name: str, index: int | None = None) -> Callable[[], Any]:
        if index is None:
            return lambda: self.values[name]
        return lambda: self.values[name][index]

    def setter(self, name: str, index: int | None = None) -> Callable[[Any], None]:
        label = name if index is None else f"{name}[{index + 1}]"

        def set_value(value: Any) -> None:
            if self.initialized:
                current = self.values[name] if index is None else self.values[name][index]
                raise self._fail(
                    f"{label} = {value!r} is refused: {label} is a fixed parameter, allowed "
                    f"to change only before initialisation (it stays {current!r})"
                )
            if index is None:
                self.values[name] = value
            else:
                self.values[name][index] = value
            self.stale = True

        return set_value

    def check_input(self, name: str, value: Any, limit: Limit | None = None) -> float:
        """A finite real input value, inside ``limit`` where the input has one."""
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not number or not math.isfinite(value):
            raise self._fail(f"{name} = {value!r} is invalid: allowed a finite real number")
        if limit is not None and not (limit.lo <= value <= limit.hi):  # type: ignore[operator]
            raise self._fail(f"{name} = {value!r} is invalid: allowed "
                             f"{limit.describe(name)} (a finite real number)")
        return float(value)

    def freeze(self) -> Any:
        """Check every parameter (at fmi2ExitInitializationMode) and build the model."""
        try:
            model = self.build(self.values)
        except ValueError as err:
            raise self._fail(f"initialisation refused: {err}") from None
        self.initialized = True
        self.stale = False
        return model

    def follow(self, function: str) -> Any:
        """The model built from the parameters as set, before initialisation (a read).

        Raises ``ValueError`` (logged, naming the parameter) for a value outside its
        limit: the values read before initialisation follow the parameters set
        (docs/design.md §6).
        """
        try:
            model = self.build(self.values)
        except ValueError as err:
            raise self._fail(f"{function} is refused: the values read before initialisation "
                             f"follow the parameters set, and {err}") from None
        self.stale = False
        return model

    def step_problem(self, h: float) -> str | None:
        """Why doStep cannot proceed, or None."""
        if self.failure is not None:
            return f"doStep refused after an earlier error: {self.failure}"
        if not self.initialized:
            return ("doStep refused: the instance is not initialised (call "
                    "fmi2EnterInitializationMode and fmi2ExitInitializationMode first)")
        if not (isinstance(h, float) and 0.0 < h <= STEP_MAX):
            return (f"communication step size h = {h!r} is invalid: allowed "
                    f"{INPUT_LIMITS['h'].describe('h')} (a finite real number)")
        return None

    def get_state(self) -> dict[str, Any]:
        return {"values": copy.deepcopy(self.values), "initialized": self.initialized,
                "failure": self.failure}

    def set_state(self, state: dict[str, Any]) -> None:
        self.values = copy.deepcopy(state["values"])
        self.initialized = bool(state["initialized"])
        self.failure = state["failure"]
        self.stale = not self.initialized  # (the model of a state before initialisation)


# ------------------------------------------------------------------- FMU states
#: The FMI 2.0 lifecycle states an FMU state records: those fmi2GetFMUstate is allowed in
#: (FMI 2.0 §4.2.4), by the names of the binary's state machine (fmi2_runtime.c); the first
#: two are before initialisation.
FMI2_LIFECYCLES = ("Instantiated", "InitializationMode", "StepComplete", "StepFailed",
                   "StepCanceled", "Terminated", "Error")


def state_checksum(body: bytes) -> str:
    """The checksum of a serialised state's values: SHA-256, the first 16 hex digits."""
    return hashlib.sha256(body).hexdigest()[:16]


def encode_state(header: dict[str, Any], values: Any) -> bytes:
    """A serialised FMU state of the pythonfmu slaves (docs/design.md §2, "FMU states").

    One line of JSON, the header: ``header`` (format, version, model, …) followed by
    ``size`` (bytes of the values) and ``checksum`` (:func:`state_checksum` of them);
    then ``values`` as JSON. No message text, no names of the instance.
    """
    body = json.dumps(values).encode()
    head = {**header, "size": len(body), "checksum": state_checksum(body)}
    return json.dumps(head).encode() + b"\n" + body


def decode_state(data: bytes, header: dict[str, Any], model: str) -> Any:
    """The values of :func:`encode_state` bytes, refused unless this FMU wrote them as they are.

    The header must be byte for byte the one this FMU writes for these values (``header``,
    the size and the checksum), the checksum that of the values: a changed bit anywhere
    is refused. Raises ``ValueError`` naming what does not match.
    """
    data = bytes(data)
    head, _, body = data.partition(b"\n")
    try:
        got = json.loads(head)
    except (ValueError, RecursionError):
        got = None
    want = {**header, "size": len(body)}
    if not isinstance(got, dict) or {k: v for k, v in got.items() if k != "checksum"} != want:
        shown = head[:160].decode("utf-8", "replace")
        raise ValueError(f"fmi2DeSerializeFMUstate refused: {len(data)} bytes with header "
                         f"{shown!r} are not a state of this {model} (allowed the header "
                         f"{json.dumps({**want, 'checksum': '<16 hex digits>'})})")
    checksum = state_checksum(body)
    if got.get("checksum") != checksum:
        raise ValueError(f"fmi2DeSerializeFMUstate refused: checksum {checksum} of the "
                         f"{len(body)} bytes after the header is invalid: allowed "
                         f"{got.get('checksum')!r} from the header (the state is corrupted)")
    if head != json.dumps({**want, "checksum": checksum}).encode():
        raise ValueError(f"fmi2DeSerializeFMUstate refused: the header {head[:160]!r} is not "
                         f"written as this {model} writes it (the state is corrupted)")
    try:
        return json.loads(body)
    except (ValueError, RecursionError) as err:  # (a checksum made for bad bytes)
        raise ValueError(f"fmi2DeSerializeFMUstate refused: the values are not JSON "
                         f"({type(err).__name__}: {err})") from None


def check_lifecycle(lifecycle: Any, initialized: Any) -> None:
    """A state's lifecycle: one of :data:`FMI2_LIFECYCLES`, initialised exactly after them.

    Raises ``ValueError`` naming the value and what is allowed.
    """
    if not isinstance(initialized, bool):
        raise ValueError(f"initialized = {initialized!r} is invalid: allowed a bool")
    if not isinstance(lifecycle, str) or lifecycle not in FMI2_LIFECYCLES:
        raise ValueError(f"lifecycle = {lifecycle!r} is invalid: allowed one of the FMI 2.0 "
                         f"states an FMU state records: {', '.join(FMI2_LIFECYCLES)}")
    before = lifecycle in FMI2_LIFECYCLES[:2]
    if lifecycle != "Error" and initialized == before:
        raise ValueError(f"initialized = {initialized!r} is invalid in state {lifecycle}: "
                         f"allowed {not before!r}")


#: The CoSimulation capability flags of both FMU backends (each honoured, docs/design.md §2).
CAPABILITIES = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
}


def _child(root: Element, tag: str) -> Element:
    """The element ``tag`` of pythonfmu's modelDescription (an error names it if missing)."""
    node = root.find(tag)
    if node is None:
        raise RuntimeError(f"modelDescription from pythonfmu has no <{tag}>: allowed a "
                           "pythonfmu 0.7 model description (CoSimulation, ModelVariables, "
                           "ModelStructure)")
    return node


def finish_model_description(
    root: Element, real_starts: dict[str, float], feedthrough: Mapping[str, Sequence[str]]
) -> Element:
    """Complete pythonfmu's modelDescription: capability flags, exact starts, ModelStructure.

    Real start values are rewritten with ``repr`` (pythonfmu writes 16 digits,
    which does not always round-trip a double); the generation date is dropped
    (optional in FMI 2.0) so that a build is reproducible; the ModelStructure is
    :func:`add_model_structure`'s.
    """
    root.attrib.pop("generationDateAndTime", None)
    cosim = _child(root, "CoSimulation")
    for key, value in CAPABILITIES.items():
        cosim.set(key, value)
    variables = _child(root, "ModelVariables")
    for sv in variables:
        real = sv.find("Real")
        if real is not None and sv.get("name") in real_starts:
            real.set("start", repr(real_starts[sv.get("name")]))
    _child(root, "ModelStructure")
    return add_model_structure(root, feedthrough)


def add_model_structure(root: Element, feedthrough: Mapping[str, Sequence[str]]) -> Element:
    """The FMI 2.0 ``<ModelStructure>`` of ``root``, from its ``<ModelVariables>`` (both
    FMI 2.0 builds: the pythonfmu slaves and the native modelDescription).

    Every output is an Unknown whose ``dependencies`` are empty (no direct feedthrough)
    unless ``feedthrough`` (output row → input names,
    :func:`~pdo_fmu.core.interface.feedthrough`) names the inputs its row depends on;
    calculated parameters are InitialUnknowns. An existing ModelStructure is emptied and
    filled in place, else one is appended.
    """
    variables = _child(root, "ModelVariables")
    index = {sv.get("name"): k + 1 for k, sv in enumerate(variables)}
    structure = root.find("ModelStructure")
    if structure is None:
        structure = SubElement(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = SubElement(structure, "Outputs")
    for sv in variables:
        if sv.get("causality") == "output":
            deps = feedthrough.get(sv.get("name", "").partition("[")[0], ())
            attrib = {"index": str(index[sv.get("name")]),
                      "dependencies": " ".join(str(index[d]) for d in deps)}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
            SubElement(outputs, "Unknown", attrib)
    calculated = [sv for sv in variables if sv.get("causality") == "calculatedParameter"]
    if calculated:
        initial = SubElement(structure, "InitialUnknowns")
        for sv in calculated:
            SubElement(initial, "Unknown", {"index": str(index[sv.get("name")]),
                                            "dependencies": ""})
    return root


def add_units(root: Element, units: dict[str, str]) -> Element:
    """Declare the units of the Real variables (FMI 2.0 ``UnitDefinitions``, ``unit=``).

    ``units`` maps variable name → unit name; every variable of this project is
    dimensionless (eq. (3)), unit "1". The definitions go right after
    ``<CoSimulation>``, where the FMI 2.0 schema expects them.
    """
    defs = Element("UnitDefinitions")
    for name in sorted(set(units.values())):
        SubElement(defs, "Unit", name=name)
    cosim = _child(root, "CoSimulation")
    root.insert(list(root).index(cosim) + 1, defs)
    for sv in _child(root, "ModelVariables"):
        real = sv.find("Real")
        if real is not None and sv.get("name") in units:
            real.set("unit", units[sv.get("name", "")])
    return root
