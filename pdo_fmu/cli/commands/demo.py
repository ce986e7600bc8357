"""``demo``: the paper's two cases through the FMUs (studies.demo.run_demo)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ...core.validation import check_real
from ..options import add_json, out_option

__all__ = ["demo_options", "demo"]


def demo_options(d: argparse.ArgumentParser) -> None:
    """``demo``'s options: --out, --scale, --fmu-dir."""
    out_option(d, "out")
    d.add_argument("--scale", type=float, default=1.0,
                   help="factor on the samples per case (default %(default)s = the counts of "
                   "studies.demo.PAPER_CASES)")
    d.add_argument("--fmu-dir", type=Path,
                   help="use the FMUs in this folder (default: build them afresh)")
    add_json(d)


def demo(args: argparse.Namespace) -> dict[str, object]:
    """Run both paper cases through the FMUs (run_demo); exit status 1 if one disagrees."""
    from ...studies.demo import run_demo

    scale = check_real("--scale", args.scale, 0.0, 100.0, lo_open=True)
    summary = run_demo(args.out, scale, args.fmu_dir)
    for name, case in summary.items():
        c = case  # type: ignore[assignment]
        amp = np.array2string(np.array(c["amplitudes"]), precision=4)
        ver = c["verification"]
        dom = "-" if c["dominant_mode"] is None else c["dominant_mode"]
        print(f"{name}: f1 = {c['params']['f1']}, {c['n_samples']} samples through the FMUs: "
              f"loop {c['loop_state']}, A = {amp}, dominant mode {dom}")
        print(f"  vs map: bit mismatches {ver['bit_mismatches']}, max rel. deviation "
              f"x {ver['max_rel_dx']:.2e}, v {ver['max_rel_dv']:.2e}"
              f" -> {'AGREE' if ver['ok'] else 'DISAGREE'}")
        alt = c["from_x0_1e-3_map"]
        alt_dom = "-" if alt["dominant_mode"] is None else alt["dominant_mode"]
        print(f"  (from x0 = (1e-3, 0) instead: loop {alt['loop_state']}, dominant mode "
              f"{alt_dom}, map)")
        print(f"  figure: {c['figure']}")
    print(f"summary: {Path(args.out) / 'summary.json'}")
    ok = all(c["verification"]["ok"] for c in summary.values())  # type: ignore[index]
    return {"command": "demo", **summary, "exit_status": 0 if ok else 1}
