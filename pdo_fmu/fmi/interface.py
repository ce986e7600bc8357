"""What is generated from the interface table (:mod:`pdo_fmu.core.interface`).

The table itself is in the core, because the pythonfmu FMUs register their
variables from it at run time; this module holds what only the build and the
tools need: parameter values of a :class:`~pdo_fmu.physics.params.PDOParams`
by FMI name, the SSP connectors and the README variable tables.
"""

from __future__ import annotations

from ..core.interface import MODELS, TABLE, ScalarVariable, Variable, expand
from ..physics.params import PDOParams

__all__ = ["MODELS", "TABLE", "ScalarVariable", "Variable", "expand", "parameter_values",
           "beam_parameters", "controller_parameters",
           "connectors", "markdown_table", "start_text"]


def parameter_values(model: str, p: PDOParams) -> dict[str, float | int]:
    """The FMU parameters of ``model`` for the loop ``p``, by FMI name (``x0[1]``, …).

    Table rows are named after the :class:`PDOParams` fields they carry.
    """
    values: dict[str, float | int] = {}
    for var in expand(model, p.n_modes):
        if var.row.causality != "parameter":
            continue
        value = getattr(p, var.base)
        values[var.name] = value if var.index is None else value[var.index]
    return values


def connectors(model: str, n_modes: int) -> list[tuple[str, str, str]]:
    """SSP connectors (name, kind, type) of ``model``: every FMI variable, kind = causality."""
    return [(var.name, var.row.causality, var.row.type) for var in expand(model, n_modes)]


def start_text(row: Variable) -> str:
    """The start value of a table row as the README shows it."""
    if callable(row.start):
        return ", ".join(repr(v) for v in row.start(2)) + " (M = 2)"
    if row.start is None:
        return "—"
    return repr(row.start) if isinstance(row.start, float) else str(row.start)


def markdown_table(model: str) -> str:
    """The README variable table of ``model`` (a test keeps README.md equal to it)."""
    lines = ["| variable | type | causality | variability | start | unit | description |",
             "|---|---|---|---|---|---|---|"]
    for row in TABLE[model]:
        name = {"modes": f"{row.name}[1..M]", "profile": f"{row.name}[1..11]"}.get(
            row.shape, row.name)
        text = row.description.replace("{i}", "i").replace("{xi:.1f}", "(k-1)/10")
        lines.append(f"| `{name}` | {row.type} | {row.causality} | {row.variability} | "
                     f"{start_text(row)} | {row.unit} | {text} |")
    return "\n".join(lines) + "\n"


def beam_parameters(p: PDOParams) -> dict[str, float | int]:
    """ModalBeam parameter values for ``p`` (:func:`parameter_values`)."""
    return parameter_values("ModalBeam", p)


def controller_parameters(p: PDOParams) -> dict[str, float | int]:
    """PulseController parameter values for ``p`` (:func:`parameter_values`)."""
    return parameter_values("PulseController", p)
