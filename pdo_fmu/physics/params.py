"""Validated parameters of the PDO loop and the derived map constants, eq. (14).

Conventions (docs/design.md §1): dimensionless time τ of eq. (3); the sample ratio
of mode i is fᵢ = ω_d,ᵢ Ts / (2π) with ω_d,ᵢ = Ωᵢ²√(1 − ρᵢ²); given f₁ the
sampling period is Ts = 2π f₁ / ω_d,₁. Then the contraction of eq. (14) is
exactly αᵢ = exp(−γᵢ Ts / 2) for every mode (γᵢ = γ for the paper's single
damping; with one damping per mode, αᵢ differ): the reading of the paper's
"Ts = 1/fs" of docs/model.md §8.1.

Beyond the paper (docs/model.md §10): a finite rectangular pulse of
width δ·Ts (``pulse_width``), one damping γᵢ per mode (``gamma`` a sequence) and a
comparator offset y₀ (``offset``); their defaults (δ = 0, scalar γ, y₀ = 0) give
the paper's map, bit for bit. Noise (docs/model.md §11): thermomechanical force noise
at thermal energy ``kT``, comparator noise, pulse-amplitude noise, drawn from ``seed``
by the counter-based generator of :mod:`pdo_fmu.core.noise`; none by default.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..core.limits import (
    DEFAULTS,
    LIMITS,
    STATE_LIMIT,
    TS_MAX,
    check,
    check_b_pre,
    check_gamma,
    check_L,
    check_map,
    check_position,
    check_seed,
    check_sigma,
    check_Ts,
    default_x0,
    default_xdot0,
    omega_d1,
)
from ..core.modes import cantilever_roots, mode_shapes
from ..core.noise import (
    STREAM_COMPARATOR,
    STREAM_PULSE,
    stream_key,
    thermal_factor_map,
    thermal_stream,
)
from ..core.oscillator import to_map_coordinates
from ..core.validation import check_real, check_real_vector

__all__ = ["PDOParams", "PaperApproximations", "PAPER_F1", "paper_params", "pulse_factor"]

Array = NDArray[np.float64]


class PaperApproximations(NamedTuple):
    """The paper's approximate relations of eq. (16), per mode (index 0 = mode 1).

    ``rho`` is exact (ρᵢ = ρ₁/νᵢ²); ``f``, ``zeta`` and ``alpha`` neglect the
    √(1−ρᵢ²) factors and differ from the exact values by O(ρ₁²).
    """

    nu: Array  #: νᵢ = Ωᵢ/Ω₁ (eq. (15))
    rho: Array  #: ρ₁/νᵢ²
    f: Array  #: νᵢ² f₁
    zeta: Array  #: μᵢ ζ₁ / νᵢ²
    alpha: Array  #: α₁ for every mode


@dataclass(frozen=True)
class PDOParams:
    """One parameter set of the PDO loop (eqs. (8)–(14)), checked on creation.

    Parameters
    ----------
    n_modes : int
        Number of beam modes M, 1 ≤ M ≤ 100.
    gamma : float or sequence of float
        Dimensionless damping γ of eq. (3), 0 ≤ γ < 2Ω₁² ≈ 7.032 (every mode
        under-damped, ρᵢ < 1, which the map of eq. (13) needs): one value for
        every mode (the paper; kept as a float), or one value γᵢ per mode
        (length M, each within the same range; mode i then obeys
        ẍᵢ + γᵢẋᵢ + Ωᵢ⁴xᵢ = Fᵢ, a modal quality factor Qᵢ = Ωᵢ²/γᵢ). Ts from f₁
        uses γ₁.
    f1 : float, optional
        Sample ratio of mode 1, f₁ = ω_d,₁Ts/(2π) (cycles of mode 1 per sample),
        0 < f₁ ≤ ω_d,₁·10⁶/(2π) ≈ 5.6·10⁵ (the largest Ts). Give either ``f1``
        or ``Ts``; with neither, f₁ = 0.19.
    Ts : float, optional
        Sampling period in τ, 0 < Ts ≤ 10⁶.
    L : int
        Extra loop delay, 0 ≤ L ≤ 1000: the pulse at τₙ uses b₍ₙ₋L₋₁₎ (L + 1
        samples of delay in total, Fig. 1).
    sigma : int
        Loop sign σ = ±1 of eq. (8); the impulse is Jₙ = −σ F₀ b₍ₙ₋L₋₁₎.
        The default +1 is the sign that sustains the oscillations of the
        paper's Figs. 4–5 (docs/model.md §8.2, docs/findings/loop-sign.md).
    F0 : float
        Pulse strength F₀ of eq. (8) (impulse per pulse, dimensionless),
        0 ≤ F₀ ≤ 10¹⁰⁰; F₀ = 0 opens the loop (the free beam, e.g. with noise).
    xi_s, xi_a : float
        Sensing and actuation points, 0 < ξ ≤ 1 (1 = tip).
    x0, xdot0 : sequence of float, optional
        Modal positions and velocities at τ₀, after the (absent) pulse at τ₀.
        Defaults: x0 = (1e−3, 0, …), xdot0 = 0.
    b_pre : int
        The bits b₋L … b₋₁ before the start, −1, 0 or +1 (0 = no pulse);
        they drive the pulses at τ₁ … τ_L.
    pulse_width : float
        δ, the duration of each pulse as a fraction of Ts, 0 ≤ δ < 1: the pulse
        starting at τₙ is the force Jₙ/(δTs) on [τₙ, τₙ + δTs), impulse Jₙ.
        0 (default) is the paper's Dirac kick of eq. (8).
    offset : float
        Comparator offset y₀, |y₀| ≤ 10¹⁵⁰: bₙ = sgn(u(ξs, τₙ) − y₀), sgn(0) = +1
        (eq. (10) with a threshold; 0 = the paper's ideal comparator).
    kT : float
        Thermal energy of the force noise on every mode, 0 ≤ kT ≤ 10¹⁰⁰, in the
        units of the energy Σ½(ẋᵢ² + Ωᵢ⁴xᵢ²): white force noise of intensity 2γᵢkT on
        mode i, added as the exact increment of each step, so that ⟨ẋᵢ²⟩ = kT and
        Ωᵢ⁴⟨xᵢ²⟩ = kT (docs/model.md §11.2). 0: none.
    comparator_noise : float
        Standard deviation of a Gaussian added to the sensed deflection before the
        quantiser, bₙ = sgn(u(ξs, τₙ) + eₙ − y₀), 0 ≤ … ≤ 10¹⁵⁰ (§11.3). 0: none.
    pulse_noise : float
        Relative standard deviation of each pulse's strength, F₀(1 + pulse_noise·gₙ)
        with gₙ standard normal, 0 ≤ pulse_noise ≤ 1 (§11.3). 0: none.
    seed : int
        Seed of the noise, 0 ≤ seed ≤ 2⁶⁴ − 1: the draws of sample n depend only on
        (seed, stream, n) (§11.1).

    Raises
    ------
    ValueError
        For any invalid value; the message names the parameter, the value and
        the allowed range.

    Examples
    --------
    >>> p = PDOParams(f1=0.19)
    >>> round(p.Ts, 6), p.f.round(4).tolist()
    (0.339534, [0.19, 1.1907])
    """

    n_modes: int = int(DEFAULTS["n_modes"])
    gamma: float | Sequence[float] = float(DEFAULTS["gamma"])
    f1: float | None = None
    Ts: float | None = None
    L: int = int(DEFAULTS["L"])
    sigma: int = int(DEFAULTS["sigma"])
    F0: float = float(DEFAULTS["F0"])
    xi_s: float = float(DEFAULTS["xi_s"])
    xi_a: float = float(DEFAULTS["xi_a"])
    x0: Sequence[float] | None = None
    xdot0: Sequence[float] | None = None
    b_pre: int = int(DEFAULTS["b_pre"])
    pulse_width: float = float(DEFAULTS["pulse_width"])
    offset: float = float(DEFAULTS["offset"])
    kT: float = float(DEFAULTS["kT"])
    comparator_noise: float = float(DEFAULTS["comparator_noise"])
    pulse_noise: float = float(DEFAULTS["pulse_noise"])
    seed: int = int(DEFAULTS["seed"])

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        m = int(check("n_modes", self.n_modes))
        set_(self, "n_modes", m)
        set_(self, "gamma", _check_gammas(self.gamma, m))
        wd1 = omega_d1(self.gamma if isinstance(self.gamma, float) else self.gamma[0])
        if self.f1 is not None and self.Ts is not None:
            raise ValueError(
                f"f1 = {self.f1!r} and Ts = {self.Ts!r} both given: allowed one of them "
                "(Ts = 2*pi*f1/omega_d1)"
            )
        if self.Ts is not None:
            ts = check_Ts(self.Ts)
            set_(self, "Ts", ts)
            set_(self, "f1", wd1 * ts / (2.0 * math.pi))
        else:
            f1 = DEFAULTS["f1"] if self.f1 is None else self.f1
            # f1 ≤ ω_d,1·Ts_max/(2π): the sampling period stays within check_Ts's range
            f1 = check_real("f1", f1, 0.0, wd1 * TS_MAX / (2.0 * math.pi), lo_open=True)
            set_(self, "f1", f1)
            set_(self, "Ts", 2.0 * math.pi * f1 / wd1)
        set_(self, "L", check_L(self.L))
        set_(self, "sigma", check_sigma(self.sigma))
        set_(self, "F0", float(check_map("F0", self.F0)))  # F₀ = 0: the open loop
        set_(self, "xi_s", check_position("xi_s", self.xi_s))
        set_(self, "xi_a", check_position("xi_a", self.xi_a))
        x0 = default_x0(m) if self.x0 is None else self.x0
        xdot0 = default_xdot0(m) if self.xdot0 is None else self.xdot0
        set_(self, "x0", check_real_vector("x0", _as_sequence("x0", x0), m, STATE_LIMIT))
        set_(self, "xdot0",
             check_real_vector("xdot0", _as_sequence("xdot0", xdot0), m, STATE_LIMIT))
        set_(self, "b_pre", check_b_pre(self.b_pre))
        set_(self, "pulse_width", float(check("pulse_width", self.pulse_width)))
        set_(self, "offset", float(check("offset", self.offset)))
        for name in ("kT", "comparator_noise", "pulse_noise"):
            set_(self, name, float(check_map(name, getattr(self, name))))
        set_(self, "seed", check_seed(self.seed))

    # ----------------------------------------------------------------- modes
    @property
    def per_mode_gamma(self) -> bool:
        """Whether ``gamma`` was given per mode (a tuple) rather than as one float."""
        return not isinstance(self.gamma, float)

    @cached_property
    def gamma_modes(self) -> Array:
        """γᵢ of each mode, shape (M,) (all equal to γ for a scalar ``gamma``)."""
        return np.array(self.gamma) if self.per_mode_gamma else np.full(self.n_modes, self.gamma)

    @property
    def _gamma(self) -> float | Array:
        """γ as the formulas take it: the float (today's operations) or the (M,) array."""
        return self.gamma_modes if self.per_mode_gamma else self.gamma  # type: ignore[return-value]

    @cached_property
    def Omega(self) -> Array:
        """Spatial frequencies Ωᵢ (eq. (5)), shape (M,)."""
        return cantilever_roots(self.n_modes)

    @cached_property
    def omega0(self) -> Array:
        """Undamped angular frequencies ω₀ᵢ = Ωᵢ² (eq. (6))."""
        return self.Omega**2

    @cached_property
    def rho(self) -> Array:
        """Damping ratios ρᵢ = γᵢ/(2Ωᵢ²) (eq. (14))."""
        return self._gamma / (2.0 * self.omega0)

    @cached_property
    def omega_d(self) -> Array:
        """Damped angular frequencies ω_d,ᵢ = Ωᵢ²√(1 − ρᵢ²)."""
        a = 0.5 * self._gamma
        return np.sqrt((self.omega0 - a) * (self.omega0 + a))

    @cached_property
    def psi_s(self) -> Array:
        """ψᵢ(ξs), the sensing projections (eqs. (10)–(11))."""
        return mode_shapes(self.xi_s, self.n_modes)

    @cached_property
    def psi_a(self) -> Array:
        """ψᵢ(ξa), the actuation projections (eqs. (11)–(12))."""
        return mode_shapes(self.xi_a, self.n_modes)

    @property
    def beta(self) -> Array:
        """βᵢ = ψᵢ(ξs)/ψ₁(ξs) (eq. (11); the paper's β is β₂)."""
        return self.psi_s / self.psi_s[0]

    @property
    def mu(self) -> Array:
        """μᵢ = ψᵢ(ξa)/ψ₁(ξa) (eq. (11); the paper's μ is μ₂)."""
        return self.psi_a / self.psi_a[0]

    @property
    def F0_modes(self) -> Array:
        """Modal pulse amplitudes F₀ᵢ = F₀ ψᵢ(ξa) (eq. (12))."""
        return self.F0 * self.psi_a

    # ------------------------------------------------------- map constants
    @cached_property
    def f(self) -> Array:
        """Exact sample ratios fᵢ = ω_d,ᵢ Ts/(2π) (eq. (14), docs/design.md §1)."""
        return self.omega_d * self.Ts / (2.0 * np.pi)

    @cached_property
    def alpha(self) -> Array:
        """Contraction factors αᵢ = exp(−γᵢTs/2) (eq. (14)).

        Equal for all modes with one γ (the paper's α₂ = α₁); with one γᵢ per mode
        αᵢ/α₁ = exp(−(γᵢ − γ₁)Ts/2), so αᵢ = α₁ only where γᵢ = γ₁.
        """
        if self.per_mode_gamma:
            gammas: tuple[float, ...] = self.gamma  # type: ignore[assignment]
            return np.array([math.exp(-0.5 * g * self.Ts) for g in gammas])
        return np.full(self.n_modes, math.exp(-0.5 * self.gamma * self.Ts))

    @cached_property
    def zeta(self) -> Array:
        """Normalised increments ζᵢ = σF₀ᵢ/(Ωᵢ²√(1 − ρᵢ²)) (eq. (14))."""
        return self.sigma * self.F0_modes / self.omega_d

    @cached_property
    def rotation(self) -> NDArray[np.complex128]:
        """αᵢ e^{2πifᵢ}, the free motion over Ts in the complex form of eq. (13)."""
        return self.alpha * np.exp(2j * np.pi * self.f)

    @cached_property
    def pulse_response(self) -> NDArray[np.complex128]:
        """P_δ per mode: z(τₙ₊₁) of the rectangular pulse of unit bit starting at τₙ.

        In the complex coordinates zᵢ = xᵢ + ivᵢ of eq. (13) (λᵢ = −γᵢ/2 + iω_d,ᵢ,
        d = δTs), the force ζ-normalised as ż = λz + iζᵢ/d on [0, d) gives, exactly,

            P_δ = iζᵢ (e^{λTs} − e^{λ(Ts−d)})/(λd) = αᵢe^{2πifᵢ}·iζᵢ·(1 + g(−λd)),

        g(w) = (eʷ − 1)/w − 1 (docs/model.md §10). δ = 0: P₀ = αᵢe^{2πifᵢ}·iζᵢ (the kick).
        """
        return self.rotation * 1j * self.zeta + self.pulse_correction

    @cached_property
    def pulse_correction(self) -> NDArray[np.complex128]:
        """cᵢ = P_δ − αᵢe^{2πifᵢ}·iζᵢ, the middle coefficient of the affine map (0 for δ = 0).

        w₍ₙ₊₁₎ = αR wₙ + cᵢ b₍ₙ₋L₋₁₎ + iζᵢ b₍ₙ₋L₎ (docs/model.md §10); cᵢ = O(δ).
        """
        if self.pulse_width == 0.0:
            return np.zeros(self.n_modes, dtype=complex)
        lam = -0.5 * self.gamma_modes + 1j * self.omega_d
        return self.rotation * 1j * self.zeta * _expm1_ratio_minus_one(
            -lam * self.pulse_width * self.Ts)

    @cached_property
    def pulse_centre_factor(self) -> NDArray[np.complex128]:
        """sᵢ = sinh(λd/2)/(λd/2): the finite pulse acts as a kick iζᵢsᵢ at τₙ + d/2.

        P_δ = e^{λ(Ts − d/2)}·iζᵢsᵢ exactly; sᵢ ≈ sinc(ω_d,ᵢ d/2) for light damping
        (1 for δ = 0). Used by the energy rule (:mod:`pdo_fmu.physics.energy`).
        """
        return pulse_factor(-0.5 * self.gamma_modes + 1j * self.omega_d,
                            self.pulse_width * self.Ts)

    def approximations(self) -> PaperApproximations:
        """The paper's approximations of eq. (16), for comparison with the exact values."""
        nu = self.Omega / self.Omega[0]
        return PaperApproximations(
            nu=nu,
            rho=self.rho[0] / nu**2,
            f=nu**2 * self.f1,
            zeta=self.mu * self.zeta[0] / nu**2,
            alpha=np.full(self.n_modes, self.alpha[0]),
        )

    # ----------------------------------------------------------------- noise
    @property
    def thermal_noise(self) -> bool:
        """Whether the thermal force noise acts: kT > 0 and some γᵢ > 0 (§11.2)."""
        return self.kT > 0.0 and bool(np.any(self.gamma_modes > 0.0))

    @property
    def noisy(self) -> bool:
        """Whether any noise source is on (docs/model.md §11); False: today's map exactly."""
        return self.thermal_noise or self.comparator_noise > 0.0 or self.pulse_noise > 0.0

    @cached_property
    def thermal_factor(self) -> Array:
        """(m₁₁, m₂₁, m₂₂) per mode, shape (3, M): the thermal increment over Ts in (x, v).

        Δxᵢ = m₁₁n₁, Δvᵢ = m₂₁n₁ + m₂₂n₂ for the normal pair (n₁, n₂) of mode i's stream at
        the step's counter: the Cholesky factor of Σ∞ − ΦΣ∞Φᵀ (docs/model.md §11.2).
        """
        return np.array(thermal_factor_map(self.Ts, self.omega0, self.gamma_modes, self.kT))

    @property
    def noise_keys(self) -> tuple[tuple[int, ...], int, int]:
        """The stream keys of the noise: (one per mode for the thermal force, the
        comparator's, the pulse amplitude's) under ``seed`` (:mod:`pdo_fmu.core.noise`)."""
        thermal = tuple(stream_key(self.seed, thermal_stream(i + 1))
                        for i in range(self.n_modes))
        return (thermal, stream_key(self.seed, STREAM_COMPARATOR),
                stream_key(self.seed, STREAM_PULSE))

    # ------------------------------------------------------- initial state
    def initial_map_state(self) -> tuple[Array, Array]:
        """(x, v) at τ₀ (post-pulse) in the coordinates of eq. (13)."""
        return to_map_coordinates(np.array(self.x0), np.array(self.xdot0), self.omega0,
                                  self._gamma)

    def replace(self, **changes: object) -> PDOParams:
        """A copy with some fields changed (f1/Ts: giving one drops the other).

        Changing ``n_modes`` drops x0/xdot0 (defaults for the new M); a per-mode
        ``gamma`` must then be given again (its length is checked against M).
        """
        values = {
            name: getattr(self, name)
            for name in (
                "n_modes", "gamma", "f1", "L", "sigma", "F0", "xi_s", "xi_a", "x0",
                "xdot0", "b_pre", "pulse_width", "offset", "kT", "comparator_noise",
                "pulse_noise", "seed",
            )
        }
        if "Ts" in changes:
            values.pop("f1")
        if "n_modes" in changes:
            values.pop("x0")
            values.pop("xdot0")
        values.update(changes)
        return PDOParams(**values)  # type: ignore[arg-type]

    def summary(self) -> dict[str, object]:
        """Parameters and derived constants as plain JSON-serialisable values."""
        return {
            "n_modes": self.n_modes,
            "gamma": self.gamma if isinstance(self.gamma, float) else list(self.gamma),
            "f1": self.f1,
            "Ts": self.Ts,
            "L": self.L,
            "sigma": self.sigma,
            "F0": self.F0,
            "xi_s": self.xi_s,
            "xi_a": self.xi_a,
            "x0": list(self.x0),
            "xdot0": list(self.xdot0),
            "b_pre": self.b_pre,
            "pulse_width": self.pulse_width,
            "offset": self.offset,
            "kT": self.kT,
            "comparator_noise": self.comparator_noise,
            "pulse_noise": self.pulse_noise,
            "seed": self.seed,
            "Omega": self.Omega.tolist(),
            "gamma_modes": self.gamma_modes.tolist(),
            "omega_d": self.omega_d.tolist(),
            "f": self.f.tolist(),
            "rho": self.rho.tolist(),
            "alpha": self.alpha.tolist(),
            "zeta": self.zeta.tolist(),
            "psi_s": self.psi_s.tolist(),
            "psi_a": self.psi_a.tolist(),
            "pulse_correction": [[c.real, c.imag] for c in self.pulse_correction.tolist()],
        }


def _check_gammas(value: object, n_modes: int) -> float | tuple[float, ...]:
    """γ as a float, or one γᵢ per mode (length M, each 0 ≤ γᵢ < 2Ω₁²) as a tuple."""
    if isinstance(value, (str, bytes)) or np.ndim(value) == 0:  # type: ignore[arg-type]
        return check_gamma(value)
    if np.ndim(value) != 1:  # type: ignore[arg-type]
        raise ValueError(f"gamma = {value!r} is invalid: allowed one finite real number or a "
                         f"sequence of {n_modes} (one per mode)")
    items = list(value)  # type: ignore[call-overload]
    if len(items) != n_modes:
        raise ValueError(f"gamma = {items!r} is invalid: allowed one number or a sequence of "
                         f"exactly n_modes = {n_modes} (one per mode), not {len(items)}")
    return tuple(float(LIMITS["gamma"].check(f"gamma[{k + 1}]", g)) for k, g in enumerate(items))


def _expm1_ratio_minus_one(w: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """g(w) = (eʷ − 1)/w − 1 = Σ_{k≥1} wᵏ/(k+1)!, without cancellation for small |w|."""
    w = np.asarray(w, dtype=complex)
    out = np.empty_like(w)
    small = np.abs(w) < 0.5
    if np.any(small):
        ws = w[small]
        term = np.ones_like(ws)
        total = np.zeros_like(ws)
        for k in range(1, 30):  # |w|^29/30! < 1e-40: converged to rounding
            term = term * ws / (k + 1)
            total = total + term
        out[small] = total
    big = ~small
    if np.any(big):
        wb = w[big]
        out[big] = (np.exp(wb) - 1.0) / wb - 1.0
    return out


def pulse_factor(lam: NDArray[np.complex128], d: float) -> NDArray[np.complex128]:
    """sinh(λd/2)/(λd/2) per mode (1 for d = 0): the finite pulse's equivalent kick at its centre.

    A constant force of impulse 1 on [0, d) moves z = x + iv of eq. (13) as a Dirac
    kick of strength s at d/2: ∫₀ᵈ e^{λ(d−t)} dt/d = e^{λd/2}·s (docs/model.md §10).
    """
    u = 0.5 * np.asarray(lam, dtype=complex) * d
    # sinh(u)/u = e^{−u}(e^{2u} − 1)/(2u) = e^{−u}(1 + g(2u))
    return np.exp(-u) * (1.0 + _expm1_ratio_minus_one(2.0 * u))


def _as_sequence(name: str, value: object) -> Sequence[object]:
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1:  # type: ignore[arg-type]
        raise ValueError(
            f"{name} = {value!r} is invalid: allowed a sequence of finite real numbers"
        )
    return list(value)  # type: ignore[call-overload]


#: The sample ratios of the paper's two cases: Fig. 4 (mode 1 dominates) and Fig. 5
#: (mode 2 dominates from rest; bistable).
PAPER_F1 = {"fig4": 0.19, "fig5": 0.024}


def paper_params(f1: float, x0: Sequence[float] = (0.0, 0.0)) -> PDOParams:
    """The paper's case at sample ratio f₁ (Figs. 4–5): γ = 0.005, ξs = ξa = 1, M = 2.

    With σ = +1 and L = 0 (the sign that sustains the paper's oscillations with
    eq. (8) as printed, docs/model.md), F₀ = 10⁻³, started from ``x0`` (default:
    rest) with zero velocities.
    """
    return PDOParams(n_modes=2, gamma=0.005, f1=f1, xi_s=1.0, xi_a=1.0, sigma=1, L=0,
                     F0=1e-3, b_pre=0, x0=list(x0))
