"""Linear modes of the clamped-free (cantilever) beam, eqs. (2), (5) of the paper.

Dimensionless as in eq. (3): ξ ∈ [0, 1] (0 clamped, 1 the free tip), the spatial
frequencies Ωᵢ are the roots of cos Ω cosh Ω = −1, the temporal angular frequencies
Ωᵢ². The shapes are computed in a form without cancellation or overflow for any mode
(docs/model.md §2); ∫₀¹ ψᵢ ψⱼ dξ = δᵢⱼ and ψᵢ(1) = 2(−1)ⁱ⁺¹.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .validation import check_int

__all__ = ["MAX_MODES", "cantilever_roots", "mode_shapes", "frequency_ratio", "deflection"]

#: Largest number of modes accepted by the public API.
MAX_MODES = 100


def _characteristic(omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """cos Ω + sech Ω, whose roots are those of cos Ω cosh Ω = −1 (no overflow)."""
    e = np.exp(-omega)
    return np.cos(omega) + 2.0 * e / (1.0 + e * e)


@cache
def _roots(n_modes: int) -> tuple[float, ...]:
    i = np.arange(1, n_modes + 1, dtype=float)
    lo = (i - 1.0) * np.pi  # g(lo) has the sign (-1)^(i-1): exactly one root inside
    hi = i * np.pi
    g_lo = _characteristic(lo)
    for _ in range(200):  # bisection to adjacent floating-point numbers
        mid = 0.5 * (lo + hi)
        done = (mid == lo) | (mid == hi)
        if np.all(done):
            break
        same = np.sign(_characteristic(mid)) == np.sign(g_lo)
        lo = np.where(same & ~done, mid, lo)
        hi = np.where(~same & ~done, mid, hi)
    # of the two bracketing floats take the one with the smaller residual
    pick = np.abs(_characteristic(lo)) <= np.abs(_characteristic(hi))
    return tuple(np.where(pick, lo, hi).tolist())


def cantilever_roots(n_modes: int) -> NDArray[np.float64]:
    """Spatial frequencies Ω₁ … Ω_M of the clamped-free beam.

    Roots of cos Ω cosh Ω = −1 (eq. (5)), found by bisection of the equivalent
    cos Ω + sech Ω = 0 in [(i−1)π, iπ], which holds exactly one root, to the
    last bit of a double.

    Parameters
    ----------
    n_modes : int
        Number of modes M, 1 ≤ M ≤ ``MAX_MODES``.

    Returns
    -------
    ndarray, shape (M,)
        Ωᵢ (dimensionless); the temporal angular frequencies are Ωᵢ².

    Examples
    --------
    >>> cantilever_roots(2).round(6).tolist()
    [1.875104, 4.694091]
    """
    n = check_int("n_modes", n_modes, 1, MAX_MODES)
    return np.array(_roots(n))


def frequency_ratio(n_modes: int) -> NDArray[np.float64]:
    """Ratios νᵢ = Ωᵢ/Ω₁ of eq. (15) (ν₂ ≈ 2.5034; f₂ ≈ ν₂² f₁ by eq. (16))."""
    omega = cantilever_roots(n_modes)
    return omega / omega[0]


_COS_SHIFT = ((np.cos, 1.0), (np.sin, -1.0), (np.cos, -1.0), (np.sin, 1.0))
_SIN_SHIFT = ((np.sin, 1.0), (np.cos, 1.0), (np.sin, -1.0), (np.cos, -1.0))


def mode_shapes(xi: ArrayLike, n_modes: int, derivative: int = 0) -> NDArray[np.float64]:
    """Mode shapes ψᵢ(ξ) of eq. (5), or their ξ-derivatives, in a stable form.

    Parameters
    ----------
    xi : array_like
        Axial positions ξ (dimensionless, 0 = clamp, 1 = tip); any shape.
        Values outside [0, 1] are refused.
    n_modes : int
        Number of modes M (1 ≤ M ≤ ``MAX_MODES``).
    derivative : int
        Order k of d^k ψ / dξ^k, 0 … 3.

    Returns
    -------
    ndarray, shape (M,) + shape(xi)
        ``out[i-1]`` is ψᵢ^{(k)}(ξ); normalised so ∫₀¹ ψᵢ ψⱼ dξ = δᵢⱼ.

    Examples
    --------
    >>> mode_shapes(1.0, 3).round(12).tolist()
    [2.0, -2.0, 2.0]
    """
    k = check_int("derivative", derivative, 0, 3)
    x = np.asarray(xi, dtype=float)
    if x.size and (not np.all(np.isfinite(x)) or x.min() < 0.0 or x.max() > 1.0):
        bad = x[~(np.isfinite(x) & (x >= 0.0) & (x <= 1.0))].ravel()[0]
        raise ValueError(f"xi = {float(bad)!r} is invalid: allowed 0 <= xi <= 1")
    omega = cantilever_roots(n_modes).reshape((-1,) + (1,) * x.ndim)
    theta = omega * x
    e1 = np.exp(-omega)
    d = 1.0 - e1 * e1 + 2.0 * e1 * np.sin(omega)
    nu = (1.0 + e1 * e1 + 2.0 * e1 * np.cos(omega)) / d
    kappa = np.sin(omega) - np.cos(omega) - e1
    e_plus = np.exp(omega * (x - 1.0))
    e_minus = np.exp(-omega * (x + 1.0))
    sign_k = -1.0 if k % 2 else 1.0
    fc, sc = _COS_SHIFT[k]  # d^k/dξ^k cos θ = Ω^k · sc · fc(θ)
    fs, ss = _SIN_SHIFT[k]  # d^k/dξ^k sin θ = Ω^k · ss · fs(θ)
    shape = (
        sign_k * np.exp(-theta)
        - sc * fc(theta)
        + nu * ss * fs(theta)
        + kappa * (e_plus - sign_k * e_minus) / d
    )
    return omega**k * shape


def deflection(x: ArrayLike, xi: ArrayLike) -> NDArray[np.float64]:
    """Beam deflection u(ξ) = Σᵢ xᵢ ψᵢ(ξ) of eq. (4) from modal coordinates.

    Parameters
    ----------
    x : array_like, shape (..., M)
        Modal positions (the last axis runs over the M modes).
    xi : array_like, shape (K,)
        Axial positions, 0 ≤ ξ ≤ 1.

    Returns
    -------
    ndarray, shape (..., K)
        u at every ξ for every leading index of ``x``.
    """
    x = np.asarray(x, dtype=float)
    return x @ mode_shapes(np.asarray(xi, dtype=float).ravel(), x.shape[-1])
