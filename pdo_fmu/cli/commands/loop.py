"""One run of the loop: ``map`` (the closed-form map, eq. (13)) and ``spectrum`` (its bits)."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from ...core.validation import check_int
from ..options import (
    MAP_STEPS,
    SPECTRUM_STEPS,
    add_json,
    add_loop_options,
    count,
    loop_params,
    out_option,
)
from .summary import loop_summary

__all__ = ["map_options", "map_command", "spectrum_options", "spectrum"]


def map_options(m: argparse.ArgumentParser) -> None:
    """``map``'s options: the loop with its noise, --csv."""
    add_loop_options(m, MAP_STEPS, noise=True)
    m.add_argument("--csv", type=Path,
                   help="write the trajectory to this CSV file (folder must exist)")
    add_json(m)


def map_command(args: argparse.Namespace) -> dict[str, object]:
    """Iterate the map; the loop report and the trajectory CSV asked for."""
    from ...physics.pdo_map import iterate_map

    p = loop_params(args)
    traj = iterate_map(p, args.steps)
    print(f"Ts = {p.Ts:.6g}, f = {np.array2string(p.f, precision=5)}, "
          f"alpha = {p.alpha[0]:.8f}, zeta = {np.array2string(p.zeta, precision=4)}")
    summary = loop_summary(args, p, traj.x, traj.bits, {"command": "map",
                                                        "n_steps": args.steps})
    if args.csv:
        traj.to_csv(args.csv)
        print(f"trajectory (post-pulse states) written to {args.csv}")
    return summary


def spectrum_options(sp: argparse.ArgumentParser) -> None:
    """``spectrum``'s options: the loop, --tail, --source, --out."""
    add_loop_options(sp, SPECTRUM_STEPS)
    sp.add_argument("--tail", type=count, default=32_768,
                    help="analyse the last TAIL bits (default %(default)s; the steady state)")
    sp.add_argument("--source", choices=("map", "fmu"), default="map",
                    help="bits from the closed-form map (default) or the FMU co-simulation")
    out_option(sp, "out")
    add_json(sp)


def spectrum(args: argparse.Namespace) -> dict[str, object]:
    """The bits of the map or the FMUs, analysed by run_spectrum."""
    from ...studies.bitstream import run_spectrum

    p = loop_params(args)
    tail = check_int("--tail", args.tail, 16, 10**8)
    if args.source == "map":
        from ...physics.pdo_map import iterate_map

        bits = iterate_map(p, args.steps).bits
    else:
        from ...fmi.master import cosimulate
        from .fmus import build_fmus

        with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
            built = build_fmus(tmp, p.n_modes)
            bits = cosimulate(p, args.steps, built.beam, built.controller).b
    s = run_spectrum(p, bits[-tail:], args.out, n_steps=args.steps, source=args.source)
    print(f"bit-pattern period: {s['period'] if s['period'] else 'none within the window'}; "
          f"strongest peaks {np.array2string(np.array(s['peak_frequencies']), precision=4)} "
          f"cycles/sample; mode aliases "
          f"{np.array2string(np.array(s['mode_aliases']), precision=4)}")
    print(f"figure: {s['figure']}")
    return {"command": "spectrum", **s}
