"""Counter-based Gaussian noise: the same bits in numpy and in C everywhere (docs/model.md §11).

The draw for counter n of a stream depends only on (seed, stream, n): no generator state,
so a run can be replayed from any sample, an FMU state restored, and a batch split in
any way without changing a single draw. The generator is written twice, here (numpy) and
in ``noise.h`` (C, next to this file), and both use only

* integer operations on uint64 (wrapping multiply, add, xor, shifts), and
* IEEE-754 double +, −, ×, ÷ and sqrt (correctly rounded everywhere, no fused multiply-add),

so they agree bit for bit (tests/physics/test_noise_kernel.py) — no libm exp/log/sin/cos in the
noise path: ln is :func:`log_positive`, written with those operations only.

The generator (docs/model.md §11.1):

* ``mix(z)``: SplitMix64's finaliser (Stafford's Mix13), a bijection of uint64;
* the key of a stream: ``key = mix(mix(seed + G) + stream·G)``, G = 0x9E3779B97F4A7C15;
* the words of counter n: ``x = mix(key + n·G)`` (SplitMix64 under the key), then
  ``w₀ = x`` and ``wⱼ = mix(x + j·G)`` for j ≥ 1;
* uniforms in [−1, 1) on a 2⁻⁵¹ grid: the top 52 bits of a word as the fraction of a
  double in [2, 4), minus 3 (exact);
* Marsaglia's polar method: try t uses u = U(w₂ₜ), v = U(w₂ₜ₊₁), s = u·u + v·v and is
  accepted iff 0 < s < 1 (probability π/4); then r = sqrt((−2·ln s)/s) and the pair of
  independent standard normals is (u·r, v·r).

Streams (one per noise source, one per mode for the thermal force): see
:data:`STREAM_COMPARATOR`, :data:`STREAM_PULSE`, :func:`thermal_stream`. A thermal step
uses both normals of its counter; the streams of one normal per sample (comparator,
pulse) take z₁ of pair ⌊n/2⌋ for even n and its z₂ for odd n (:func:`single_normals`).

The thermomechanical increment of one mode over a step h (docs/model.md §11.2):
:func:`thermal_covariance`, :func:`thermal_factor`, :func:`thermal_factor_map`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "SEED_MAX", "GOLDEN", "STREAM_COMPARATOR", "STREAM_PULSE", "STREAM_THERMAL",
    "thermal_stream", "mix_int", "mix", "stream_key", "counter_words", "word", "uniform",
    "log_positive", "normal_pairs", "single_normals", "single_normal_run", "normals",
    "thermal_covariance", "thermal_factor",
    "thermal_factor_map",
]

Array = NDArray[np.float64]
U64 = NDArray[np.uint64]

_MASK = (1 << 64) - 1
#: Largest seed (seeds are the integers 0 … 2⁶⁴ − 1).
SEED_MAX = _MASK
#: SplitMix64's increment (odd): 2⁶⁴/φ rounded to odd.
GOLDEN = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB

#: Stream of the comparator noise (one normal per sample n ≥ 0).
STREAM_COMPARATOR = 1
#: Stream of the pulse-amplitude noise (one normal per pulse, at its instant n ≥ 1).
STREAM_PULSE = 2
#: Base of the thermal streams: mode i (1-based) draws from ``STREAM_THERMAL + i``.
STREAM_THERMAL = 256

_U30, _U27, _U31, _U12 = (np.uint64(k) for k in (30, 27, 31, 12))
_UM1, _UM2 = np.uint64(_M1), np.uint64(_M2)
_EXP2 = np.uint64(0x4000000000000000)  # the exponent bits of [2, 4)
_ONE = np.uint64(0x3FF0000000000000)
_FRACTION = np.uint64((1 << 52) - 1)
_U52 = np.uint64(52)
_SQRT2_BITS = np.uint64(0x3FF6A09E667F3BCD)  # 1.4142135623730951, the double nearest √2
#: ln 2 split as fdlibm does: LN2_HI has 32 significant bits, so e·LN2_HI is exact
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
#: 2/(2k+1), k = 1 … 11: ln m = 2f + f·w·Σ cₖ w^{k−1}, f = (m−1)/(m+1), w = f²
_LOG_COEFFS = tuple(2.0 / (2 * k + 1) for k in range(1, 12))


def thermal_stream(mode: int) -> int:
    """The stream of the thermal force on mode ``mode`` (1-based): ``STREAM_THERMAL + mode``."""
    return STREAM_THERMAL + int(mode)


def mix_int(z: int) -> int:
    """SplitMix64's finaliser on a Python int (taken modulo 2⁶⁴)."""
    z &= _MASK
    z = ((z ^ (z >> 30)) * _M1) & _MASK
    z = ((z ^ (z >> 27)) * _M2) & _MASK
    return z ^ (z >> 31)


def mix(z: U64) -> U64:
    """SplitMix64's finaliser, elementwise on a uint64 array (a new array; wraps mod 2⁶⁴)."""
    z = z ^ (z >> _U30)
    z *= _UM1
    z ^= z >> _U27
    z *= _UM2
    z ^= z >> _U31
    return z


def stream_key(seed: int, stream: int) -> int:
    """The key of ``stream`` under ``seed``: mix(mix(seed + G) + stream·G) (docs/model.md §11.1)."""
    inner = mix_int((int(seed) + GOLDEN) & _MASK)
    return mix_int((inner + int(stream) * GOLDEN) & _MASK)


def _u64(values: ArrayLike) -> U64:
    return np.asarray(values, dtype=np.uint64)


def counter_words(keys: ArrayLike, n: ArrayLike) -> U64:
    """x = mix(key + n·G) for every key and counter (broadcast): word 0 of each draw."""
    keys, n = np.broadcast_arrays(_u64(keys), _u64(n))
    shape = keys.shape
    keys, n = keys.ravel(), n.ravel()  # 1-d arrays: numpy scalars would warn on wrapping
    return mix(keys + n * np.uint64(GOLDEN)).reshape(shape)


def word(x: U64, j: int) -> U64:
    """Word j of the draws whose word 0 is ``x``: x itself for j = 0, else mix(x + j·G)."""
    if j == 0:
        return x
    return mix(x + np.uint64((j * GOLDEN) & _MASK))


def uniform(w: U64) -> Array:
    """Uniform in [−1, 1) on the grid 2⁻⁵¹ from the top 52 bits of each word (exact)."""
    return ((w >> _U12) | _EXP2).view(np.float64) - 3.0


def log_positive(s: ArrayLike) -> Array:
    """ln s for positive normal doubles, with IEEE +, −, ×, ÷ only (≤ 2 ulp; docs/model.md §11.1).

    s = 2ᵉ·m with e and m ∈ [1, 2) read from the bits, then m ∈ (√½, √2] (halved, e + 1,
    when above the double nearest √2; integer operations on the bits, as in noise.h);
    ln m = 2 atanh f, f = (m − 1)/(m + 1) (|f| < 0.172), by 11 terms of the series in
    w = f² (Horner, in this order), and
    ln s = e·LN2_HI + (e·LN2_LO + ln m). Zero, negative, subnormal or non-finite input is
    not handled (the polar method never makes one).
    """
    s = np.asarray(s, dtype=np.float64)
    bits = s.view(np.uint64)
    mbits = (bits & _FRACTION) | _ONE  # m ∈ [1, 2)
    big = (mbits > _SQRT2_BITS).astype(np.uint64)  # positive doubles order as their bits
    mbits -= big << _U52  # m/2, exactly
    m = mbits.view(np.float64)
    e = ((bits >> _U52) + big).astype(np.float64) - 1023.0
    f = (m - 1.0) / (m + 1.0)
    w = f * f
    p = np.full_like(w, _LOG_COEFFS[-1])
    for c in _LOG_COEFFS[-2::-1]:
        p = p * w + c
    ln_m = f * 2.0 + f * (w * p)
    return e * _LN2_HI + (e * _LN2_LO + ln_m)


def _try(x: U64, t: int) -> tuple[Array, Array, Array]:
    u = uniform(word(x, 2 * t))
    v = uniform(word(x, 2 * t + 1))
    return u, v, u * u + v * v


def normal_pairs(keys: ArrayLike, n: ArrayLike) -> tuple[Array, Array]:
    """The two standard normals of counter ``n`` of each stream key (broadcast shapes).

    Marsaglia's polar method on the words of :func:`counter_words` (docs/model.md §11.1): try t
    uses words 2t and 2t + 1; the first accepted try gives (u·r, v·r), r = sqrt((−2 ln s)/s).
    """
    x = counter_words(keys, n)
    shape = x.shape
    x = x.ravel()
    u, v, s = _try(x, 0)
    bad = ~((s > 0.0) & (s < 1.0))
    t = 0
    while bad.any():
        t += 1
        idx = np.nonzero(bad)
        u2, v2, s2 = _try(x[idx], t)
        u[idx], v[idx], s[idx] = u2, v2, s2
        bad[idx] = ~((s2 > 0.0) & (s2 < 1.0))
    r = np.sqrt((-2.0 * log_positive(s)) / s)
    return (u * r).reshape(shape), (v * r).reshape(shape)


def single_normals(keys: ArrayLike, n: ArrayLike) -> Array:
    """One standard normal per counter n (broadcast with the keys): z₁ of pair ⌊n/2⌋ for even
    n, its z₂ for odd n — the streams of one normal per sample (comparator, pulse; §11.1)."""
    n = _u64(n)
    z1, z2 = normal_pairs(keys, n >> np.uint64(1))
    return np.where((n & np.uint64(1)) == 1, z2, z1)


def single_normal_run(keys: ArrayLike, lo: int, hi: int) -> Array:
    """:func:`single_normals` of counters lo … hi−1 for every key, shape (hi − lo, *keys.shape),
    each pair drawn once."""
    keys = _u64(keys)
    pairs = np.arange(lo >> 1, ((hi - 1) >> 1) + 1, dtype=np.uint64)
    z1, z2 = normal_pairs(keys[None], pairs.reshape((-1,) + (1,) * keys.ndim))
    seq = np.stack((z1, z2), axis=1).reshape((-1,) + keys.shape)
    start = lo - 2 * (lo >> 1)
    return seq[start : start + hi - lo]


def normals(seed: int, stream: int, n: ArrayLike) -> Array:
    """:func:`single_normals` of ``stream`` under ``seed`` at the counters ``n``."""
    return single_normals(np.uint64(stream_key(seed, stream)), n)


# ------------------------------------------------------------- thermal increment
def _broadcast(*values: ArrayLike) -> list[Array]:
    return list(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values)))


def _integral_s2_series(h: Array, w0: Array, g: Array) -> Array:
    """∫₀ʰ s(u)² du by the Taylor series of the impulse response s (for ω₀h ≤ 1).

    s'' + γs' + ω₀²s = 0, s(0) = 0, s'(0) = 1; with σₖ = sₖhᵏ the scaled coefficients,
    σ₁ = h, σₖ₊₂ = −(γh(k+1)σₖ₊₁ + ω₀²h²σₖ)/((k+2)(k+1)), and ∫₀ʰ s² = h Σₙ qₙ/(n+1),
    qₙ = Σⱼ σⱼσₙ₋ⱼ: every term decreases from the first (h³/3), no cancellation.
    """
    n_terms = 32
    sig = [np.zeros_like(h), h.copy()]
    gh, wh2 = g * h, (w0 * h) ** 2
    for k in range(n_terms - 2):
        sig.append(-(gh * (k + 1) * sig[k + 1] + wh2 * sig[k]) / ((k + 2) * (k + 1)))
    total = np.zeros_like(h)
    for n in range(n_terms - 1, 1, -1):  # smallest terms first
        q = np.zeros_like(h)
        for j in range(1, n):
            q = q + sig[j] * sig[n - j]
        total = total + q / (n + 1)
    return h * total


def thermal_covariance(h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike,
                       kT: ArrayLike) -> tuple[Array, Array, Array]:
    """Covariance of the exact thermal increment of (x, ẋ) over a step h (docs/model.md §11.2).

    The force noise of intensity 2γkT on ẍ + γẋ + ω₀²x = ξ(τ) adds over h the Gaussian
    increment of covariance Q = 2γkT ∫₀ʰ (s, ṡ)ᵀ(s, ṡ) du = Σ∞ − ΦΣ∞Φᵀ, s the impulse
    response, Σ∞ = diag(kT/ω₀², kT). Written without cancellation for any h:
    Q_xẋ = γkT s(h)², Q_ẋẋ = ω₀²Q_xx + 2γkT s(h)e^{−γh/2}cos ω_d h, and
    Q_xx = 2γkT ∫₀ʰ s² by a series for ω₀h ≤ 1, else in closed form. Under-damped modes.

    Returns
    -------
    q_xx, q_xxdot, q_xdotxdot : ndarray
        The three distinct entries, broadcast over the inputs.
    """
    h, w0, g, kt = _broadcast(h, omega0, gamma, kT)
    a = 0.5 * g
    wd = np.sqrt((w0 - a) * (w0 + a))
    decay = np.exp(-a * h)
    sn, cs = np.sin(wd * h), np.cos(wd * h)
    s_h = decay * sn / wd
    small = w0 * h <= 1.0
    g_int = np.empty_like(h)  # γ∫₀ʰ s² du
    if np.any(small):
        g_int[small] = g[small] * _integral_s2_series(h[small], w0[small], g[small])
    big = ~small
    if np.any(big):
        # γ∫₀ʰ s² = [4ω²(1−E) − 2γ²E sin² − 4γωE sin cos]/(2ω²(γ² + 4ω²)), E = e^{−γh},
        # ω = ω_d, the trigonometric functions of ωh (relative cancellation < 3 for ω₀h > 1)
        gb, wb, e2 = g[big], wd[big], decay[big] ** 2
        snb, csb = sn[big], cs[big]
        num = (4.0 * wb * wb * -np.expm1(-gb * h[big]) - 2.0 * gb * gb * e2 * snb * snb
               - 4.0 * gb * wb * e2 * snb * csb)
        g_int[big] = num / (2.0 * wb * wb * (gb * gb + 4.0 * wb * wb))
    q_xx = 2.0 * kt * g_int
    q_xv = g * kt * s_h * s_h
    q_vv = w0 * w0 * q_xx + 2.0 * g * kt * s_h * (decay * cs)
    return q_xx, q_xv, np.maximum(q_vv, 0.0)


def thermal_factor(h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike,
                   kT: ArrayLike) -> tuple[Array, Array, Array]:
    """Lower Cholesky factor (l₁₁, l₂₁, l₂₂) of :func:`thermal_covariance` in (x, ẋ).

    The increment is (Δx, Δẋ) = (l₁₁n₁, l₂₁n₁ + l₂₂n₂) for the normal pair (n₁, n₂) of the
    mode's stream (docs/model.md §11.2); all zero where kT = 0 or γ = 0 (no bath coupling).
    """
    q_xx, q_xv, q_vv = thermal_covariance(h, omega0, gamma, kT)
    l11 = np.sqrt(q_xx)
    with np.errstate(divide="ignore", invalid="ignore"):
        l21 = np.where(l11 > 0.0, q_xv / np.where(l11 > 0.0, l11, 1.0), 0.0)
    l22 = np.sqrt(np.maximum(q_vv - l21 * l21, 0.0))
    return l11, l21, l22


def thermal_factor_map(h: ArrayLike, omega0: ArrayLike, gamma: ArrayLike,
                       kT: ArrayLike) -> tuple[Array, Array, Array]:
    """:func:`thermal_factor` in the map's coordinates (x, v), v = −(γx/2 + ẋ)/ω_d (eq. (13)).

    (Δx, Δv) = (m₁₁n₁, m₂₁n₁ + m₂₂n₂) with m₁₁ = l₁₁, m₂₁ = −(γl₁₁/2 + l₂₁)/ω_d,
    m₂₂ = −l₂₂/ω_d: the same increment as in (x, ẋ) for the same normals (docs/model.md §11.2).
    """
    l11, l21, l22 = thermal_factor(h, omega0, gamma, kT)
    _, w0, g = _broadcast(h, omega0, gamma)
    a = 0.5 * g
    wd = np.sqrt((w0 - a) * (w0 + a))
    return l11, -(a * l11 + l21) / wd, -l22 / wd
