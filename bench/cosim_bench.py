"""µs per closed-loop co-simulation step: our FMUs vs a do-nothing pair (run by run_bench.py).

Both pairs run through the same master (pdo_fmu.fmi.master.cosimulate, which
records every output), interleaved — ours, trivial, ours, … — so that both see
the same load on a shared machine. The cost per step is the best of ``repeat``
runs of N steps less the best of ``repeat`` runs of 0 steps (loading,
instantiating, initialising and freeing the FMUs, reported as ``*_load_ms``).
Runs in its own process and ends with os._exit (the do-nothing pair carries pythonfmu
0.7's own binary, which can abort at exit);
prints one JSON line.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    from pythonfmu import FmuBuilder

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.build_pythonfmu import build_fmus
    from pdo_fmu.fmi.master import cosimulate

    steps = int(sys.argv[1])
    repeat = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    p = PDOParams(f1=0.19)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        built = build_fmus(Path(tmp) / "real", 2)
        trivial = {}
        for name in ("trivial_beam", "trivial_controller"):
            trivial[name] = FmuBuilder.build_FMU(
                HERE / "trivial" / f"{name}.py", dest=Path(tmp) / "trivial",
                project_files={HERE / "trivial" / "trivial_common.py"})
        pairs = {"ours": (built.beam, built.controller),
                 "trivial": (trivial["trivial_beam"], trivial["trivial_controller"])}
        for beam, ctrl in pairs.values():  # warm-up: one-off imports and caches
            cosimulate(p, 0, beam, ctrl, master="fmpy")
        best = {(label, n): float("inf") for label in pairs for n in (0, steps)}
        for _ in range(repeat):
            for label, (beam, ctrl) in pairs.items():
                for n in (0, steps):
                    t0 = time.perf_counter()
                    cosimulate(p, n, beam, ctrl, master="fmpy")
                    best[label, n] = min(best[label, n], time.perf_counter() - t0)
        for label in pairs:
            out[f"{label}_us_per_step"] = (best[label, steps] - best[label, 0]) / steps * 1e6
            out[f"{label}_load_ms"] = best[label, 0] * 1e3
    out["ratio"] = out["ours_us_per_step"] / out["trivial_us_per_step"]
    out["steps"] = steps
    out["repeat"] = repeat
    print(json.dumps(out))
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
