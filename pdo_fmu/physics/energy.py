r"""Energy balance of the pulses and the loop-sign rule (which modes can grow).

Derivation (docs/design.md §1, docs/findings/loop-sign.md)
----------------------------------------------------------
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

Per-mode damping and the finite pulse (docs/model.md §10)
--------------------------------------------------------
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

The latched loop and the comparator offset
------------------------------------------
With a constant bit b the map is a contracting affine map with the fixed point
wᵢ* = (cᵢ + iζᵢ) b/(1 − αᵢe^{2πifᵢ}) (cᵢ = 0 for the kick), where the sensed
deflection is y* = b·Y,

    Y = Σᵢ ψᵢ(ξs) Re[(cᵢ + iζᵢ)/(1 − αᵢe^{2πifᵢ})]                              (E7)

(for the kick and one mode, −(ζ/2)ψ(ξs) cot(πf) for γ → 0: the static deflection
of the mean force). The latched state b is self-consistent, and then stable (the
map contracts), iff sgn(bY − y₀) = b: with y₀ = 0 only where Y and b agree, and
for |y₀| > |Y| always (b = −sgn y₀). A comparator offset above the latch level |Y|
therefore gives every loop a stable latched state: started from rest, where the
first bits are −sgn(y₀) and the pulse train cannot lift u(ξs) past y₀, the loop
never starts; a running oscillation of amplitude A ≫ |y₀| keeps going. From rest
(x = ẋ = 0, b_pre = 0) the constant train b = −sgn y₀ gives wₙ = b Wₙ, Wₙ the partial
sums of (E7)'s series (the c part one sample late), so the loop stays latched iff

    |y₀| > R = −minₙ Σᵢ ψᵢ(ξs) Re Wᵢ,ₙ      (R ≥ |Y|: the ring-up overshoots)      (E8)

(strictly for y₀ > 0; y₀ = −R still latches, sgn(0) = +1).

A running oscillation of mode i with the offset: the bit is sgn(cos θ − q') with
q' = y₀/(ψᵢ(ξs) rᵢ), and ⟨sin(θ + φ) sgn(cos θ − q')⟩ = (2/π) sin φ √(1 − q'²),
so Gᵢ → Gᵢ√(1 − q'²). With q = y₀/(ψᵢ(ξs) rᵢ*(0)) (the offset over the sensed
amplitude at y₀ = 0) the limit cycle u = rᵢ*(y₀)/rᵢ*(0) solves u⁴ − u² + q² = 0:

    u = √((1 + √(1 − 4q²))/2)   for |q| ≤ ½,   no oscillation for |q| > ½.      (E9)

The oscillation shrinks only by 1 − u ≈ q²/2 (2 % at q = 0.2) and then stops at
half its amplitude: beyond |q| = ½ only the latched state remains.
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

    The sensed deflection of the constant unit-bit pulse train from rest at its
    samples, y = Σψᵢ(ξs)Re Wᵢ,ₙ with Wₙ = Σₖ₌₀ⁿ⁻¹ (αR)ᵏ iζ + Σₖ₌₀ⁿ⁻² (αR)ᵏ c (the part c
    of a finite pulse arrives one sample after its start; every shift by the L + 1
    delay and b_pre = 0 drops out), and R = −min over n = 0 … n_steps (≥ 0).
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
