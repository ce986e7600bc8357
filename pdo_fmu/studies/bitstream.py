"""The PDO's output, the bitstream: its spectrum and the period of a limit cycle.

Frequencies are in cycles per sample (the bitstream's own sample rate 1/Ts),
0 … ½. Mode i rotates by 2πfᵢ per sample (eq. (13)), so it shows up in the
bitstream at the folded (aliased) frequency of its sample ratio fᵢ.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.validation import check_int

if TYPE_CHECKING:
    from ..physics.params import PDOParams

__all__ = ["spectrum", "alias", "bit_period", "run_spectrum"]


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


def run_spectrum(params: PDOParams, bits: ArrayLike, out: str | Path, *, n_steps: int,
                 source: str = "map") -> dict[str, object]:
    """The spectrum of ``bits``, its strongest peaks and the bit period: spectrum.png in ``out``.

    Parameters
    ----------
    params : PDOParams
        The loop that made the bits (its sample ratios fᵢ give the mode aliases).
    bits : array_like of ±1
        The bits analysed (the steady-state tail of a run).
    out : path
        Output folder (created).
    n_steps : int
        Samples of the whole run (for the figure's title).
    source : {"map", "fmu"}
        Where the bits come from: the closed-form map or the FMU co-simulation.

    Returns
    -------
    dict
        ``params``, ``source``, ``n_bits``, ``period`` (None: none found), ``latched``
        (constant bits: no line, no peaks), the five strongest distinct
        ``peak_frequencies`` (cycles per sample), ``mode_aliases``,
        ``power_at_mode_aliases`` and the ``figure`` path.
    """
    from .figures import case_label, plot_spectrum

    b = np.asarray(bits)
    freq, power = spectrum(b)
    aliases = alias(params.f)
    period = bit_period(b, min(10_000, len(b) // 2))
    # a latched loop's bits are constant: no power at all, so no line (the old code listed
    # the five "strongest" of equal zero bins)
    latched = bool(b.size) and bool(np.all(b == b.ravel()[0]))
    order = [] if latched else np.argsort(power)[::-1]
    peaks: list[float] = []
    for k in order:  # the strongest distinct peaks (at least 3 bins apart)
        if all(abs(freq[k] - q) > 3 * freq[1] for q in peaks):
            peaks.append(float(freq[k]))
        if len(peaks) == 5:
            break
    at_modes = [float(power[int(np.argmin(np.abs(freq - a)))]) for a in aliases]
    x0 = ",".join(f"{v:g}" for v in params.x0)
    png = plot_spectrum(freq, power, aliases, params.f, Path(out) / "spectrum.png",
                        f"{case_label(params)}, x0 = ({x0}):\n"
                        f"last {len(b)} of {n_steps} bits "
                        f"({'closed-form map' if source == 'map' else 'FMU co-simulation'})"
                        f"; period {period if period else 'none found'}"
                        + ("; latched: no spectrum line" if latched else ""))
    return {"params": params.summary(), "source": source, "n_bits": int(len(b)),
            "period": period, "latched": latched, "peak_frequencies": peaks,
            "mode_aliases": aliases.tolist(),
            "power_at_mode_aliases": at_modes, "figure": str(png)}
