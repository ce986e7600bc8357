"""What is generated from the interface table (:mod:`pdo_fmu.core.interface`).

The table itself is in the core, because the pythonfmu FMUs register their
variables from it at run time; this module holds what only the build and the
tools need: parameter values of a :class:`~pdo_fmu.physics.params.PDOParams`
by FMI name, the output starts of the native FMUs, the SSP connectors and the variable
tables of the FMU page of the documentation (docs/fmus.md, :func:`update_readme`).
"""

from __future__ import annotations

from ..core.interface import MODELS, TABLE, ScalarVariable, Variable, expand, parameter_starts
from ..core.models import build_model, output_reader
from ..physics.params import PDOParams

__all__ = ["MODELS", "TABLE", "ScalarVariable", "Variable", "expand", "parameter_values",
           "beam_parameters", "controller_parameters", "default_outputs",
           "connectors", "markdown_table", "start_text"]


def parameter_values(model: str, p: PDOParams) -> dict[str, float | int]:
    """The FMU parameters of ``model`` for the loop ``p``, by FMI name (``x0[1]``, …).

    Dimensionless values of eq. (3) (γ, Ts, F₀ of eq. (8), ξs, ξa, the modal start of
    eq. (6)); docs/design.md §2–3.

    Table rows are named after the :class:`PDOParams` fields they carry, except
    ``gamma[i]`` (γᵢ of mode i: the one γ for every mode, or the i-th of a
    per-mode tuple) and ``pulse_duration`` (d = δ·Ts, the pulse width as a time;
    docs/model.md §10.1). Fields a PDOParams does not have take the table's start.
    """
    values: dict[str, float | int] = {}
    for var in expand(model, p.n_modes):
        if var.row.causality != "parameter":
            continue
        values[var.name] = _parameter_value(p, var)
    return values


def _parameter_value(p: PDOParams, var: ScalarVariable) -> float | int:
    if var.base == "pulse_duration":
        width = getattr(p, "pulse_width", 0.0)
        return float(width) * p.Ts if width else 0.0
    value = getattr(p, var.base, var.start)
    if var.index is None:
        return value  # type: ignore[return-value]
    if isinstance(value, (int, float)):  # one value for every element (a scalar gamma)
        return value
    return value[var.index]  # type: ignore[index]


def default_outputs(model: str, n_modes: int) -> dict[str, float | int]:
    """Output values of the default model of the Python core, by FMI name (the output starts
    of the native FMUs).

    The core model is built from the table's parameter starts
    (:func:`~pdo_fmu.core.interface.parameter_starts`, :func:`~pdo_fmu.core.models.build_model`),
    with the inputs it holds (the controller's ``y``) at their starts, stepped nowhere: the
    values at the start time (docs/design.md §4), read as the pythonfmu slaves read them
    (:func:`~pdo_fmu.core.models.output_reader`).
    """
    table = expand(model, n_modes)
    core = build_model(model, n_modes, parameter_starts(model, n_modes))
    for var in table:
        if var.row.causality == "input" and hasattr(core, var.base):
            setattr(core, var.base, var.start)
    return {var.name: (float if var.row.type == "Real" else int)(
                output_reader(model, var.base, var.index)(core))
            for var in table if var.row.causality == "output"}


def connectors(model: str, n_modes: int) -> list[tuple[str, str, str]]:
    """SSP connectors (name, kind, type) of ``model``: every FMI variable, kind = causality.

    In value-reference order (docs/design.md §2); all dimensionless, eq. (3).
    """
    return [(var.name, var.row.causality, var.row.type) for var in expand(model, n_modes)]


def start_text(row: Variable) -> str:
    """The start value of a table row as the variable tables show it."""
    if callable(row.start):
        return ", ".join(repr(v) for v in row.start(2)) + " (M = 2)"
    if row.start is None:
        return "—"
    return repr(row.start) if isinstance(row.start, float) else str(row.start)


def markdown_table(model: str) -> str:
    """The variable table of ``model`` (a test keeps docs/fmus.md equal to it).

    One line per table row (arrays as ``x0[1..M]``): type, causality, variability,
    start, allowed range, unit ("1": dimensionless, eq. (3)) and description.
    """
    lines = ["| variable | type | causality | variability | start | allowed | unit | description |",
             "|---|---|---|---|---|---|---|---|"]
    for row in TABLE[model]:
        name = {"modes": f"{row.name}[1..M]", "profile": f"{row.name}[1..11]"}.get(
            row.shape, row.name)
        text = row.description.replace("{i}", "i").replace("{xi:.1f}", "(k-1)/10")
        allowed = row.allowed.describe(row.name) if row.allowed else "—"
        lines.append(f"| `{name}` | {row.type} | {row.causality} | {row.variability} | "
                     f"{start_text(row)} | {allowed} | {row.unit} | {text} |")
    return "\n".join(lines) + "\n"


def beam_parameters(p: PDOParams) -> dict[str, float | int]:
    """ModalBeam parameter values for ``p`` (:func:`parameter_values`)."""
    return parameter_values("ModalBeam", p)


def controller_parameters(p: PDOParams) -> dict[str, float | int]:
    """PulseController parameter values for ``p`` (:func:`parameter_values`)."""
    return parameter_values("PulseController", p)


#: The page holding the marked variable tables (design §2); the default of ``__main__``.
PAGE = "docs/fmus.md"
_BEGIN = ("<!-- interface table {model}: generated by "
          f"`python -m pdo_fmu.fmi.interface {PAGE}` -->")
_END = "<!-- end of interface table {model} -->"


def update_readme(text: str) -> str:
    """``text`` with every marked interface table replaced by :func:`markdown_table`.

    ``text`` is a Markdown page with one block per model between the markers
    ``<!-- interface table MODEL: … -->`` and ``<!-- end of interface table MODEL -->``
    (today :data:`PAGE`; the name is that of the page the tables first lived in).
    """
    for model in TABLE:
        begin, end = _BEGIN.format(model=model), _END.format(model=model)
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < i:
            raise ValueError(f"the page has no marked interface table for {model}: allowed a "
                             f"block between '{begin}' and '{end}'")
        text = text[: i + len(begin)] + "\n\n" + markdown_table(model) + "\n" + text[j:]
    return text


if __name__ == "__main__":
    import sys
    from pathlib import Path

    page = Path(sys.argv[1] if len(sys.argv) > 1 else PAGE)
    page.write_text(update_readme(page.read_text()))
    print(f"updated the interface tables in {page}")
