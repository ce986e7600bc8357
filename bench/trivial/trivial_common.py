"""Registration of a do-nothing slave's variables from pdo-fmu's interface table."""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real


def register_table(slave, model: str, n_modes: int) -> dict:
    """Register every variable of ``model`` (M = ``n_modes``) on ``slave``, each a plain
    stored value (0, or its start) with the table's causality and variability."""
    from pdo_fmu.core.interface import expand

    values: dict = {}
    for var in expand(model, n_modes):
        row = var.row
        kind = Real if row.type == "Real" else Integer
        values[var.name] = var.start if var.start is not None else (
            0.0 if row.type == "Real" else 0)
        attrs = {"causality": getattr(Fmi2Causality, row.causality),
                 "variability": getattr(Fmi2Variability, row.variability)}
        if row.initial is not None:
            attrs["initial"] = getattr(Fmi2Initial, row.initial)
        if row.causality == "calculatedParameter":
            values[var.name] = n_modes
        start = var.start if row.causality in ("parameter", "input") else (
            values[var.name] if row.causality == "output" else None)
        name = var.name
        slave.register_variable(kind(
            name, description=name, start=start, **attrs,
            getter=lambda name=name: values[name],
            setter=None if row.causality in ("output", "calculatedParameter") else
            (lambda v, name=name: values.__setitem__(name, v))))
    return values
