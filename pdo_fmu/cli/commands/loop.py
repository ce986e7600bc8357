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
from .summary import RECORD_BYTES, check_record, loop_summary

__all__ = ["map_options", "map_command", "spectrum_options", "spectrum"]


def map_options(m: argparse.ArgumentParser) -> None:
    """``map``'s options: the loop with its noise, --csv."""
    add_loop_options(m, MAP_STEPS, noise=True)
    m.add_argument("--csv", type=Path,
                   help="write the trajectory to this CSV file (folder must exist)")
    add_json(m)


#: The most memory a ``map --csv`` run may record: the whole trajectory, then its CSV
#: columns (docs/commands.md, "Memory"); without --csv the map keeps only the final
#: quarter of its bits (:func:`_map_tail`), whatever ``--steps``.
CSV_RECORD_BYTES = RECORD_BYTES


def csv_bytes_per_sample(n_modes: int) -> int:
    """Bytes a ``map --csv`` run holds per sample: t, y, b, impulse and x, v of each mode
    in the trajectory (8·(2M + 3) + 1), and again in the CSV's columns (8·(2M + 4))."""
    return 8 * (2 * n_modes + 3) + 1 + 8 * (2 * n_modes + 4)


def _map_tail(p, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The steady amplitudes and the final bits (the last quarter, at least 64) of a run,
    from the batch map without recording the trajectory: the same numbers as
    ``steady_amplitude(iterate_map(p, n).x)`` and its bits (one kernel, a batch of one)."""
    from ...physics.pdo_map import iterate_map_batch

    window = max(1, int(round(0.25 * (n + 1))))  # steady_amplitude's window
    bits_last = min(n + 1, max(64, (n + 1) // 4))
    res = iterate_map_batch([p], n, window=window, bits_last=bits_last)
    return res.amplitude[0], res.bits_tail[:, 0]


def map_command(args: argparse.Namespace) -> dict[str, object]:
    """Iterate the map; the loop report and the trajectory CSV asked for."""
    from ...physics.pdo_map import iterate_map

    p = loop_params(args)
    if args.csv:  # the whole trajectory is recorded: bounded
        check_record(args, csv_bytes_per_sample(p.n_modes),
                     f"with --csv and --modes {p.n_modes} (without --csv any --steps runs "
                     "in little memory)")
    print(f"Ts = {p.Ts:.6g}, f = {np.array2string(p.f, precision=5)}, "
          f"alpha = {p.alpha[0]:.8f}, zeta = {np.array2string(p.zeta, precision=4)}")
    extra: dict[str, object] = {"command": "map", "n_steps": args.steps}
    if not args.csv:
        amp, bits = _map_tail(p, args.steps)
        return loop_summary(args, p, None, bits, extra, amplitudes=amp,
                            n_samples=args.steps + 1)
    traj = iterate_map(p, args.steps)
    summary = loop_summary(args, p, traj.x, traj.bits, extra)
    if args.csv:
        from ...studies.files import atomic_path

        with atomic_path(args.csv) as tmp:  # whole or not at all (Ctrl-C, a full disk)
            traj.to_csv(tmp)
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
        from ...physics.pdo_map import iterate_map_batch

        # only the last --tail bits are analysed: not the whole trajectory
        bits = iterate_map_batch([p], args.steps, window=1,
                                 bits_last=min(tail, args.steps + 1)).bits_tail[:, 0]
    else:
        from ...fmi.master import cosimulate
        from .fmus import build_fmus, cosim_bytes_per_sample

        check_record(args, cosim_bytes_per_sample(p.n_modes, 1),
                     f"with --source fmu and --modes {p.n_modes}")
        with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
            built = build_fmus(tmp, p.n_modes)
            bits = cosimulate(p, args.steps, built.beam, built.controller).b
    s = run_spectrum(p, bits[-tail:], args.out, n_steps=args.steps, source=args.source)
    lines = ("latched: no spectrum line" if s["latched"] else "strongest peaks "
             f"{np.array2string(np.array(s['peak_frequencies']), precision=4)} cycles/sample")
    print(f"bit-pattern period: {s['period'] if s['period'] else 'none within the window'}; "
          f"{lines}; mode aliases "
          f"{np.array2string(np.array(s['mode_aliases']), precision=4)}")
    print(f"figure: {s['figure']}")
    return {"command": "spectrum", **s}
