"""``sensor``: the bitstream's frequency, locking, responsivity and Allan deviation of one loop."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ...core.validation import check_int, check_real
from ..options import add_json, add_loop_options, count, floats, loop_params

__all__ = ["sensor_options", "sensor", "SENSOR_STEPS"]

#: samples of ``sensor`` without --steps (the Allan deviation needs long runs)
SENSOR_STEPS = 200_000


def sensor_options(s: argparse.ArgumentParser) -> None:
    """``sensor``'s options: the loop (as ``map``), the gate, the locking, the staircase."""
    from ...studies.readout import DEFAULT_GATE, DEFAULT_MAX_PERIOD

    add_loop_options(s, SENSOR_STEPS, noise=True)
    r = s.add_argument_group("read-out (docs/sensor.md)")
    r.add_argument("--gate", type=count, default=DEFAULT_GATE,
                   help="gate of the bits estimators in samples, >= 4 (default %(default)s)")
    r.add_argument("--max-period", type=count, default=DEFAULT_MAX_PERIOD,
                   help="longest bit period counted as locked to the sampling clock, "
                   "1 ... 10^7, checked over the analysed samples, which must hold 10 periods "
                   "(default %(default)s)")
    r.add_argument("--skip", type=count, default=None,
                   help="samples left out at the start, the transient (by default a fifth "
                   "of --steps)")
    r.add_argument("--taus", type=floats, default=None,
                   help="Allan deviation gates tau in samples, comma-separated multiples of "
                   "--gate (by default octaves from --gate while 8 fit)")
    r.add_argument("--staircase", type=floats, default=None, metavar="F1MIN,F1MAX,POINTS",
                   help="also sweep f1 over POINTS values in [F1MIN, F1MAX], noise-free (the "
                   "pulling and locking staircase; staircase.png in --out)")
    s.add_argument("--out", type=Path, default=None,
                   help="folder of the figures, created when missing: allan.png with noise, "
                   "staircase.png with --staircase (without --out: no figures)")
    add_json(s)


def _staircase_grid(values: list[float]) -> np.ndarray:
    if len(values) != 3:
        raise ValueError(f"--staircase = {values} is invalid: allowed F1MIN,F1MAX,POINTS")
    lo = check_real("--staircase F1MIN", values[0], 0.0, 1e6, lo_open=True)
    hi = check_real("--staircase F1MAX", values[1], lo, 1e6, lo_open=True)
    if values[2] != int(values[2]):
        raise ValueError(f"--staircase POINTS = {values[2]!r} is invalid: allowed a whole number")
    points = check_int("--staircase POINTS", int(values[2]), 3, 100_000)
    return np.linspace(lo, hi, points)


def sensor(args: argparse.Namespace) -> dict[str, object]:
    """The read-out of one run (studies.readout.run_sensor), optionally the staircase."""
    from tqdm import tqdm

    from ...studies.readout import REPEATS, run_sensor, staircase

    p = loop_params(args)
    check_int("--max-period", args.max_period, 1, 10**7)
    gate = check_int("--gate", args.gate, 4, args.steps)
    if args.skip is not None:
        check_int("--skip", args.skip, 0, args.steps - gate)
    taus = None
    if args.taus is not None:
        taus = []
        for t in args.taus:
            if t != int(t) or t < gate or int(t) % gate:
                raise ValueError(f"--taus = {t!r} is invalid: allowed multiples of --gate "
                                 f"{gate}")
            taus.append(int(t))
    grid = _staircase_grid(args.staircase) if args.staircase is not None else None
    beam = getattr(args, "physical_beam", None)
    stages = ["map", "responsivity", "plateau", "allan"]
    with tqdm(total=len(stages), unit="stage", desc="sensor", disable=None,
              file=sys.stderr) as bar:
        def progress(stage: str) -> None:
            bar.set_postfix_str(stage)
            bar.update(stages.index(stage) - bar.n)

        s = run_sensor(p, args.out, n_steps=args.steps, skip=args.skip, gate=gate,
                       max_period=args.max_period, taus=taus, beam=beam, progress=progress)
        bar.update(bar.total - bar.n)
    lock = s["locked"]
    hz = f" = {s['f_osc_hz']:.9g} Hz" if beam is not None else ""
    print(f"f_osc = {s['f_osc']:.10f} cycles/sample{hz} "
          f"({'locked at ' + str(lock[0]) + '/' + str(lock[1]) if lock else 'not locked'}"
          f" within periods <= {args.max_period}); dominant mode {s['dominant_mode']}")
    demod = "none" if s["f_osc_demod"] is None else f"{s['f_osc_demod']:.10f}"
    print(f"modal rotation number {s['f_osc_modal']:.10f} (ideal read-out), counting "
          f"{s['f_osc_count']:.10f}, demodulating {demod}; pulling {s['pulling']:+.3e}")
    if s["responsivity"] is None:
        print("latched (constant bits): no oscillation, no responsivity")
    else:
        print(f"responsivity d f_osc/d f1 = {s['responsivity']:.4g} (mean over f1 +- 1e-4 f1: "
              f"{s['responsivity_mean']:.4g})")
    if s["plateau"] is not None:
        q = s["plateau"]
        dead = (f" = {q['width_hz']:.3g} Hz, an added mass of {q['dead_band_kg']:.3g} kg"
                if "width_hz" in q else "")
        print(f"plateau {q['p']}/{q['q']}: f1 in [{q['f1_min']:.9f}, {q['f1_max']:.9f}], width "
              f"{q['width']:.3g}{dead}: the read-out does not respond inside it")
    if "adev" in s:
        adev = s["adev"]
        for k, tau in enumerate(adev["tau"]):
            secs = f" ({adev['tau_s'][k]:.3g} s)" if "tau_s" in adev else ""
            th = f", thermal {adev['thermal'][k]:.3g}" if "thermal" in adev else ""
            bits = "-" if adev["bits"] is None else f"{adev['bits'][k]:.3g}"
            print(f"  tau = {tau}{secs}: sigma_y modal {adev['modal'][k]:.3g}, bits "
                  f"{bits}, count {adev['count'][k]:.3g}{th}")
        if adev["bits"] is None:
            print(f"note: the demodulating estimator lost its reference in "
                  f"{adev['bits_invalid_gates']} gates (no Allan deviation of the bits): the "
                  "phase moved by more than a quarter turn within a gate; try a shorter --gate")
    figures = list(s.pop("figures"))  # type: ignore[arg-type]
    if grid is not None:
        from ...studies.figures import case_label, plot_staircase

        with tqdm(total=args.steps, unit="step", desc=f"staircase {len(grid)} points",
                  disable=None, file=sys.stderr) as bar:
            bits_tail = min(args.steps + 1, 20_000)
            stair = staircase(p.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0), grid,
                              args.steps, tail=min(args.steps, 8000), bits_tail=bits_tail,
                              max_period=max(1, min(args.max_period, bits_tail // REPEATS)),
                              progress=lambda n: bar.update(n - bar.n))
        if args.out is not None:
            figures.append(str(plot_staircase(stair, args.out / "staircase.png",
                                              case_label(p, with_f1=False))))
        s["staircase"] = {"plateaus": stair["plateaus"][:20],
                          "locked_fraction": float(np.mean([lk is not None
                                                            for lk in stair["locked"]]))}
        widest = ", ".join(f"{q['p']}/{q['q']} ({q['width']:.2g})"
                           for q in stair["plateaus"][:5])
        print(f"staircase: locked at {s['staircase']['locked_fraction']:.0%} of {len(grid)} "
              f"values of f1; widest plateaus (width in f1): {widest or 'none'}")
    for f in figures:
        print(f"figure: {f}")
    return {"command": "sensor", "params": p.summary(), **s, "figures": figures}
