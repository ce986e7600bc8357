"""A physical cantilever in SI units ↔ the dimensionless model of eq. (3).

The conversion is (N1)–(N3) of docs/model.md §1: u = w/l, τ = t/T with
T = l²√(ρA/EI), F₀ = Pl²/(EI·T) for a pulse of impulse P (N·s), Ts = 1/(fs·T); a quality
factor gives γ = Ω₁²/Q₁, one Qᵢ per mode γᵢ = Ωᵢ²/Qᵢ (docs/model.md §10.2); a pulse of
duration d (s) is the finite pulse of width δ = d·fs. A rectangular section has A = bh
and I = bh³/12.

Validity (:meth:`PhysicalBeam.check_validity`): a tip amplitude above
``TIP_AMPLITUDE_LIMIT``, a pulse longer than ``PULSE_PERIOD_LIMIT`` and a run shorter
than ``DECAY_TIMES_MIN`` leave the model's assumptions (linear beam, short pulse, steady
state) and get a :class:`ModelValidityWarning`, never a refusal; why each limit is where
it is: docs/commands.md, "Validity warnings".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.limits import F0_MAX, TS_MAX, Limit
from ..core.modes import cantilever_roots
from ..core.validation import check_real
from .params import PDOParams

__all__ = ["PhysicalBeam", "ModelValidityWarning", "TIP_AMPLITUDE_LIMIT",
           "PULSE_PERIOD_LIMIT", "DECAY_TIMES_MIN", "SI_INPUTS", "SI_DERIVED", "BOLTZMANN"]

#: Largest tip amplitude of the linear beam, as a fraction of the length (0.7 % curvature error).
TIP_AMPLITUDE_LIMIT = 0.05
#: Largest pulse duration in periods of the highest modelled mode, δ·f_M, of a "short" pulse.
PULSE_PERIOD_LIMIT = 0.1
#: Fewest decay times 2/γᵢ (of the slowest-decaying mode) a run should cover.
DECAY_TIMES_MIN = 5.0

_POSITIVE = Limit(0.0, 1e30, lo_open=True)
_NONNEG = Limit(0.0, 1e30)
#: The inputs of a physical beam by name, with their ranges: the CLI's SI options and the
#: SI keys of a study's ``[base]`` (``c`` or ``Q``; ``impulse``, or ``force`` with
#: ``pulse_duration``; :meth:`PhysicalBeam.pdo_params`).
SI_INPUTS: dict[str, Limit] = {
    "length": _POSITIVE, "width": _POSITIVE, "thickness": _POSITIVE, "E": _POSITIVE,
    "density": _POSITIVE, "c": _NONNEG, "Q": Limit(0.5, 1e30, lo_open=True), "fs": _POSITIVE,
    "impulse": _POSITIVE, "force": _POSITIVE, "pulse_duration": _NONNEG,
    "temperature": _NONNEG,
}
#: The loop parameters a physical beam determines (refused together with one, eq. (3)).
SI_DERIVED = ("gamma", "f1", "Ts", "F0")
#: Boltzmann's constant k_B (J/K, exact in the SI since 2019).
BOLTZMANN = 1.380649e-23


class ModelValidityWarning(UserWarning):
    """A result outside the model's assumptions (linear beam, short pulse, steady state).

    Issued by :meth:`PhysicalBeam.check_validity`; ``pdo-fmu`` prints each as a
    ``warning:`` line and lists them under ``"warnings"`` in its JSON summary.
    """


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
    q_factor : float or sequence of float, optional
        Quality factor Q₁ of mode 1, > ½ (mode 1 under-damped: ρ₁ = 1/(2Q₁) < 1),
        giving one γ = Ω₁²/Q₁ for every mode; or one Qᵢ per mode (each > ½), giving
        γᵢ = Ωᵢ²/Qᵢ (the loop's n_modes must then equal their number).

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
    q_factor: float | Sequence[float] | None = None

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
        elif isinstance(self.q_factor, (str, bytes)) or np.ndim(self.q_factor) == 0:
            object.__setattr__(self, "q_factor",
                               check_real("q_factor", self.q_factor, 0.5, 1e30, lo_open=True))
        else:
            qs = list(self.q_factor)  # type: ignore[arg-type]
            if not qs or np.ndim(self.q_factor) != 1:
                raise ValueError(f"q_factor = {self.q_factor!r} is invalid: allowed one number "
                                 "or one per mode")
            object.__setattr__(self, "q_factor", tuple(
                check_real(f"q_factor[{k + 1}]", q, 0.5, 1e30, lo_open=True)
                for k, q in enumerate(qs)))
        self._check_scales()

    def _check_scales(self) -> None:
        """The derived scales (A, I, EI, ρA, T, γ) as finite, non-zero doubles.

        Each input is within (0, 1e30], but their products may still leave double precision
        (``length = 1e-300``: T underflows to 0, then 1/T divides by zero); the input
        farthest from 1 in decades is named.
        """
        names = ("length", "width", "thickness", "youngs_modulus", "density")
        try:
            scales = {"A = b*h": self.area, "I = b*h^3/12": self.inertia,
                      "E*I": self.bending_stiffness, "rho*A": self.mass_per_length,
                      "T = l^2*sqrt(rho*A/(E*I))": self.time_scale}
            if self.damping is not None:
                scales["gamma = c*l^2/sqrt(rho*A*E*I)"] = self.gamma  # type: ignore[assignment]
            bad = next((f"{k} = {v!r}" for k, v in scales.items() if not math.isfinite(v)
                        or (v == 0.0 and not k.startswith("gamma"))), None)
        except (OverflowError, ZeroDivisionError) as err:
            bad = f"derived scales cannot be computed ({err})"
        if bad is None:
            return
        worst = max(names, key=lambda n: abs(math.log10(getattr(self, n))))
        given = ", ".join(f"{n} = {getattr(self, n)!r}" for n in names if n != worst)
        raise ValueError(
            f"{worst} = {getattr(self, worst)!r} is invalid with {given}: the beam's {bad}, "
            "outside double precision; allowed inputs whose derived scales A, I, E*I, rho*A, "
            "T (and gamma) are finite and non-zero")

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
    def gamma(self) -> float | tuple[float, ...]:
        """Dimensionless damping γ = c l²/√(ρA·EI) (eq. (3)), or Ω₁²/Q₁.

        With one Qᵢ per mode: the tuple γᵢ = Ωᵢ²/Qᵢ (eq. (6) with one damping per mode).
        """
        if self.damping is not None:
            return self.damping * self.length**2 / math.sqrt(
                self.mass_per_length * self.bending_stiffness)
        if isinstance(self.q_factor, tuple):
            w2 = cantilever_roots(len(self.q_factor)) ** 2
            return tuple(float(w) / q for w, q in zip(w2, self.q_factor, strict=True))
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
        with np.errstate(all="ignore"):  # out of range: refused by the caller
            return float(np.float64(p) * self.length**2
                         / (self.bending_stiffness * self.time_scale))

    def kT_from_temperature(self, temperature: float) -> float:
        """The dimensionless thermal energy kT = k_B Θ l/(EI) of a temperature Θ in K.

        The energy unit of eq. (3) is EI/l (docs/model.md §11.2, (T7)); the losses enter
        through γᵢ = Ωᵢ²/Qᵢ, the modal mass is ρAl for every mode.
        """
        theta = check_real("temperature", temperature, 0.0, 1e30)
        return BOLTZMANN * theta * self.length / self.bending_stiffness

    def pdo_params(self, sampling_frequency: float, *, impulse: float | None = None,
                   force: float | None = None, pulse_duration: float | None = None,
                   temperature: float | None = None, **loop: object) -> PDOParams:
        """The dimensionless loop for this beam.

        Parameters
        ----------
        sampling_frequency : float
            fs in Hz (> 0); Ts = 1/(fs·T).
        impulse : float, optional
            Impulse per pulse P in N·s; or give ``force`` (N) and ``pulse_duration`` (s),
            P = force·duration.
        pulse_duration : float, optional
            Duration d of each pulse in s, 0 ≤ d < 1/fs: the finite pulse of width
            δ = d·fs (docs/model.md §10.1; the force P/d for the time d). Without it the pulse is
            the paper's kick (δ = 0).
        temperature : float, optional
            Temperature Θ in K (≥ 0) of the thermomechanical noise: kT of
            :meth:`kT_from_temperature` (docs/model.md §11.2). Not together with ``kT``.
        **loop
            Other PDOParams fields (n_modes, L, sigma, xi_s, xi_a, x0, xdot0, b_pre, offset,
            kT, comparator_noise, pulse_noise, seed).

        Raises
        ------
        ValueError
            A pulse_duration not shorter than the sampling period 1/fs (naming both);
            both impulse and force given, or neither (nor force with pulse_duration);
            both temperature and kT given.
        """
        if temperature is not None:
            if "kT" in loop:
                raise ValueError(f"kT = {loop['kT']!r} is invalid with temperature = "
                                 f"{temperature!r} K: allowed one of them (the temperature "
                                 "gives kT = k_B*T*l/(EI))")
            loop["kT"] = self.kT_from_temperature(temperature)
        fs = check_real("sampling_frequency", sampling_frequency, 0.0, 1e30, lo_open=True)
        width = 0.0
        if pulse_duration is not None:
            d = check_real("pulse_duration", pulse_duration, 0.0, 1e30)
            if not d * fs < 1.0:
                raise ValueError(
                    f"pulse_duration = {d!r} s is invalid with sampling_frequency = {fs!r} Hz: "
                    f"allowed 0 <= pulse_duration < 1/fs = {1.0 / fs!r} s (a pulse ends before "
                    "the next one starts)")
            width = d * fs
        if impulse is not None and force is not None:  # one would be silently ignored
            raise ValueError(f"force = {force!r} N is invalid with impulse = {impulse!r} N*s: "
                             "allowed one of them (the impulse is force*pulse_duration)")
        if impulse is None:
            if force is None or pulse_duration is None:
                raise ValueError("impulse = None is invalid: allowed an impulse in N*s, or "
                                 "both force (N) and pulse_duration (s)")
            impulse = (check_real("force", force, 0.0, 1e30, lo_open=True)
                       * check_real("pulse_duration", pulse_duration, 0.0, 1e30, lo_open=True))
        if "pulse_width" in loop and width:
            raise ValueError(f"pulse_width = {loop['pulse_width']!r} is invalid with "
                             f"pulse_duration = {pulse_duration!r} s: allowed one of them")
        if width:
            loop["pulse_width"] = width
        t = self.time_scale
        ts = 1.0 / (fs * t) if fs * t > 0.0 else math.inf
        if not 0.0 < ts <= TS_MAX:  # fs*T under- or overflowed, or a period beyond TS_MAX
            raise ValueError(
                f"sampling_frequency = {fs!r} Hz is invalid with this beam (T = {t:.6g} s): it "
                f"gives Ts = 1/(fs*T) = {ts!r}; allowed fs >= {1.0 / (TS_MAX * t):.6g} Hz "
                f"(0 < Ts <= {TS_MAX:g})")
        f0 = self.F0_from_impulse(impulse)
        if not 0.0 < f0 <= F0_MAX:
            raise ValueError(
                f"impulse = {impulse!r} N*s is invalid with this beam: it gives F0 = "
                f"P*l^2/(E*I*T) = {f0!r}; allowed 0 < F0 <= {F0_MAX:g}, an impulse up to "
                f"{F0_MAX * self.bending_stiffness * t / self.length**2:.6g} N*s")
        return PDOParams(gamma=self.gamma, Ts=ts, F0=f0, **loop)  # type: ignore[arg-type]

    def check_validity(self, params: PDOParams, *, n_steps: int | None = None,
                       tip_amplitude: float | None = None, warn: bool = True) -> list[str]:
        """Where a run leaves the model's assumptions (module docstring); warnings only.

        Parameters
        ----------
        params : PDOParams
            The loop (e.g. from :meth:`pdo_params`).
        n_steps : int, optional
            Samples of the run: checks that it covers ``DECAY_TIMES_MIN`` decay times.
        tip_amplitude : float, optional
            Largest tip deflection |u(1)| of the run (dimensionless, u = w/l): checked
            against ``TIP_AMPLITUDE_LIMIT``.
        warn : bool
            Issue each finding as a :class:`ModelValidityWarning` (default).

        Returns
        -------
        list of str
            One message per finding (empty: within the assumptions).
        """
        found = []
        if tip_amplitude is not None and abs(tip_amplitude) > TIP_AMPLITUDE_LIMIT:
            found.append(
                f"tip amplitude {abs(tip_amplitude) * self.length:.3g} m is "
                f"{abs(tip_amplitude):.3g} times the length {self.length:.3g} m, above "
                f"{TIP_AMPLITUDE_LIMIT:g}: the linear Euler-Bernoulli beam (small slopes, "
                "curvature error ~1.5*slope^2) may not hold")
        periods = params.pulse_width * float(params.f[-1])
        if periods > PULSE_PERIOD_LIMIT:
            t_mode = 2.0 * math.pi / float(params.omega_d[-1]) * self.time_scale
            found.append(
                f"pulse duration {params.pulse_width * params.Ts * self.time_scale:.3g} s is "
                f"{periods:.3g} periods ({t_mode:.3g} s) of mode {params.n_modes}, the highest "
                f"modelled, above {PULSE_PERIOD_LIMIT:g}: the pulse is not short against it "
                "(not a kick; the map still integrates it exactly)")
        if n_steps is not None:
            g_min = float(params.gamma_modes.min())
            covered = n_steps * params.Ts * g_min / 2.0
            if covered < DECAY_TIMES_MIN:
                found.append(
                    f"the run covers {covered:.4g} decay times 2/gamma_i of the slowest-"
                    f"decaying mode ({n_steps} samples of {params.Ts * self.time_scale:.3g} s), "
                    f"fewer than {DECAY_TIMES_MIN:g}: the result may not be the steady state "
                    "(more --steps)")
        if warn:
            for text in found:
                warnings.warn(text, ModelValidityWarning, stacklevel=2)
        return found

    def summary(self, n_modes: int = 2) -> dict[str, object]:
        """Derived SI and dimensionless quantities, JSON-ready."""
        return {"length_m": self.length, "width_m": self.width, "thickness_m": self.thickness,
                "youngs_modulus_Pa": self.youngs_modulus, "density_kg_m3": self.density,
                "damping_Ns_m2": self.damping,
                "q_factor_mode1": (self.q_factor[0] if isinstance(self.q_factor, tuple)
                                   else self.q_factor),
                "q_factors": (list(self.q_factor) if isinstance(self.q_factor, tuple)
                              else None),
                "time_scale_s": self.time_scale,
                "gamma": list(self.gamma) if isinstance(self.gamma, tuple) else self.gamma,
                "natural_frequencies_Hz": self.natural_frequencies_hz(n_modes).tolist()}
