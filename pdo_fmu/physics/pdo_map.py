"""The closed-form iterated map of the PDO, eq. (13), for M modes.

(x, v)ₙ is the state just **after** the pulse at τₙ (docs/design.md §1); one step is
zᵢ ← αᵢ e^{2πifᵢ} zᵢ + iζᵢ b₍ₙ₋L₎ with zᵢ = xᵢ + ivᵢ (docs/model.md §6), bₙ = sgn(u(ξs, τₙ))
with sgn(0) = +1 and b₋L … b₋₁ = ``b_pre``; the impulse applied at τₙ is
Jₙ = −σF₀b₍ₙ₋L₋₁₎ (eq. (8)), J₀ = 0. The extensions of docs/model.md §10 (finite pulse:
the affine map (P2) in the state wₙ; offset y₀; one γᵢ per mode) take a general loop; a
batch whose sets all have δ = 0 and y₀ = 0 runs the paper's map operation for
operation.

:func:`iterate_map` records one whole trajectory; :func:`iterate_map_batch` runs many
parameter sets at once and keeps only what sweeps need. Two loops give the same bits:
the compiled kernel (``_kernel.c``) and the numpy loop here (the reference and the
fallback); :data:`KERNEL` says which one runs, :data:`KERNEL_INFO` why, and
``PDO_FMU_KERNEL=numpy|compiled`` forces one. How the kernel reproduces numpy's
rounding, checked at import: docs/performance.md. Noise (``kT``,
``comparator_noise``, ``pulse_noise``) runs a third loop, counter-based draws added to
the noise-free steps: docs/model.md §11.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.noise import STREAM_PULSE as _STREAM_PULSE
from ..core.noise import normal_pairs, normals, single_normal_run
from ..core.validation import check_int
from .params import PDOParams

__all__ = ["MapTrajectory", "BatchResult", "iterate_map", "iterate_map_batch", "sgn",
           "KERNEL", "KERNEL_INFO"]

Array = NDArray[np.float64]

#: Longest run accepted by the map (steps).
MAX_STEPS = 10**9


def sgn(y: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """The quantiser of eq. (10): +1 for y ≥ 0 (also for −0.0), −1 for y < 0."""
    return np.where(np.asarray(y) >= 0.0, 1.0, -1.0)


@dataclass(frozen=True)
class MapTrajectory:
    """One trajectory of the map, n = 0 … N (N = number of steps).

    Attributes
    ----------
    params : PDOParams
        The parameters it was computed with.
    t : ndarray, shape (N+1,)
        Sampling instants τₙ = n·Ts.
    x, v : ndarray, shape (N+1, M)
        Modal positions and map velocities of eq. (13), **post-pulse** at τₙ
        (for δ > 0: x the true positions at τₙ, v the map state wₙ's velocity
        coordinate, i.e. the state before the pulse plus the kick a Dirac pulse
        would add, docs/model.md §10).
    bits : ndarray of int8, shape (N+1,)
        bₙ = sgn(u(ξs, τₙ) − y₀) (y₀ = ``params.offset``, 0 by default).
    impulse : ndarray, shape (N+1,)
        Jₙ = −σF₀b₍ₙ₋L₋₁₎ applied at τₙ (J₀ = 0; b_pre before the start); with pulse
        noise −σF₀b₍ₙ₋L₋₁₎(1 + pulse_noise·gₙ) (docs/model.md §11.3).
    pulse : ndarray, shape (N+1,), optional
        The pulse amplitudes Jₙ/(−σF₀) the map applied (b₍ₙ₋L₋₁₎, times 1 + pulse_noise·gₙ
        with pulse noise), kept where they are not impulse/(−σF₀) exactly: with pulse
        noise or F₀ = 0 (the open loop); else None.
    """

    params: PDOParams
    t: Array
    x: Array
    v: Array
    bits: NDArray[np.int8]
    impulse: Array
    pulse: Array | None = None

    @property
    def y(self) -> Array:
        """Sensed deflection u(ξs, τₙ) = Σ ψᵢ(ξs) xᵢ,ₙ."""
        return self.x @ self.params.psi_s

    def v_pre(self) -> Array:
        """Map velocities just **before** the pulse at τₙ (v₀ unchanged: no pulse at τ₀).

        vₙ − ζ b₍ₙ₋L₋₁₎: for δ > 0 exactly the velocity coordinate of the true state
        at τₙ, the instant the pulse starts (docs/model.md §10).
        """
        if self.pulse is not None:
            return self.v - np.outer(self.pulse, self.params.zeta)
        return self.v - np.outer(self.impulse / (-self.params.sigma * self.params.F0),
                                 self.params.zeta)

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per sample n: t, y, b, impulse, x[i], v[i] (post-pulse).

        17 significant digits (round-trips doubles); the columns are named as the FMU
        variables and the co-simulation CSV (``x[1]``, ``v[1]``, …); the folder must exist.
        """
        path = Path(path)
        m = self.params.n_modes
        names = (["t", "y", "b", "impulse"] + [f"x[{i + 1}]" for i in range(m)]
                 + [f"v[{i + 1}]" for i in range(m)])
        cols = [self.t, self.y, self.bits, self.impulse, *self.x.T, *self.v.T]
        np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(names),
                   comments="", fmt="%.17g")
        return path


@dataclass(frozen=True)
class BatchResult:
    """Summary of a batch run of B parameter sets over N steps.

    Attributes
    ----------
    x, v : ndarray, shape (B, M)
        Final (post-pulse) state at τ_N.
    x_max, x_min : ndarray, shape (B, M)
        Extremes of xᵢ,ₙ over the window n ≥ ``window_start``; the steady-state
        amplitude of docs/design.md §4 is ½(x_max − x_min).
    window_start : int
        First step of that window.
    x_tail, v_tail : ndarray, shape (K, B, M)
        States of the last K = ``record_last`` steps (n = N−K+1 … N).
    bits_tail : ndarray of int8, shape (K, B)
        Bits of the last ``bits_last`` steps.
    """

    x: Array
    v: Array
    x_max: Array
    x_min: Array
    window_start: int
    x_tail: Array
    v_tail: Array
    bits_tail: NDArray[np.int8]

    @property
    def amplitude(self) -> Array:
        """Half peak-to-peak of xᵢ over the window, shape (B, M) (docs/design.md §4)."""
        return 0.5 * (self.x_max - self.x_min)


def _stack(params: Sequence[PDOParams]) -> dict[str, np.ndarray]:
    """Map constants of B parameter sets, mode-major: arrays of shape (M, B)."""
    m = params[0].n_modes
    lag = params[0].L
    for k, p in enumerate(params):
        if p.n_modes != m or p.L != lag:
            raise ValueError(
                f"params[{k}] has n_modes = {p.n_modes}, L = {p.L}: allowed only the "
                f"n_modes = {m}, L = {lag} of params[0] within one batch"
            )
    alpha = np.array([p.alpha for p in params]).T
    f = np.array([p.f for p in params]).T
    x0, v0 = zip(*(p.initial_map_state() for p in params), strict=True)
    c = {
        "rot": alpha * np.exp(2j * np.pi * f),
        "zeta": np.array([p.zeta for p in params]).T.copy(),
        "psi_s": np.array([p.psi_s for p in params]).T.copy(),
        "z0": (np.array(x0) + 1j * np.array(v0)).T.copy(),
        "b_pre": np.array([float(p.b_pre) for p in params]),
    }
    if any(p.pulse_width > 0.0 for p in params):
        c["corr"] = np.array([p.pulse_correction for p in params]).T.copy()
    if any(p.offset != 0.0 for p in params):
        c["offset"] = np.array([p.offset for p in params])
    # noise (docs/model.md §11): only the sources some set has; sets without get 0
    if any(p.thermal_noise for p in params):
        c["thermal_keys"] = np.array([p.noise_keys[0] for p in params], dtype=np.uint64).T.copy()
        c["thermal_factor"] = np.ascontiguousarray(
            np.array([p.thermal_factor for p in params]).transpose(1, 2, 0))
    if any(p.comparator_noise > 0.0 for p in params):
        c["comparator_keys"] = np.array([p.noise_keys[1] for p in params], dtype=np.uint64)
        c["comparator_sd"] = np.array([p.comparator_noise for p in params])
    if any(p.pulse_noise > 0.0 for p in params):
        c["pulse_keys"] = np.array([p.noise_keys[2] for p in params], dtype=np.uint64)
        c["pulse_sd"] = np.array([p.pulse_noise for p in params])
    return c


_NOISE_KEYS = ("thermal_keys", "comparator_keys", "pulse_keys")
#: steps whose draws the numpy noise loop computes at once
_NOISE_SPAN = 256


def _noise_draws(c: dict[str, np.ndarray], lo: int, hi: int) -> dict[str, np.ndarray]:
    """The draws of steps lo … hi−1 (docs/model.md §11): thermal (Δx, Δv) of shape (S, M, B),
    comparator noise e and pulse factors g of shape (S, B). State-independent (counter-based),
    so computed ahead, vectorised; the compiled kernel computes the same bits."""
    n = np.arange(lo, hi, dtype=np.uint64)
    out = {}
    if "thermal_keys" in c:
        n1, n2 = normal_pairs(c["thermal_keys"][None], n[:, None, None])
        m11, m21, m22 = c["thermal_factor"]
        out["dx"] = m11 * n1
        out["dv"] = m21 * n1 + m22 * n2
    if "comparator_keys" in c:
        out["e"] = c["comparator_sd"] * single_normal_run(c["comparator_keys"], lo, hi)
    if "pulse_keys" in c:
        out["g"] = 1.0 + c["pulse_sd"] * single_normal_run(c["pulse_keys"], lo, hi)
    return out


def _run(
    c: dict[str, np.ndarray], lag: int, n_steps: int, record_from: int, window_start: int,
    bits_from: int | None = None, progress: Callable[[int], None] | None = None,
    kernel: str | None = None,
) -> tuple[np.ndarray, ...]:
    """Iterate eq. (13) on the constants ``c`` of :func:`_stack`.

    Returns the final state z (M, B), the states recorded for n ≥ ``record_from``,
    the bits for n ≥ ``bits_from`` (default: ``record_from``) and the extremes of
    x over n ≥ ``window_start``. ``progress`` is called now and then with the
    number of steps done. The loop body is a handful of in-place ufunc calls on
    (M, B) arrays. ``kernel``: "compiled" runs :func:`_run_compiled` instead
    (default :data:`KERNEL`); what follows is the numpy reference.
    """
    noisy = any(k in c for k in _NOISE_KEYS)
    if (KERNEL if kernel is None else kernel) == "compiled" and (not noisy or _noise_compiled()):
        return _run_compiled(c, lag, n_steps, record_from, window_start, bits_from, progress)
    if noisy:
        return _run_noise(c, lag, n_steps, record_from, window_start, bits_from, progress)
    if "corr" in c or "offset" in c:
        return _run_general(c, lag, n_steps, record_from, window_start, bits_from, progress)
    bits_from = record_from if bits_from is None else bits_from
    rot, zeta, psi_s = c["rot"], c["zeta"], c["psi_s"]
    z = c["z0"].copy()
    n_modes, n_batch = z.shape
    n_rec = n_steps + 1 - record_from
    z_rec = np.empty((n_rec, n_modes, n_batch), dtype=complex)
    bits_rec = np.empty((n_steps + 1 - bits_from, n_batch), dtype=np.int8)
    ring = np.empty((lag + 1, n_batch))  # ring[k mod (L+1)] = b_k, k = n-L … n
    ring[:] = c["b_pre"]
    zr, zi = z.real, z.imag  # views: stay current while z is updated in place
    y = np.empty(n_batch)
    tmp = np.empty((n_modes, n_batch))
    x_max = np.full((n_modes, n_batch), -np.inf)
    x_min = np.full((n_modes, n_batch), np.inf)
    slots = list(ring)  # row views; slots[k % (L+1)] holds b_k
    mul, add, csign, reduce_ = np.multiply, np.add, np.copysign, np.add.reduce
    vmax, vmin = np.maximum, np.minimum
    # ufuncs take `out` positionally here: measurably faster in this hot loop

    def quantise(slot: np.ndarray) -> None:  # slot ← sgn(Σ ψᵢ(ξs) xᵢ)
        mul(zr, psi_s, tmp)
        reduce_(tmp, 0, None, y, False, 0.0)  # initial +0.0: a zero sum is +0.0, sgn(0) = +1
        csign(1.0, y, slot)

    quantise(slots[0])
    first_observed = min(window_start, record_from, bits_from)
    plain_end = min(first_observed, n_steps + 1)
    chunk = max(1000, n_steps // 100)
    # The step n-1 → n is written out in full below; it is the hot loop of
    # every sweep. Steps before the window and the record need no bookkeeping.
    for lo in range(1, plain_end, chunk):
        for n in range(lo, min(lo + chunk, plain_end)):
            slot = slots[n % (lag + 1)]  # holds b_{(n-1)-L}, drives the pulse at τ_n
            mul(z, rot, z)  # free motion over Ts: α R(2πf)
            mul(zeta, slot, tmp)  # pulse at τ_n: v += ζ b_{n-1-L}
            add(zi, tmp, zi)
            mul(zr, psi_s, tmp)  # b_n = sgn(Σ ψᵢ(ξs) xᵢ) replaces b_{n-1-L}
            reduce_(tmp, 0, None, y, False, 0.0)
            csign(1.0, y, slot)
        if progress is not None:
            progress(min(lo + chunk, plain_end) - 1)
    for n in range(max(0, first_observed), n_steps + 1):
        slot = slots[n % (lag + 1)]
        if n:
            mul(z, rot, z)
            mul(zeta, slot, tmp)
            add(zi, tmp, zi)
            mul(zr, psi_s, tmp)
            reduce_(tmp, 0, None, y, False, 0.0)
            csign(1.0, y, slot)
        if n >= window_start:
            vmax(x_max, zr, out=x_max)
            vmin(x_min, zr, out=x_min)
        if n >= record_from:
            z_rec[n - record_from] = z
        if n >= bits_from:
            bits_rec[n - bits_from] = slot
        if progress is not None and n % chunk == 0:
            progress(n)
    if progress is not None:
        progress(n_steps)
    return z, z_rec, bits_rec, x_max, x_min


def _run_general(
    c: dict[str, np.ndarray], lag: int, n_steps: int, record_from: int, window_start: int,
    bits_from: int | None = None, progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, ...]:
    """:func:`_run` with a finite pulse and/or a comparator offset (docs/model.md §10).

    The step n-1 → n is wₙ = αR wₙ₋₁ + c b₍ₙ₋L₋₂₎ + iζ b₍ₙ₋L₋₁₎ (c = P_δ − αR·iζ,
    ``c["corr"]``; absent when every δ = 0) and bₙ = sgn(Σψᵢ(ξs)xᵢ − y₀) (``c["offset"]``,
    absent when every y₀ = 0). There is no pulse at τ₀, so b₍₋L₋₁₎ counts as 0.
    """
    bits_from = record_from if bits_from is None else bits_from
    rot, zeta, psi_s = c["rot"], c["zeta"], c["psi_s"]
    corr, y0 = c.get("corr"), c.get("offset")
    z = c["z0"].copy()
    n_modes, n_batch = z.shape
    z_rec = np.empty((n_steps + 1 - record_from, n_modes, n_batch), dtype=complex)
    bits_rec = np.empty((n_steps + 1 - bits_from, n_batch), dtype=np.int8)
    ring = np.empty((lag + 1, n_batch))  # ring[k mod (L+1)] = b_k, k = n-L … n
    ring[:] = c["b_pre"]
    slots = list(ring)
    prev = np.zeros(n_batch)  # b_{(n-1)-L-1}: the bit of the pulse that started at τ_{n-1}
    zr, zi = z.real, z.imag
    y = np.empty(n_batch)
    tmp = np.empty((n_modes, n_batch))
    ctmp = np.empty((n_modes, n_batch), dtype=complex)
    x_max = np.full((n_modes, n_batch), -np.inf)
    x_min = np.full((n_modes, n_batch), np.inf)
    mul, add, sub, csign, reduce_ = np.multiply, np.add, np.subtract, np.copysign, np.add.reduce
    chunk = max(1000, n_steps // 100)

    def quantise(slot: np.ndarray) -> None:  # slot ← sgn(Σ ψᵢ(ξs) xᵢ − y₀), sgn(0) = +1
        mul(zr, psi_s, tmp)
        reduce_(tmp, 0, None, y, False, 0.0)
        if y0 is not None:
            sub(y, y0, y)
        csign(1.0, y, slot)

    for n in range(n_steps + 1):
        slot = slots[n % (lag + 1)]  # holds b_{(n-1)-L}, drives the pulse at τ_n
        if n:
            mul(z, rot, z)  # free motion over Ts: α R(2πf)
            if corr is not None:  # the rest of the finite pulse that started at τ_{n-1}
                mul(corr, prev, ctmp)
                add(z, ctmp, z)
                np.copyto(prev, slot)
            mul(zeta, slot, tmp)  # the kick part of the pulse starting at τ_n
            add(zi, tmp, zi)
        quantise(slot)
        if n >= window_start:
            np.maximum(x_max, zr, out=x_max)
            np.minimum(x_min, zr, out=x_min)
        if n >= record_from:
            z_rec[n - record_from] = z
        if n >= bits_from:
            bits_rec[n - bits_from] = slot
        if progress is not None and n % chunk == 0:
            progress(n)
    if progress is not None:
        progress(n_steps)
    return z, z_rec, bits_rec, x_max, x_min


def _run_noise(
    c: dict[str, np.ndarray], lag: int, n_steps: int, record_from: int, window_start: int,
    bits_from: int | None = None, progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, ...]:
    """:func:`_run_general` with noise (docs/model.md §11), the numpy reference.

    The step n−1 → n: z ← αRz (+ c·a₍ₙ₋₁₎ of a finite pulse), z += Δx + iΔv (thermal, counter
    n), then the kick v += ζ·aₙ with the amplitude aₙ = b₍ₙ₋L₋₁₎·gₙ (gₙ = 1 + sd·normal with
    pulse noise, else aₙ = b₍ₙ₋L₋₁₎); bₙ = sgn((Σψᵢ(ξs)xᵢ + eₙ) − y₀), eₙ = sd·normal at n.
    """
    bits_from = record_from if bits_from is None else bits_from
    rot, zeta, psi_s = c["rot"], c["zeta"], c["psi_s"]
    corr, y0 = c.get("corr"), c.get("offset")
    thermal, comparator, pulse = (k in c for k in _NOISE_KEYS)
    z = c["z0"].copy()
    n_modes, n_batch = z.shape
    z_rec = np.empty((n_steps + 1 - record_from, n_modes, n_batch), dtype=complex)
    bits_rec = np.empty((n_steps + 1 - bits_from, n_batch), dtype=np.int8)
    ring = np.empty((lag + 1, n_batch))  # ring[k mod (L+1)] = b_k, k = n-L … n
    ring[:] = c["b_pre"]
    slots = list(ring)
    prev = np.zeros(n_batch)  # the amplitude of the pulse that started at τ_{n-1}
    amp = np.empty(n_batch)
    zr, zi = z.real, z.imag
    y = np.empty(n_batch)
    tmp = np.empty((n_modes, n_batch))
    ctmp = np.empty((n_modes, n_batch), dtype=complex)
    x_max = np.full((n_modes, n_batch), -np.inf)
    x_min = np.full((n_modes, n_batch), np.inf)
    mul, add, sub, csign, reduce_ = np.multiply, np.add, np.subtract, np.copysign, np.add.reduce
    chunk = max(1000, n_steps // 100)
    for lo in range(0, n_steps + 1, _NOISE_SPAN):
        hi = min(lo + _NOISE_SPAN, n_steps + 1)
        draws = _noise_draws(c, lo, hi)
        for n in range(lo, hi):
            k = n - lo
            slot = slots[n % (lag + 1)]  # holds b_{(n-1)-L}, drives the pulse at τ_n
            if n:
                mul(z, rot, z)  # free motion over Ts: α R(2πf)
                if corr is not None:  # the rest of the finite pulse that started at τ_{n-1}
                    mul(corr, prev, ctmp)
                    add(z, ctmp, z)
                if thermal:  # the exact thermal increment over the step
                    add(zr, draws["dx"][k], zr)
                    add(zi, draws["dv"][k], zi)
                a = slot
                if pulse:
                    mul(slot, draws["g"][k], amp)
                    a = amp
                if corr is not None:
                    np.copyto(prev, a)
                mul(zeta, a, tmp)  # the kick (part) of the pulse starting at τ_n
                add(zi, tmp, zi)
            mul(zr, psi_s, tmp)  # b_n = sgn((Σ ψᵢ(ξs) xᵢ + e_n) − y₀), sgn(0) = +1
            reduce_(tmp, 0, None, y, False, 0.0)
            if comparator:
                add(y, draws["e"][k], y)
            if y0 is not None:
                sub(y, y0, y)
            csign(1.0, y, slot)
            if n >= window_start:
                np.maximum(x_max, zr, out=x_max)
                np.minimum(x_min, zr, out=x_min)
            if n >= record_from:
                z_rec[n - record_from] = z
            if n >= bits_from:
                bits_rec[n - bits_from] = slot
            if progress is not None and n % chunk == 0:
                progress(n)
    if progress is not None:
        progress(n_steps)
    return z, z_rec, bits_rec, x_max, x_min


def _run_compiled(
    c: dict[str, np.ndarray], lag: int, n_steps: int, record_from: int, window_start: int,
    bits_from: int | None = None, progress: Callable[[int], None] | None = None,
    fused: int | None = None, split: bool = False,
) -> tuple[np.ndarray, ...]:
    """:func:`_run` / :func:`_run_general` in the compiled kernel (same returns, same bits).

    The arrays are allocated here with numpy and filled in place by
    ``_kernel.run`` (buffer protocol, the GIL released), in chunks of steps so that
    ``progress`` is called and Ctrl-C acts between them. ``fused``: numpy's complex
    multiply variants (flags 1: fused for M·B > 1, 16: fused for M = B = 1; default
    the ones the import-time self-check found).
    ``split``: the recorded states as real x and v, shape (2, K, M, B), instead of z (K, M, B).
    """
    if _kernel is None:
        raise RuntimeError(f"the compiled kernel is not available: {KERNEL_INFO}")
    bits_from = record_from if bits_from is None else bits_from
    rot = np.ascontiguousarray(c["rot"], dtype=np.complex128)
    zeta = np.ascontiguousarray(c["zeta"], dtype=np.float64)
    psi_s = np.ascontiguousarray(c["psi_s"], dtype=np.float64)
    corr, y0 = c.get("corr"), c.get("offset")
    flags = _FUSED if fused is None else fused
    if corr is not None:
        corr = np.ascontiguousarray(corr, dtype=np.complex128)
        flags |= 2
    if y0 is not None:
        y0 = np.ascontiguousarray(y0, dtype=np.float64)
        flags |= 4
    noise = None
    if any(k in c for k in _NOISE_KEYS):
        noise = tuple(np.ascontiguousarray(c[k]) if k in c else None for k in (
            "thermal_keys", "thermal_factor", "comparator_keys", "comparator_sd", "pulse_keys",
            "pulse_sd"))
        flags |= sum(bit for bit, k in zip((32, 64, 128), _NOISE_KEYS, strict=True) if k in c)
    z = np.array(c["z0"], dtype=np.complex128, order="C")
    n_modes, n_batch = z.shape
    ring = np.empty((lag + 1, n_batch))  # ring[k mod (L+1)] = b_k, as in _run
    ring[:] = c["b_pre"]
    prev = np.zeros(n_batch)
    x_max = np.full((n_modes, n_batch), -np.inf)
    x_min = np.full((n_modes, n_batch), np.inf)
    if split:
        z_rec = np.empty((2, n_steps + 1 - record_from, n_modes, n_batch))
        flags |= 8
    else:
        z_rec = np.empty((n_steps + 1 - record_from, n_modes, n_batch), dtype=complex)
    bits_rec = np.empty((n_steps + 1 - bits_from, n_batch), dtype=np.int8)
    chunk = max(1000, n_steps // 100)
    for lo in range(0, n_steps + 1, chunk):
        hi = min(lo + chunk, n_steps + 1)
        _kernel.run(rot, zeta, psi_s, corr, y0, z, ring, prev, x_max, x_min, z_rec, bits_rec,
                    n_modes, n_batch, lag, lo, hi, n_steps, record_from, window_start,
                    bits_from, flags, noise)
        if progress is not None:
            progress(hi - 1)
    return z, z_rec, bits_rec, x_max, x_min


def _probe_constants(n_modes: int, n_batch: int, general: bool,
                     noisy: bool = False) -> dict[str, np.ndarray]:
    """Constants of a small chaotic batch for the import-time self-check (fixed seed)."""
    rng = np.random.default_rng(20261215)
    shape = (n_modes, n_batch)
    c = {
        "rot": (1.0 - rng.uniform(0.0, 1e-3, shape)) * np.exp(2j * np.pi * rng.random(shape)),
        "zeta": rng.uniform(0.01, 0.1, shape),
        "psi_s": rng.uniform(-2.0, 2.0, shape),
        "z0": 0.1 * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)),
        "b_pre": rng.choice([-1.0, 0.0, 1.0], n_batch),
    }
    if general:
        c["corr"] = 0.01 * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape))
        c["offset"] = rng.uniform(-0.01, 0.01, n_batch)
    if noisy:  # every source, mixed levels (some sets without)
        c["thermal_keys"] = rng.integers(0, 2**63, shape, dtype=np.uint64)
        c["thermal_factor"] = np.stack([rng.uniform(0.0, 1e-3, shape),
                                        rng.uniform(-1e-3, 1e-3, shape),
                                        rng.uniform(0.0, 1e-3, shape)])
        c["comparator_keys"] = rng.integers(0, 2**63, n_batch, dtype=np.uint64)
        c["comparator_sd"] = rng.choice([0.0, 1e-3], n_batch)
        c["pulse_keys"] = rng.integers(0, 2**63, n_batch, dtype=np.uint64)
        c["pulse_sd"] = rng.choice([0.0, 0.1], n_batch)
    return c


_PROBES = ((9, 1, False, 0), (2, 1, True, 1), (3, 5, False, 1), (2, 70, True, 0),
           (1, 1, False, 0), (1, 1, True, 2))
#: probes of the noise loop (docs/model.md §11): one run, a narrow and a wide block with tails
_NOISE_PROBES = ((2, 1, True, 1), (3, 5, False, 0), (2, 130, True, 2))


def _self_check(fused: int, _refs: dict | None = None) -> bool:
    """Whether the compiled kernel with complex-multiply variants ``fused`` gives numpy's bits.

    Covers one element (M = B = 1: numpy multiplies it unfused), the single-run loop
    (B = 1, numpy's pairwise sum for M ≥ 8), the narrow and the wide blocks with a tail,
    both paths (plain and finite pulse + offset).
    """
    refs = {} if _refs is None else _refs
    for probe in _PROBES:
        n_modes, n_batch, general, lag = probe
        c = _probe_constants(n_modes, n_batch, general)
        if probe not in refs:
            refs[probe] = _run(c, lag, 48, 0, 10, 0, kernel="numpy")
        got = _run_compiled(c, lag, 48, 0, 10, 0, fused=fused)
        if any(a.tobytes() != b.tobytes() for a, b in zip(refs[probe], got, strict=True)):
            return False
    return True


def _noise_self_check(fused: int) -> bool:
    """Whether the kernel's noise loop gives the numpy noise loop's bits (and noise.h its
    known draws) on the probes."""
    if _kernel.noise_self_test() != 0:  # type: ignore[attr-defined]
        return False
    for n_modes, n_batch, general, lag in _NOISE_PROBES:
        c = _probe_constants(n_modes, n_batch, general, noisy=True)
        ref = _run(c, lag, 48, 0, 10, 0, kernel="numpy")
        got = _run_compiled(c, lag, 48, 0, 10, 0, fused=fused)
        if any(a.tobytes() != b.tobytes() for a, b in zip(ref, got, strict=True)):
            return False
    return True


def _load_kernel() -> tuple[object, int, str, str]:
    """The extension module, numpy's complex-multiply variant, KERNEL and KERNEL_INFO."""
    choice = os.environ.get("PDO_FMU_KERNEL", "").strip().lower() or "auto"
    if choice not in ("auto", "compiled", "numpy"):
        raise ValueError(f"PDO_FMU_KERNEL = {choice!r} is invalid: allowed auto, compiled, numpy")
    if choice == "numpy":
        return None, 0, "numpy", "PDO_FMU_KERNEL=numpy: the numpy loop runs"
    try:
        from . import _kernel as ext
    except ImportError as exc:
        if choice == "compiled":
            raise ImportError(f"PDO_FMU_KERNEL=compiled but the extension "
                              f"pdo_fmu.physics._kernel is not built ({exc}): reinstall with a "
                              f"C compiler (pip install -e .)") from exc
        return None, 0, "numpy", (f"the compiled kernel pdo_fmu.physics._kernel is not built "
                                  f"({exc}); the numpy loop runs")
    global _kernel
    _kernel = ext
    refs: dict = {}
    names = {0: "unfused", 1: "fused"}
    try:
        for fused in (1, 17, 0, 16):  # x86-64-v3 and up first: fused but for one element
            if _self_check(fused, refs):
                return ext, fused, "compiled", (
                    f"compiled kernel {ext.__file__} (numpy's complex multiply: "
                    f"{names[fused & 1]}, {names[fused >> 4]} for one element)")
    finally:
        _kernel = None
    info = ("the compiled kernel does not reproduce the numpy loop's bits on this machine "
            "(self-check failed); the numpy loop runs")
    if choice == "compiled":
        raise ImportError(f"PDO_FMU_KERNEL=compiled but {info}")
    return None, 0, "numpy", info


def _check_kernel(kernel: str | None) -> str:
    if kernel is None:
        return KERNEL
    if kernel not in ("compiled", "numpy"):
        raise ValueError(f"kernel = {kernel!r} is invalid: allowed None, 'compiled', 'numpy'")
    if kernel == "compiled" and _kernel is None:
        raise ValueError(f"kernel = 'compiled' is not available: {KERNEL_INFO}")
    return kernel


_kernel = None
_FUSED = 0
_NOISE_CHECKED: bool | None = None
KERNEL = "numpy"
_kernel, _FUSED, KERNEL, KERNEL_INFO = _load_kernel()


def _noise_compiled() -> bool:
    """Whether noisy runs may take the compiled kernel: its noise self-check, run once at the
    first noisy run (not at import: noise-free use pays nothing). If it fails, noisy runs
    take the numpy loop and :data:`KERNEL_INFO` says so."""
    global _NOISE_CHECKED, KERNEL_INFO
    if _NOISE_CHECKED is None:
        _NOISE_CHECKED = _kernel is not None and _noise_self_check(_FUSED)
        if _kernel is not None and not _NOISE_CHECKED:
            KERNEL_INFO += ("; its noise loop does not reproduce the numpy noise loop's bits "
                            "(self-check failed): noisy runs take the numpy loop")
    return _NOISE_CHECKED
#: KERNEL: the loop that runs the map, "compiled" (pdo_fmu/physics/_kernel.c) or "numpy".
#: KERNEL_INFO: why (the extension's file and numpy's complex-multiply variant, or the
#: reason the numpy loop runs).


def _pulse_normals(params: PDOParams, n: int, kernel: str) -> Array:
    """The pulse stream's normals of samples 1 … n (:func:`pdo_fmu.core.noise.single_normals`),
    by the compiled noise.h when the kernel is compiled (the same bits, faster)."""
    if kernel != "compiled" or n == 0 or not _noise_compiled():
        return normals(params.seed, _STREAM_PULSE, np.arange(1, n + 1, dtype=np.uint64))
    pairs = np.arange(0, (n >> 1) + 1, dtype=np.uint64)
    out = np.empty((2, 1, len(pairs)))
    _kernel.noise_pairs(np.array([params.noise_keys[2]], dtype=np.uint64), pairs, out)
    return out[:, 0, :].T.reshape(-1)[1 : n + 1]


def iterate_map(params: PDOParams, n_steps: int, *, kernel: str | None = None) -> MapTrajectory:
    """Iterate the closed-form map of eq. (13) for one parameter set.

    Parameters
    ----------
    params : PDOParams
        The loop (M modes, L, σ, ξs, ξa, initial state, b_pre …).
    n_steps : int
        Number of map steps N ≥ 0 (samples τ₀ … τ_N).
    kernel : {"compiled", "numpy"}, optional
        The loop that runs it (default :data:`KERNEL`); the same bits either way.

    Returns
    -------
    MapTrajectory
        Bits, post-pulse (x, v) and impulses for n = 0 … N.

    Examples
    --------
    >>> traj = iterate_map(PDOParams(f1=0.19), 1000)
    >>> traj.bits[:8].tolist()
    [1, 1, -1, -1, 1, 1, 1, -1]
    """
    n = check_int("n_steps", n_steps, 0, MAX_STEPS)
    kernel = _check_kernel(kernel)
    if kernel == "compiled" and (not params.noisy or _noise_compiled()):
        # x and v written by the kernel: no copies
        _, xv, bits_rec, _, _ = _run_compiled(_stack([params]), params.L, n, 0, n + 1,
                                              split=True)
        x, v = xv[0, :, :, 0], xv[1, :, :, 0]
    else:
        _, z_rec, bits_rec, _, _ = _run(_stack([params]), params.L, n, 0, n + 1, kernel="numpy")
        x = np.ascontiguousarray(z_rec[:, :, 0].real)
        v = np.ascontiguousarray(z_rec[:, :, 0].imag)
    bits = bits_rec[:, 0]
    j = min(params.L, n)
    pulse = None
    if params.pulse_noise > 0.0 or params.F0 == 0.0:
        # the amplitudes the map applied: b_{k-L-1}·g_k, g_k = 1 + sd·normal of counter k (the
        # kernel's operations; counter-based, so drawn again here), or b_{k-L-1} alone
        pulse = np.empty(n + 1)
        pulse[0] = 0.0
        pulse[1 : j + 1] = float(params.b_pre)
        pulse[j + 1 :] = bits[: n - j]
        if params.pulse_noise > 0.0:
            g = 1.0 + params.pulse_noise * _pulse_normals(params, n, kernel)
            pulse[1:] = pulse[1:] * g
        impulse = pulse * (-params.sigma * params.F0)
        impulse[0] = 0.0
    else:
        # impulse[k] = -σF₀ b_{k-L-1} (J₀ = 0): the pre-history b_pre for k ≤ L, then the bits
        # (written in place: a long trajectory's time goes into touching fresh memory)
        impulse = np.empty(n + 1)
        impulse[0] = 0.0
        impulse[1 : j + 1] = -params.sigma * params.F0 * float(params.b_pre)
        np.multiply(bits[: n - j], -params.sigma * params.F0, out=impulse[j + 1 :])
    t = np.arange(n + 1, dtype=np.float64)
    t *= params.Ts
    return MapTrajectory(
        params=params,
        t=t,
        x=x,
        v=v,
        bits=bits,
        impulse=impulse,
        pulse=pulse,
    )


def iterate_map_batch(
    params: Sequence[PDOParams],
    n_steps: int,
    *,
    window: int | None = None,
    record_last: int = 0,
    bits_last: int | None = None,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    kernel: str | None = None,
) -> BatchResult:
    """Iterate eq. (13) for B parameter sets at once (vectorised over the batch).

    All sets must share ``n_modes`` and ``L``; everything else (f₁ or Ts, γ or
    the γᵢ per mode, σ, F₀, ξs, ξa, initial state, b_pre, pulse width δ, offset
    y₀) may differ.

    Parameters
    ----------
    params : sequence of PDOParams
        The B parameter sets.
    n_steps : int
        Number of map steps N.
    window : int, optional
        Length of the final window over which the extremes of xᵢ are taken
        (default: the last quarter of the run, at least one sample).
    record_last : int
        Number of final steps whose states are kept (0 … N+1).
    bits_last : int, optional
        Number of final steps whose bits are kept (default: ``record_last``).
    workers : int
        Processes to split the batch over (1 … 64; 1 = this process). The
        sets are independent, so the result is the same for any value.
    progress : callable, optional
        Called now and then with the number of steps done (one process only).
    kernel : {"compiled", "numpy"}, optional
        The loop that runs it (default :data:`KERNEL`); the same bits either way.

    Returns
    -------
    BatchResult
        Final state, extremes over the window, and the recorded tail.
    """
    if len(params) == 0:
        raise ValueError("params = [] is invalid: allowed a non-empty sequence of PDOParams")
    n = check_int("n_steps", n_steps, 0, MAX_STEPS)
    win = max(1, (n + 1) // 4) if window is None else check_int("window", window, 1, n + 1)
    k = check_int("record_last", record_last, 0, n + 1)
    kb = k if bits_last is None else check_int("bits_last", bits_last, 0, n + 1)
    jobs = min(check_int("workers", workers, 1, 64), len(params))
    kernel = _check_kernel(kernel)
    params = list(params)
    _stack(params)  # refuse a mixed batch here, not in a worker
    if jobs == 1:
        return _batch(params, n, win, k, kb, progress, kernel)
    bounds = np.linspace(0, len(params), jobs + 1).astype(int)
    chunks = [params[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    with ctx.Pool(jobs) as pool:
        parts = pool.starmap(_batch, [(c, n, win, k, kb, None, kernel) for c in chunks])
    return BatchResult(
        x=np.concatenate([r.x for r in parts]),
        v=np.concatenate([r.v for r in parts]),
        x_max=np.concatenate([r.x_max for r in parts]),
        x_min=np.concatenate([r.x_min for r in parts]),
        window_start=parts[0].window_start,
        x_tail=np.concatenate([r.x_tail for r in parts], axis=1),
        v_tail=np.concatenate([r.v_tail for r in parts], axis=1),
        bits_tail=np.concatenate([r.bits_tail for r in parts], axis=1),
    )


def _batch(params: list[PDOParams], n: int, win: int, k: int, kb: int,
           progress: Callable[[int], None] | None = None,
           kernel: str | None = None) -> BatchResult:
    z, z_rec, bits_rec, x_max, x_min = _run(_stack(params), params[0].L, n, n + 1 - k,
                                            n + 1 - win, n + 1 - kb, progress, kernel)
    tail = z_rec.transpose(0, 2, 1)  # (K, B, M)
    return BatchResult(
        x=z.real.T.copy(),
        v=z.imag.T.copy(),
        x_max=x_max.T.copy(),
        x_min=x_min.T.copy(),
        window_start=n + 1 - win,
        x_tail=np.ascontiguousarray(tail.real),
        v_tail=np.ascontiguousarray(tail.imag),
        bits_tail=bits_rec,
    )
