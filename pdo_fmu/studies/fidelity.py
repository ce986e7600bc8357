"""How many modes? The M-mode map of eq. (13) measured against the beam PDE of eqs. (1)–(2).

Two independent models of the damped cantilever in the normalisation of eq. (3), both
driven by the PDO's pulses at ξa and sensed at ξs (the models and what they found:
docs/findings/fidelity.md):

* :func:`finite_element_model` — N cubic Hermite beam elements, consistent mass, damping
  γM, propagated exactly in the eigen-coordinates of K φ = λMφ (2N oscillators);
* :func:`galerkin_model` — K analytic cantilever modes of eq. (5) (:mod:`pdo_fmu.core.modes`;
  beyond its ``MAX_MODES`` = 100 the asymptotic form, exact to double precision there).

Both are :class:`ModalModel` objects stepped by :func:`run_loop` with their own exact
2 × 2 transition in (x, ẋ), a code path independent of :mod:`pdo_fmu.physics.pdo_map`
and of ``core.oscillator``. States, bits and pulses follow docs/design.md §1 (the state
at τₙ before its pulse; the finite pulse of docs/model.md §10.1 when δ > 0).
:func:`fidelity` compares them with the M-mode map for M = 1, 2, 3, 5, 10, 30, open and
closed loop, and reports the M a requested tip accuracy needs. scipy is used here only
(never in core/).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.modes import MAX_MODES, cantilever_roots, mode_shapes
from ..core.validation import check_int, check_real
from ..physics.params import PDOParams
from ..physics.pdo_map import iterate_map
from .files import atomic_write

__all__ = [
    "ModalModel", "LoopRun", "MAP_MODES", "galerkin_model", "finite_element_model",
    "fe_matrices", "fe_factors", "hermite_shape", "analytic_modes", "run_loop", "map_open_loop",
    "fidelity", "plot_fidelity", "run_fidelity", "DEFAULT_GALERKIN_MODES", "DEFAULT_ELEMENTS",
]

Array = NDArray[np.float64]

#: The truncations M of the map that :func:`fidelity` reports (docs/findings/fidelity.md).
MAP_MODES = (1, 2, 3, 5, 10, 30)
#: Modes of the reference Galerkin model and elements of the FE model by default.
DEFAULT_GALERKIN_MODES = 400
DEFAULT_ELEMENTS = 400
#: Upper bounds (cost: one step is O(K) work; the FE eigenproblem is O(N³)).
MAX_GALERKIN_MODES = 5000
MAX_ELEMENTS = 2000


# ----------------------------------------------------------------------------- models
@dataclass(frozen=True)
class ModalModel:
    """A linear beam model in uncoupled modal coordinates (eq. (6) or the FE modes).

    Attributes
    ----------
    name : str
        Label in results and figures.
    omega0 : ndarray, shape (K,)
        Undamped angular frequencies (Ωᵢ² of eq. (6), √λⱼ of the FE eigenproblem).
    phi_a, phi_s, phi_tip : ndarray, shape (K,)
        Mode shapes at ξa (the load of a unit point force, eq. (7)), at ξs (sensing,
        eq. (10)) and at the tip ξ = 1; the mass-normalised modes make the modal mass 1.
    gamma : float
        Damping γ of eq. (1) (every mode decays at γ/2: the damping is γ·mass).
    """

    name: str
    omega0: Array
    phi_a: Array
    phi_s: Array
    phi_tip: Array
    gamma: float

    @property
    def n_modes(self) -> int:
        return int(self.omega0.size)

    def truncated(self, m: int, name: str | None = None) -> ModalModel:
        """The same model with its first ``m`` modes only."""
        return ModalModel(name or f"{self.name}[:{m}]", self.omega0[:m], self.phi_a[:m],
                          self.phi_s[:m], self.phi_tip[:m], self.gamma)


def analytic_modes(n_modes: int, xi: Sequence[float]) -> tuple[Array, Array]:
    """Ωᵢ and ψᵢ(ξ) of eq. (5) for any number of modes.

    Modes 1 … min(K, 100) are those of :mod:`pdo_fmu.core.modes`. Beyond, e^{−Ω} < 1e−136:
    the root of cos Ω cosh Ω = −1 is (i − ½)π to double precision and the stable form of
    docs/model.md §2 reduces to (ν = D = 1, κ = sin Ω − cos Ω)

        ψᵢ(ξ) = e^{−Ωξ} − cos Ωξ + sin Ωξ + (sin Ω − cos Ω) e^{Ω(ξ−1)}.

    Returns
    -------
    omega : ndarray, shape (K,)
    psi : ndarray, shape (K, len(xi))
    """
    k = check_int("n_modes", n_modes, 1, MAX_GALERKIN_MODES)
    x = np.asarray(xi, dtype=float).ravel()
    m = min(k, MAX_MODES)
    omega = cantilever_roots(m)
    psi = mode_shapes(x, m)
    if k > m:
        hi, tail = _asymptotic_modes(np.arange(m + 1, k + 1), x)
        omega = np.concatenate([omega, hi])
        psi = np.concatenate([psi, tail])
    return omega, psi


def _asymptotic_modes(index: Array, x: Array) -> tuple[Array, Array]:
    """Ωᵢ = (i − ½)π and ψᵢ(ξ) of :func:`analytic_modes` for high modes (e^{−Ω} dropped)."""
    hi = (np.asarray(index, dtype=float) - 0.5) * np.pi
    th = np.outer(hi, x)
    kappa = (np.sin(hi) - np.cos(hi))[:, None]
    return hi, np.exp(-th) - np.cos(th) + np.sin(th) + kappa * np.exp(hi[:, None] * (x - 1.0))


def galerkin_model(params: PDOParams, n_modes: int = DEFAULT_GALERKIN_MODES) -> ModalModel:
    """Eq. (6) with ``n_modes`` analytic cantilever modes (a Galerkin model of eq. (1))."""
    omega, psi = analytic_modes(n_modes, [params.xi_a, params.xi_s, 1.0])
    return ModalModel(f"Galerkin K={omega.size}", omega**2, psi[:, 0].copy(),
                      psi[:, 1].copy(), psi[:, 2].copy(), _scalar_gamma(params))


def hermite_shape(s: float, h: float, derivative: int = 0) -> Array:
    """Cubic Hermite shape functions of one element at local s = (ξ − ξₑ)/h ∈ [0, 1].

    Order of the element DOFs: (w₁, w'₁, w₂, w'₂); ``derivative`` = 1 gives d/dξ.
    """
    if derivative == 0:
        return np.array([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3),
                         3 * s**2 - 2 * s**3, h * (s**3 - s**2)])
    return np.array([(-6 * s + 6 * s**2) / h, 1 - 4 * s + 3 * s**2,
                     (6 * s - 6 * s**2) / h, 3 * s**2 - 2 * s])


def fe_matrices(n_elements: int) -> tuple[Array, Array]:
    """Stiffness K and consistent mass M of the clamped-free beam (EI = ρA = 1, length 1).

    Uniform mesh of ``n_elements`` cubic Hermite elements, h = 1/N; the clamp's DOFs
    (w, w' at ξ = 0) are removed, so both are (2N × 2N), DOF 2k − 2 = w(ξₖ), 2k − 1 = w'(ξₖ)
    for node k = 1 … N.
    """
    n = check_int("n_elements", n_elements, 1, MAX_ELEMENTS)
    h = 1.0 / n
    ke = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                   [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h**3
    me = np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                   [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]]
                  ) * (h / 420.0)
    size = 2 * (n + 1)
    k_full = np.zeros((size, size))
    m_full = np.zeros((size, size))
    for e in range(n):
        sl = slice(2 * e, 2 * e + 4)
        k_full[sl, sl] += ke
        m_full[sl, sl] += me
    return k_full[2:, 2:].copy(), m_full[2:, 2:].copy()


def fe_factors(n_elements: int) -> tuple[Array, Array]:
    """G with K = GᵀG exactly, and M, both in the scaled DOFs (w, h·w') of the free nodes.

    ∫(w'')² dξ over an element is integrated exactly by 2-point Gauss (w'' is linear):
    the rows of G are √(h/2)·w''(s_g) at the two Gauss points of every element.
    """
    n = check_int("n_elements", n_elements, 1, MAX_ELEMENTS)
    h = 1.0 / n
    gauss = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))
    g = np.zeros((2 * n, 2 * (n + 1)))
    for e in range(n):
        for k, s in enumerate(gauss):  # d²N/dξ² with w' scaled by h: all entries ~ 1/h²
            row = np.array([12 * s - 6, 6 * s - 4, 6 - 12 * s, 6 * s - 2]) / h**2
            g[2 * e + k, 2 * e: 2 * e + 4] = math.sqrt(0.5 * h) * row
    _, m = fe_matrices(n)
    d = np.tile([1.0, 1.0 / h], n)  # q = D q̃: w' = (h·w')/h
    return g[:, 2:].copy(), m * np.outer(d, d)


def _fe_interpolation(n: int, xi: float) -> Array:
    """Row vector r with w(ξ) = r·q for the (2N,) free DOFs q (Hermite interpolation)."""
    h = 1.0 / n
    e = min(int(xi * n), n - 1)
    full = np.zeros(2 * (n + 1))
    full[2 * e: 2 * e + 4] = hermite_shape(xi * n - e, h)
    return full[2:]


def _fe_nodal_field(n: int, x0: Sequence[float]) -> Array:
    """Nodal (w, w') of the field u(ξ) = Σ x0ᵢ ψᵢ(ξ) of eq. (4), at the free nodes."""
    m = len(x0)
    nodes = np.arange(1, n + 1) / n
    w = np.asarray(x0) @ mode_shapes(nodes, m)
    dw = np.asarray(x0) @ mode_shapes(nodes, m, derivative=1)
    return np.column_stack([w, dw]).ravel()


@dataclass(frozen=True)
class FiniteElementModel(ModalModel):
    """The FE model's modes plus what maps modal (eq. (4)) initial states onto them."""

    n_elements: int = 0
    mass: Array | None = None
    vectors: Array | None = None

    def modal_state(self, x: Sequence[float]) -> Array:
        """FE modal coordinates ηⱼ = φⱼᵀ M q of the field Σ xᵢψᵢ(ξ) (nodal interpolant)."""
        if not np.any(np.asarray(x, dtype=float)):
            return np.zeros(self.n_modes)
        q = _fe_nodal_field(self.n_elements, x)
        return self.vectors.T @ (self.mass @ q)  # type: ignore[union-attr, operator]


def finite_element_model(params: PDOParams, n_elements: int = DEFAULT_ELEMENTS
                         ) -> FiniteElementModel:
    """The FE model (cubic Hermite, consistent mass, damping γM) in its eigen-coordinates.

    The eigenvectors are mass-normalised (φᵀMφ = 1, so each mode obeys η̈ + γη̇ + λη =
    φ(ξa)F, the FE form of eq. (6)) and signed like the analytic ones, φⱼ(1) having the
    sign of ψⱼ(1) = 2(−1)ʲ⁺¹, so that FE and modal amplitudes compare mode by mode.
    """
    try:
        from scipy.linalg import cholesky, solve_triangular, svd
    except ImportError as err:  # scipy is not a dependency of the core package
        raise ModuleNotFoundError(
            "the finite-element model needs scipy, which is not installed: "
            "pip install scipy (a dependency of pdo-fmu)") from err

    n = check_int("n_elements", n_elements, 1, MAX_ELEMENTS)
    g, m = fe_factors(n)
    # K = GᵀG, M = LLᵀ (rotations scaled by h: M well conditioned). The singular values of
    # A = G L⁻ᵀ are √λ with absolute error ~ eps·√λ_max, so λ₁ keeps ~ eps·√(λ_max/λ₁)
    # ~ 1e-12 (N = 200) relative; eigh(K, M) itself loses eps·λ_max/λ₁ ~ 1e-4 (the
    # condition of the fourth-order operator, ~N⁴), which shows as a phase drift of mode 1.
    low = cholesky(m, lower=True)
    a = solve_triangular(low, g.T, lower=True).T  # G L⁻ᵀ
    _, sv, vt = svd(a, full_matrices=False)
    order = np.argsort(sv)
    lam = sv[order] ** 2
    vec = solve_triangular(low.T, vt[order].T, lower=False)  # φ̃ = L⁻ᵀu, φ̃ᵀM̃φ̃ = 1
    vec = vec * np.tile([1.0, float(n)], n)[:, None]  # back to (w, w'): w' = (h·w')/h
    r_a, r_s, r_tip = (_fe_interpolation(n, xi) for xi in (params.xi_a, params.xi_s, 1.0))
    tip = r_tip @ vec
    sign = np.where(tip * (-1.0) ** np.arange(lam.size) >= 0.0, 1.0, -1.0)
    vec = vec * sign
    return FiniteElementModel(f"FE N={n}", np.sqrt(lam), r_a @ vec, r_s @ vec, r_tip @ vec,
                              _scalar_gamma(params), n_elements=n, mass=fe_matrices(n)[1],
                              vectors=vec)


def _scalar_gamma(params: PDOParams) -> float:
    gamma = np.asarray(params.gamma, dtype=float)
    if gamma.ndim and not np.all(gamma == gamma.flat[0]):
        raise ValueError(f"gamma = {params.gamma!r} is invalid for the beam PDE of eq. (1): "
                         "allowed one damping γ for every mode (its damping is γ·mass)")
    return float(gamma.flat[0])


# ------------------------------------------------------------------------- stepping
@dataclass(frozen=True)
class LoopRun:
    """One run of a :class:`ModalModel`, n = 0 … N.

    Attributes
    ----------
    tip : ndarray, shape (N+1,)
        u(1, τₙ) (positions are continuous: the same before and after a pulse).
    bits : ndarray of int8, shape (N+1,)
        bₙ = sgn(u(ξs, τₙ) − y₀) (closed loop: the ones that drove it).
    x : ndarray, shape (N+1, R)
        The first R modal positions.
    tail_error_max, tail_error_sq : ndarray, shape (K,), optional
        Open loop with ``dense=True``: for every truncation M = 1 … K the largest
        |Σᵢ>M φᵢ(1)xᵢ(τₙ)| and the sum of its squares over the window n ≥ ``window_start``.
    mode_sq : ndarray, shape (K,), optional
        With ``dense=True``: Σₙ (φᵢ(1)xᵢ(τₙ))² over the window, each mode's own share.
    """

    tip: Array
    bits: NDArray[np.int8]
    x: Array
    window_start: int
    tail_error_max: Array | None = None
    tail_error_sq: Array | None = None
    mode_sq: Array | None = None


def _transition(omega0: Array, gamma: float, h: float) -> tuple[Array, Array, Array, Array]:
    """Exact (x, ẋ)(h) = Φ(h)(x, ẋ)(0) of ẍ + γẋ + ω₀²x = 0 (under-damped, every mode)."""
    a = 0.5 * gamma
    wd = np.sqrt((omega0 - a) * (omega0 + a))
    if np.any(~(wd > 0.0)):
        raise ValueError(f"gamma = {gamma!r} is invalid here: allowed 0 <= gamma < "
                         f"2*omega0 = {2 * float(np.min(omega0))!r} (every mode under-damped)")
    decay = math.exp(-a * h)
    c = decay * np.cos(wd * h)
    s = decay * np.sin(wd * h) / wd
    return c + a * s, s, -omega0**2 * s, c - a * s


def _sgn(y: float) -> int:
    return 1 if y >= 0.0 else -1


def run_loop(
    model: ModalModel,
    params: PDOParams,
    n_steps: int,
    x0: Array | None = None,
    xdot0: Array | None = None,
    bits: NDArray[np.int8] | None = None,
    record_modes: int = 2,
    dense: bool = False,
    window_start: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> LoopRun:
    """Step a modal model through the PDO loop (closed) or a given bitstream (open loop).

    Parameters
    ----------
    model : ModalModel
        The beam model.
    params : PDOParams
        Ts, L, σ, F₀, b_pre, ``pulse_width`` δ and ``offset`` y₀.
    n_steps : int
        Samples τ₁ … τ_N after τ₀.
    x0, xdot0 : ndarray, shape (K,), optional
        The model's modal state at τ₀ (default rest).
    bits : ndarray, shape (N+1,), optional
        Open loop: the bitstream b₀ … b_N that drives the pulses (Jₙ = −σF₀b₍ₙ₋L₋₁₎)
        instead of the model's own samples.
    record_modes : int
        Modal positions kept per sample (the first R modes).
    dense : bool
        Also accumulate the truncation errors of the tip for every M (see :class:`LoopRun`).
    window_start : int, optional
        First sample of the error window (default: the last quarter, docs/design.md §4).
    progress : callable, optional
        Called now and then with the number of steps done.
    """
    n = check_int("n_steps", n_steps, 0, 10**8)
    k = model.n_modes
    ts = float(params.Ts)
    delta, offset = float(params.pulse_width), float(params.offset)
    lag, gain, b_pre = params.L, -params.sigma * params.F0, int(params.b_pre)
    x = np.zeros(k) if x0 is None else np.array(x0, dtype=float)
    xd = np.zeros(k) if xdot0 is None else np.array(xdot0, dtype=float)
    if delta > 0.0:
        on = _transition(model.omega0, model.gamma, delta * ts)
        off = _transition(model.omega0, model.gamma, (1.0 - delta) * ts)
        static = model.phi_a / (delta * ts * model.omega0**2)  # x_p per unit impulse
    full = _transition(model.omega0, model.gamma, ts)
    r = min(record_modes, k)
    tip = np.empty(n + 1)
    xrec = np.empty((n + 1, r))
    own = np.empty(n + 1, dtype=np.int8)
    win = (n + 1) - max(1, (n + 1) // 4) if window_start is None else window_start
    emax = np.zeros(k) if dense else None
    esq = np.zeros(k) if dense else None
    msq = np.zeros(k) if dense else None
    phi_s, phi_a, phi_tip = model.phi_s, model.phi_a, model.phi_tip
    chunk = max(1000, n // 100)

    def sample(i: int) -> None:
        tip[i] = phi_tip @ x
        xrec[i] = x[:r]
        own[i] = _sgn(float(phi_s @ x) - offset) if offset else _sgn(float(phi_s @ x))
        if dense and i >= win:
            c = phi_tip * x
            tail = np.cumsum(c[::-1])[::-1]  # tail[j] = Σ_{i ≥ j} (0-based)
            err = np.empty(k)
            err[:-1] = tail[1:]  # err[M-1] = Σ_{i > M}
            err[-1] = 0.0
            np.maximum(emax, np.abs(err), out=emax)
            esq[:] += err * err  # type: ignore[index]
            msq[:] += c * c  # type: ignore[index]

    drive = own if bits is None else np.asarray(bits)
    sample(0)
    for i in range(n):  # τ_i → τ_{i+1}: the pulse starting at τ_i, then free motion
        j = i - lag - 1
        b = (drive[j] if j >= 0 else b_pre) if i else 0
        impulse = gain * float(b)
        if delta > 0.0 and impulse:
            xp = static * impulse
            y = x - xp
            x, xd = on[0] * y + on[1] * xd + xp, on[2] * y + on[3] * xd
            x, xd = off[0] * x + off[1] * xd, off[2] * x + off[3] * xd
        else:
            if impulse:
                xd = xd + phi_a * impulse
            x, xd = full[0] * x + full[1] * xd, full[2] * x + full[3] * xd
        sample(i + 1)
        if progress is not None and (i + 1) % chunk == 0:
            progress(i + 1)
    if progress is not None:
        progress(n)
    return LoopRun(tip, own if bits is None else np.asarray(bits, dtype=np.int8), xrec, win,
                   emax, esq, msq)


def map_open_loop(params: PDOParams, bits: NDArray[np.int8]) -> Array:
    """The M-mode map of eq. (13) driven by a given bitstream: u(1, τₙ), n = 0 … N.

    zᵢ ← αᵢe^{2πifᵢ}zᵢ + iζᵢb₍ₙ₋L₋₁₎ with the constants of eq. (14) (``PDOParams``); the
    bits are b₀ … b_N, b_pre before the start (docs/design.md §1).
    """
    x, v = params.initial_map_state()
    z = x + 1j * v
    rot = params.alpha * np.exp(2j * np.pi * params.f)
    kick = 1j * params.zeta
    corr = params.pulse_correction if params.pulse_width > 0.0 else None  # P_δ − αR·iζ, model §10.1
    psi_tip = mode_shapes(1.0, params.n_modes)
    n = len(bits) - 1

    def bit(k: int) -> float:  # the bit of the pulse at τ_k (none at τ₀)
        j = k - params.L - 1
        return 0.0 if k == 0 else float(bits[j] if j >= 0 else params.b_pre)

    tip = np.empty(n + 1)
    tip[0] = psi_tip @ z.real
    for i in range(1, n + 1):
        z = rot * z + kick * bit(i)
        if corr is not None:
            z = z + corr * bit(i - 1)
        tip[i] = psi_tip @ z.real
    return tip


# -------------------------------------------------------------------------- study
def _window_amplitude(a: Array, start: int) -> float:
    return float(0.5 * np.ptp(a[start:]))


def _map_params(params: PDOParams, m: int) -> PDOParams:
    x0 = (list(params.x0) + [0.0] * m)[:m]
    xd0 = (list(params.xdot0) + [0.0] * m)[:m]
    return params.replace(n_modes=m, gamma=_scalar_gamma(params), x0=x0, xdot0=xd0)


def _initial(model: ModalModel, params: PDOParams) -> tuple[Array, Array]:
    if isinstance(model, FiniteElementModel):
        return model.modal_state(params.x0), model.modal_state(params.xdot0)
    k = model.n_modes
    x0 = np.zeros(k)
    xd0 = np.zeros(k)
    m = min(k, params.n_modes)
    x0[:m] = params.x0[:m]
    xd0[:m] = params.xdot0[:m]
    return x0, xd0


def _bit_agreement(a: NDArray[np.int8], b: NDArray[np.int8], start: int) -> dict[str, object]:
    diff = np.flatnonzero(a != b)
    return {"fraction_window": float(np.mean(a[start:] == b[start:])),
            "fraction_all": float(np.mean(a == b)),
            "first_difference": int(diff[0]) if diff.size else None}


def _fit_slope(m: Array, err: Array) -> float | None:
    """Least-squares slope of log err against log M for 10 ≤ M ≤ K/4.

    Above K/4 the error is measured against a reference that itself lacks the modes
    beyond K, and drops to 0 at M = K.
    """
    ok = (m >= 10) & (m <= m[-1] / 4) & (err > 0)
    if np.count_nonzero(ok) < 3:
        return None
    return float(np.polyfit(np.log(m[ok]), np.log(err[ok]), 1)[0])


def fidelity(
    params: PDOParams,
    n_samples: int,
    *,
    map_modes: Sequence[int] = MAP_MODES,
    galerkin_modes: int = DEFAULT_GALERKIN_MODES,
    elements: int = DEFAULT_ELEMENTS,
    accuracy: float = 1e-3,
    bits_from: str = "reference",
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, object]:
    """The M-mode map against the beam PDE: open-loop tip error and closed-loop agreement.

    Parameters
    ----------
    params : PDOParams
        The loop (its ``n_modes`` and x0/xdot0 give the initial field Σ x0ᵢψᵢ(ξ) of eq. (4);
        γ must be one value for every mode: the PDE's damping is γ·mass).
    n_samples : int
        Samples N of every run.
    map_modes : sequence of int
        The truncations M of the map (1 … 100).
    galerkin_modes : int
        Modes K of the reference Galerkin model (≥ every M).
    elements : int
        Elements of the FE model (2N modes).
    accuracy : float
        Requested relative tip accuracy: the answer is the smallest M whose open-loop tip
        error, and that of every larger M up to K, is below ``accuracy`` × the tip amplitude
        (``modes_needed_resolved``: that M ≤ K/4, well inside the reference's own modes).
    bits_from : {"reference", "map"}
        The open-loop bitstream: the reference's own closed loop, or that of the map with
        ``params.n_modes`` modes.
    progress : callable, optional
        ``progress(stage, done, total)`` now and then.

    Returns
    -------
    dict
        JSON-serialisable: ``open_loop`` (tip error per M of the map, the dense curve for
        M = 1 … K from the Galerkin model's partial sums, the FE model's error, the fitted
        decay exponent, the white-bit baseline, and the modes > 10 with the largest share:
        their alias ``(ω_d,ᵢTs/2π) mod 1`` and their amplitude over the white-bit level —
        resonant ones sit on a line of the bitstream), ``closed_loop`` (tip and modal
        amplitudes, bit agreement with the reference, per model), ``modes_needed``.
    """
    n = check_int("n_samples", n_samples, 1, 10**7)
    kref = check_int("galerkin_modes", galerkin_modes, 1, MAX_GALERKIN_MODES)
    mlist = sorted({check_int("map_modes", m, 1, MAX_MODES) for m in map_modes})
    if mlist[-1] > kref:
        raise ValueError(f"galerkin_modes = {kref} is invalid: allowed at least the largest "
                         f"map truncation M = {mlist[-1]}")
    acc = check_real("accuracy", accuracy, 0.0, 1.0, lo_open=True)
    if bits_from not in ("reference", "map"):
        raise ValueError(f"bits_from = {bits_from!r} is invalid: allowed 'reference' or 'map'")
    _scalar_gamma(params)

    def bar(stage: str) -> Callable[[int], None] | None:
        return None if progress is None else (lambda done: progress(stage, done, n))

    ref = galerkin_model(params, kref)
    fe = finite_element_model(params, elements)
    models = {"galerkin": ref, "fe": fe}
    closed = {}
    for key, model in models.items():
        x0, xd0 = _initial(model, params)
        closed[key] = run_loop(model, params, n, x0, xd0, progress=bar(f"closed {model.name}"))
    map_closed = {m: iterate_map(_map_params(params, m), n) for m in mlist}
    win = closed["galerkin"].window_start
    if bits_from == "reference":
        drive = closed["galerkin"].bits
    else:
        drive = iterate_map(params, n).bits
    x0, xd0 = _initial(ref, params)
    open_ref = run_loop(ref, params, n, x0, xd0, bits=drive, dense=True,
                        progress=bar(f"open {ref.name}"))
    x0, xd0 = _initial(fe, params)
    open_fe = run_loop(fe, params, n, x0, xd0, bits=drive, progress=bar(f"open {fe.name}"))
    amp = _window_amplitude(open_ref.tip, win)
    scale = amp if amp > 0 else 1.0
    count = n + 1 - win

    def err(tip: Array) -> dict[str, float]:
        d = tip[win:] - open_ref.tip[win:]
        mx, rms = float(np.max(np.abs(d))), float(np.sqrt(np.mean(d * d)))
        return {"max_abs": mx, "rms_abs": rms, "max_rel": mx / scale, "rms_rel": rms / scale}

    per_m = {}
    for m in mlist:
        tip_m = map_open_loop(_map_params(params, m), drive)
        e = err(tip_m)
        dense_max = float(open_ref.tail_error_max[m - 1])  # type: ignore[index]
        e["galerkin_truncated_max_abs"] = dense_max
        per_m[str(m)] = e
    dense_max = open_ref.tail_error_max / scale  # type: ignore[operator]
    dense_rms = np.sqrt(open_ref.tail_error_sq / count) / scale  # type: ignore[operator]
    # White-bit baseline: independent random bits give E xᵢ² = (φᵢ(ξa)F₀/ω_d,ᵢ)²/(2(1 − α²))
    # per mode (α = e^{−γTs/2}); the tail Σ_{i>M} φᵢ(1)² E xᵢ² ∝ M⁻³ (docs/findings/fidelity.md)
    alpha = math.exp(-0.5 * ref.gamma * float(params.Ts))
    wd = np.sqrt((ref.omega0 - 0.5 * ref.gamma) * (ref.omega0 + 0.5 * ref.gamma))
    white = (ref.phi_a * ref.phi_tip * params.F0 / wd) ** 2 / (2.0 * (1.0 - alpha**2))
    white_tail = np.append(np.sqrt(np.cumsum(white[::-1])[::-1][1:]), 0.0) / scale
    share = np.sqrt(open_ref.mode_sq / count) / scale  # type: ignore[operator]
    amplification = share / np.sqrt(white) * scale
    alias = (wd * float(params.Ts) / (2.0 * np.pi)) % 1.0
    top = [int(i) for i in np.argsort(share[10:])[::-1][:6] + 10]
    strongest = [{"mode": i + 1, "rms_rel": float(share[i]), "alias": float(alias[i]),
                  "over_white": float(amplification[i])} for i in top]
    ms = np.arange(1, kref + 1, dtype=float)
    envelope = np.maximum.accumulate(dense_max[::-1])[::-1]  # max over every M' ≥ M
    fe_err = err(open_fe.tip)
    below = np.flatnonzero(envelope <= acc)
    needed = int(below[0]) + 1 if below.size else None
    ref_amp = _window_amplitude(closed["galerkin"].tip, win)

    def summary(run: LoopRun, name: str) -> dict[str, object]:
        return {"model": name,
                "tip_amplitude": _window_amplitude(run.tip, win),
                "tip_amplitude_rel_error": (_window_amplitude(run.tip, win) - ref_amp)
                / (ref_amp or 1.0),
                "modal_amplitudes": (0.5 * np.ptp(run.x[win:], axis=0)).tolist(),
                "bits": _bit_agreement(run.bits, closed["galerkin"].bits, win)}

    closed_out = {key: summary(run, models[key].name) for key, run in closed.items()}
    for m, traj in map_closed.items():
        tip = traj.x @ mode_shapes(1.0, m)
        run = LoopRun(tip, traj.bits, traj.x[:, :2], win)
        closed_out[f"map M={m}"] = summary(run, f"map M={m}")
    return {
        "params": params.summary(),
        "n_samples": n,
        "window": [win, n],
        "reference": ref.name,
        "fe": fe.name,
        "bits_from": bits_from,
        "accuracy": acc,
        "open_loop": {
            "tip_amplitude": amp,
            "map": per_m,
            "fe_vs_reference": fe_err,
            "dense_M": ms.astype(int).tolist(),
            "dense_max_rel": dense_max.tolist(),
            "dense_rms_rel": dense_rms.tolist(),
            "white_bits_estimate_rel": white_tail.tolist(),
            "strongest_modes_above_10": strongest,
            "slope_max_rel": _fit_slope(ms, dense_max),
            "slope_rms_rel": _fit_slope(ms, dense_rms),
        },
        "closed_loop": closed_out,
        "modes_needed": needed,
        # trusted when far from the reference's own truncation (M ≤ K/4, as the slope fit)
        "modes_needed_resolved": bool(needed is not None and needed <= kref / 4),
    }


def plot_fidelity(result: dict[str, object], path: str | Path, title: str) -> Path:
    """Tip error against M (log–log): the dense Galerkin curve, the map's points, FE's level.

    Agg canvas, fixed metadata (reproducible PNG, as :mod:`pdo_fmu.studies.figures`).
    """
    from .figures import _figure, _save

    ol = result["open_loop"]  # type: ignore[index]
    fig = _figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
    m = np.array(ol["dense_M"])[:-1]  # M = K: no modes left, error 0
    dmax = np.array(ol["dense_max_rel"])[:-1]
    drms = np.array(ol["dense_rms_rel"])[:-1]
    ax.loglog(m, dmax, "-", color="tab:blue", lw=1.2,
              label="max over window, Galerkin truncated to M")
    ax.loglog(m, drms, "-", color="tab:cyan", lw=1.0, label="rms over window")
    pts = [(int(k), v["max_rel"]) for k, v in ol["map"].items()]
    ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o", color="tab:red", ms=6,
              label="M-mode map, eq. (13) (max)")
    white = np.array(ol["white_bits_estimate_rel"])[:-1]
    ax.loglog(m, white, "--", color="0.3", lw=0.9,
              label="rms if the bits were white (∝ M^-3/2)")
    ax.axhline(ol["fe_vs_reference"]["max_rel"], color="tab:green", ls="--", lw=1,
               label=f"{result['fe']} vs reference (max)")
    ax.axhline(result["accuracy"], color="0.4", ls=":", lw=1,
               label=f"requested accuracy {result['accuracy']:g}")
    ax.axvspan((m[-1] + 1) / 4, m[-1] + 1, color="0.9", zorder=0,
               label="M > K/4: near the reference's own truncation")
    positive = drms[drms > 0]
    lo = 0.3 * positive.min() if positive.size else 1e-12
    ax.set_xlim(1, m[-1] + 1)
    ax.set_ylim(lo, 3 * max(dmax.max(), result["accuracy"]))
    ax.set_xlabel("modes M of the truncated model")
    ax.set_ylabel(f"open-loop tip error / tip amplitude\n(reference {result['reference']})")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def run_fidelity(params: PDOParams, out: str | Path, *, n_samples: int,
                 map_modes: Sequence[int] = MAP_MODES,
                 galerkin_modes: int = DEFAULT_GALERKIN_MODES, elements: int = DEFAULT_ELEMENTS,
                 accuracy: float = 1e-3, bits_from: str = "reference",
                 progress: Callable[[str, int, int], None] | None = None) -> dict[str, object]:
    """:func:`fidelity` written into ``out``: fidelity.json, fidelity.png (``pdo-fmu fidelity``).

    Parameters
    ----------
    params : PDOParams
        The loop, as for :func:`fidelity`.
    out : path
        Output folder (created).
    n_samples, map_modes, galerkin_modes, elements, accuracy, bits_from, progress
        As for :func:`fidelity`.

    Returns
    -------
    dict
        The result of :func:`fidelity` with ``seconds``, as fidelity.json holds it, plus
        the paths ``json`` and ``figure``.
    """
    from .figures import case_label

    out = Path(out)
    t0 = time.perf_counter()
    result = fidelity(params, n_samples, map_modes=map_modes, galerkin_modes=galerkin_modes,
                      elements=elements, accuracy=accuracy, bits_from=bits_from,
                      progress=progress)
    result["seconds"] = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / "fidelity.json"
    text = json.dumps(result, indent=1) + "\n"
    atomic_write(json_path, lambda fh: fh.write(text), mode="w")
    png = plot_fidelity(result, out / "fidelity.png",
                        f"{case_label(params)}\n{n_samples} samples, open loop, the bits of "
                        f"the {bits_from}; window: the last quarter")
    return {**result, "json": str(json_path), "figure": str(png)}
