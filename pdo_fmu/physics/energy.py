r"""Energy balance of the pulses and the loop-sign rule (which modes can grow).

Derivation (docs/design.md §1, README "Loop sign")
---------------------------------------------
Mode i has the energy Eᵢ = ½ẋᵢ² + ½Ωᵢ⁴xᵢ² (unit modal mass). A pulse at τₙ
changes only the velocity, ẋᵢ⁺ = ẋᵢ⁻ + ψᵢ(ξa)Jₙ, so the energy it injects is
exactly

    ΔEᵢ = ψᵢ(ξa) Jₙ ẋᵢ⁻ + ½ ψᵢ(ξa)² Jₙ²,       Jₙ = −σF₀ b₍ₙ₋L₋₁₎ .      (E1)

In the coordinates of eq. (13), zᵢ = xᵢ + i vᵢ = rᵢ e^{iθᵢ}, the same pulse is
vᵢ⁺ = vᵢ⁻ + ζᵢ b₍ₙ₋L₋₁₎ and the free motion contracts rᵢ² by exactly α² per
sample; ½Ωᵢ⁴rᵢ² is the energy to O(ρᵢ). Per pulse, exactly,

    Δ(rᵢ²) = 2 ζᵢ b₍ₙ₋L₋₁₎ vᵢ⁻ + ζᵢ² .                                      (E2)

Suppose mode i dominates the sensed signal, so b₍ₙ₋L₋₁₎ =
sgn(ψᵢ(ξs)) sgn(cos θᵢ,₍ₙ₋L₋₁₎). Between that sample and the pulse L + 1 samples
later the phase advances by φᵢ = 2πfᵢ(L + 1), so vᵢ⁻ ≈ α rᵢ sin(θ + φᵢ) with
rᵢ the radius after the previous pulse (rᵢ changes little over L samples).
Averaged over the phase θ (the bit pattern of a PDO is not locked to the
oscillation), ⟨sin(θ + φ) sgn(cos θ)⟩ = (2/π) sin φ, and the net change per
sample, damping included, is

    ⟨Δ(rᵢ²)⟩ = −(1 − α²) rᵢ² + Gᵢ rᵢ + ζᵢ²,
    Gᵢ = (4/π) α |ζᵢ| · σ sgn(ψᵢ(ξa) ψᵢ(ξs)) sin(2πfᵢ(L + 1)).        (E3)

The linear term decides: mode i grows from small amplitude and settles on a
limit cycle of radius rᵢ* ≈ Gᵢ/(1 − α²) iff

    σ ψᵢ(ξa) ψᵢ(ξs) sin(2π fᵢ (L + 1)) > 0 .                                (E4)

Otherwise the pulses remove energy (the "reverse mode" of the paper's [12])
and the mode stays at the ζ-level set by the last term. At the tip
(ψᵢ(1)² = 4 > 0) and L = 0, (E4) is σ sin(2πfᵢ) > 0: in the oversampled range
0 < f₁ < ½ only σ = +1 sustains mode 1. With physical energy (E1) instead of
rᵢ² the phase φᵢ gains the O(ρᵢ) shift arcsin ρᵢ; ρ₁ ≈ 7·10⁻⁴ in the paper.

Per-mode damping and the finite pulse (issue #12, docs/model.md §10)
-------------------------------------------------------------------
With one γᵢ per mode the free motion contracts rᵢ² by αᵢ² = exp(−γᵢTs) per
sample: α → αᵢ in (E3), and rᵢ* = Gᵢ/(1 − αᵢ²). The sign rule (E4) does not
depend on the damping.

A rectangular pulse of width d = δTs starting at τₙ moves zᵢ exactly as a Dirac
kick iζᵢsᵢ at the pulse centre τₙ + d/2 (λᵢ = −γᵢ/2 + iω_d,ᵢ):

    ∫₀ᵈ e^{λ(d−t)} dt/d = e^{λd/2} sᵢ,     sᵢ = sinh(λᵢd/2)/(λᵢd/2),            (E5)

so (E2) holds with ζᵢ → ζᵢsᵢ and the phase of the loop is measured to the centre
and turned by the phase of sᵢ (Re(conj(z) iζs) = |ζs| r sin(θ − arg s)):

    φᵢ = 2πfᵢ(L + 1 + δ/2) − arg sᵢ,   Gᵢ = (4/π) αᵢ |ζᵢsᵢ| σ sgn(ψᵢ(ξa)ψᵢ(ξs)) sin φᵢ .  (E6)

For light damping sᵢ ≈ sinc(ω_d,ᵢd/2) is real: |sᵢ| < 1 (the pulse's spectrum
rolls off at the mode), and sᵢ < 0 (arg sᵢ = π, the band flips) where the pulse
is longer than one period of the mode, fᵢδ > 1. δ = 0 gives sᵢ = 1 and (E3)–(E4).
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
]

Array = NDArray[np.float64]


def pulse_energy(xdot_pre: Array, psi_a: Array, impulse: float) -> Array:
    """Energy injected into each mode by one pulse, exactly: eq. (E1) above.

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

