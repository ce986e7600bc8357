"""The PDO's output, the bitstream: its spectrum and the period of a limit cycle.

Frequencies are in cycles per sample (the bitstream's own sample rate 1/Ts),
0 … ½. Mode i rotates by 2πfᵢ per sample (eq. (13)), so it shows up in the
bitstream at the folded (aliased) frequency of its sample ratio fᵢ.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.validation import check_int

__all__ = ["spectrum", "alias", "bit_period"]


def alias(f: ArrayLike) -> NDArray[np.float64]:
    """Fold sample ratios into the band 0 … ½ cycles per sample (what sampling shows)."""
    frac = np.mod(np.asarray(f, dtype=float), 1.0)
    return np.minimum(frac, 1.0 - frac)


def spectrum(
    bits: ArrayLike, segment: int = 4096
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Power spectral density of a bitstream (Welch: Hann segments, half overlap).

    Parameters
    ----------
    bits : array_like of ±1 (or 0)
        The bitstream; its mean is removed first.
    segment : int
        Segment length (≥ 16; shortened to the data length).

    Returns
    -------
    freq : ndarray
        0 … ½ cycles per sample.
    power : ndarray
        Mean |FFT|² per segment, normalised so that Σ power · Δf equals the
        variance of the bits (a one-sided density).
    """
    b = np.asarray(bits, dtype=float).ravel()
    n = check_int("segment", segment, 16, 2**24)
    if b.size < 16:
        raise ValueError(f"bits has {b.size} samples: allowed at least 16")
    n = min(n, b.size)
    b = b - b.mean()
    win = np.hanning(n)
    step = max(1, n // 2)
    starts = range(0, b.size - n + 1, step)
    acc = np.zeros(n // 2 + 1)
    for k in starts:
        acc += np.abs(np.fft.rfft(b[k:k + n] * win)) ** 2
    acc /= len(starts)
    power = acc / np.sum(win**2)  # two-sided density per cycle/sample
    if n % 2 == 0:  # one-sided: fold the negative frequencies (not DC, not Nyquist)
        power[1:-1] *= 2.0
    else:
        power[1:] *= 2.0
    return np.fft.rfftfreq(n), power


def bit_period(bits: ArrayLike, max_period: int = 5000) -> int | None:
    """Smallest P with b[n + P] = b[n] for every n of the given bits, or None.

    Use the steady-state tail of a run; the result is the period of the limit
    cycle's bit pattern (a PDO limit cycle is periodic in the bits).
    """
    b = np.asarray(bits).ravel()
    pmax = min(check_int("max_period", max_period, 1, 10**7), b.size // 2)
    for p in range(1, pmax + 1):
        if np.array_equal(b[p:], b[:-p]):
            return p
    return None
