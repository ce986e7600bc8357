"""The bitstream's frequency from the bits alone, gate by gate (docs/sensor.md, model §12).

Two estimators, each a function of one gate's bits plus a small carried state, so that a
read-out FMU can run them once per gate (docs/sensor.md, "The estimators"):

* **counting** — :func:`count_gate`: the sign changes of the bits, with the last bit of
  the previous gate carried so that consecutive gates add up exactly;
  f = changes/(2·pairs) cycles per sample (a sampled oscillation of 0 < f < ½ changes
  sign 2f times per sample on average; the count is 2f·pairs to within one).
* **demodulating** — :func:`demod_gate`: the phase of the bits' fundamental per gate
  (the DFT of the gate at a reference frequency f_ref), and the frequency from the phase
  advance between consecutive gates. The first gate acquires f_ref (its count, refined by
  the phase difference of its two halves, :func:`split_frequency`); f_ref then stays
  fixed, so the phases of successive gates telescope: averaging m gates is the phase
  difference over m gates, and the 1-bit quantisation falls as 1/τ.

Arithmetic: IEEE-754 double +, −, ×, ÷, sqrt and floor only (correctly rounded, or exact,
on every conforming platform), sums in sample order, no fused multiply-add; the sine,
cosine and arctangent are the polynomials of :func:`sincos_turns` and
:func:`phase_turns`, not libm's, so numpy and a C mirror give the same bits (a C build
needs ``-ffp-contract=off``, as ``noise.h``). Phases and frequencies are in turns and
cycles per sample.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MIN_GATE", "DemodState", "sincos_turns", "phase_turns", "wrap_turns",
           "count_gate", "count_frequency", "gate_phasor", "split_frequency", "demod_gate",
           "count_run", "demod_run"]

Array = NDArray[np.float64]

#: Shortest gate (bits) the estimators accept.
MIN_GATE = 4

# Taylor coefficients of sin(2πw) (odd powers) and cos(2πw) (even powers) in w (turns),
# |w| ≤ 1/8: the first omitted terms are below 1e-19 (the same literals in C)
_SIN = (6.283185307179586, -41.34170224039976, 81.60524927607506, -76.70585975306139,
        42.058693944897655, -15.09464257682299, 3.819952584848282, -0.7181223017785006,
        0.10422916220813984, -0.012031585942120627)
_COS = (1.0, -19.739208802178716, 64.9393940226683, -85.45681720669373, 60.24464137187666,
        -26.4262567833744, 7.903536371318469, -1.714390711088672, 0.28200596845579123,
        -0.03638284114254567)
# atan(z) = Σ (−1)ᵏ z²ᵏ⁺¹/(2k+1) for |z| ≤ tan(π/16) ≈ 0.199 (first omitted term < 1e-18)
_ATAN = (1.0, -0.3333333333333333, 0.2, -0.14285714285714285, 0.1111111111111111,
         -0.09090909090909091, 0.07692307692307693, -0.06666666666666667,
         0.058823529411764705, -0.05263157894736842, 0.047619047619047616,
         -0.043478260869565216)
_TWO_OVER_PI = 0.6366197723675814  # 4 atan(·) in radians → turns: ×4/(2π)


def _horner(coeffs: tuple[float, ...], w2: Array | float) -> Array | float:
    p = coeffs[-1]
    for c in coeffs[-2::-1]:
        p = p * w2 + c
    return p


def sincos_turns(t: ArrayLike) -> tuple[Array, Array]:
    """cos(2πt) and sin(2πt) for t ≥ 0 (turns), IEEE operations only (module docstring).

    t is reduced exactly: r = t − floor(t), the quadrant q = floor(4r), w = r − q/4 (exact:
    Sterbenz), and for w > 1/8 the complement 1/4 − w (exact) with sine and cosine swapped;
    the polynomials then run on |2πw| ≤ π/4. Accurate to a few ulp.

    Returns
    -------
    (cos, sin) : ndarrays of the shape of t
    """
    t = np.asarray(t, dtype=np.float64)
    r = t - np.floor(t)
    q = np.floor(4.0 * r)
    w = r - 0.25 * q
    swap = w > 0.125
    w = np.where(swap, 0.25 - w, w)
    w2 = w * w
    s = w * _horner(_SIN, w2)
    c = _horner(_COS, w2)
    c, s = np.where(swap, s, c), np.where(swap, c, s)
    # rotate by q quarter turns: (c, s) → (−s, c) per quarter
    cos = np.where(q == 0, c, np.where(q == 1, -s, np.where(q == 2, -c, s)))
    sin = np.where(q == 0, s, np.where(q == 1, c, np.where(q == 2, -s, -c)))
    return cos, sin


def phase_turns(y: float, x: float) -> float:
    """atan2(y, x)/(2π) in [−½, ½] (turns), IEEE operations only; 0 for x = y = 0.

    |y|/|x| or its inverse (≤ 1) is halved twice with atan z = 2 atan(z/(1 + √(1 + z²)))
    to ≤ tan(π/16), where the series of :data:`_ATAN` converges; then the octant and
    quadrant are restored exactly.
    """
    ax, ay = abs(float(x)), abs(float(y))
    if ax == 0.0 and ay == 0.0:
        return 0.0
    swap = ay > ax
    z = ax / ay if swap else ay / ax
    for _ in range(2):
        z = z / (1.0 + float(np.sqrt(1.0 + z * z)))
    a = z * float(_horner(_ATAN, z * z)) * _TWO_OVER_PI  # atan in turns, 0 … 1/8
    if swap:
        a = 0.25 - a
    if x < 0.0:
        a = 0.5 - a
    return -a if y < 0.0 else a


def wrap_turns(t: float) -> float:
    """t − floor(t + ½): a phase difference in turns brought into [−½, ½)."""
    return t - float(np.floor(t + 0.5))


def _bits(bits: ArrayLike) -> NDArray[np.float64]:
    b = np.asarray(bits)
    if b.ndim != 1 or len(b) < MIN_GATE:
        raise ValueError(f"bits of shape {b.shape} are invalid: allowed one gate of at least "
                         f"{MIN_GATE} bits")
    b = b.astype(np.float64)
    if not np.all(np.abs(b) == 1.0):
        raise ValueError("bits are invalid: allowed the values -1 and +1 only")
    return b


def count_gate(bits: ArrayLike, last_bit: int = 0) -> tuple[int, int, int]:
    """Sign changes in one gate: ``(changes, pairs, last_bit)``.

    Parameters
    ----------
    bits : array of ±1
        The gate's bits in sample order (at least :data:`MIN_GATE`).
    last_bit : int
        The carried state: the previous gate's last bit (±1), or 0 for the first gate.

    Returns
    -------
    changes : int
        Sign changes between consecutive bits, the pair (last_bit, bits[0]) included when
        last_bit ≠ 0.
    pairs : int
        The pairs compared: len(bits), or len(bits) − 1 for the first gate.
    last_bit : int
        bits[−1], the state for the next gate.

    Notes
    -----
    f = changes/(2·pairs) (:func:`count_frequency`): consecutive gates add up to the count of
    their union, so the error of m gates is that of one gate of m times the length, < 1/(2·pairs)
    for a clean sampled oscillation of 0 < f < ½ (docs/sensor.md).
    """
    b = _bits(bits)
    if last_bit not in (-1, 0, 1):
        raise ValueError(f"last_bit = {last_bit!r} is invalid: allowed -1, 0 or +1")
    changes = int(np.count_nonzero(b[1:] != b[:-1]))
    pairs = len(b) - 1
    if last_bit != 0:
        changes += int(b[0] != last_bit)
        pairs += 1
    return changes, pairs, int(b[-1])


def count_frequency(changes: int, pairs: int) -> float:
    """The counting estimate changes/(2·pairs) in cycles per sample (0 … ½)."""
    return changes / (2.0 * pairs)


def gate_phasor(bits: ArrayLike, f_ref: float) -> tuple[float, float]:
    """The gate's DFT at f_ref: Σⱼ bⱼ e^{−2πi f_ref j}, j = 0 … N−1 (the gate's own index).

    The reference's phase f_ref·j is rounded once (a product), reduced and fed to
    :func:`sincos_turns`; the sums run in sample order (``np.cumsum``), as a C loop does.

    Returns
    -------
    (re, im) : floats
    """
    b = _bits(bits)
    f_ref = float(f_ref)
    cos, sin = sincos_turns(f_ref * np.arange(len(b), dtype=np.float64))
    return float(np.cumsum(b * cos)[-1]), float(np.cumsum(-(b * sin))[-1])


def split_frequency(bits: ArrayLike, f_ref: float) -> float:
    """The frequency of one gate from the phase advance between its two halves.

    X₁, X₂ = the DFT at f_ref of the first and the second h = N//2 bits, with one index
    j = 0 … 2h−1 for both, so that arg(X₂X̄₁) = 2π(f − f_ref)h: f = f_ref + phase/h.
    Unambiguous for |f − f_ref|·h < ½; f_ref from the count of the same gate is within
    1/(2(N−1)) of f, a quarter turn of margin.
    """
    b = _bits(bits)
    h = len(b) // 2
    f_ref = float(f_ref)
    cos, sin = sincos_turns(f_ref * np.arange(2 * h, dtype=np.float64))
    re, im = b[: 2 * h] * cos, -(b[: 2 * h] * sin)
    r1, i1 = float(np.cumsum(re[:h])[-1]), float(np.cumsum(im[:h])[-1])
    r2, i2 = float(np.cumsum(re[h:])[-1]), float(np.cumsum(im[h:])[-1])
    # X₂·conj(X₁)
    return f_ref + phase_turns(i2 * r1 - r2 * i1, r2 * r1 + i2 * i1) / h


class DemodState(NamedTuple):
    """The carried state of :func:`demod_gate` (three numbers: a C struct mirrors it).

    Attributes
    ----------
    f_ref : float
        The reference frequency (cycles per sample) fixed at acquisition; 0 before.
    phase : float
        The previous gate's phase arg X/(2π) in turns (−½ … ½).
    gates : int
        Gates since acquisition (0: the next gate acquires).
    """

    f_ref: float = 0.0
    phase: float = 0.0
    gates: int = 0


#: Largest |f − f_ref|·N of a valid gate (a quarter turn of margin to the ambiguity at ½).
_MARGIN = 0.25


def demod_gate(bits: ArrayLike, state: DemodState | None = None
               ) -> tuple[float, bool, DemodState]:
    """The demodulating estimate of one gate: ``(f, valid, state)``.

    Parameters
    ----------
    bits : array of ±1
        The gate's N bits in sample order (N ≥ :data:`MIN_GATE`, the same N every gate).
    state : DemodState, optional
        The carried state; None or ``DemodState()`` for the first gate (acquisition).

    Returns
    -------
    f : float
        Cycles per sample. Acquisition: f_ref = :func:`split_frequency` at the gate's count.
        After: f = f_ref + wrap(φ − φ_prev − f_ref·N)/N, φ = arg X/(2π) of
        :func:`gate_phasor` at f_ref (the index of each gate starts at 0, so the reference
        phase falls back by f_ref·N per gate).
    valid : bool
        False when the gate has no sign change (a latched loop, constant bits: f = 0, in
        either state), no fundamental (X = 0) or |f − f_ref|·N > ¼ (the frequency moved out
        of the reference's capture range); the state then returns to acquisition, and the
        next gate acquires again (docs/sensor.md, "The estimators").
    state : DemodState
        For the next gate.

    Notes
    -----
    The sign changes are checked first: constant bits have a small non-zero phasor unless
    f_ref·N is an integer, the same every gate, so after acquisition the phase advance
    alone would read round(f_ref·N)/N, valid when that is within the capture range.
    """
    b = _bits(bits)
    n = len(b)
    if state is None:
        state = DemodState()
    changes, pairs, _ = count_gate(b)
    if changes == 0:
        return 0.0, False, DemodState()
    if state.gates == 0:
        f_ref = split_frequency(b, count_frequency(changes, pairs))
        re, im = gate_phasor(b, f_ref)
        if re == 0.0 and im == 0.0:
            return 0.0, False, DemodState()
        return f_ref, True, DemodState(f_ref, phase_turns(im, re), 1)
    re, im = gate_phasor(b, state.f_ref)
    if re == 0.0 and im == 0.0:
        return state.f_ref, False, DemodState()
    phase = phase_turns(im, re)
    offset = wrap_turns(phase - state.phase - state.f_ref * n) / n
    if abs(offset) * n > _MARGIN:
        return state.f_ref + offset, False, DemodState()
    return state.f_ref + offset, True, DemodState(state.f_ref, phase, state.gates + 1)


def _gates(bits: ArrayLike, gate: int) -> NDArray[np.int8]:
    b = np.asarray(bits)
    if not isinstance(gate, int | np.integer) or gate < MIN_GATE:
        raise ValueError(f"gate = {gate!r} is invalid: allowed an integer >= {MIN_GATE}")
    k = len(b) // gate
    if k < 1:
        raise ValueError(f"gate = {gate} is invalid with {len(b)} bits: allowed at most "
                         f"{len(b)}")
    return b[: k * gate].reshape(k, gate)


def count_run(bits: ArrayLike, gate: int) -> Array:
    """:func:`count_gate` over consecutive gates of a bit sequence: one frequency per gate
    (the first gate N − 1 pairs, then N, the last bit carried)."""
    out, last = [], 0
    for g in _gates(bits, gate):
        changes, pairs, last = count_gate(g, last)
        out.append(count_frequency(changes, pairs))
    return np.array(out)


def demod_run(bits: ArrayLike, gate: int) -> tuple[Array, NDArray[np.bool_]]:
    """:func:`demod_gate` over consecutive gates: the frequencies and valid flags."""
    f, ok, state = [], [], DemodState()
    for g in _gates(bits, gate):
        fk, valid, state = demod_gate(g, state)
        f.append(fk)
        ok.append(valid)
    return np.array(f), np.array(ok, dtype=bool)
