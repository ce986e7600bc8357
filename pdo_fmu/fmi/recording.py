"""What a co-simulation records: the recorded beam outputs, the rows of a run, the result.

:data:`RECORDED` is the one list of the recorded beam outputs; the FMI 2.0 names of a
run (:func:`record_names`), the columns of :class:`Recording`, the arrays of
:class:`CoSimResult` and the CSV columns of :meth:`CoSimResult.to_csv` all follow it
(docs/design.md §3–4).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.interface import TABLE, expand
from ..core.validation import check_int
from ..physics.params import PDOParams

__all__ = ["CoSimResult", "Recording", "RECORDED", "record_names", "COUNTER_OUTPUTS"]

Array = NDArray[np.float64]

#: The recorded beam outputs, as FMI 3.0 variables (the per-mode ones are arrays; FMI 2.0
#: has them element by element), in record order; y first: the loops read y and the record
#: in one call. Each is an array of :class:`CoSimResult` (per-mode: one column per mode).
RECORDED = ("y", "x", "xdot", "v", "u_tip", "energy", "energy_injected", "energy_dissipated")
_PER_MODE = {row.name for row in TABLE["ModalBeam"] if row.shape == "modes"}
#: The recorded outputs of the FrequencyCounter (Real ones first, then Integer ones), the
#: last CSV columns of a run with the counter.
COUNTER_OUTPUTS = ("f_osc", "frequency", "valid", "gates")


def record_names(n_modes: int) -> list[str]:
    """FMI 2.0 names of the recorded beam outputs for M = ``n_modes`` (:data:`RECORDED`,
    arrays element by element: y, x[1], …, x[M], xdot[1], …)."""
    scalars = expand("ModalBeam", n_modes)
    return [var.name for name in RECORDED for var in scalars if var.base == name]


@dataclass
class CoSimResult:
    """The recorded co-simulation, one row per communication point tⱼ = j·Ts/k.

    Beam outputs (``y``, ``x``, ``xdot``, ``v``, ``u_tip``, ``energy``, …: :data:`RECORDED`)
    are taken **before** the impulse at tⱼ; ``impulse`` is the value passed to the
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
    #: the FrequencyCounter's outputs per row (:data:`COUNTER_OUTPUTS` → values, read at tⱼ
    #: before its step), or None for a run without the counter
    counter: dict[str, np.ndarray] | None = None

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

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """(name, values) of every CSV column: t, then :data:`RECORDED` element by element,
        the controller's ``b`` and ``impulse`` right after ``y`` (the order of the loop)."""
        out: list[tuple[str, np.ndarray]] = [("t", self.t)]
        for name in RECORDED:
            values = getattr(self, name)
            if name in _PER_MODE:
                out += [(f"{name}[{i + 1}]", col) for i, col in enumerate(values.T)]
            else:
                out.append((name, values))
            if name == "y":
                out += [("b", self.b), ("impulse", self.impulse)]
        if self.counter is not None:
            out += [(name, self.counter[name]) for name in COUNTER_OUTPUTS]
        return out

    def to_csv(self, path: str | Path) -> Path:
        """Write every recorded row (17 significant digits, round-trips doubles)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names, cols = zip(*self.columns(), strict=True)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*cols, strict=True):
                w.writerow([repr(float(c)) if not isinstance(c, np.integer) else int(c)
                            for c in row])
        return path


class Recording:
    """Preallocated rows of a run: beam outputs, controller bit and impulse per row.

    ``rows`` is one array of ``n_rec`` × len(:func:`record_names`), written row by
    row by the loops of both FMI versions; :meth:`result` makes the
    :class:`CoSimResult`. ``by_output``: instead of ``rows``, ``outputs`` holds the
    result's arrays of :data:`RECORDED` (n_rec, or n_rec × M), written by the compiled
    master (no copy at the end).
    """

    def __init__(self, params: PDOParams, n_samples: int, substeps: int,
                 record_every: int, *, counter: bool = False,
                 by_output: bool = False) -> None:
        self.params = params
        self.n = check_int("n_samples", n_samples, 0, 10**9)
        self.k = check_int("substeps", substeps, 1, 10**6)
        self.every = check_int("record_every", record_every, 1, 10**9)
        self.h = params.Ts / self.k
        self.total = self.n * self.k
        n_rec = self.total // self.every + 1
        self.names = record_names(params.n_modes)
        self.n_rec = n_rec
        self.b = np.empty(n_rec, dtype=np.int8)
        self.impulse = np.empty(n_rec)
        #: with the counter: its Real outputs (f_osc, frequency) and Integer ones per row
        self.counter_real = np.empty((n_rec, 2)) if counter else None
        self.counter_int = np.empty((n_rec, 2), dtype=np.int64) if counter else None
        m = params.n_modes
        if by_output:  # the compiled master writes the arrays of the result directly
            self.outputs: dict[str, Array] | None = {
                name: np.empty((n_rec, m) if name in _PER_MODE else n_rec)
                for name in RECORDED}
        else:
            self.outputs = None
            self.rows = np.empty((n_rec, len(self.names)))

    def result(self, messages: list[tuple[str, int, str, str]]) -> CoSimResult:
        m = self.params.n_modes
        arrays: dict[str, Array] = {}
        if self.outputs is not None:
            arrays = self.outputs
        else:
            rec, first = self.rows, 0
            for name in RECORDED:  # the columns of each recorded output, in record order
                if name in _PER_MODE:
                    arrays[name] = rec[:, first:first + m].copy()
                    first += m
                else:
                    arrays[name] = rec[:, first].copy()
                    first += 1
        counter = None
        if self.counter_real is not None and self.counter_int is not None:
            counter = {"f_osc": self.counter_real[:, 0].copy(),
                       "frequency": self.counter_real[:, 1].copy(),
                       "valid": self.counter_int[:, 0].copy(),
                       "gates": self.counter_int[:, 1].copy()}
        return CoSimResult(params=self.params, substeps=self.k, counter=counter,
                           t=np.arange(self.n_rec) * self.every * self.h,
                           b=self.b, impulse=self.impulse, messages=messages,
                           record_every=self.every, **arrays)
