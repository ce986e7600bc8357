"""Benchmarks (``make bench``): figures into bench/results.json and bench/results.md.

The closed-form map (single trajectory, batch, f₁ sweep) and the closed-loop
co-simulation through fmpy (pythonfmu and native FMUs, the master and a lean
loop, libcosim, the C host). Every ratio is to a reference measured in the same
run: our pythonfmu pair to a do-nothing pythonfmu pair with the same variables
(bench/trivial/), the native pair to the pythonfmu pair.

Measured, never asserted: the test suite only checks that this script runs
(``--quick``); ``targets`` in the results says which targets this run met.
Targets on the 2-core machine: batch ≥ 5e7 mode-steps/s, the 500-point ×
200,000-step f₁ sweep ≤ 10 s, pythonfmu pair ≤ 1.5 × the do-nothing pair,
native pair ≤ 10 µs/step in fmpy (our master and the lean loop), ≤ 0.1 µs/step
in the C host.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def targets(r: dict) -> list[dict[str, object]]:
    """The targets with this run's figures; ``met`` says whether each holds."""
    c, n, b, w = r["cosim"], r["native"], r["batch"], r["f1_sweep"]
    rows = [
        (f"batch map, {b['sets']} sets x {b['steps']} steps, M = 2, one process",
         b["mode_steps_per_s"], ">=", 5e7, "mode-steps/s"),
        (f"f1 sweep, {w['points']} points x {w['steps']} steps, one process",
         w["seconds"], "<=", 10.0, "s"),
        ("pythonfmu pair / do-nothing pythonfmu pair, our fmpy master",
         c["ratio"], "<=", 1.5, "x"),
        ("native pair, our fmpy master", n["native_master_us"], "<=", 10.0, "us/step"),
        ("native pair, lean fmpy loop", n["native_lean_fmpy_us"], "<=", 10.0, "us/step"),
        ("native pair, C host", n["native_c_host_us"], "<=", 0.1, "us/step"),
        ("native FMI 3.0 pair, clocked / plain, our fmpy master",
         n["ratio_clocked_to_plain_fmi3"], "<=", 2.0, "x"),
    ]
    return [{"what": what, "measured": value, "relation": rel, "target": target,
             "unit": unit, "met": bool(value >= target if rel == ">=" else value <= target)}
            for what, value, rel, target, unit in rows]


def markdown(r: dict) -> str:
    """bench/results.md: the figures of one run as tables."""
    m, c, n = r["machine"], r["cosim"], r["native"]
    s, b, w = r["single_trajectory"], r["batch"], r["f1_sweep"]
    lines = [
        "# Benchmark results (`make bench`)",
        "",
        f"Measured {r['date']} on {m['cpus']} CPUs ({m['processor']}), Python {m['python']}, "
        f"numpy {m['numpy']}; written by bench/run_bench.py with bench/results.json.",
    ]
    if r["quick"]:
        lines += ["", "**Quick run (tiny sizes): the figures only show that the script runs.**"]
    lines += [
        "",
        "## Targets",
        "",
        "| benchmark | measured | target | met |",
        "| --- | --- | --- | --- |",
    ]
    for t in r["targets"]:
        lines.append(f"| {t['what']} | {t['measured']:.3g} {t['unit']} | {t['relation']} "
                     f"{t['target']:g} {t['unit']} | {'yes' if t['met'] else '**no**'} |")
    lines += [
        "",
        "## Closed-form map",
        "",
        "| benchmark | result |",
        "| --- | --- |",
        f"| single trajectory, M = 2, {s['steps']} steps | {s['steps_per_s']:.3g} steps/s |",
        f"| batch, {b['sets']} sets x {b['steps']} steps, M = 2 | "
        f"{b['mode_steps_per_s']:.3g} mode-steps/s (2 workers: "
        f"{b['mode_steps_per_s_2_workers']:.3g}) |",
        f"| f1 sweep, {w['points']} points x {w['steps']} steps | {w['seconds']:.2f} s "
        f"(2 workers: {w['seconds_2_workers']:.2f} s) |",
        "",
        f"## Closed-loop co-simulation, M = 2, {c['steps']} steps (us/step)",
        "",
        "Ratios are to references measured in the same run; fmpy figures are the best of "
        "interleaved runs; the master's exclude loading the FMUs (a run of N steps less a "
        "run of 0 steps).",
        "",
        "| loop | pythonfmu FMUs | native FMUs | native / pythonfmu |",
        "| --- | --- | --- | --- |",
        f"| our fmpy master (records every output) | {n['pythonfmu_master_us']:.1f} | "
        f"{n['native_master_us']:.1f} | {n['ratio_master_native_to_pythonfmu']:.2f} |",
        f"| lean fmpy loop (exchange only) | {n['pythonfmu_lean_fmpy_us']:.1f} | "
        f"{n['native_lean_fmpy_us']:.1f} | {n['ratio_lean_native_to_pythonfmu']:.2f} |",
        f"| libcosim (PDO.ssp) | {n['pythonfmu_libcosim_us']:.1f} | "
        f"{n['native_libcosim_us']:.1f} | "
        f"{n['native_libcosim_us'] / n['pythonfmu_libcosim_us']:.2f} |",
        f"| C host (tests/c_host) | — | {n['native_c_host_us']:.3f} | — |",
        "",
        "| native FMUs in our fmpy master | us/step | / FMI 2.0 |",
        "| --- | --- | --- |",
        f"| FMI 2.0 | {n['native_master_us']:.1f} | 1.00 |",
        f"| FMI 3.0, plain (Step Mode) | {n['native3_master_us']:.1f} | "
        f"{n['native3_master_us'] / n['native_master_us']:.2f} |",
        f"| FMI 3.0, clocked (Event Mode at every tick) | {n['native3_clocked_master_us']:.1f} | "
        f"{n['native3_clocked_master_us'] / n['native_master_us']:.2f} |",
        f"| clocked / plain FMI 3.0 | {n['ratio_clocked_to_plain_fmi3']:.2f} (target <= 2) | |",
        "",
        "| our fmpy master | us/step |",
        "| --- | --- |",
        f"| our pythonfmu pair | {c['ours_us_per_step']:.1f} |",
        f"| do-nothing pythonfmu pair, same variables (bench/trivial/) | "
        f"{c['trivial_us_per_step']:.1f} |",
        f"| ratio ours / do-nothing | {c['ratio']:.2f} (target <= 1.5) |",
        "",
        f"Loading, initialising and freeing a pair: ours {c['ours_load_ms']:.0f} ms, "
        f"do-nothing {c['trivial_load_ms']:.0f} ms.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results.json"))
    ap.add_argument("--quick", action="store_true", help="tiny sizes: check the script runs")
    args = ap.parse_args()
    q = args.quick
    single_steps = 2_000 if q else 200_000
    batch_sets, batch_steps = (20, 500) if q else (500, 20_000)
    sweep_points, sweep_steps = (20, 1_000) if q else (500, 200_000)
    repeat = 1 if q else 5  # best of 5: the least disturbed run on a shared VM

    results: dict[str, object] = {
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
        },
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "quick": q,
    }

    p = PDOParams(n_modes=2, f1=0.19)
    t = best_of(lambda: iterate_map(p, single_steps), repeat)
    results["single_trajectory"] = {
        "n_modes": 2, "steps": single_steps, "seconds": t, "steps_per_s": single_steps / t,
    }

    params = [PDOParams(n_modes=2, f1=f) for f in np.linspace(0.001, 0.499, batch_sets)]
    t = best_of(lambda: iterate_map_batch(params, batch_steps), repeat)
    t2 = best_of(lambda: iterate_map_batch(params, batch_steps, workers=2), repeat)
    results["batch"] = {
        "n_modes": 2, "sets": batch_sets, "steps": batch_steps,
        "seconds": t, "mode_steps_per_s": 2 * batch_sets * batch_steps / t,
        "seconds_2_workers": t2, "mode_steps_per_s_2_workers": 2 * batch_sets * batch_steps / t2,
        "target_mode_steps_per_s": 5e7,
    }

    sweep = [PDOParams(n_modes=2, f1=f) for f in np.linspace(0.001, 0.499, sweep_points)]
    sweep_times = {}
    for w in (1, 2):
        t0 = time.perf_counter()
        iterate_map_batch(sweep, sweep_steps, window=sweep_steps // 4, workers=w)
        sweep_times[w] = time.perf_counter() - t0
    results["f1_sweep"] = {
        "points": sweep_points, "steps": sweep_steps, "seconds": sweep_times[1],
        "seconds_2_workers": sweep_times[2], "target_seconds": 10.0,
    }

    # closed-loop co-simulation through fmpy (its own process: pythonfmu exit-time abort)
    cosim_steps = 5_000 if q else 20_000  # enough steps that N − 0 steps is not noise
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("cosim_bench.py")),
                           str(cosim_steps), str(max(repeat, 2))], capture_output=True, text=True,
                          check=True)
    results["cosim"] = json.loads(proc.stdout.strip().splitlines()[-1])
    results["cosim"]["target_ratio"] = 1.5
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("native_bench.py")),
                           str(cosim_steps), str(2 if q else 3)], capture_output=True,
                          text=True, check=True)
    nat = results["native"] = json.loads(proc.stdout.strip().splitlines()[-1])
    nat["ratio_master_native_to_pythonfmu"] = nat["native_master_us"] / nat["pythonfmu_master_us"]
    nat["ratio_lean_native_to_pythonfmu"] = (nat["native_lean_fmpy_us"]
                                             / nat["pythonfmu_lean_fmpy_us"])
    results["targets"] = targets(results)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    md = args.out.with_suffix(".md")
    md.write_text(markdown(results))
    s, b, w = results["single_trajectory"], results["batch"], results["f1_sweep"]
    print(f"single trajectory (M=2): {s['steps_per_s']:.3g} steps/s")
    print(f"batch ({batch_sets} sets, M=2): {b['mode_steps_per_s']:.3g} mode-steps/s in one "
          f"process, {b['mode_steps_per_s_2_workers']:.3g} with 2 workers (target 5e7)")
    print(f"f1 sweep {sweep_points} x {sweep_steps} steps: {w['seconds']:.2f} s in one process, "
          f"{w['seconds_2_workers']:.2f} s with 2 workers (target 10 s)")
    c = results["cosim"]
    print(f"co-simulation (fmpy, M=2, {c['steps']} steps): {c['ours_us_per_step']:.1f} us/step; "
          f"trivial pythonfmu pair {c['trivial_us_per_step']:.1f} us/step; ratio "
          f"{c['ratio']:.2f} (target <= 1.5)")
    nb = results["native"]
    print(f"native vs pythonfmu, us/step: fmpy master {nb['native_master_us']:.1f} vs "
          f"{nb['pythonfmu_master_us']:.1f}; lean fmpy loop {nb['native_lean_fmpy_us']:.1f} vs "
          f"{nb['pythonfmu_lean_fmpy_us']:.1f} (target 10); libcosim "
          f"{nb['native_libcosim_us']:.1f} vs {nb['pythonfmu_libcosim_us']:.1f}; C host "
          f"{nb['native_c_host_us']:.3f} (target 0.1); FMI 3.0 master plain "
          f"{nb['native3_master_us']:.1f}, clocked {nb['native3_clocked_master_us']:.1f} "
          f"(clocked / plain {nb['ratio_clocked_to_plain_fmi3']:.2f}, target 2)")
    for t in results["targets"]:
        print(f"  target {t['what']}: {t['measured']:.3g} {t['unit']} "
              f"({t['relation']} {t['target']:g}): {'met' if t['met'] else 'NOT met'}")
    print(f"written to {args.out} and {md}")


if __name__ == "__main__":
    main()
