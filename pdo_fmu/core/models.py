"""The core model of each FMU, built from the interface table's values and asked for an
output by the table's name.

The one mapping between the table (:mod:`.interface`) and the models (:mod:`.beam`,
:mod:`.controller`, :mod:`.counter`): every parameter row is a keyword of the model's
constructor, every output row an attribute of the model of that name, except those computed by
:data:`COMPUTED_OUTPUTS`. The pythonfmu slaves (``fmu_src/slave.py``) and the native FMUs'
output starts (:func:`pdo_fmu.fmi.interface.default_outputs`) both use it
(docs/design.md §2).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from operator import attrgetter
from typing import Any

from .beam import BeamModel
from .controller import PulseControllerModel
from .counter import FrequencyCounterModel
from .interface import TABLE

__all__ = ["MODEL_TYPES", "COMPUTED_OUTPUTS", "build_model", "output_reader"]

#: The core model class of each FMU.
MODEL_TYPES: dict[str, type] = {"ModalBeam": BeamModel, "PulseController": PulseControllerModel,
                                "FrequencyCounter": FrequencyCounterModel}

#: The outputs that are no attribute of the model of their name: (FMU, output row) →
#: the value of element k (0-based) of the core model.
COMPUTED_OUTPUTS: dict[tuple[str, str], Callable[[Any, Any], float]] = {
    ("ModalBeam", "v"): lambda beam, i: beam.v(i),
    ("ModalBeam", "u"): lambda beam, k: beam.deflection_at(beam.psi_profile[k]),
}


def _check_model(model: str) -> None:
    if model not in MODEL_TYPES:
        raise ValueError(f"model = {model!r} is invalid: allowed one of {', '.join(MODEL_TYPES)}")


def build_model(model: str, n_modes: int, values: Mapping[str, Any]) -> Any:
    """The core model of ``model`` from its parameter values by row name (every parameter
    of ``TABLE[model]``, arrays as sequences, as
    :func:`~pdo_fmu.core.interface.parameter_starts` gives them); the beam has M =
    ``n_modes`` modes, the controller none.

    Raises
    ------
    ValueError
        For an unknown model, or (from the model) naming a bad parameter value and the
        allowed range.
    """
    _check_model(model)
    if model == "ModalBeam":
        return BeamModel(n_modes, **values)
    return MODEL_TYPES[model](**values)


def output_reader(model: str, name: str, index: int | None = None, *,
                  owner: str | None = None) -> Callable[[Any], Any]:
    """``read(obj)``: the output row ``name`` of ``model`` (element ``index``, 0-based, of
    an array row) of the core model ``obj`` — or of ``obj.<owner>``.

    The pythonfmu slaves read every output on every step: they pass ``owner="model"``
    and get, for an attribute output, a C-level attribute lookup (no Python frame).

    Raises
    ------
    ValueError
        For an unknown model or a name that is no output of it.
    """
    _check_model(model)
    outputs = [row.name for row in TABLE[model] if row.causality == "output"]
    if name not in outputs:
        raise ValueError(f"output = {name!r} is invalid for {model}: allowed one of "
                         f"{', '.join(outputs)}")
    computed = COMPUTED_OUTPUTS.get((model, name))
    if computed is not None:
        if owner is None:
            return lambda obj: computed(obj, index)
        core = attrgetter(owner)
        return lambda obj: computed(core(obj), index)
    get = attrgetter(f"{owner}.{name}" if owner else name)
    if index is None:
        return get
    return lambda obj: get(obj)[index]
