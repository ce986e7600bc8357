"""Independent references for the finite pulse, per-mode damping and comparator offset
(docs/model.md §10).

Neither reference uses the map's complex form or its coefficients (P_δ, αR):

``ivp_loop`` integrates the modal ODE of eq. (6), ẍᵢ + γᵢẋᵢ + Ωᵢ⁴xᵢ = ψᵢ(ξa)F(τ), with
scipy's ``solve_ivp`` (DOP853, tight tolerances) over the two pieces of every sampling
period: the rectangular force Jₙ/(δTs) on [τₙ, τₙ + δTs), then no force up to τₙ₊₁.
``shifted_loop`` uses the exact free oscillator of :mod:`pdo_fmu.core.oscillator`
stepped through the pulse in many substeps; under a constant modal force g the state
moves as the free oscillator about the shifted rest position g/Ωᵢ⁴ (exact).

Both run the loop themselves: bₙ = sgn(Σψᵢ(ξs)xᵢ(τₙ) − y₀) (sgn(0) = +1), the pulse
starting at τₙ uses b₍ₙ₋L₋₁₎ (b_pre before the start, no pulse at τ₀), and return the
true positions and velocities (x, ẋ) at τ₀ … τ_N (τₙ: the instant a pulse starts,
before it acts) and the bits.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from pdo_fmu.core.oscillator import propagate


def _constants(p):
    omega0 = cantilever_roots(p.n_modes) ** 2
    gamma = np.broadcast_to(np.asarray(p.gamma, dtype=float), (p.n_modes,)).copy()
    return (omega0, gamma, mode_shapes(p.xi_s, p.n_modes), mode_shapes(p.xi_a, p.n_modes))


def _sgn(y: float) -> int:
    return 1 if y >= 0.0 else -1


def _loop(p, n_steps, advance):
    """The PDO loop around ``advance(state, J, d, Ts) -> state`` (state = (x, ẋ))."""
    omega0, gamma, psi_s, psi_a = _constants(p)
    m = p.n_modes
    d = p.pulse_width * p.Ts
    s = (np.array(p.x0, dtype=float), np.array(p.xdot0, dtype=float))
    x = np.zeros((n_steps + 1, m))
    xd = np.zeros((n_steps + 1, m))
    bits = np.zeros(n_steps + 1, dtype=int)
    history = [p.b_pre] * p.L  # b_{-L} … b_{-1}
    for n in range(n_steps + 1):
        x[n], xd[n] = s
        bits[n] = _sgn(float(psi_s @ s[0]) - p.offset)
        history.append(bits[n])  # history[k] = b_{k-L}
        if n < n_steps:  # the pulse starting at τ_n uses b_{n-L-1} (none at τ_0: J_0 = 0)
            j = -p.sigma * p.F0 * history[n - 1] if n >= 1 else 0.0
            s = advance(s, j, d, p.Ts)
    return x, xd, bits


def ivp_loop(p, n_steps: int, rtol: float = 1e-12, atol: float = 1e-17):
    """Closed loop with the modal ODE integrated by solve_ivp (DOP853)."""
    omega0, gamma, _, psi_a = _constants(p)
    m = p.n_modes

    def rhs(_t, y, g):
        return np.concatenate([y[m:], g - gamma * y[m:] - omega0**2 * y[:m]])

    def advance(s, j, d, ts):
        y = np.concatenate(s)
        if d == 0.0:  # Dirac kick: a velocity jump
            y[m:] += psi_a * j
            pieces = [(ts, np.zeros(m))]
        else:
            pieces = [(d, psi_a * j / d), (ts - d, np.zeros(m))]
        for h, g in pieces:
            if h > 0.0:
                sol = solve_ivp(rhs, (0.0, h), y, method="DOP853", rtol=rtol, atol=atol,
                                args=(g,))
                y = sol.y[:, -1].copy()
        return y[:m], y[m:]

    return _loop(p, n_steps, advance)


def shifted_loop(p, n_steps: int, substeps: int = 64):
    """Closed loop with the exact free oscillator, the pulse in ``substeps`` pieces."""
    omega0, gamma, _, psi_a = _constants(p)

    def advance(s, j, d, ts):
        x, xd = s
        if d == 0.0:
            xd = xd + psi_a * j
        else:
            rest = psi_a * j / d / omega0**2  # the rest position under the force
            for _ in range(substeps):
                xs, xd = propagate(x - rest, xd, d / substeps, omega0, gamma)
                x = xs + rest
        x, xd = propagate(x, xd, ts - d, omega0, gamma)
        return x, xd

    return _loop(p, n_steps, advance)


def map_true_state(traj):
    """(x, ẋ) at τₙ from a MapTrajectory: ẋ = −(γᵢx/2 + ω_d,ᵢ v_pre) (eq. (13))."""
    p = traj.params
    a = 0.5 * p.gamma_modes
    return traj.x, -(a * traj.x + p.omega_d * traj.v_pre())
