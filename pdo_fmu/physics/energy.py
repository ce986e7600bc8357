r"""Energy balance of the pulses and the loop-sign rule (which modes can grow).

The equations (E1)–(E9) are derived in docs/model.md: the pulse's energy (E1), the
averaged growth (E2)–(E3) and the sign rule (E4) in §7; the finite pulse (E5)–(E6),
damping per mode and the latched loop with a comparator offset (E7)–(E9) in §10. The
evidence that the rule predicts the simulated onset: docs/findings/loop-sign.md.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .params import PDOParams

__all__ = [
    "pulse_energy",
    "loop_phase",
    "growth_indicator",
    "linear_gain",
    "mode_grows",
    "predicted_radius",
    "latch_level",
    "latch_bits",
    "rest_latch_offset",
    "offset_amplitude_factor",
]

Array = NDArray[np.float64]


def pulse_energy(xdot_pre: Array, psi_a: Array, impulse: float) -> Array:
    """Energy injected into each mode by one pulse, exactly: eq. (E1) (docs/model.md §7).

    Equal to ``modal_energy`` after minus before the kick (the position, and so
    the potential energy, does not change).
    """
    xdot_pre = np.asarray(xdot_pre, dtype=float)
    psi_a = np.asarray(psi_a, dtype=float)
    return psi_a * impulse * xdot_pre + 0.5 * (psi_a * impulse) ** 2


def loop_phase(params: PDOParams) -> Array:
    """φᵢ = 2πfᵢ(L + 1), the phase of mode i across the loop delay (radians).

    For a finite pulse (δ > 0) the phase to the pulse centre turned by the phase of
    the pulse factor sᵢ, 2πfᵢ(L + 1 + δ/2) − arg sᵢ, eq. (E6).
    """
    if params.pulse_width > 0.0:
        return (2.0 * np.pi * params.f * (params.L + 1 + 0.5 * params.pulse_width)
                - np.angle(params.pulse_centre_factor))
    return 2.0 * np.pi * params.f * (params.L + 1)


def _pulse_magnitude(params: PDOParams) -> Array | float:
    """|sᵢ| of eq. (E5) (1 for the Dirac kick)."""
    return np.abs(params.pulse_centre_factor) if params.pulse_width > 0.0 else 1.0


def growth_indicator(params: PDOParams) -> Array:
    """σ ψᵢ(ξa) ψᵢ(ξs) sin(2πfᵢ(L+1)) per mode; mode i can grow iff it is > 0 (E4).

    For δ > 0: σψᵢ(ξa)ψᵢ(ξs)|sᵢ| sin φᵢ with φᵢ of eq. (E6).
    """
    g = params.sigma * params.psi_a * params.psi_s * np.sin(loop_phase(params))
    return g * _pulse_magnitude(params) if params.pulse_width > 0.0 else g


def linear_gain(params: PDOParams) -> Array:
    """Gᵢ of eq. (E3) (per-mode αᵢ; (E6) for δ > 0): the mean growth of rᵢ² per sample
    per unit radius."""
    sign = params.sigma * np.sign(params.psi_a * params.psi_s)
    gain = (
        4.0 / np.pi
        * params.alpha
        * np.abs(params.zeta)
        * sign
        * np.sin(loop_phase(params))
    )
    return gain * _pulse_magnitude(params) if params.pulse_width > 0.0 else gain


def mode_grows(params: PDOParams) -> NDArray[np.bool_]:
    """Whether each mode grows from small amplitude when it dominates the sensed signal (E4)."""
    return growth_indicator(params) > 0.0


def predicted_radius(params: PDOParams) -> Array:
    """Single-mode limit-cycle radius rᵢ* = Gᵢ/(1 − αᵢ²) of (E3) (0 where Gᵢ ≤ 0).

    Valid for rᵢ* ≫ |ζᵢ| and for the mode that dominates the bitstream; ``inf``
    for γ = 0 with Gᵢ > 0 (no damping: the amplitude grows without bound).
    """
    gain = np.maximum(linear_gain(params), 0.0)
    loss = 1.0 - params.alpha**2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(gain > 0.0, gain / loss, 0.0)



def latch_level(params: PDOParams) -> float:
    """Y of eq. (E7): the sensed deflection of the constant-bit (+1) fixed point of the map."""
    w = (params.pulse_correction + 1j * params.zeta) / (1.0 - params.rotation)
    return float(params.psi_s @ w.real)


def latch_bits(params: PDOParams) -> list[int]:
    """The constant bits b = ±1 whose latched state is self-consistent (E7), with the offset.

    b is self-consistent iff sgn(b·Y − y₀) = b (sgn(0) = +1); an empty list means the
    loop cannot latch.
    """
    y = latch_level(params)
    return [b for b in (1, -1) if (1 if b * y - params.offset >= 0.0 else -1) == b]


def rest_latch_offset(params: PDOParams, n_steps: int) -> float:
    """R of eq. (E8): from rest, an offset |y₀| > R keeps the loop latched for n_steps samples.

    R = −minₙ Σᵢ ψᵢ(ξs) Re Wᵢ,ₙ over n = 0 … n_steps, at least 0 (docs/model.md §10.3).
    """
    n = np.arange(n_steps + 1)[:, None]
    rot = params.rotation
    # the kick part iζb enters wₙ with the pulse, the rest c b one sample later
    w = (1j * params.zeta * (1.0 - rot**n)
         + params.pulse_correction * (1.0 - rot ** np.maximum(n - 1, 0))) / (1.0 - rot)
    return float(max(0.0, -(w.real @ params.psi_s).min()))


def offset_amplitude_factor(q: float | Array) -> Array:
    """u of eq. (E9): the limit-cycle radius with an offset over the radius without it.

    ``q`` is y₀ over the sensed amplitude ψᵢ(ξs)rᵢ* at y₀ = 0; ``nan`` where |q| > ½
    (the oscillation cannot be sustained; the loop latches).
    """
    q = np.asarray(q, dtype=float)
    disc = 1.0 - 4.0 * q * q
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0.0, np.sqrt(0.5 * (1.0 + np.sqrt(np.maximum(disc, 0.0)))),
                        np.nan)
