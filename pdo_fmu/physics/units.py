"""A physical cantilever in SI units ↔ the dimensionless model of eq. (3).

The beam equation EI w'''' + ρA ẅ + c ẇ = f(x, t) (w deflection in m, f force
per length in N/m, c viscous damping per length in N·s/m²) becomes eq. (1) with

    ξ = x/l,   τ = t/T,   T = l²√(ρA/EI),   γ = c l²/√(ρA·EI)          (eq. (3))

and, in this project, the deflection scaled by the beam length, u = w/l, so
that F = f l³/EI. A point pulse of impulse P (N·s) at x_a, f = P δ(x − x_a)
δ(t − tₙ), is then F₀ δ(ξ − ξa) δ(τ − τₙ) with

    F₀ = P l² / (EI · T)                                                (eq. (8))

Mode i rings at Ωᵢ²/(2πT) Hz; its quality factor is Qᵢ = Ωᵢ²/γ (ρᵢ = γ/(2Ωᵢ²)),
so a measured Q of mode 1 gives γ = Ω₁²/Q₁. A sampling frequency fs (Hz) gives
Ts = 1/(fs·T). A rectangular cross-section has A = b h and I = b h³/12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.modes import cantilever_roots
from ..core.validation import check_real
from .params import PDOParams

__all__ = ["PhysicalBeam"]


@dataclass(frozen=True)
class PhysicalBeam:
    """A rectangular silicon-like cantilever in SI units.

    Parameters
    ----------
    length, width, thickness : float
        l, b, h in m (> 0).
    youngs_modulus : float
        E in Pa (> 0).
    density : float
        ρ in kg/m³ (> 0).
    damping : float, optional
        Viscous damping per unit length c in N·s/m² (≥ 0). Give this or ``q_factor``.
    q_factor : float, optional
        Quality factor Q₁ of mode 1, > ½ (mode 1 under-damped: ρ₁ = 1/(2Q₁) < 1).

    Raises
    ------
    ValueError
        Naming the parameter, its value and the allowed range.

    Examples
    --------
    >>> beam = PhysicalBeam(200e-6, 20e-6, 2e-6, 169e9, 2330.0, q_factor=1000.0)
    >>> round(beam.natural_frequencies_hz(1)[0])
    68788
    """

    length: float
    width: float
    thickness: float
    youngs_modulus: float
    density: float
    damping: float | None = None
    q_factor: float | None = None

    def __post_init__(self) -> None:
        for name in ("length", "width", "thickness", "youngs_modulus", "density"):
            object.__setattr__(self, name,
                               check_real(name, getattr(self, name), 0.0, 1e30, lo_open=True))
        if (self.damping is None) == (self.q_factor is None):
            raise ValueError(
                f"damping = {self.damping!r}, q_factor = {self.q_factor!r}: allowed exactly one "
                "of them (c in N*s/m^2, or the quality factor of mode 1)")
        if self.damping is not None:
            object.__setattr__(self, "damping", check_real("damping", self.damping, 0.0, 1e30))
        else:
            object.__setattr__(self, "q_factor",
                               check_real("q_factor", self.q_factor, 0.5, 1e30, lo_open=True))

    # ------------------------------------------------------------- geometry
    @property
    def area(self) -> float:
        """A = b h (m²)."""
        return self.width * self.thickness

    @property
    def inertia(self) -> float:
        """I = b h³/12 (m⁴)."""
        return self.width * self.thickness**3 / 12.0

    @property
    def bending_stiffness(self) -> float:
        """EI (N·m²)."""
        return self.youngs_modulus * self.inertia

    @property
    def mass_per_length(self) -> float:
        """ρA (kg/m)."""
        return self.density * self.area

    @property
    def time_scale(self) -> float:
        """T = l²√(ρA/EI) (s): one unit of τ (eq. (3))."""
        return self.length**2 * math.sqrt(self.mass_per_length / self.bending_stiffness)

    @property
    def gamma(self) -> float:
        """Dimensionless damping γ = c l²/√(ρA·EI) (eq. (3)), or Ω₁²/Q₁."""
        if self.damping is not None:
            return self.damping * self.length**2 / math.sqrt(
                self.mass_per_length * self.bending_stiffness)
        return float(cantilever_roots(1)[0] ** 2) / float(self.q_factor)  # type: ignore[arg-type]

    # ---------------------------------------------------------- conversions
    def natural_frequencies_hz(self, n_modes: int) -> NDArray[np.float64]:
        """Undamped natural frequencies Ωᵢ²/(2πT) of the first modes, in Hz."""
        return cantilever_roots(n_modes) ** 2 / (2.0 * math.pi * self.time_scale)

    def to_tau(self, seconds: float) -> float:
        """A time in s as τ."""
        return seconds / self.time_scale

    def to_seconds(self, tau: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
        """τ as seconds."""
        return tau * self.time_scale

    def to_metres(self, u: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
        """Dimensionless deflection u = w/l as w in m."""
        return u * self.length

    def F0_from_impulse(self, impulse: float) -> float:
        """F₀ = P l²/(EI·T) for a point pulse of impulse P (N·s)."""
        p = check_real("impulse", impulse, 0.0, 1e30, lo_open=True)
        return p * self.length**2 / (self.bending_stiffness * self.time_scale)

    def pdo_params(self, sampling_frequency: float, *, impulse: float | None = None,
                   force: float | None = None, pulse_duration: float | None = None,
                   **loop: object) -> PDOParams:
        """The dimensionless loop for this beam.

        Parameters
        ----------
        sampling_frequency : float
            fs in Hz (> 0); Ts = 1/(fs·T).
        impulse : float, optional
            Impulse per pulse P in N·s; or give ``force`` (N) and ``pulse_duration`` (s),
            P = force·duration (a pulse short against the periods of the modes).
        **loop
            Other PDOParams fields (n_modes, L, sigma, xi_s, xi_a, x0, xdot0, b_pre).
        """
        fs = check_real("sampling_frequency", sampling_frequency, 0.0, 1e30, lo_open=True)
        if impulse is None:
            if force is None or pulse_duration is None:
                raise ValueError("impulse = None is invalid: allowed an impulse in N*s, or "
                                 "both force (N) and pulse_duration (s)")
            impulse = (check_real("force", force, 0.0, 1e30, lo_open=True)
                       * check_real("pulse_duration", pulse_duration, 0.0, 1e30, lo_open=True))
        return PDOParams(gamma=self.gamma, Ts=1.0 / (fs * self.time_scale),
                         F0=self.F0_from_impulse(impulse), **loop)  # type: ignore[arg-type]

    def summary(self, n_modes: int = 2) -> dict[str, object]:
        """Derived SI and dimensionless quantities, JSON-ready."""
        return {"length_m": self.length, "width_m": self.width, "thickness_m": self.thickness,
                "youngs_modulus_Pa": self.youngs_modulus, "density_kg_m3": self.density,
                "damping_Ns_m2": self.damping, "q_factor_mode1": self.q_factor,
                "time_scale_s": self.time_scale, "gamma": self.gamma,
                "natural_frequencies_Hz": self.natural_frequencies_hz(n_modes).tolist()}
