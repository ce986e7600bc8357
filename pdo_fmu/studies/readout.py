"""The PDO as a sensor: the bitstream's frequency, locking, pulling and the Allan deviation.

Frequencies are in cycles per sample, the bits' band 0 … ½ (``f_osc``); an SI run gives
them in Hz too (× fs). Three read-outs of one run (docs/sensor.md):

* the **modal** read-out (ideal): the rotation number of the dominant mode, the mean
  phase advance per sample of zᵢ = xᵢ + ivᵢ in the map's coordinates (eq. (13)), from
  the map's state — what no bits estimator can beat;
* **counting** and **demodulating** estimators on the bits alone
  (:mod:`pdo_fmu.core.readout`, what the read-out FMU runs gate by gate).

Locking: the bits are periodic with a period q ≤ ``max_period`` — f_osc = p/q exactly, and
the sensor does not respond inside the plateau (:func:`staircase`). The Allan deviations
are the overlapping ones of ``allantools``, with the thermal white-FM line of
docs/model.md §12 (:func:`thermal_adev`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core import readout as est
from ..core.validation import check_int
from .bitstream import alias

if TYPE_CHECKING:
    from ..physics.params import PDOParams
    from ..physics.pdo_map import MapTrajectory
    from ..physics.units import PhysicalBeam

__all__ = ["DEFAULT_MAX_PERIOD", "DEFAULT_GATE", "REPEATS", "modal_phase", "rotation_numbers",
           "dominant_mode", "locked_period", "locking", "read_out", "allan",
           "thermal_diffusion", "thermal_adev", "staircase", "plateau_around", "plateaus",
           "mass_scaling", "mass_params", "min_detectable_mass", "run_sensor"]

Array = NDArray[np.float64]

#: Longest bit period that counts as locked (samples).
DEFAULT_MAX_PERIOD = 10_000
#: Gate of the bits estimators (samples).
DEFAULT_GATE = 1000


def _z(traj: MapTrajectory, mode: int, start: int) -> NDArray[np.complex128]:
    return traj.x[start:, mode - 1] + 1j * traj.v[start:, mode - 1]


def modal_phase(traj: MapTrajectory, mode: int, start: int = 0) -> Array:
    """Unwrapped phase θₙ (rad) of zᵢ = xᵢ + ivᵢ of mode ``mode`` (1-based), n ≥ start.

    Each step's advance is 2πfᵢ plus the deviation arg(zₙ₊₁ z̄ₙ e^{−2πifᵢ}) from the free
    rotation of eq. (13), so the phase counts whole turns too (fᵢ may exceed ½).
    """
    p = traj.params
    z = _z(traj, mode, start)
    f = float(p.f[mode - 1])
    dev = np.angle(z[1:] * np.conj(z[:-1]) * np.exp(-2j * np.pi * f))
    theta = np.empty(len(z))
    theta[0] = np.angle(z[0])
    theta[1:] = theta[0] + np.cumsum(2.0 * np.pi * f + dev)
    return theta


def rotation_numbers(traj: MapTrajectory, start: int = 0) -> Array:
    """The rotation number of every mode over n ≥ start: mean phase advance per sample / 2π."""
    p = traj.params
    n = len(traj.t) - 1 - start
    if n < 1:
        raise ValueError(f"start = {start} is invalid: allowed 0 ... {len(traj.t) - 2}")
    out = []
    for i in range(p.n_modes):
        z = _z(traj, i + 1, start)
        dev = np.angle(z[1:] * np.conj(z[:-1]) * np.exp(-2j * np.pi * float(p.f[i])))
        out.append(float(p.f[i]) + float(np.sum(dev)) / (2.0 * np.pi * n))
    return np.array(out)


def dominant_mode(traj: MapTrajectory, start: int = 0) -> int:
    """The mode (1-based) with the largest mean square ψᵢ(ξs)²|zᵢ|² in the sensed signal."""
    x, v = traj.x[start:], traj.v[start:]
    power = np.mean(x**2 + v**2, axis=0) * traj.params.psi_s**2
    return int(np.argmax(power)) + 1


#: A period counts only if the bits given hold this many repetitions of it: a quasi-periodic
#: sequence near a rational p/q (|qf − p| small) repeats over a few periods without being
#: locked, and W bits hold ~2W|qf − p| mismatches, so a window of 10q makes that rare.
REPEATS = 10


def locked_period(bits: ArrayLike, max_period: int = DEFAULT_MAX_PERIOD,
                  repeats: int = REPEATS) -> int | None:
    """Smallest q ≤ max_period with b[n + q] = b[n] throughout the bits, or None.

    Only q ≤ len(bits)/``repeats`` are tried (:data:`REPEATS`). Candidates from the bits'
    autocorrelation (FFT: lag q matches everywhere iff the correlation is N − q), each then
    checked exactly.
    """
    b = np.asarray(bits, dtype=np.float64).ravel()
    qmax = min(check_int("max_period", max_period, 1, 10**7),
               len(b) // check_int("repeats", repeats, 2, 10**6))
    if qmax < 1:
        return None
    size = 1 << int(2 * len(b) - 1).bit_length()
    spec = np.fft.rfft(b, size)
    corr = np.fft.irfft(spec * np.conj(spec), size)[: qmax + 1]
    lags = np.arange(qmax + 1)
    for q in np.nonzero(corr > (len(b) - lags) - 0.5)[0]:
        if q >= 1 and np.array_equal(b[q:], b[:-q]):
            return int(q)
    return None


def locking(bits: ArrayLike, max_period: int = DEFAULT_MAX_PERIOD) -> tuple[int, int] | None:
    """(p, q) in lowest terms when the bits are periodic (:func:`locked_period`), else None.

    2p is the number of sign changes in one period, so f_osc = p/q exactly; a latched loop
    (constant bits) is (0, 1).
    """
    b = np.asarray(bits).ravel()
    q = locked_period(b, max_period)
    if q is None:
        return None
    window = b[-(q + 1):]
    changes = int(np.count_nonzero(window[1:] != window[:-1]))
    p = changes // 2  # changes is even: the pattern closes on itself
    g = math.gcd(p, q)
    return p // g, q // g


def _check_start(n_steps: int, skip: int | None) -> int:
    start = n_steps // 5 if skip is None else check_int("skip", skip, 0, n_steps - 1)
    return start


def read_out(params: PDOParams, n_steps: int, *, skip: int | None = None,
             gate: int = DEFAULT_GATE, max_period: int = DEFAULT_MAX_PERIOD,
             traj: MapTrajectory | None = None) -> dict[str, object]:
    """The three read-outs of one run of the map and its locking (module docstring).

    Parameters
    ----------
    params : PDOParams
        The loop.
    n_steps : int
        Samples of the run.
    skip : int, optional
        Samples left out at the start (the transient; default a fifth of the run).
    gate : int
        Gate of the bits estimators (samples, ≥ 4, at most the analysed samples).
    max_period : int
        Longest bit period counted as locked (checked over all the analysed bits, which
        must hold :data:`REPEATS` periods).
    traj : MapTrajectory, optional
        The run, when already computed.

    Returns
    -------
    dict
        ``f_osc`` (p/q when locked, 0 for constant bits, else the demodulating estimate),
        ``f_osc_modal``, ``f_osc_count``, ``f_osc_demod`` (None without a valid gate),
        ``demod_valid`` (every gate valid),
        ``dominant_mode``, ``rotation_numbers`` (unfolded, per mode), ``pulling``
        (rotation number − fᵢ of the dominant mode), ``locked`` (None or [p, q]),
        ``period``, ``skip``, ``gate``, ``n_analysed``.
    """
    from ..physics.pdo_map import iterate_map

    if traj is None:
        traj = iterate_map(params, n_steps)
    start = _check_start(n_steps, skip)
    bits = traj.bits[start:]
    gate = check_int("gate", gate, est.MIN_GATE, len(bits))
    rho = rotation_numbers(traj, start)
    dom = dominant_mode(traj, start)
    changes, pairs, _ = est.count_gate(bits)
    f_demod, valid = est.demod_run(bits, gate)
    lock = locking(bits, max_period)
    f_modal = float(alias(rho[dom - 1]))
    # no valid gate (a latched loop, constant bits): no demodulated frequency (null)
    demod = float(np.mean(f_demod[valid])) if valid.any() else None
    latched = changes == 0
    return {
        "f_osc": lock[0] / lock[1] if lock else (0.0 if latched else demod),
        "f_osc_modal": f_modal,
        "f_osc_count": est.count_frequency(changes, pairs),
        "f_osc_demod": demod,
        "demod_valid": bool(valid.all()),
        "dominant_mode": dom,
        "rotation_numbers": rho.tolist(),
        "pulling": float(rho[dom - 1] - params.f[dom - 1]),
        "locked": list(lock) if lock else None,
        "skip": start,
        "gate": gate,
        "n_analysed": int(len(bits)),
    }


def _octave_taus(n: int, gate: int) -> list[int]:
    """τ = gate·2ᵏ while at least 8 gates of τ fit into n samples."""
    taus, m = [], 1
    while m * gate * 8 <= n:
        taus.append(m * gate)
        m *= 2
    return taus or [gate]


def allan(traj: MapTrajectory, *, skip: int = 0, gate: int = DEFAULT_GATE,
          taus: Sequence[int] | None = None, mode: int | None = None) -> dict[str, list]:
    """Overlapping Allan deviations (``allantools.oadev``) of the three read-outs.

    y is the fractional frequency of the bits, (f − f̄)/f_osc with f_osc the dominant
    mode's folded rotation number (the one frequency the three share). The modal read-out is
    phase data, θₙ/(2πf_osc) samples, one per sample; counting and demodulation give one
    frequency per gate (rate 1/gate), so τ are multiples of the gate.

    Parameters
    ----------
    traj : MapTrajectory
        The run (with noise, for a statistic worth the name).
    skip : int
        Samples left out at the start.
    gate : int
        Gate of the bits estimators (samples).
    taus : sequence of int, optional
        τ in samples, multiples of ``gate`` (default octaves from the gate while 8 τ fit).
    mode : int, optional
        The mode read out (default the dominant one).

    Returns
    -------
    dict
        ``tau`` (samples), ``count``, ``bits`` (demodulating; None when a gate lost the
        reference, ``bits_invalid_gates`` of them: try a shorter gate), ``modal`` (σ_y
        each), ``f_osc``, ``mode``.
    """
    import allantools

    n = len(traj.t) - 1 - skip
    gate = check_int("gate", gate, est.MIN_GATE, n)
    mode = dominant_mode(traj, skip) if mode is None else mode
    taus = _octave_taus(n, gate) if taus is None else [int(t) for t in taus]
    for t in taus:
        if t < gate or t % gate or t * 2 > n:
            raise ValueError(f"tau = {t} is invalid: allowed multiples of the gate {gate} "
                             f"up to half the analysed samples ({n})")
    theta = modal_phase(traj, mode, skip)
    rho = (theta[-1] - theta[0]) / (2.0 * np.pi * n)
    f0 = float(alias(rho))
    bits = traj.bits[skip:]
    f_count = est.count_run(bits, gate)
    f_demod, valid = est.demod_run(bits, gate)
    tau_arr = np.array(taus, dtype=np.float64)
    t_m, modal, _, _ = allantools.oadev(theta / (2.0 * np.pi * f0), rate=1.0,
                                        data_type="phase", taus=tau_arr)
    out: dict[str, list] = {"tau": [int(round(t)) for t in t_m], "modal": modal.tolist()}
    out["bits_invalid_gates"] = int((~valid).sum())  # type: ignore[assignment]
    for name, f in (("count", f_count), ("bits", f_demod)):
        if name == "bits" and not valid.all():
            # the estimator lost its reference (the phase moved by more than a quarter turn
            # within a gate, e.g. the free beam's Brownian motion): no Allan deviation
            out[name] = None  # type: ignore[assignment]
            continue
        t_b, dev, _, _ = allantools.oadev((f - f.mean()) / f0, rate=1.0 / gate,
                                          data_type="freq", taus=tau_arr)
        if [int(round(t)) for t in t_b] != out["tau"]:
            raise ValueError(f"taus = {taus} are invalid: allowed at most n/2 samples")
        out[name] = dev.tolist()
    out["f_osc"], out["mode"] = f0, mode  # type: ignore[assignment]
    return out


def thermal_diffusion(params: PDOParams, mode: int, r2: float) -> float:
    """Phase diffusion per sample D (rad²) of mode ``mode`` at ⟨|z|²⟩ = r2 (model §12, (S2)).

    D = kT(1 − e^{−γᵢTs})/(ω_d,ᵢ² r²): the tangential half of the thermal increment (T6)
    over the radius, per sample.
    """
    i = mode - 1
    g = float(params.gamma_modes[i])
    return params.kT * -math.expm1(-g * params.Ts) / (float(params.omega_d[i]) ** 2 * r2)


def thermal_adev(params: PDOParams, mode: int, r2: float, f_osc: float,
                 taus: ArrayLike) -> Array:
    """The white-FM thermal limit σ_y(τ) = √(D/τ)/(2πf_osc), τ in samples (model §12, (S3))."""
    d = thermal_diffusion(params, mode, r2)
    return np.sqrt(d / np.asarray(taus, dtype=np.float64)) / (2.0 * np.pi * f_osc)


def staircase(base: PDOParams, f1: ArrayLike, n_steps: int, *, tail: int = 8000,
              bits_tail: int = 20_000, max_period: int = 2000, workers: int = 1,
              progress: Callable[[int], None] | None = None) -> dict[str, object]:
    """f_osc, the pulling and the locking over f₁ (the batch map; noise-free or not).

    Parameters
    ----------
    base : PDOParams
        The loop; f₁ takes each value of ``f1``.
    f1 : array_like
        The sample ratios, increasing.
    n_steps : int
        Samples of each run.
    tail : int
        The last samples whose states give the rotation numbers, ≤ n_steps.
    bits_tail : int
        The last bits checked for locking, ≤ n_steps + 1.
    max_period : int
        Longest period counted as locked (≤ bits_tail/:data:`REPEATS`; the plateaus of
        longer periods are narrower than any grid here).
    workers : int
        Processes of the batch map.
    progress : callable, optional
        Called with the number of steps done.

    Returns
    -------
    dict
        ``f1``, ``f_osc`` (the dominant mode's folded rotation number), ``rotation``,
        ``pulling`` (rotation − fᵢ), ``dominant_mode``, ``locked`` (None or [p, q] per
        point), ``responsivity`` (d f_osc/d f₁, central differences), ``plateaus``.
    """
    from ..physics.pdo_map import iterate_map_batch

    f1 = np.asarray(f1, dtype=np.float64)
    tail = check_int("tail", tail, 16, n_steps)
    bits_tail = check_int("bits_tail", bits_tail, 16, n_steps + 1)
    max_period = check_int("max_period", max_period, 1, bits_tail // REPEATS)
    params = [base.replace(f1=float(f)) for f in f1]
    res = iterate_map_batch(params, n_steps, record_last=tail, bits_last=bits_tail,
                            workers=workers, progress=progress)
    z = res.x_tail + 1j * res.v_tail  # (K, B, M)
    f_modes = np.array([p.f for p in params])  # (B, M)
    dev = np.angle(z[1:] * np.conj(z[:-1]) * np.exp(-2j * np.pi * f_modes)[None])
    rot = f_modes + dev.sum(axis=0) / (2.0 * np.pi * (tail - 1))
    power = np.mean(np.abs(z) ** 2, axis=0) * np.array([p.psi_s for p in params]) ** 2
    dom = np.argmax(power, axis=1)
    idx = np.arange(len(f1))
    rot_dom = rot[idx, dom]
    f_osc = alias(rot_dom)
    locked = [locking(res.bits_tail[:, b], max_period) for b in range(len(f1))]
    # where locked, the rotation number is p/q exactly (the tail's estimate carries the
    # phase wobble of one window)
    for b, lock in enumerate(locked):
        if lock:
            f_osc[b] = lock[0] / lock[1]
    resp = np.gradient(f_osc, f1) if len(f1) > 2 else np.full(len(f1), np.nan)
    return {
        "f1": f1.tolist(), "f_osc": f_osc.tolist(), "rotation": rot_dom.tolist(),
        "pulling": (rot_dom - f_modes[idx, dom]).tolist(),
        "dominant_mode": (dom + 1).tolist(),
        "locked": [list(lk) if lk else None for lk in locked],
        "responsivity": resp.tolist(),
        "plateaus": plateaus(f1, locked),
    }


def plateau_around(params: PDOParams, n_steps: int, *, skip: int | None = None,
                   max_period: int = DEFAULT_MAX_PERIOD, rel_tol: float = 1e-3
                   ) -> dict[str, float] | None:
    """The edges of the locking plateau that holds ``params`` (noise-free), by bisection.

    The lock p/q of the run at f₁ is followed outwards: steps of 10⁻⁷·f₁ doubling until a
    run is no longer locked to p/q, then bisection to ``rel_tol`` of the width. None when
    the loop is not locked (or latched). Each probe is one run of ``n_steps``.

    Returns
    -------
    dict
        ``p``, ``q``, ``f1_min``, ``f1_max``, ``width`` (in f₁; ×fs in Hz), ``probes``.
    """
    from ..physics.pdo_map import iterate_map

    quiet = params.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0)
    start = _check_start(n_steps, skip)
    probes = 0

    def lock_at(f1: float) -> tuple[int, int] | None:
        nonlocal probes
        probes += 1
        bits = iterate_map(quiet.replace(f1=f1), n_steps).bits[start:]
        return locking(bits, max_period)

    f1 = float(quiet.f1)
    lock = lock_at(f1)
    if lock is None or lock[0] == 0:
        return None
    edges = []
    for sign in (-1.0, 1.0):
        inside, step = f1, 1e-7 * f1
        outside = f1 + sign * step
        while lock_at(outside) == lock and step < 0.1 * f1:
            inside, step = outside, 2.0 * step
            outside = f1 + sign * step
        while abs(outside - inside) > rel_tol * max(abs(outside - f1), 1e-7 * f1):
            mid = 0.5 * (inside + outside)
            if lock_at(mid) == lock:
                inside = mid
            else:
                outside = mid
        edges.append(0.5 * (inside + outside))
    return {"p": lock[0], "q": lock[1], "f1_min": edges[0], "f1_max": edges[1],
            "width": edges[1] - edges[0], "probes": probes}


def plateaus(f1: ArrayLike, locked: Sequence[Sequence[int] | None]) -> list[dict[str, object]]:
    """Runs of consecutive grid points locked to the same p/q, widest first.

    ``width`` = f1_max − f1_min + one grid step (the edges lie within half a step of the
    outermost locked points on an even grid; ``resolution`` is that step).
    """
    f1 = np.asarray(f1, dtype=np.float64)
    step = float(np.min(np.diff(f1))) if len(f1) > 1 else 0.0
    out: list[dict[str, object]] = []
    k = 0
    while k < len(f1):
        lk = locked[k]
        if lk is None or lk[0] == 0:
            k += 1
            continue
        j = k
        while j + 1 < len(f1) and locked[j + 1] is not None and list(locked[j + 1]) == list(lk):
            j += 1
        out.append({"p": int(lk[0]), "q": int(lk[1]), "f_osc": lk[0] / lk[1],
                    "f1_min": float(f1[k]), "f1_max": float(f1[j]), "points": j - k + 1,
                    "width": float(f1[j] - f1[k]) + step, "resolution": step})
        k = j + 1
    out.sort(key=lambda p: -float(p["width"]))  # type: ignore[arg-type]
    return out


def mass_scaling(dm_over_m: float) -> float:
    """√(m/(m + Δm)): the factor of every modal frequency for a uniform added mass Δm.

    ρA → ρA(1 + Δm/m) in ω = Ωᵢ²√(EI/(ρA))/l² (eq. (3)); the damped frequencies at a fixed Q
    scale alike (ρᵢ = 1/(2Qᵢ) does not change).
    """
    if not dm_over_m > -1.0:
        raise ValueError(f"dm_over_m = {dm_over_m!r} is invalid: allowed > -1")
    return math.sqrt(1.0 / (1.0 + dm_over_m))


def mass_params(beam: PhysicalBeam, fs: float, dm_over_m: float, **loop: object
                ) -> tuple[PhysicalBeam, PDOParams]:
    """The beam with a uniform added mass Δm = dm_over_m·m (density scaled) and its loop."""
    from dataclasses import replace

    heavy = replace(beam, density=beam.density * (1.0 + dm_over_m))
    return heavy, heavy.pdo_params(fs, **loop)  # type: ignore[arg-type]


def min_detectable_mass(mass: float, sigma_y: ArrayLike, responsivity: float = 1.0,
                        f1: float = 1.0, f_osc: float = 1.0) -> Array:
    """The smallest uniform Δm (kg) seen at one σ_y: Δm = 2m·σ_y·f_osc/(R·f₁) (docs/sensor.md).

    δf_osc/f_osc = R(f₁/f_osc)·δf₁/f₁ and δf₁/f₁ = −½Δm/m to first order.
    """
    return (2.0 * mass * np.asarray(sigma_y, dtype=np.float64) * f_osc
            / (abs(responsivity) * f1))


def run_sensor(params: PDOParams, out: str | Path | None, *, n_steps: int,
               skip: int | None = None, gate: int = DEFAULT_GATE,
               max_period: int = DEFAULT_MAX_PERIOD, taus: Sequence[int] | None = None,
               beam: PhysicalBeam | None = None,
               progress: Callable[[str], None] | None = None) -> dict[str, object]:
    """``pdo-fmu sensor``: the read-out of one run, its responsivity, with noise the Allan
    deviations, and the σ_y figure into ``out`` (docs/sensor.md).

    Returns the JSON summary of docs/commands.md ("sensor"): the keys of :func:`read_out`,
    ``responsivity_mean`` (central difference over f₁(1 ± 10⁻⁴), noise-free: the mean slope
    across the narrow plateaus there), ``responsivity`` (0 when locked: on a plateau,
    else the mean), ``plateau`` (:func:`plateau_around` when locked,
    else None), with noise ``adev`` {tau, bits, count, modal, thermal} and, for a
    physical beam, the SI values (``f_osc_hz``, ``tau_s``, ``min_mass_kg``, the plateau's
    ``dead_band_kg`` …).
    """
    from ..physics.pdo_map import iterate_map

    def say(text: str) -> None:
        if progress is not None:
            progress(text)

    say("map")
    traj = iterate_map(params, n_steps)
    s = read_out(params, n_steps, skip=skip, gate=gate, max_period=max_period, traj=traj)
    s["plateau"] = None
    s["responsivity"] = s["responsivity_mean"] = None
    if s["locked"] is not None and s["locked"][0] == 0:  # type: ignore[index]
        pass  # latched: no oscillation, nothing responds
    else:
        say("responsivity")
        h = 1e-4 * params.f1
        quiet = params.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0)
        near = [read_out(quiet.replace(f1=params.f1 + d), n_steps, skip=skip, gate=gate,
                         max_period=max_period) for d in (-h, h)]
        s["responsivity"] = s["responsivity_mean"] = (
            float(near[1]["f_osc_modal"]) - float(near[0]["f_osc_modal"])) / (2 * h)
        say("plateau")
        if s["locked"] is not None:
            s["plateau"] = plateau_around(params, n_steps, skip=skip, max_period=max_period)
            s["responsivity"] = 0.0  # on a plateau f_osc = p/q does not move with f₁
    figures = []
    if params.noisy:
        say("allan")
        adev = allan(traj, skip=int(s["skip"]), gate=gate, taus=taus)  # type: ignore[arg-type]
        mode = int(adev["mode"])  # type: ignore[arg-type]
        z = _z(traj, mode, int(s["skip"]))  # type: ignore[arg-type]
        r2 = float(np.mean(np.abs(z) ** 2))
        if params.kT > 0.0:
            adev["thermal"] = thermal_adev(params, mode, r2, float(adev["f_osc"]),
                                           adev["tau"]).tolist()  # type: ignore[arg-type]
        s["adev"] = adev
        if out is not None:
            from .figures import case_label, plot_allan

            figures.append(str(plot_allan(adev, Path(out) / "allan.png",
                                          f"{case_label(params)}, kT = {params.kT:g}",
                                          ts=None if beam is None else
                                          params.Ts * beam.time_scale)))
    if beam is not None:
        ts = params.Ts * beam.time_scale
        fs = 1.0 / ts
        s["fs_hz"] = fs
        for k in ("f_osc", "f_osc_modal", "f_osc_count", "f_osc_demod"):
            s[f"{k}_hz"] = None if s[k] is None else float(s[k]) * fs  # type: ignore[arg-type]
        s["f_mode_hz"] = (params.f * fs).tolist()
        s["pulling_hz"] = float(s["pulling"]) * fs  # type: ignore[arg-type]
        mass = beam.mass_per_length * beam.length
        s["mass_kg"] = mass
        plateau = s["plateau"]
        if plateau is not None:
            # the added mass that moves f₁ across the plateau: f₁ ∝ (1 + Δm/m)^(−½)
            plateau["width_hz"] = plateau["width"] * fs  # type: ignore[index]
            plateau["dead_band_kg"] = (2.0 * mass * plateau["width"]  # type: ignore[index]
                                       / params.f1)
        if "adev" in s:
            adev = s["adev"]  # type: ignore[assignment]
            adev["tau_s"] = [t * ts for t in adev["tau"]]
            if adev["bits"] is not None and s["responsivity_mean"]:
                dm = min_detectable_mass(mass, adev["bits"], float(s["responsivity_mean"]),
                                         params.f1, float(adev["f_osc"]))
                adev["min_mass_kg"] = dm.tolist()
    s["figures"] = figures
    return s
