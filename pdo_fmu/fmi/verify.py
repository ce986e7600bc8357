"""Verification of the FMU co-simulation against the closed-form map (docs/design.md §3).

Compared at the sampling instants τₙ: the bits (must be identical), the impulses,
the positions (relative to their largest magnitude) and the velocities after
converting both to the same convention — the FMU outputs are taken before the
pulse at τₙ, so the map's post-pulse vₙ is compared as
:meth:`~pdo_fmu.physics.pdo_map.MapTrajectory.v_pre`.

Every FMU variant is verified the same way: FMI 2.0 (pythonfmu or native) and
native FMI 3.0, plain or clocked (:func:`~pdo_fmu.fmi.master.cosimulate` reads
the version from the files and runs the matching loop). In the clocked variant
the recorded ``impulse`` between two ticks is 0 as in the others (no kick there),
so :func:`compare` applies unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..physics.params import PDOParams
from ..physics.pdo_map import MapTrajectory, iterate_map
from .master import cosimulate
from .recording import CoSimResult

__all__ = ["Verification", "compare", "verify", "TOLERANCE"]

#: Largest accepted relative state deviation over the run (docs/design.md §3).
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Verification:
    """Outcome of one comparison; ``ok`` only with 0 bit mismatches and both deviations ≤ tol."""

    n_samples: int
    substeps: int
    bit_mismatches: int
    first_bit_mismatch: int | None
    impulse_mismatches: int
    max_rel_dx: float
    max_rel_dv: float
    tolerance: float
    ok: bool

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    def report(self) -> str:
        verdict = "AGREE" if self.ok else "DISAGREE"
        first = "" if self.first_bit_mismatch is None else (
            f" (first at sample {self.first_bit_mismatch})")
        return (f"co-simulation vs closed-form map over {self.n_samples} samples "
                f"(k = {self.substeps} substeps): {verdict}\n"
                f"  bit mismatches: {self.bit_mismatches}{first}; impulse mismatches: "
                f"{self.impulse_mismatches}\n"
                f"  max |dx|/max|x| = {self.max_rel_dx:.3e}, max |dv|/max|v| = "
                f"{self.max_rel_dv:.3e} (tolerance {self.tolerance:g})")


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    diff = float(np.max(np.abs(a - b))) if b.size else 0.0
    return diff / scale if scale > 0.0 else diff


def compare(cosim: CoSimResult, traj: MapTrajectory, tol: float = TOLERANCE) -> Verification:
    """Compare a co-simulation with the map trajectory of the same parameters.

    The rows at the sampling instants τₙ are every (k/r)-th recorded row (k =
    ``substeps``, r = ``record_every``, :meth:`CoSimResult.samples`); every other
    recorded row lies between two instants and must carry no impulse.
    """
    s = cosim.samples()
    bits, x, v, imp = cosim.b[s], cosim.x[s], cosim.v[s], cosim.impulse[s]
    n = min(len(bits), len(traj.bits))
    wrong = np.flatnonzero(bits[:n] != traj.bits[:n])
    between = np.delete(cosim.impulse, np.arange(0, len(cosim.impulse), s.step))
    imp_bad = int(np.count_nonzero(imp[:n] != traj.impulse[:n]) + np.count_nonzero(between))
    dx = _rel(x[:n], traj.x[:n])
    dv = _rel(v[:n], traj.v_pre()[:n])
    ok = wrong.size == 0 and imp_bad == 0 and dx <= tol and dv <= tol and n == len(traj.bits)
    return Verification(n_samples=n - 1, substeps=cosim.substeps, bit_mismatches=int(wrong.size),
                        first_bit_mismatch=int(wrong[0]) if wrong.size else None,
                        impulse_mismatches=imp_bad, max_rel_dx=dx, max_rel_dv=dv,
                        tolerance=tol, ok=bool(ok))


def verify(params: PDOParams, n_samples: int, beam_fmu: str | Path, controller_fmu: str | Path,
           *, substeps: int = 1, record_every: int = 1, tol: float = TOLERANCE,
           master: str | None = None) -> tuple[Verification, CoSimResult]:
    """Co-simulate with the FMUs and compare with :func:`~pdo_fmu.physics.pdo_map.iterate_map`.

    ``substeps``, ``record_every`` and ``master`` as for
    :func:`~pdo_fmu.fmi.master.cosimulate`
    (``record_every`` must divide ``substeps``: the sampling rows are compared); the
    FMUs may be of any variant that ``pdo-fmu build`` makes (FMI 2.0, or FMI 3.0 with or
    without clocks), both the same.
    """
    cosim = cosimulate(params, n_samples, beam_fmu, controller_fmu, substeps=substeps,
                       record_every=record_every, master=master)
    return compare(cosim, iterate_map(params, n_samples), tol), cosim
