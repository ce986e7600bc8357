"""``sweep``: mode dominance over f₁ (studies.sweep.run_sweep), or with
``--offset-fractions`` the comparator-offset study (studies.sweep.run_offset_sweep)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ...core.validation import check_int, check_real
from ...physics.params import PDOParams
from ...studies.sweep import (
    DEFAULT_F1_MAX,
    DEFAULT_F1_MIN,
    DEFAULT_POINTS,
    OFFSET_SWEEP_FILES,
    SWEEP_FILES,
    default_starts,
)
from ...studies.sweep import DEFAULT_STEPS as SWEEP_STEPS
from ..options import (
    add_json,
    add_loop_options,
    count,
    csv_numbers,
    floats,
    loop_params,
    out_option,
)
from ..outputs import refuse_previous

__all__ = ["sweep_options", "sweep"]


def sweep_options(w: argparse.ArgumentParser) -> None:
    """``sweep``'s options: the loop (without f1), the f1 grid, the starts, the offset study."""
    add_loop_options(w, SWEEP_STEPS, sweep=True, noise=True)
    w.add_argument("--f1-min", type=float, default=DEFAULT_F1_MIN,
                   help="smallest f1 (default %(default)s)")
    w.add_argument("--f1-max", type=float, default=DEFAULT_F1_MAX,
                   help="largest f1 (default %(default)s)")
    w.add_argument("--points", type=count, default=DEFAULT_POINTS,
                   help="number of f1 values (default %(default)s)")
    w.add_argument("--start", type=floats, action="append", dest="starts",
                   help="initial modal positions of one start, velocities 0 (repeatable; "
                   "--x0 adds one more; default without either: rest and "
                   f"{csv_numbers(default_starts(3)[1])},...)")
    w.add_argument("--offset-fractions", type=floats,
                   help="the comparator-offset study instead: offsets y0 = each fraction "
                   "(comma-separated, e.g. 0,0.001,0.01,0.1,0.3) of the sensed amplitude at "
                   "y0 = 0 of every f1, from the first start and from the running "
                   "oscillation; writes offset_sweep.png and offset_sweep.json")
    out_option(w, "out")
    w.add_argument("--overwrite", action="store_true",
                   help="replace a previous sweep in the default --out folder (refused "
                   "without --overwrite; a sweep into a given --out replaces what it holds)")
    add_json(w)


def sweep(args: argparse.Namespace) -> dict[str, object]:
    """Run the sweep (run_sweep) or the offset study (run_offset_sweep) and report it."""
    for opt in ("f1", "Ts"):  # the sweep sets f1 itself: refuse rather than ignore
        if getattr(args, opt) is not None:
            raise ValueError(f"--{opt} = {getattr(args, opt)!r} is invalid with sweep: allowed "
                             "only --f1-min, --f1-max and --points (the sweep varies f1)")
    if args.xdot0 is not None:
        raise ValueError(f"--xdot0 = {csv_numbers(args.xdot0)!r} is invalid with sweep: "
                         "allowed only starts at zero velocity (--start or --x0 positions)")
    base = loop_params(args)
    if args.physical_beam is not None:  # fs gives only f1, which the sweep replaces
        print(f"note: --fs = {args.fs!r} Hz sets f1 = {base.f1:.6g}; the sweep replaces it "
              "by --f1-min ... --f1-max (the beam still sets gamma and F0)", file=sys.stderr)
    lo = check_real("--f1-min", args.f1_min, 0.0, 1e6, lo_open=True)
    hi = check_real("--f1-max", args.f1_max, lo, 1e6)
    points = check_int("--points", args.points, 1, 100_000)
    starts = ([args.x0] if args.x0 is not None else []) + (args.starts or [])
    starts = starts or default_starts(base.n_modes)
    f1 = np.linspace(lo, hi, points)
    offset = args.offset_fractions is not None
    refuse_previous(args, OFFSET_SWEEP_FILES if offset else SWEEP_FILES,
                    "offset sweep" if offset else "sweep")
    if offset:
        return _offset_study(args, base, f1, starts)
    from tqdm import tqdm

    from ...studies.sweep import run_sweep

    with tqdm(total=args.steps, unit="step", desc=f"sweep {points} x {len(starts)} sets",
              disable=None, file=sys.stderr) as bar:
        summary = {"command": "sweep", **run_sweep(
            base, args.out, f1=f1, starts=starts, n_steps=args.steps,
            progress=lambda n: bar.update(n - bar.n))}
    states = ", ".join(f"{k} {v}" for k, v in summary["states_first_start"].items())
    modes = ", ".join(f"{k} {v}" for k, v in
                      summary["dominant_counts_oscillating_first_start"].items())
    print(f"{points} x {len(starts)} runs of {args.steps} samples in "
          f"{summary['seconds']:.1f} s")
    print(f"loop states (first start): {states}; dominant mode where it oscillates: {modes}; "
          f"starts disagree at {summary['disagreeing_points']} points")
    if summary["f1_with_fewer_than_5_decay_times"]:
        print(f"note: {summary['f1_with_fewer_than_5_decay_times']} values of f1 ran for fewer "
              "than 5 decay times 1/(1-alpha) (small f1): raise --steps there")
    print(f"wrote {summary['csv']}, {summary['npz']}, {summary['figure']}")
    return summary


def _offset_study(args: argparse.Namespace, base: PDOParams, f1: np.ndarray,
                  starts: list) -> dict[str, object]:
    """``sweep --offset-fractions``: studies.sweep.run_offset_sweep."""
    from ...studies.sweep import run_offset_sweep

    if base.offset != 0.0:
        raise ValueError(f"--offset = {base.offset!r} is invalid with --offset-fractions: "
                         "allowed only 0 (the study sets the offset of every point)")
    print(f"offset study: {len(args.offset_fractions)} fractions x {len(f1)} values of f1 "
          f"x 2 starts, {args.steps} samples each ...", file=sys.stderr)
    summary = run_offset_sweep(base, args.out, f1=f1, fractions=args.offset_fractions,
                               starts=starts[:1], n_steps=args.steps)
    for row in summary["rows"]:  # type: ignore[union-attr]
        states = ", ".join(f"{k} {v}" for k, v in row["states"].items())
        print(f"y0 = {row['fraction']:g} x amplitude, {row['start']}: {states}")
    print(f"wrote {summary['figure']}, {summary['json']}")
    return summary
