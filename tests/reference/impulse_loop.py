"""Independent references for the map tests: they never use the rotation form of eq. (13).

``duhamel_pdo`` superposes the closed-form impulse response of eq. (6),
h(t) = e^{−γt/2} sin(ω_d t)/ω_d, evaluated at absolute times (n − k)·Ts, on
the free response from the initial state, with the quantiser and delay line of
eq. (8) in the loop. ``ivp_pdo`` integrates eq. (6) numerically with scipy's
``solve_ivp`` between the pulses and applies each pulse as a velocity jump.
Both return positions and post-pulse velocities (x, ẋ) at τ₀ … τ_N.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pdo_fmu.core.modes import cantilever_roots, mode_shapes


def _constants(p):
    omega0 = cantilever_roots(p.n_modes) ** 2
    a = 0.5 * p.gamma
    wd = np.sqrt(omega0**2 - a**2)
    psi_s = mode_shapes(p.xi_s, p.n_modes)
    psi_a = mode_shapes(p.xi_a, p.n_modes)
    return omega0, a, wd, psi_s, psi_a


def _sgn(y: float) -> int:
    return 1 if y >= 0.0 else -1


def duhamel_pdo(p, n_steps: int):
    omega0, a, wd, psi_s, psi_a = _constants(p)
    x0 = np.array(p.x0)
    xd0 = np.array(p.xdot0)
    t = np.arange(n_steps + 1)[:, None] * p.Ts  # (N+1, 1)
    e = np.exp(-a * t)
    cos, sin = np.cos(wd * t), np.sin(wd * t)
    # free response from the initial state and the impulse response, at all τ_j = j·Ts
    x_free = e * (x0 * cos + (xd0 + a * x0) / wd * sin)
    xd_free = e * (xd0 * cos - (omega0**2 * x0 + a * xd0) / wd * sin)
    h = e * sin / wd  # response of x to a unit velocity jump, after time j·Ts
    hd = e * (cos - a * sin / wd)  # and of ẋ (hd[0] = 1: the jump itself)
    bits = np.zeros(n_steps + 1, dtype=int)
    impulse = np.zeros(n_steps + 1)
    x = np.zeros((n_steps + 1, p.n_modes))
    xd = np.zeros((n_steps + 1, p.n_modes))
    history = [p.b_pre] * p.L  # b_{-L} … b_{-1}
    for n in range(n_steps + 1):
        if n >= 1:
            impulse[n] = -p.sigma * p.F0 * history[n - 1]  # b_{n-L-1}
        j = impulse[1 : n + 1]  # J_1 … J_n
        lags = slice(n - 1, None, -1) if n >= 1 else slice(0, 0)
        x[n] = x_free[n] + psi_a * (j @ h[lags])
        xd[n] = xd_free[n] + psi_a * (j @ hd[lags])
        bits[n] = _sgn(float(psi_s @ x[n]))
        history.append(bits[n])
    return x, xd, bits, impulse


def ivp_pdo(p, n_steps: int, rtol: float = 1e-12, atol: float = 1e-16):
    omega0, a, wd, psi_s, psi_a = _constants(p)
    m = p.n_modes

    def rhs(_t, s):
        return np.concatenate([s[m:], -2.0 * a * s[m:] - omega0**2 * s[:m]])

    s = np.concatenate([np.array(p.x0), np.array(p.xdot0)])
    x = np.zeros((n_steps + 1, m))
    xd = np.zeros((n_steps + 1, m))
    bits = np.zeros(n_steps + 1, dtype=int)
    history = [p.b_pre] * p.L
    for n in range(n_steps + 1):
        if n >= 1:
            sol = solve_ivp(rhs, (0.0, p.Ts), s, method="DOP853", rtol=rtol, atol=atol)
            s = sol.y[:, -1].copy()
            s[m:] += psi_a * (-p.sigma * p.F0 * history[n - 1])
        x[n], xd[n] = s[:m], s[m:]
        bits[n] = _sgn(float(psi_s @ x[n]))
        history.append(bits[n])
    return x, xd, bits
