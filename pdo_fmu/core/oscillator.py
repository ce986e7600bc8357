"""Exact motion of one damped modal oscillator between pulses, eq. (6).

Each mode obeys ẍ + γẋ + ω₀²x = Fᵢ(τ), ω₀ = Ωᵢ². Between pulses the motion is the
free solution, in closed form for any step h and every damping regime; a pulse
ψᵢ(ξa)Jδ(τ − τₙ) jumps the velocity by ψᵢ(ξa)J; a constant force over a step has a
closed form too (docs/model.md §3). The map of eq. (13) needs ρ < 1, which
:class:`pdo_fmu.physics.params.PDOParams` enforces. All functions broadcast over numpy
arrays (one element per mode).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "free_response_coefficients",
    "forced_response_coefficients",
    "propagate",
    "propagate_forced",
    "kick",
    "to_map_coordinates",
    "from_map_coordinates",
    "modal_energy",
    "dissipated_energy",
    "dissipation_form",
]

Array = NDArray[np.float64]


def free_response_coefficients(
    h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array, Array, Array]:
    """Transition matrix Φ(h) of the free oscillator, (x, ẋ)(h) = Φ(h)·(x, ẋ)(0).

    Parameters
    ----------
    h : array_like
        Step length (dimensionless time τ of eq. (3)), h ≥ 0.
    omega0 : array_like
        Undamped angular frequency ω₀ = Ωᵢ² > 0 of each mode.
    gamma : array_like
        Dimensionless damping γ ≥ 0 of eq. (1).

    Returns
    -------
    phi11, phi12, phi21, phi22 : ndarray
        Entries of Φ(h), broadcast over the inputs.
    """
    h = np.asarray(h, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    a = 0.5 * np.asarray(gamma, dtype=float)
    h, w0, a = np.broadcast_arrays(h, w0, a)
    disc = (w0 - a) * (w0 + a)  # ω_d² = ω₀²(1 − ρ²), exact 0 at ρ = 1
    decay = np.exp(-a * h)
    c = np.empty_like(disc)
    s = np.empty_like(disc)
    under = disc > 0.0
    over = disc < 0.0
    crit = ~(under | over)
    if np.any(under):
        w = np.sqrt(disc[under])
        c[under] = decay[under] * np.cos(w * h[under])
        s[under] = decay[under] * np.sin(w * h[under]) / w
    if np.any(crit):
        c[crit] = decay[crit]
        s[crit] = decay[crit] * h[crit]
    if np.any(over):
        w = np.sqrt(-disc[over])
        ho = h[over]
        slow = 0.5 * np.exp(-(a[over] - w) * ho)  # a > w, so this decays
        fast = np.exp(-2.0 * w * ho)
        c[over] = slow * (1.0 + fast)
        s[over] = slow * -np.expm1(-2.0 * w * ho) / w
    return c + a * s, s, -(w0 * w0) * s, c - a * s


def propagate(
    x: ArrayLike, xdot: ArrayLike, h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array]:
    """Free motion of eq. (6) over a step h, exactly.

    Parameters
    ----------
    x, xdot : array_like
        Modal position xᵢ and velocity dxᵢ/dτ at the start of the step.
    h : array_like
        Step length in τ (h ≥ 0; any size, the solution is exact).
    omega0 : array_like
        ω₀ = Ωᵢ² per mode.
    gamma : array_like
        Damping γ of eq. (1).

    Returns
    -------
    x, xdot : ndarray
        State at the end of the step.
    """
    p11, p12, p21, p22 = free_response_coefficients(h, omega0, gamma)
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    return p11 * x + p12 * xdot, p21 * x + p22 * xdot


def forced_response_coefficients(
    h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array]:
    """Response over h to a constant force f from rest: Δx = g₁·f, Δẋ = g₂·f (eq. (6)).

    g₂ = s is the impulse response and g₁ = (1 − Φ₁₁)/ω₀², evaluated without
    cancellation for small h (docs/model.md §3); a segment of the finite pulse
    (docs/model.md §10.1). Under-damped modes only.

    Parameters
    ----------
    h : array_like
        Segment length in τ (h ≥ 0).
    omega0 : array_like
        ω₀ = Ωᵢ² per mode.
    gamma : array_like
        Damping γᵢ of eq. (1) (per mode or one for all).

    Returns
    -------
    g1, g2 : ndarray
        Position and velocity response per unit force.
    """
    h = np.asarray(h, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    g = np.asarray(gamma, dtype=float)
    wd = _damped_frequency(w0, g)
    a = 0.5 * g
    h, w0, a, wd = np.broadcast_arrays(h, w0, a, wd)
    decay = np.exp(-a * h)
    s = decay * np.sin(wd * h) / wd
    half = np.sin(0.5 * wd * h)
    one_minus_p11 = -np.expm1(-a * h) * np.cos(wd * h) + 2.0 * half * half - a * s
    return one_minus_p11 / (w0 * w0), s


def propagate_forced(
    x: ArrayLike, xdot: ArrayLike, h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike,
    force: ArrayLike,
) -> tuple[Array, Array]:
    """Exact motion of eq. (6) over h under a constant modal force fᵢ (``force``).

    See :func:`forced_response_coefficients`; ``force = 0`` is :func:`propagate`.
    """
    p11, p12, p21, p22 = free_response_coefficients(h, omega0, gamma)
    g1, g2 = forced_response_coefficients(h, omega0, gamma)
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    f = np.asarray(force, dtype=float)
    return p11 * x + p12 * xdot + g1 * f, p21 * x + p22 * xdot + g2 * f


def kick(xdot: ArrayLike, psi_a: ArrayLike, impulse: float) -> Array:
    """Velocity jump of a delta pulse: ẋᵢ⁺ = ẋᵢ⁻ + ψᵢ(ξa)·J (eqs. (7)–(8)).

    ``impulse`` is J = −σ F₀ b (eq. (8)), ``psi_a`` the mode shapes at the
    actuation point.
    """
    return np.asarray(xdot, dtype=float) + np.asarray(psi_a, dtype=float) * impulse


def _damped_frequency(omega0: Array, gamma: Array) -> Array:
    a = 0.5 * gamma
    disc = (omega0 - a) * (omega0 + a)
    if np.any(disc <= 0.0):
        rho = np.max(np.broadcast_to(a / omega0, disc.shape))
        raise ValueError(
            f"rho = {float(rho)!r} (gamma/(2*Omega_i^2)) is invalid for map coordinates: "
            "allowed rho < 1 (an under-damped mode)"
        )
    return np.sqrt(disc)


def to_map_coordinates(
    x: ArrayLike, xdot: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array]:
    """(x, ẋ) → (x, v) with v = −(ρx + ẋ/Ω²)/√(1−ρ²) of eq. (13).

    Equivalently v = −(a x + ẋ)/ω_d with a = γ/2 and ω_d = Ω²√(1−ρ²); in (x, v)
    the free motion over Ts is the rotation by 2πf with contraction α of eq. (13).
    """
    w0 = np.asarray(omega0, dtype=float)
    g = np.asarray(gamma, dtype=float)
    wd = _damped_frequency(w0, g)
    x = np.asarray(x, dtype=float)
    return x, -(0.5 * g * x + np.asarray(xdot, dtype=float)) / wd


def from_map_coordinates(
    x: ArrayLike, v: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array]:
    """(x, v) → (x, ẋ), the inverse of :func:`to_map_coordinates`: ẋ = −a x − ω_d v."""
    w0 = np.asarray(omega0, dtype=float)
    g = np.asarray(gamma, dtype=float)
    wd = _damped_frequency(w0, g)
    x = np.asarray(x, dtype=float)
    return x, -0.5 * g * x - wd * np.asarray(v, dtype=float)


def modal_energy(x: ArrayLike, xdot: ArrayLike, omega0: ArrayLike) -> Array:
    """Mechanical energy of each mode, Eᵢ = ½ẋᵢ² + ½ω₀ᵢ²xᵢ² (unit modal mass, ∫ψᵢ² = 1).

    The beam's energy is the sum over modes (the modes are orthogonal in both
    the kinetic and the strain energy).
    """
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    return 0.5 * xdot * xdot + 0.5 * (w0 * x) ** 2


def dissipation_form(
    h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> tuple[Array, Array, Array]:
    """Coefficients of the energy lost to damping over a free step h, as a quadratic form.

    D = γ ∫₀ʰ ẋ(τ)² dτ = q_xx x₀² + q_xv x₀ẋ₀ + q_vv ẋ₀² for the state (x₀, ẋ₀) at
    the start of the step, derived in docs/model.md §7; under-damped modes only.
    """
    h = np.asarray(h, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    g = np.asarray(gamma, dtype=float)
    wd = _damped_frequency(w0, g)
    a = 0.5 * g
    with np.errstate(divide="ignore", invalid="ignore"):
        i0 = np.where(a > 0.0, -np.expm1(-2.0 * a * h) / (2.0 * a), h)
    # ∫₀ʰ e^{cτ} dτ with c = −2a + 2iω_d, written without cancellation for small h
    growth = (np.expm1(-2.0 * a * h) * np.exp(2j * wd * h)
              + 2j * np.sin(wd * h) * np.exp(1j * wd * h))
    ic_is = growth / (-2.0 * a + 2j * wd)
    i_c, i_s = ic_is.real, ic_is.imag
    bx, bv = -w0 * w0 / wd, -a / wd  # B = bx·x₀ + bv·ẋ₀
    q_xx = 0.5 * bx * bx * (i0 - i_c)
    q_xv = bx * bv * (i0 - i_c) + bx * i_s
    q_vv = 0.5 * (1.0 + bv * bv) * i0 + 0.5 * (1.0 - bv * bv) * i_c + bv * i_s
    return g * q_xx, g * q_xv, g * q_vv


def dissipated_energy(
    x: ArrayLike, xdot: ArrayLike, h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike
) -> Array:
    """Energy lost to damping during free motion over h, D = γ ∫₀ʰ ẋ² dτ (closed form).

    See :func:`dissipation_form`.
    """
    q_xx, q_xv, q_vv = dissipation_form(h, omega0, gamma)
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    return q_xx * x * x + q_xv * x * xdot + q_vv * xdot * xdot
