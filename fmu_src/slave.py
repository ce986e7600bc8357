"""The shared pythonfmu slave base of the FMUs: variables registered from the interface table.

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
import math
from functools import partial

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from . import interface, models, slave_support
from .limits import STEP_MAX

_TYPES = {"Real": Real, "Integer": Integer}
#: Serialised FMU states: format name and version (bump the version when the layout changes).
#: Version 2: the beam's state carries the active pulse (docs/model.md §10.1); version 3: a
#: checksum in the header, the lifecycle state in the values (docs/design.md §2); version 4:
#: the beam's step count, the counter of its thermal draws (docs/model.md §11.4).
STATE_FORMAT, STATE_VERSION = "pdo-fmu pythonfmu state", 4
#: the fields of a state's values (slave_support.encode_state), and of its "params"
_STATE_KEYS = frozenset({"params", "model", "inputs", "time", "lifecycle"})
_PARAMS_KEYS = frozenset({"values", "initialized", "failure"})


def _same_fields(what, got, want):
    """Refuse ``got`` unless it is a dict with exactly the keys of ``want``."""
    if not isinstance(got, dict):
        raise ValueError(f"{what} = {got!r:.80}: its fields are not those of this FMU "
                         "(allowed a JSON object)")
    missing, extra = sorted(set(want) - set(got)), sorted(set(got) - set(want))
    if missing or extra:
        raise ValueError(f"its fields are not those of this FMU: {what} has "
                         + ", ".join([f"no {k!r}" for k in missing]
                                     + [f"an unknown {k!r}" for k in extra]))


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
        #: the parameters read as set (a model value read follows them: _follow)
        self._parameter_vrs = frozenset(vr for vr, v in self.vars.items()
                                        if v.causality == Fmi2Causality.parameter)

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
        if self._integer_input(name):  # an Integer input stays an int (the counter's b)
            fail = self.params._fail

            def check(name, value, limit):
                if isinstance(value, bool) or not isinstance(value, int) or (
                        limit is not None and not limit.lo <= value <= limit.hi):
                    allowed = limit.describe(name) + " " if limit is not None else ""
                    raise fail(f"{name} = {value!r} is invalid: allowed {allowed}(an integer)")
                return value
        if type(self).apply_input is TableSlave.apply_input:
            def set_input(value):
                inputs[name] = check(name, value, limit)
        else:
            def set_input(value):
                inputs[name] = check(name, value, limit)
                self.apply_input(name, inputs[name])
        return set_input

    def _integer_input(self, name):
        """Whether the input ``name`` is of type Integer in the table."""
        return any(var.name == name and var.row.type == "Integer" for var in self._input_vars)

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
    @classmethod
    def build_model(cls, values):
        """The core model (``core.beam``/``.controller``/``.counter``) for the parameter values."""
        return models.build_model(cls.MODEL, cls.N_MODES, values)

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

    def get_real(self, vrs):
        """fmi2GetReal: before initialisation the model follows the parameters set (§6)."""
        if self.params.stale and not self._parameter_vrs.issuperset(vrs):
            self._follow("fmi2GetReal")
        return Fmi2Slave.get_real(self, vrs)

    def get_integer(self, vrs):
        """fmi2GetInteger: before initialisation the model follows the parameters set (§6)."""
        if self.params.stale and not self._parameter_vrs.issuperset(vrs):
            self._follow("fmi2GetInteger")
        return Fmi2Slave.get_integer(self, vrs)

    def _follow(self, function):
        """The model built again from the parameters set before initialisation, the inputs
        applied (docs/design.md §6); a parameter outside its limit refuses the read."""
        self.model = self.params.follow(function)
        for name, value in self.inputs.items():
            self.apply_input(name, value)

    # ---------------------------------------------------------------- state
    @classmethod
    def _state_header(cls):
        """The header fields of this FMU's states (size and checksum are added)."""
        return {"format": STATE_FORMAT, "version": STATE_VERSION, "model": cls.MODEL,
                "n_modes": cls.N_MODES, "guid": _guid_hash(cls.GUID)}

    @classmethod
    def _fmu_state_to_bytes(cls, state):
        """Serialised state: a one-line JSON header, then the state's values as JSON.

        The header names the format and its version, the model, M, a hash of the GUID,
        the size of the values and their checksum, so that foreign, truncated, corrupted
        or other builds' bytes are refused; the values carry no message text
        (docs/design.md §2, ``slave_support.encode_state``).
        """
        values = {**state, "params": {**state["params"], "failure": None}}
        return slave_support.encode_state(cls._state_header(), values)

    @classmethod
    def _fmu_state_from_bytes(cls, data):
        """The state of :meth:`_fmu_state_to_bytes` bytes, refused unless made by this FMU
        as they are (header, checksum) and every field is one of this FMU's."""
        state = slave_support.decode_state(data, cls._state_header(), cls.MODEL)
        cls._check_state(state, "fmi2DeSerializeFMUstate")
        return state

    def _get_fmu_state(self):
        """The whole instance as JSON-serialisable values (parameters, model, inputs, time);
        the binary adds the lifecycle state (``lifecycle``, fmi2_python.c)."""
        return {"params": self.params.get_state(), "model": self.model.get_state(),
                "inputs": dict(self.inputs), "time": self.time}

    @classmethod
    def _check_state(cls, state, function):
        """Every field of a state of :meth:`_get_fmu_state` checked: the fields are those of
        this FMU, the lifecycle one of FMI 2.0's and consistent with the initialisation, the
        parameters against core.limits (by building the model), the model's state, inputs
        finite and in range, time finite. Returns (parameter values, initialised, failure,
        model, inputs, time); a refusal is a logged-ready ``ValueError`` naming ``function``.
        """
        try:
            _same_fields("the state", state, _STATE_KEYS)
            params, time = state["params"], float(state["time"])
            _same_fields("params", params, _PARAMS_KEYS)
            _same_fields("params.values", params["values"],
                         interface.parameter_starts(cls.MODEL, cls.N_MODES))
            _same_fields("inputs", state["inputs"], {var.name for var in cls._inputs()})
            if not math.isfinite(time):
                raise ValueError(f"time = {time!r}: its fields are not those of this FMU "
                                 "(allowed a finite time)")
            initialized, failure = params["initialized"], params["failure"]
            if not isinstance(initialized, bool) or not (failure is None or isinstance(
                    failure, str)):
                raise ValueError(f"initialized = {initialized!r}, failure = {failure!r}: "
                                 "allowed a bool and None or a message")
            slave_support.check_lifecycle(state["lifecycle"], initialized)
            model = cls.build_model(params["values"])
            model.set_state(state["model"])
            inputs = {}
            for var in cls._inputs():
                value = state["inputs"][var.name]
                if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                        and math.isfinite(value)):
                    raise ValueError(f"{var.name} = {value!r} is invalid: allowed a finite "
                                     "real number")
                if var.row.allowed is not None:
                    var.row.allowed.check(var.name, value)
                inputs[var.name] = int(value) if var.row.type == "Integer" else float(value)
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise ValueError(f"{function} refused: the state is not one of this {cls.MODEL} "
                             f"({err})") from None
        return params["values"], initialized, failure, model, inputs, time

    @classmethod
    def _inputs(cls):
        return [var for var in interface.expand(cls.MODEL, cls.N_MODES)
                if var.row.causality == "input"]

    def _set_fmu_state(self, state):
        """Restore a state of :meth:`_get_fmu_state` (:meth:`_check_state` first: a refused
        state is logged and changes nothing). The binary restores its lifecycle state, also
        into a fresh instance: it carries on from the state (docs/robustness.md)."""
        try:
            values, initialized, failure, model, inputs, time = self._check_state(
                state, "fmi2SetFMUstate")
        except ValueError as err:
            self.params.report(str(err))
            raise
        self.params.set_state({"values": values, "initialized": initialized,
                               "failure": failure})
        self.model = model
        self.inputs.update(inputs)
        self.time = time
