"""The shared pythonfmu slave base of both FMUs: variables registered from the interface table.

``pdo-fmu build`` bundles this file into each FMU's copy of the physics core
(``_pdo_core_<hash>/slave.py``), next to the modules it imports relatively;
it is not importable from the source tree. A model's slave (``modal_beam.py``,
``pulse_controller.py``) only names its table entry and steps its core model; the
core model is built from the parameter values and read output by output through
``core.models`` (the one mapping of table and model, shared with the native build).

Error policy (docs/design.md §2): a bad parameter value is refused at
fmi2ExitInitializationMode, a change of a fixed parameter after it and a
non-finite input at the set call — by raising ``ValueError``, which the FMU's
binary (our glue, pdo_fmu/fmi/native/fmi2_python.c) turns into fmi2Error with
a log line naming the FMI function and the message; the message is logged
first through the importer's callback. Steps that cannot be taken make doStep
return False (fmi2Discard) with a logged message.
"""

import hashlib
import json
import math
from functools import partial

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from . import interface, models, slave_support
from .limits import STEP_MAX

_TYPES = {"Real": Real, "Integer": Integer}
#: Serialised FMU states: format name and version (bump the version when the layout changes).
#: Version 2: the beam's state carries the active pulse (docs/model.md §10.1); version 3: its
#: step count, the counter of the thermal draws (docs/model.md §11.4).
STATE_FORMAT, STATE_VERSION = "pdo-fmu pythonfmu state", 3


def _guid_hash(guid):
    return hashlib.sha256(str(guid).encode()).hexdigest()[:16]


class TableSlave(Fmi2Slave):
    """A pythonfmu slave whose variables come from ``interface.TABLE[MODEL]``.

    Subclasses set ``MODEL``, ``N_MODES`` and ``GUID`` (the build configuration) and
    implement :meth:`do_step`.
    """

    MODEL = ""
    N_MODES = 1
    GUID = None
    author = "pdo-fmu"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.GUID is not None:
            self.guid = self.GUID
        self.modelName = self.MODEL
        self.time = 0.0
        experiment = interface.DEFAULT_EXPERIMENT
        self.default_experiment = DefaultExperiment(
            experiment["startTime"], experiment["stopTime"], experiment["stepSize"])
        table = interface.expand(self.MODEL, self.N_MODES)
        defaults = interface.parameter_starts(self.MODEL, self.N_MODES)
        self._input_vars = [var for var in table if var.row.causality == "input"]
        self.inputs = {var.name: var.start for var in self._input_vars}
        self.params = slave_support.ParameterStore(
            defaults, self.build_model, lambda msg: self.log(msg, Fmi2Status.error))
        self.model = self.build_model(self.params.values)
        for var in table:
            self.register_variable(self._variable(var))

    # ------------------------------------------------------------ interface
    def _variable(self, var):
        row = var.row
        kind = _TYPES[row.type]
        common = dict(description=var.description,
                      causality=getattr(Fmi2Causality, row.causality),
                      variability=getattr(Fmi2Variability, row.variability))
        if row.initial is not None:
            common["initial"] = getattr(Fmi2Initial, row.initial)
        if row.causality == "parameter":
            return kind(var.name, **common, getter=self.params.getter(var.base, var.index),
                        setter=self.params.setter(var.base, var.index))
        if row.causality == "calculatedParameter":
            return kind(var.name, **common, getter=lambda: self.N_MODES)
        if row.causality == "input":
            name = var.name
            return kind(name, **common, start=var.start, getter=lambda: self.inputs[name],
                        setter=self._input_setter(name, row.allowed))
        return kind(var.name, **common, getter=self._output_getter(var.base, var.index))

    def _output_getter(self, name, index):
        # of self.model: a C-level attribute lookup where the output is an attribute (no
        # Python frame of ours; getters run on every step)
        return partial(models.output_reader(self.MODEL, name, index, owner="model"), self)

    def _input_setter(self, name, limit):
        # one closure per input, no hook call where the model takes none: the setter is
        # on the per-step path of every co-simulation
        check, inputs = self.params.check_input, self.inputs
        if type(self).apply_input is TableSlave.apply_input:
            def set_input(value):
                inputs[name] = check(name, value, limit)
        else:
            def set_input(value):
                inputs[name] = check(name, value, limit)
                self.apply_input(name, inputs[name])
        return set_input

    def apply_input(self, name, value):
        """Hand an input to the model as soon as it is set (direct feedthrough); default: none."""

    def set_real(self, vrs, values):
        """fmi2SetReal: refuse unknown or Integer value references by name, then set."""
        self.params.check_types(self.vars, vrs, values, Real, "fmi2SetReal")
        variables = self.vars  # types checked: set directly (this is on every step)
        for vr, value in zip(vrs, values):  # noqa: B905 - the C layer passes equal lengths
            variables[vr].setter(value)

    def set_integer(self, vrs, values):
        """fmi2SetInteger: refuse unknown or Real value references by name, then set."""
        self.params.check_types(self.vars, vrs, values, Integer, "fmi2SetInteger")
        variables = self.vars
        for vr, value in zip(vrs, values):  # noqa: B905 - the C layer passes equal lengths
            variables[vr].setter(value)

    def to_xml(self, model_options=None):
        """pythonfmu's modelDescription completed: flags, exact starts, ModelStructure
        with the table's direct feedthrough (``depends_on``), docs/design.md §2."""
        root = super().to_xml(model_options or {})
        starts = {v.name: float(v.getter()) for v in self.vars.values()
                  if isinstance(v, Real) and v.start is not None}
        root = slave_support.finish_model_description(root, starts,
                                                      interface.feedthrough(self.MODEL))
        units = {v.name: v.row.unit for v in interface.expand(self.MODEL, self.N_MODES)
                 if v.row.type == "Real"}
        return slave_support.add_units(root, units)

    # ------------------------------------------------------------ lifecycle
    def build_model(self, values):
        """The core model (``core.beam``/``core.controller``) for the parameter values."""
        return models.build_model(self.MODEL, self.N_MODES, values)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the start time τ₀ (eq. (3) units)."""
        self.time = float(start_time)

    def exit_initialization_mode(self):
        """Check every parameter against core.limits and build the model (refusal: logged)."""
        self.model = self.params.freeze()
        for name, value in self.inputs.items():
            self.apply_input(name, value)

    def step_problem(self, step_size):
        """Why doStep cannot proceed (logged), or None."""
        p = self.params
        if p.initialized and p.failure is None and step_size.__class__ is float and (
                0.0 < step_size <= STEP_MAX):
            return None  # the usual case, decided without a call (every step)
        problem = p.step_problem(step_size)
        if problem is not None:
            self.log(problem, Fmi2Status.error)
        return problem

    # ---------------------------------------------------------------- state
    @classmethod
    def _fmu_state_to_bytes(cls, state):
        """Serialised state: a one-line JSON header, then the state's values as JSON.

        The header names the format and its version, the model, M, a hash of the GUID
        and the size of the values, so that foreign, truncated or other builds' bytes
        are refused; the values carry no message text (docs/design.md §2).
        """
        values = {**state, "params": {**state["params"], "failure": None}}
        body = json.dumps(values).encode()
        header = {"format": STATE_FORMAT, "version": STATE_VERSION, "model": cls.MODEL,
                  "n_modes": cls.N_MODES, "guid": _guid_hash(cls.GUID), "size": len(body)}
        return json.dumps(header).encode() + b"\n" + body

    @classmethod
    def _fmu_state_from_bytes(cls, data):
        """The state of :meth:`_fmu_state_to_bytes` bytes, refused unless made by this FMU."""
        head, _, body = bytes(data).partition(b"\n")
        try:
            header = json.loads(head)
        except ValueError:
            header = None
        want = {"format": STATE_FORMAT, "version": STATE_VERSION, "model": cls.MODEL,
                "n_modes": cls.N_MODES, "guid": _guid_hash(cls.GUID), "size": len(body)}
        if not isinstance(header, dict) or header != want:
            shown = head[:120].decode("utf-8", "replace")
            raise ValueError(f"fmi2DeSerializeFMUstate refused: {len(bytes(data))} bytes with "
                             f"header {shown!r} are not a state of this {cls.MODEL} "
                             f"(allowed the header {json.dumps(want)})")
        return json.loads(body)

    def _get_fmu_state(self):
        """The whole instance as JSON-serialisable values (parameters, model, inputs, time)."""
        return {"params": self.params.get_state(), "model": self.model.get_state(),
                "inputs": dict(self.inputs), "time": self.time}

    def _set_fmu_state(self, state):
        """Restore a state of :meth:`_get_fmu_state`.

        Every field is checked (parameters against core.limits, the model's state,
        inputs finite and in range, time finite) before anything is set: a refused
        state is logged and changes nothing.
        """
        try:
            params, time = state["params"], float(state["time"])
            if set(params["values"]) != set(self.params.values) or set(
                    state["inputs"]) != set(self.inputs) or not math.isfinite(time):
                raise ValueError("its fields are not those of this FMU")
            initialized, failure = params["initialized"], params["failure"]
            if not isinstance(initialized, bool) or not (failure is None or isinstance(
                    failure, str)):
                raise ValueError(f"initialized = {initialized!r}, failure = {failure!r}: "
                                 "allowed a bool and None or a message")
            model = self.build_model(params["values"])
            model.set_state(state["model"])
            inputs = {}
            for var in self._input_vars:
                value = state["inputs"][var.name]
                if not (isinstance(value, (int, float)) and math.isfinite(value)):
                    raise ValueError(f"{var.name} = {value!r} is invalid: allowed a finite "
                                     "real number")
                if var.row.allowed is not None:
                    var.row.allowed.check(var.name, value)
                inputs[var.name] = float(value)
        except (KeyError, TypeError, ValueError) as err:
            message = f"fmi2SetFMUstate refused: the state is not one of this {self.MODEL} ({err})"
            self.params.report(message)
            raise ValueError(message) from None
        self.params.set_state({"values": params["values"], "initialized": initialized,
                               "failure": failure})
        self.model = model
        self.inputs.update(inputs)
        self.time = time
