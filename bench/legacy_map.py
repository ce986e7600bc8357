"""The numpy loop of the map as it was before the extensions of docs/model.md §10 (commit
727fb5f^ of pdo_fmu/physics/pdo_map.py: ``_stack`` and ``_run``, verbatim), kept only so
that `make bench` can time today's δ = 0, y₀ = 0 numpy path against it in the same run: the
extensions must not slow the paper's map down (docs/performance.md). Not used by the
package."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from pdo_fmu.physics.params import PDOParams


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
    return {
        "rot": alpha * np.exp(2j * np.pi * f),
        "zeta": np.array([p.zeta for p in params]).T.copy(),
        "psi_s": np.array([p.psi_s for p in params]).T.copy(),
        "z0": (np.array(x0) + 1j * np.array(v0)).T.copy(),
        "b_pre": np.array([float(p.b_pre) for p in params]),
    }


def _run(
    c: dict[str, np.ndarray], lag: int, n_steps: int, record_from: int, window_start: int,
    bits_from: int | None = None, progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, ...]:
    """Iterate eq. (13) on the constants ``c`` of :func:`_stack`.

    Returns the final state z (M, B), the states recorded for n ≥ ``record_from``,
    the bits for n ≥ ``bits_from`` (default: ``record_from``) and the extremes of
    x over n ≥ ``window_start``. ``progress`` is called now and then with the
    number of steps done. The loop body is a handful of in-place ufunc calls on
    (M, B) arrays.
    """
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
