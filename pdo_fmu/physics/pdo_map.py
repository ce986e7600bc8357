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
rounding, checked at import: docs/performance.md.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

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
        Jₙ = −σF₀b₍ₙ₋L₋₁₎ applied at τₙ (J₀ = 0; b_pre before the start).
    """

    params: PDOParams
    t: Array
    x: Array
    v: Array
    bits: NDArray[np.int8]
    impulse: Array

    @property
    def y(self) -> Array:
        """Sensed deflection u(ξs, τₙ) = Σ ψᵢ(ξs) xᵢ,ₙ."""
        return self.x @ self.params.psi_s

    def v_pre(self) -> Array:
        """Map velocities just **before** the pulse at τₙ (v₀ unchanged: no pulse at τ₀).

        vₙ − ζ b₍ₙ₋L₋₁₎: for δ > 0 exactly the velocity coordinate of the true state
        at τₙ, the instant the pulse starts (docs/model.md §10).
        """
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
    return c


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
    if (KERNEL if kernel is None else kernel) == "compiled":
        return _run_compiled(c, lag, n_steps, record_from, window_start, bits_from, progress)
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
                    bits_from, flags)
        if progress is not None:
            progress(hi - 1)
    return z, z_rec, bits_rec, x_max, x_min


def _probe_constants(n_modes: int, n_batch: int, general: bool) -> dict[str, np.ndarray]:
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
    return c


_PROBES = ((9, 1, False, 0), (2, 1, True, 1), (3, 5, False, 1), (2, 70, True, 0),
           (1, 1, False, 0), (1, 1, True, 2))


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
KERNEL = "numpy"
_kernel, _FUSED, KERNEL, KERNEL_INFO = _load_kernel()
#: KERNEL: the loop that runs the map, "compiled" (pdo_fmu/physics/_kernel.c) or "numpy".
#: KERNEL_INFO: why (the extension's file and numpy's complex-multiply variant, or the
#: reason the numpy loop runs).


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
    if _check_kernel(kernel) == "compiled":  # x and v written by the kernel: no copies
        _, xv, bits_rec, _, _ = _run_compiled(_stack([params]), params.L, n, 0, n + 1,
                                              split=True)
        x, v = xv[0, :, :, 0], xv[1, :, :, 0]
    else:
        _, z_rec, bits_rec, _, _ = _run(_stack([params]), params.L, n, 0, n + 1, kernel="numpy")
        x = np.ascontiguousarray(z_rec[:, :, 0].real)
        v = np.ascontiguousarray(z_rec[:, :, 0].imag)
    bits = bits_rec[:, 0]
    # impulse[k] = -σF₀ b_{k-L-1} (J₀ = 0): the pre-history b_pre for k ≤ L, then the bits
    # (written in place: a long trajectory's time goes into touching fresh memory)
    impulse = np.empty(n + 1)
    impulse[0] = 0.0
    j = min(params.L, n)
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
