"""The report of one loop run, shared by map, simulate and verify (docs/design.md §4).

Printed as text and returned as the JSON summary: the loop state first (a latched
or chattering loop has no dominant mode), the amplitudes, the dominant mode, the
last bits and, for a physical beam, the results in SI units with the model-validity
warnings of :meth:`pdo_fmu.physics.units.PhysicalBeam.check_validity`.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ...physics.params import PDOParams
from ...studies.analysis import bit_string, dominant_mode, loop_state, steady_amplitude
from ..options import csv_numbers

__all__ = ["loop_summary", "RECORD_BYTES", "check_record"]


#: The most memory a run may record (the whole trajectory: ``map --csv``, the FMU
#: co-simulations; docs/commands.md, "Memory"): above it ``--steps`` is refused, exit 2.
RECORD_BYTES = 2 * 2**30


def check_record(args: argparse.Namespace, per_sample: int, what: str) -> None:
    """Refuse ``--steps`` whose record would pass :data:`RECORD_BYTES` (``per_sample``
    bytes a sample; ``what`` says what is recorded and why)."""
    most = RECORD_BYTES // per_sample - 1
    if args.steps > most:
        raise ValueError(f"--steps = {args.steps} is invalid {what}: allowed --steps <= "
                         f"{most} (the run records {per_sample} bytes per sample, up to "
                         f"{RECORD_BYTES // 2**30} GiB)")


def loop_summary(args: argparse.Namespace, p: PDOParams, x: np.ndarray | None,
                 bits: np.ndarray, extra: dict[str, object], *,
                 amplitudes: np.ndarray | None = None,
                 n_samples: int | None = None) -> dict[str, object]:
    """Loop state, amplitudes, dominant mode and last bits of a run, printed and returned.

    ``x`` and ``bits`` of every sample; or, of a run that kept only its tail (``map``),
    ``amplitudes`` (:func:`steady_amplitude` of its x), the last bits (at least the final
    quarter and 64) and the run's ``n_samples``.
    """
    amp = steady_amplitude(x) if amplitudes is None else np.asarray(amplitudes, dtype=float)
    window = max(1, (len(bits) if n_samples is None else n_samples) // 4)
    state = loop_state(amp, p.zeta, bits[-window:])
    summary = {
        **extra,
        "params": p.summary(),
        "loop_state": state,
        "amplitudes": amp.tolist(),
        "dominant_mode": dominant_mode(amp, state),
        "bits_last_64": bit_string(bits[-64:]),
    }
    summary |= _si_block(args, p, amp)
    dom = summary["dominant_mode"]
    print(f"loop {state}; amplitudes (half peak-to-peak, last quarter): "
          f"{np.array2string(amp, precision=5)}; dominant mode {'-' if dom is None else dom}")
    print(f"last bits: {summary['bits_last_64']}")
    return summary


def _si_block(args: argparse.Namespace, p: PDOParams, amp: np.ndarray) -> dict[str, object]:
    """The results back in SI units, when the loop was given as a physical beam."""
    beam = getattr(args, "physical_beam", None)
    if beam is None:
        return {}
    block = {**beam.summary(p.n_modes), "sampling_period_s": beam.to_seconds(p.Ts),
             "pulse_duration_s": beam.to_seconds(p.pulse_width * p.Ts),
             "amplitudes_m": [float(beam.to_metres(a)) for a in amp],
             "F0": p.F0, "warnings": _validity(args, beam, p, amp)}
    gamma = np.atleast_1d(np.asarray(beam.gamma, dtype=float))
    print(f"physical beam: T = {beam.time_scale:.6g} s per unit of tau, gamma = "
          f"{csv_numbers(gamma.round(12).tolist())}, f_modes = "
          f"{np.array2string(beam.natural_frequencies_hz(p.n_modes), precision=6)} Hz; "
          f"amplitudes {np.array2string(np.array(block['amplitudes_m']), precision=4)} m")
    return {"si": block}


def _validity(args: argparse.Namespace, beam, p: PDOParams, amp: np.ndarray) -> list[str]:
    """The model-validity warnings of an SI run (physics/units.py), each printed as a line.

    The tip amplitude is bounded by Σ|ψᵢ(1)|Aᵢ of the modal amplitudes (eq. (4)).
    """
    import warnings

    from ...core.modes import mode_shapes

    tip = float(np.abs(mode_shapes(1.0, p.n_modes)) @ np.asarray(amp, dtype=float))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = beam.check_validity(p, n_steps=getattr(args, "steps", None),
                                    tip_amplitude=tip)
    del caught  # printed here instead, one line each
    for text in found:
        print(f"warning: {text}", file=sys.stderr)
    return found
