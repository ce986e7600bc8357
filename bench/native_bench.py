"""µs per closed-loop step, native vs pythonfmu FMUs: fmpy (our master and a lean loop),
libcosim, and the C host of tests/c_host; and the native FMI 3.0 FMUs, plain and clocked, in
our master; the native FMI 2.0 pair with noise on (docs/model.md §11.4) as a ratio to the
noise-free pair in the same run (run by run_bench.py; ends with os._exit).

The fmpy figures are the best of ``repeat`` runs, the two backends interleaved;
the master's cost per step is that of N steps less that of 0 steps (loading,
instantiating and freeing the FMUs), as in cosim_bench.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the repository root: tests.cases


def libcosim_us(ssp: Path, ts: float, n: int) -> float:
    from libcosimpy.CosimExecution import CosimExecution

    ex = CosimExecution.from_ssp_file(str(ssp), step_size=round(ts * 1e9))
    ex.step(10)
    t0 = time.perf_counter()
    ex.step(n)
    return (time.perf_counter() - t0) / n * 1e6


#: The FMI 2.0 headers vendored with the native runtime.
HEADERS = HERE.parent / "pdo_fmu" / "fmi" / "native" / "include"


#: the noise of the bench's noisy pair: every source on (docs/model.md §11)
NOISE = {"kT": 1e-8, "comparator_noise": 1e-4, "pulse_noise": 0.05, "seed": 2026}


def noise_row(beam: Path, controller: Path, n: int, repeat: int) -> dict[str, float]:
    """µs per closed-loop step of one native FMI 2.0 pair in our master, noise-free and with
    every noise source on (:data:`NOISE`), interleaved, best of ``repeat``, N − 0 steps."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    loops = {"noise_free": PDOParams(), "noise": PDOParams(**NOISE)}
    for p in loops.values():  # warm-up
        cosimulate(p, 0, beam, controller, master="fmpy")
    best: dict[str, float] = {}
    for _ in range(repeat):
        for name, p in loops.items():
            for steps in (0, n):
                t0 = time.perf_counter()
                cosimulate(p, steps, beam, controller, master="fmpy")
                key = f"{name}_{steps}"
                best[key] = min(time.perf_counter() - t0, best.get(key, float("inf")))
    us = {name: (best[f"{name}_{n}"] - best[f"{name}_0"]) / n * 1e6 for name in loops}
    return {"native_noise_free_master_us": us["noise_free"],
            "native_noise_master_us": us["noise"],
            "ratio_noise_to_noise_free": us["noise"] / us["noise_free"]}


def main() -> None:
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.build_native import build_native_fmus
    from pdo_fmu.fmi.build_pythonfmu import build_fmus
    from pdo_fmu.fmi.master import cosimulate
    from tests.cases.native_cases import lean_loop

    n = int(sys.argv[1])
    repeat = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    p = PDOParams()
    out: dict[str, object] = {"steps": n}
    with tempfile.TemporaryDirectory() as tmp:
        builds = {"pythonfmu": build_fmus(Path(tmp) / "py", 2),
                  "native": build_native_fmus(Path(tmp) / "nat", 2),
                  "native3": build_native_fmus(Path(tmp) / "nat3", 2, fmi=3),
                  "native3_clocked": build_native_fmus(Path(tmp) / "nat3c", 2, fmi=3,
                                                       clocks=True)}
        fmi2 = ("pythonfmu", "native")  # the lean loop, libcosim and the C host are FMI 2.0
        for b in builds.values():  # warm-up: one-off imports and caches
            cosimulate(p, 0, b.beam, b.controller, master="fmpy")
        best: dict[str, float] = {}
        for _ in range(repeat):
            for name, b in builds.items():
                for steps in (0, n):
                    t0 = time.perf_counter()
                    cosimulate(p, steps, b.beam, b.controller, master="fmpy")
                    key = f"{name}_master_s_{steps}"
                    best[key] = min(time.perf_counter() - t0, best.get(key, float("inf")))
                if name not in fmi2:
                    continue
                lean = lean_loop(str(b.beam), str(b.controller), n, p.Ts)["us_per_step"]
                key = f"{name}_lean_fmpy_us"
                best[key] = min(lean, best.get(key, float("inf")))
        for name in builds:
            out[f"{name}_master_us"] = (best[f"{name}_master_s_{n}"]
                                        - best[f"{name}_master_s_0"]) / n * 1e6
        for name in fmi2:
            out[f"{name}_lean_fmpy_us"] = best[f"{name}_lean_fmpy_us"]
            out[f"{name}_libcosim_us"] = libcosim_us(builds[name].ssp, p.Ts, n)
        out["ratio_clocked_to_plain_fmi3"] = (out["native3_clocked_master_us"]
                                              / out["native3_master_us"])
        out.update(noise_row(builds["native"].beam, builds["native"].controller, n, repeat))
        host = Path(tmp) / "pdo_host"
        subprocess.run(["gcc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L",
                        f"-I{HEADERS}", "-o", str(host),
                        str(HERE.parent / "tests" / "c_host" / "pdo_host.c"), "-ldl"], check=True)
        dirs = []
        for fmu in (builds["native"].beam, builds["native"].controller):
            d = Path(tmp) / fmu.stem
            with zipfile.ZipFile(fmu) as z:
                z.extractall(d)
            dirs.append(str(d))
        r = subprocess.run([str(host), *dirs, str(max(n, 1_000_000)), repr(p.Ts)],
                           capture_output=True, text=True, env={}, check=True)
        out["native_c_host_us"] = float(dict(line.split() for line in
                                             r.stdout.splitlines())["us_per_step"])
    out["repeat"] = repeat
    out["targets"] = {"native_master_us": 10.0, "native_lean_fmpy_us": 10.0,
                      "native_c_host_us": 0.1, "ratio_clocked_to_plain_fmi3": 2.0}
    print(json.dumps(out))
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
