"""``fidelity``: the M-mode map against a beam PDE (studies.fidelity.run_fidelity)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..options import MAP_STEPS, add_json, add_loop_options, count, csv_numbers, floats, loop_params

__all__ = ["fidelity_options", "fidelity"]


def fidelity_options(f: argparse.ArgumentParser) -> None:
    """Loop options as for simulate, the models' sizes, --accuracy."""
    from ...studies.fidelity import DEFAULT_ELEMENTS, DEFAULT_GALERKIN_MODES, MAP_MODES

    add_loop_options(f, MAP_STEPS)
    f.add_argument("--accuracy", type=float, default=1e-3,
                   help="requested open-loop tip accuracy, relative to the tip amplitude: "
                   "report the M it needs (default %(default)s)")
    f.add_argument("--map-modes", type=floats, default=tuple(MAP_MODES),
                   help="truncations M of the map, comma-separated (default "
                   f"{csv_numbers(MAP_MODES)})")
    f.add_argument("--galerkin-modes", type=count, default=DEFAULT_GALERKIN_MODES,
                   help="modes K of the reference Galerkin model (default %(default)s)")
    f.add_argument("--elements", type=count, default=DEFAULT_ELEMENTS,
                   help="cubic Hermite elements of the FE model (default %(default)s)")
    f.add_argument("--bits", choices=("reference", "map"), default="reference",
                   help="open-loop bitstream: the reference's own closed loop or the map's "
                   "(default %(default)s)")
    f.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder for fidelity.json and fidelity.png (default "
                   "%(default)s)")
    add_json(f)


def fidelity(args: argparse.Namespace) -> dict[str, object]:
    """Run the fidelity study (run_fidelity) and report it."""
    from tqdm import tqdm

    from ...studies.fidelity import run_fidelity

    p = loop_params(args)
    modes = []
    for m in args.map_modes:
        if not math.isfinite(m) or m != int(m):
            raise ValueError(f"--map-modes = {csv_numbers(args.map_modes)!r} is invalid: "
                             "allowed whole numbers 1 ... 100")
        modes.append(int(m))
    bars: dict[str, tqdm] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            for bar in bars.values():
                bar.close()
            bars[stage] = tqdm(total=total, unit="step", desc=stage, disable=None,
                               file=sys.stderr)
        bars[stage].update(done - bars[stage].n)

    try:
        result = run_fidelity(p, args.out, n_samples=args.steps, map_modes=modes,
                              galerkin_modes=args.galerkin_modes, elements=args.elements,
                              accuracy=args.accuracy, bits_from=args.bits, progress=progress)
    except ModuleNotFoundError as err:  # scipy missing: a set-up problem, not a bug (exit 2)
        raise ValueError(str(err)) from None
    finally:
        for bar in bars.values():
            bar.close()
    _report(args, result)
    ol, cl = result["open_loop"], result["closed_loop"]
    return {"command": "fidelity", "json": result["json"], "figure": result["figure"],
            **{k: result[k] for k in ("n_samples", "reference", "fe", "accuracy",
                                      "modes_needed", "modes_needed_resolved", "seconds")},
            "open_loop_max_rel": {m: e["max_rel"] for m, e in ol["map"].items()},
            "fe_vs_reference_max_rel": ol["fe_vs_reference"]["max_rel"],
            "slope_rms_rel": ol["slope_rms_rel"],
            "closed_loop": {k: {"tip_amplitude": c["tip_amplitude"],
                                "bit_agreement": c["bits"]["fraction_window"]}
                            for k, c in cl.items()}}


def _report(args: argparse.Namespace, result: dict) -> None:
    """The text report: open-loop errors per M, the closed loops, the M needed."""
    ol = result["open_loop"]
    print(f"{args.steps} samples in {result['seconds']:.1f} s; reference "
          f"{result['reference']}, {result['fe']}; tip amplitude {ol['tip_amplitude']:.6g}")
    print("open-loop tip error / amplitude (max over the last quarter):")
    for m, e in ol["map"].items():
        print(f"  M = {m:>3}: {e['max_rel']:.3e} (rms {e['rms_rel']:.3e})")
    slope = ol["slope_rms_rel"]
    fit = "-" if slope is None else f"M^{slope:.2f}"
    print(f"  {result['fe']} vs {result['reference']}: {ol['fe_vs_reference']['max_rel']:.3e}"
          f"; fitted decay (rms, 10 <= M <= K/4): {fit}")
    for top in ol["strongest_modes_above_10"][:1]:
        print(f"  largest mode above 10: {top['mode']} (alias {top['alias']:.4f} of the "
              f"sampling, {top['over_white']:.2g} x its white-bit level, rms "
              f"{top['rms_rel']:.2e})")
    print("closed loop (own bits): tip amplitude, bit agreement with the reference (window):")
    for name, c in result["closed_loop"].items():
        print(f"  {name:>16}: {c['tip_amplitude']:.6g} ({c['tip_amplitude_rel_error']:+.2e}),"
              f" bits {c['bits']['fraction_window']:.4f}")
    needed = result["modes_needed"]
    if needed is None:
        print(f"no M <= {args.galerkin_modes} reaches the accuracy {args.accuracy:g}")
    else:
        note = "" if result["modes_needed_resolved"] else (
            f" (above K/4 = {args.galerkin_modes / 4:g}: near the reference's own "
            "truncation, raise --galerkin-modes)")
        print(f"modes needed for a tip accuracy {args.accuracy:g}: M = {needed}{note}")
    print(f"wrote {result['json']}, {result['figure']}")
