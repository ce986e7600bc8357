"""The modal beam with delta-kick or finite-pulse input, as stepped by the ``ModalBeam`` FMU.

State: modal positions xᵢ and velocities ẋᵢ (eq. (6)). One step of length h:
apply the current impulse J as a velocity jump ẋᵢ += ψᵢ(ξa)J (eqs. (7)–(8)),
then the exact free motion over h (:mod:`pdo_fmu.core.oscillator`). Outputs are
read at communication points, **before** the impulse of that point
(docs/design.md §2).

With ``pulse_duration`` d > 0 (docs/model.md §10.1) an impulse J does not jump the velocity:
it starts a rectangular force J/d on [t, t + d) (modal force ψᵢ(ξa)J/d) that the
steps integrate exactly (:func:`~pdo_fmu.core.oscillator.forced_response_coefficients`),
across as many steps as it spans; a pulse ending inside a step is split there. The
state then also holds the active pulse's force and the time it has left. An impulse
arriving while a pulse still acts is refused.

Each mode may have its own damping γᵢ (``gamma`` a scalar or one value per mode).

Thermal noise (``kT`` > 0, docs/model.md §11.2, §11.4): after the motion of step m (1-based,
counted in the state as ``steps``) each mode i adds the exact Gaussian increment of that
step, (Δx, Δẋ) = (l₁₁n₁, l₂₁n₁ + l₂₂n₂) with (n₁, n₂) the pair of counter m of stream
256 + i under ``seed`` (:mod:`pdo_fmu.core.noise`): with steps of Ts (k = 1) the map's
increment of sample m, with Ts/k the exact increment of each shorter step.

The per-step work is plain Python floats (the FMU steps one sample at a time,
where numpy's per-call overhead would dominate); the transition coefficients
come from :mod:`pdo_fmu.core.oscillator` and are cached per segment length.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .limits import (
    FMU_NOISE_LIMITS,
    IMPULSE_LIMIT,
    LIMITS,
    PROFILE_POINTS,
    STATE_LIMIT,
    check,
    check_gamma,
    check_position,
)
from .modes import cantilever_roots, mode_shapes
from .noise import normal_pairs, stream_key, thermal_factor, thermal_stream
from .oscillator import (
    dissipation_form,
    forced_response_coefficients,
    free_response_coefficients,
)
from .validation import check_int, check_real, check_real_vector

__all__ = ["BeamModel", "PROFILE_POINTS"]

_CACHE_SIZE = 8


class BeamModel:
    """M damped modal oscillators of the cantilever, kicked at ξa and sensed at ξs.

    Parameters
    ----------
    n_modes : int
        Number of modes M (1 … 100).
    gamma : float or sequence of float
        Damping γ, 0 ≤ γ < 2Ω₁² (eq. (3)): one for every mode, or γᵢ per mode
        (M values, each in that range).
    xi_s, xi_a : float
        Sensing and actuation points, 0 < ξ ≤ 1.
    x0, xdot0 : sequence of float
        Modal state at the start time.
    pulse_duration : float
        Duration d of the force an impulse starts, 0 ≤ d ≤ 10⁶ (0: the delta kick).
    kT : float
        Thermal energy of the force noise, 0 ≤ kT ≤ 10¹⁰⁰ (0: none; docs/model.md §11.2).
    seed : int
        Seed of the thermal noise, 0 … 2³¹ − 1 (docs/model.md §11.1).

    Raises
    ------
    ValueError
        Naming the parameter, its value and the allowed range.
    """

    def __init__(
        self,
        n_modes: int,
        gamma: float | Sequence[float],
        xi_s: float,
        xi_a: float,
        x0: Sequence[float],
        xdot0: Sequence[float],
        pulse_duration: float = 0.0,
        kT: float = 0.0,
        seed: int = 0,
    ) -> None:
        m = int(check("n_modes", n_modes))
        self.kT = float(FMU_NOISE_LIMITS["kT"].check("kT", kT))
        self.seed = int(FMU_NOISE_LIMITS["seed"].check("seed", seed))
        self.n_modes = m
        self.gamma = _check_gammas(gamma, m)
        self.pulse_duration = float(check("pulse_duration", pulse_duration))
        self.xi_s = check_position("xi_s", xi_s)
        self.xi_a = check_position("xi_a", xi_a)
        self.x = list(check_real_vector("x0", x0, m, STATE_LIMIT))
        self.xdot = list(check_real_vector("xdot0", xdot0, m, STATE_LIMIT))
        omega = cantilever_roots(m)
        self._omega0_arr = omega**2
        self.omega0 = self._omega0_arr.tolist()
        self._gamma_arr = np.array(self.gamma)
        a = 0.5 * self._gamma_arr
        self._omega_d_list = np.sqrt((self._omega0_arr - a) * (self._omega0_arr + a)).tolist()
        self.psi_s = mode_shapes(self.xi_s, m).tolist()
        self.psi_a = mode_shapes(self.xi_a, m).tolist()
        self.psi_tip = mode_shapes(1.0, m).tolist()
        self.psi_profile = mode_shapes(np.array(PROFILE_POINTS), m).T.tolist()  # [k][i]
        self.energy_injected = 0.0
        self.energy_dissipated = 0.0
        self.pulse_force = 0.0  # J/d of the active pulse (0: none)
        self.pulse_left = 0.0  # time the active pulse still acts (0: none)
        self._coeffs: dict[float, list[tuple[float, ...]]] = {}
        self._forced: dict[float, list[tuple[float, ...]]] = {}
        self.steps = 0  # successful steps: the counter of the thermal draws
        self._thermal = self.kT > 0.0 and any(g > 0.0 for g in self.gamma)
        self._thermal_keys = np.array([stream_key(self.seed, thermal_stream(i + 1))
                                       for i in range(m)], dtype=np.uint64)
        self._factors: dict[float, list[tuple[float, float, float]]] = {}
        problem = self.energy_problem()
        if problem is not None:
            raise ValueError(problem)

    def energy_problem(self) -> str | None:
        """Why the modal state has no finite energy, or None (the native FMU's same check).

        A finite energy bounds every output: |ẋᵢ|, |Ωᵢ²xᵢ| ≤ √(2E) < 1.9e154, so y,
        u_tip, u[k] (|ψ| ≤ 2, M ≤ 100 terms) and v stay finite; bounded inputs
        (|J| ≤ IMPULSE_LIMIT, h ≤ STEP_MAX) keep the energy finite from there.
        """
        e = self.energy
        if math.isfinite(e) and math.isfinite(self.energy_injected) and math.isfinite(
                self.energy_dissipated):
            return None
        return (f"the modal state has no finite energy (energy = {e!r}, energy_injected = "
                f"{self.energy_injected!r}, energy_dissipated = {self.energy_dissipated!r}): "
                "allowed states whose energy is finite (|xdot_i|, |Omega_i^2 x_i| below 1e154)")

    # ------------------------------------------------------------ stepping
    def _coefficients(self, h: float) -> list[tuple[float, ...]]:
        """Per mode: the transition matrix Φ(h) and the dissipation form over h."""
        c = self._coeffs.get(h)
        if c is None:
            phi = free_response_coefficients(h, self._omega0_arr, self._gamma_arr)
            q = dissipation_form(h, self._omega0_arr, self._gamma_arr)
            c = list(zip(*(a.tolist() for a in (*phi, *q)), strict=True))
            if len(self._coeffs) >= _CACHE_SIZE:
                self._coeffs.pop(next(iter(self._coeffs)))
            self._coeffs[h] = c
        return c

    def _forced_coefficients(self, h: float) -> list[tuple[float, ...]]:
        """Per mode: Φ(h), the forced response (g₁, g₂) and the dissipation form over h."""
        c = self._forced.get(h)
        if c is None:
            phi = free_response_coefficients(h, self._omega0_arr, self._gamma_arr)
            g = forced_response_coefficients(h, self._omega0_arr, self._gamma_arr)
            q = dissipation_form(h, self._omega0_arr, self._gamma_arr)
            c = list(zip(*(a.tolist() for a in (*phi, *g, *q)), strict=True))
            if len(self._forced) >= _CACHE_SIZE:
                self._forced.pop(next(iter(self._forced)))
            self._forced[h] = c
        return c

    def kick(self, impulse: float) -> None:
        """Velocity jump ẋᵢ += ψᵢ(ξa)·J; adds the injected energy (E1) to the tally."""
        if impulse == 0.0:
            return
        xdot, psi_a = self.xdot, self.psi_a
        gain = 0.0
        for i in range(self.n_modes):
            dv = psi_a[i] * impulse
            gain += dv * xdot[i] + 0.5 * dv * dv
            xdot[i] += dv
        self.energy_injected += gain

    def advance(self, h: float) -> None:
        """Exact free motion over h ≥ 0 (eq. (6) with F = 0); tallies the dissipated energy."""
        x, xdot = self.x, self.xdot
        lost = 0.0
        for i, (p11, p12, p21, p22, q_xx, q_xv, q_vv) in enumerate(self._coefficients(h)):
            xi, vi = x[i], xdot[i]
            lost += (q_xx * xi + q_xv * vi) * xi + q_vv * vi * vi
            x[i] = p11 * xi + p12 * vi
            xdot[i] = p21 * xi + p22 * vi
        self.energy_dissipated += lost

    def step(self, impulse: float, h: float) -> None:
        """One communication step: kick with ``impulse``, then move freely over ``h``.

        With ``pulse_duration`` d > 0 a nonzero ``impulse`` starts the force J/d
        instead, integrated exactly over this and the following steps.

        Raises
        ------
        ValueError
            For an impulse while a pulse still acts (:meth:`pulse_problem`) or a
            result that would not be finite; the state is unchanged.
        """
        if self.pulse_duration > 0.0:
            self._step_pulsed(impulse, h)
        else:
            if impulse != 0.0:
                self.kick(impulse)
            self.advance(h)
        self.steps += 1
        if self._thermal:
            self.add_thermal(h, self.steps)

    def _thermal_factor(self, h: float) -> list[tuple[float, float, float]]:
        """Per mode: the Cholesky factor (l₁₁, l₂₁, l₂₂) of the increment over h (cached)."""
        f = self._factors.get(h)
        if f is None:
            parts = thermal_factor(h, self._omega0_arr, self._gamma_arr, self.kT)
            f = list(zip(*(a.tolist() for a in parts), strict=True))
            if len(self._factors) >= _CACHE_SIZE:
                self._factors.pop(next(iter(self._factors)))
            self._factors[h] = f
        return f

    def add_thermal(self, h: float, counter: int) -> None:
        """Add the exact thermal increment of a step h with draw counter ``counter``
        (docs/model.md §11.2): (Δx, Δẋ) = (l₁₁n₁, l₂₁n₁ + l₂₂n₂) per mode."""
        n1, n2 = normal_pairs(self._thermal_keys, np.uint64(counter))
        x, xdot = self.x, self.xdot
        for i, ((l11, l21, l22), a, b) in enumerate(zip(
                self._thermal_factor(h), n1.tolist(), n2.tolist(), strict=True)):
            x[i] += l11 * a
            xdot[i] += l21 * a + l22 * b

    def pulse_problem(self, impulse: float) -> str | None:
        """Why ``impulse`` cannot start a pulse now, or None (always None for d = 0)."""
        if impulse == 0.0 or self.pulse_duration == 0.0:
            return None
        d = self.pulse_duration
        if self.pulse_left > 0.0:
            return (f"impulse = {impulse!r} is refused: the previous pulse (pulse_duration = "
                    f"{d!r}) still acts for {self.pulse_left!r}; allowed impulse = 0 until it "
                    "has ended (pulses must not overlap: pulse_duration shorter than the time "
                    "between impulses)")
        if not math.isfinite(impulse / d):
            return (f"impulse = {impulse!r} with pulse_duration = {d!r} is refused: the force "
                    f"impulse/pulse_duration = {impulse / d!r} is not finite; allowed a finite "
                    "force")
        return None

    def _step_pulsed(self, impulse: float, h: float) -> None:
        """A step with d > 0: the forced segment of the active pulse, then free motion."""
        problem = self.pulse_problem(impulse)
        if problem is not None:
            raise ValueError(problem)
        force, left = self.pulse_force, self.pulse_left
        if impulse != 0.0:
            force = impulse / self.pulse_duration
            left = self.pulse_duration if force != 0.0 else 0.0
        if left == 0.0:
            self.advance(h)
            return
        seg = left if left < h else h
        x, xdot, psi_a = list(self.x), list(self.xdot), self.psi_a
        lost = gain = 0.0
        omega0 = self.omega0
        for i, (p11, p12, p21, p22, g1, g2, q_xx, q_xv, q_vv) in enumerate(
                self._forced_coefficients(seg)):
            fi = psi_a[i] * force
            xi, vi = x[i], xdot[i]
            shifted = xi - fi / (omega0[i] * omega0[i])  # x − f/ω₀²: free motion
            lost += (q_xx * shifted + q_xv * vi) * shifted + q_vv * vi * vi
            xn = p11 * xi + p12 * vi + g1 * fi
            xdot[i] = p21 * xi + p22 * vi + g2 * fi
            gain += fi * (xn - xi)  # work of the constant force
            x[i] = xn
        rest = h - seg
        if rest > 0.0:
            for i, (p11, p12, p21, p22, q_xx, q_xv, q_vv) in enumerate(self._coefficients(rest)):
                xi, vi = x[i], xdot[i]
                lost += (q_xx * xi + q_xv * vi) * xi + q_vv * vi * vi
                x[i] = p11 * xi + p12 * vi
                xdot[i] = p21 * xi + p22 * vi
        e_inj, e_dis = self.energy_injected + gain, self.energy_dissipated + lost
        energy = sum(0.5 * (v * v + (w * u) * (w * u)) for u, v, w in zip(x, xdot, omega0,
                                                                       strict=True))
        if not (math.isfinite(energy) and math.isfinite(e_inj) and math.isfinite(e_dis)):
            raise ValueError(
                f"with impulse = {impulse!r} and h = {h!r} the result would not be finite "
                f"(energy = {energy!r}, energy_injected = {e_inj!r}, energy_dissipated = "
                f"{e_dis!r}): allowed a step whose state stays finite")
        left -= seg
        self.x, self.xdot = x, xdot
        self.energy_injected, self.energy_dissipated = e_inj, e_dis
        self.pulse_force, self.pulse_left = (force, left) if left > 0.0 else (0.0, 0.0)

    # ------------------------------------------------------------- outputs
    def deflection_at(self, psi: Sequence[float]) -> float:
        """Σ ψᵢ xᵢ for mode-shape values ψ at one point (eq. (4))."""
        u = 0.0
        for p, xi in zip(psi, self.x):  # noqa: B905 - both have M entries
            u += p * xi
        return u

    @property
    def y(self) -> float:
        """Sensed deflection u(ξs) = Σ ψᵢ(ξs)xᵢ (eq. (10))."""
        return self.deflection_at(self.psi_s)

    @property
    def u_tip(self) -> float:
        """Tip deflection u(1)."""
        return self.deflection_at(self.psi_tip)

    def profile(self) -> list[float]:
        """u(ξ) at ξ = 0, 0.1, …, 1 (eq. (4))."""
        return [self.deflection_at(row) for row in self.psi_profile]

    def v(self, i: int) -> float:
        """Map velocity vᵢ = −(a xᵢ + ẋᵢ)/ω_d,ᵢ of eq. (13) (0-based i), current state."""
        return -(0.5 * self.gamma[i] * self.x[i] + self.xdot[i]) / self._omega_d_list[i]

    @property
    def energy(self) -> float:
        """Stored energy Σ ½(ẋᵢ² + Ωᵢ⁴xᵢ²) (unit modal mass)."""
        e = 0.0
        for x, xd, w in zip(self.x, self.xdot, self.omega0):  # noqa: B905 - M entries each
            wx = w * x
            e += 0.5 * (xd * xd + wx * wx)
        return e

    # --------------------------------------------------------------- state
    def get_state(self) -> dict[str, object]:
        """The full dynamic state as JSON-serialisable plain lists/floats."""
        return {
            "x": list(self.x),
            "xdot": list(self.xdot),
            "energy_injected": self.energy_injected,
            "energy_dissipated": self.energy_dissipated,
            "pulse_force": self.pulse_force,
            "pulse_left": self.pulse_left,
            "steps": self.steps,
        }

    def set_state(self, state: dict[str, object]) -> None:
        """Restore a state from :meth:`get_state`; every field is checked before any is set.

        Raises
        ------
        ValueError
            Naming the field, its value and what is allowed; the state is unchanged.
        """
        m = self.n_modes
        x = list(check_real_vector("x", state["x"], m, STATE_LIMIT))  # type: ignore[arg-type]
        xdot = list(check_real_vector("xdot", state["xdot"], m, STATE_LIMIT))  # type: ignore[arg-type]
        e_inj = check_real("energy_injected", state["energy_injected"])
        e_dis = check_real("energy_dissipated", state["energy_dissipated"])
        force, left = self._check_pulse(state["pulse_force"], state["pulse_left"])
        steps = check_int("steps", state["steps"], 0, 2**53)
        energy = sum(0.5 * (v * v + (w * u) * (w * u)) for u, v, w in zip(x, xdot, self.omega0,
                                                                       strict=True))
        if not math.isfinite(energy):
            raise ValueError(f"x = {x!r}, xdot = {xdot!r} is invalid: the energy is {energy!r}, "
                             "allowed states whose energy is finite")
        self.x, self.xdot, self.energy_injected, self.energy_dissipated = x, xdot, e_inj, e_dis
        self.pulse_force, self.pulse_left = force, left
        self.steps = steps

    def _check_pulse(self, force: object, left: object) -> tuple[float, float]:
        """The active pulse of a state: 0 ≤ left ≤ d, |force·d| ≤ IMPULSE_LIMIT, both 0 or none."""
        d = self.pulse_duration
        force = check_real("pulse_force", force)
        left = check_real("pulse_left", left, 0.0, d)
        if (force == 0.0) != (left == 0.0):
            raise ValueError(f"pulse_force = {force!r}, pulse_left = {left!r} is invalid: "
                             "allowed both 0 (no pulse) or neither")
        if not abs(force * d) <= IMPULSE_LIMIT:
            raise ValueError(f"pulse_force = {force!r} is invalid: allowed |pulse_force * "
                             f"pulse_duration| <= {IMPULSE_LIMIT!r} (pulse_duration = {d!r})")
        return force, left


def _check_gammas(gamma: object, n_modes: int) -> list[float]:
    """γᵢ per mode from one γ (every mode) or M values, each 0 ≤ γᵢ < 2Ω₁²."""
    if isinstance(gamma, (list, tuple, np.ndarray)):
        values = list(gamma)
        if len(values) != n_modes:
            raise ValueError(f"gamma = {values!r} is invalid: allowed one value or "
                             f"{n_modes} values (one per mode, M = {n_modes})")
        return [float(LIMITS["gamma"].check(f"gamma[{i + 1}]", g)) for i, g in enumerate(values)]
    return [check_gamma(gamma)] * n_modes
