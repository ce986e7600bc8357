"""Benchmarks (``make bench``): figures into bench/results.json and bench/results.md.

The closed-form map (bench/map_bench.py: single trajectory, batch, the paper's f₁
sweep, a 10 000-sample design study on 1 and 2 workers) and the closed-loop
co-simulation through fmpy (pythonfmu and native FMUs, the master and a lean
loop, libcosim, the C host), the compiled master (bench/compiled_bench.py: the same FMUs,
and a study with the FMU engine) and, as information, the native pair on each platform this
machine runs (bench/platform_bench.py: natively, under wine, under qemu). Every ratio is
to a reference measured in the same run: the map's to a plain scalar C loop of the same
map (bench/ref_map.c), our pythonfmu pair to a do-nothing pythonfmu pair with the same
variables (bench/trivial/), the native pair to the pythonfmu pair.

Measured, never asserted: the test suite only checks that this script runs
(``--quick``); ``targets`` in the results says which targets this run met.
Targets on the 2-core machine: single trajectory (M = 2) ≥ 3e7 steps/s and ≥ 0.15
× the C loop; batch ≥ 5e8 mode-steps/s in one process and ≥ 1 × the C loop; the
500-point × 200,000-step f₁ sweep ≤ 1 s; the 10 000 × 200 000-step study in
minutes (≤ 600 s on 2 workers); pythonfmu pair ≤ 1.5 × the do-nothing pair,
native pair ≤ 10 µs/step in fmpy (our master and the lean loop), ≤ 0.1 µs/step
in the C host; the compiled master ≤ 2 × the C host (its calls), ≥ 30 × faster than the
fmpy master (native FMI 2.0 and FMI 3.0 plain), ≥ 20 samples/s per worker in a study of
200 000-step native FMU samples.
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

import map_bench  # bench/map_bench.py: this script's folder is first on sys.path
import numpy as np
import platform_bench  # bench/platform_bench.py


def targets(r: dict) -> list[dict[str, object]]:
    """The targets with this run's figures; ``met`` says whether each holds."""
    c, n, b, w = r["cosim"], r["native"], r["batch"], r["f1_sweep"]
    s, st, cm = r["single_trajectory"], r["study"], r["compiled"]
    rows = [
        (f"single trajectory, M = 2, {s['steps']} steps", s["steps_per_s"], ">=", 3e7,
         "steps/s"),
        ("single trajectory / plain scalar C loop", s["ratio_to_reference"], ">=", 0.15, "x"),
        (f"batch map, {b['sets']} sets x {b['steps']} steps, M = 2, one process",
         b["mode_steps_per_s"], ">=", 5e8, "mode-steps/s"),
        ("batch map / plain scalar C loop", b["ratio_to_reference"], ">=", 1.0, "x"),
        ("numpy batch map, delta = 0: today / the frozen pre-finite-pulse loop (same run)",
         b["ratio_numpy_today_to_legacy"], ">=", 0.9, "x"),
        (f"f1 sweep, {w['points']} points x {w['starts']} starts x {w['steps']} steps, "
         "one process", w["seconds"], "<=", 1.0, "s"),
        (f"study, {st['samples']} map samples x {st['steps']} steps, 2 workers",
         st["seconds_2_workers"], "<=", 600.0, "s"),
        ("pythonfmu pair / do-nothing pythonfmu pair, our fmpy master",
         c["ratio"], "<=", 1.5, "x"),
        ("native pair, our fmpy master", n["native_master_us"], "<=", 10.0, "us/step"),
        ("native pair, lean fmpy loop", n["native_lean_fmpy_us"], "<=", 10.0, "us/step"),
        ("native pair, C host", n["native_c_host_us"], "<=", 0.1, "us/step"),
        ("native FMI 3.0 pair, clocked / plain, our fmpy master",
         n["ratio_clocked_to_plain_fmi3"], "<=", 2.0, "x"),
        ("native pair, compiled master (the C host's calls) / C host",
         cm["native_compiled_lean_us"] / n["native_c_host_us"], "<=", 2.0, "x"),
        ("native pair, our fmpy master / compiled master (both record every output)",
         n["native_master_us"] / cm["native_compiled_us"], ">=", 30.0, "x"),
        ("native FMI 3.0 plain pair, our fmpy master / compiled master",
         n["native3_master_us"] / cm["native3_compiled_us"], ">=", 30.0, "x"),
        (f"study, FMU engine (compiled master), native, {cm['study']['steps']}-step samples, "
         "one worker", cm["study"]["samples_per_s"], ">=", 20.0, "samples/s"),
        ("batch map with thermal noise on every mode / noise-free (same run)",
         b["noise_thermal_ratio_to_noise_free"], ">=", 0.5, "x"),
        ("batch map with every noise source / noise-free (same run)",
         b["noise_all_ratio_to_noise_free"], ">=", 0.5, "x"),
    ]
    return [{"what": what, "measured": value, "relation": rel, "target": target,
             "unit": unit, "met": bool(value >= target if rel == ">=" else value <= target)}
            for what, value, rel, target, unit in rows]


def noise_lines(b: dict) -> list[str]:
    """The batch with noise, and what a normal pair costs at least (bench/noise_floor.c)."""
    f = b["noise_floor"]
    return [
        f"With noise ({b['noise_what']}): thermal {b['noise_thermal_mode_steps_per_s']:.3g} "
        f"mode-steps/s ({b['noise_thermal_ratio_to_noise_free']:.2f} x noise-free), every "
        f"source {b['noise_all_mode_steps_per_s']:.3g} "
        f"({b['noise_all_ratio_to_noise_free']:.2f} x). The exact thermal increment needs a "
        "fresh pair of normals per mode-step; what a pair costs at least on this machine "
        "(bench/noise_floor.c, vectorised loops, ns per lane), and the ceiling that puts on "
        f"the ratio beside the noise-free mode-step of this run ({f['free_mode_step_ns']:.2f} "
        "ns):",
        "",
        "| work of one pair | ns | ceiling of noisy / noise-free |",
        "| --- | --- | --- |",
        f"| its two words (SplitMix64) | {f['words_ns']:.2f} | |",
        f"| one division and one square root | {f['div_sqrt_ns']:.2f} | |",
        f"| the least of an exact pair: both of the above | {f['least_pair_ns']:.2f} | "
        f"{f['ceiling_least_pair']:.2f} |",
        f"| the arithmetic-only ln (noise.h) | {f['log_ns']:.2f} | |",
        f"| the polar method's accepted try and radius (noise.h) | {f['pair_ns']:.2f} | "
        f"{f['ceiling_polar_try0']:.2f} |",
        f"| a ziggurat's fast path, two normals (a table lookup each) | "
        f"{2 * f['table_ns']:.2f} | {f['ceiling_table']:.2f} |",
    ]


def markdown(r: dict) -> str:
    """bench/results.md: the figures of one run as tables."""
    m, c, n = r["machine"], r["cosim"], r["native"]
    s, b, w = r["single_trajectory"], r["batch"], r["f1_sweep"]
    ref, st = r["map"]["reference"], r["study"]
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
        f"Kernel: {r['map']['kernel']} ({r['map']['kernel_info']}). The reference: "
        f"{ref['what']}, measured in this run: one run {ref['single_steps_per_s']:.3g} "
        f"steps/s, {ref['batch_sets']} runs x {ref['batch_steps']} steps "
        f"{ref['batch_mode_steps_per_s']:.3g} mode-steps/s.",
        "",
        "| benchmark | result | / C loop | numpy loop |",
        "| --- | --- | --- | --- |",
        f"| single trajectory, M = 2, {s['steps']} steps | {s['steps_per_s']:.3g} steps/s | "
        f"{s['ratio_to_reference']:.2f} | {s['numpy_steps_per_s']:.3g} steps/s |",
        f"| batch, {b['sets']} sets x {b['steps']} steps, M = 2, one process | "
        f"{b['mode_steps_per_s']:.3g} mode-steps/s | {b['ratio_to_reference']:.2f} | "
        f"{b['numpy_mode_steps_per_s']:.3g} mode-steps/s |",
        f"| the same batch, 2 worker processes | {b['mode_steps_per_s_2_workers']:.3g} "
        "mode-steps/s | | |",
        f"| the same batch, the frozen pre-finite-pulse numpy loop (bench/legacy_map.py) | | | "
        f"{b['numpy_legacy_mode_steps_per_s']:.3g} mode-steps/s (today / before: "
        f"{b['ratio_numpy_today_to_legacy']:.2f}) |",
        f"| f1 sweep (pdo_fmu.studies.sweep), {w['points']} points x {w['starts']} starts x "
        f"{w['steps']} steps | {w['seconds']:.2f} s | | |",
        "",
        *noise_lines(b),
        "",
        f"Design study ({st['spec']}): {st['samples']} map samples x {st['steps']} steps, "
        f"M = {st['n_modes']}, chunks of {st['chunk']}, through run_study on a LocalCluster "
        "(wall time including the cluster's start):",
        "",
        "| workers | seconds | samples/s | speedup | efficiency |",
        "| --- | --- | --- | --- | --- |",
        f"| 1 | {st['seconds_1_worker']:.1f} | {st['samples'] / st['seconds_1_worker']:.0f} | "
        "1.00 | 1.00 |",
        f"| 2 | {st['seconds_2_workers']:.1f} | {st['samples_per_s_2_workers']:.0f} | "
        f"{st['speedup']:.2f} | {st['efficiency']:.2f} |",
        "",
        f"Same samples.csv from 1 and 2 workers: "
        f"{'yes' if st['same_samples_csv_1_and_2_workers'] else '**no**'}.",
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
        "",
        "| native FMI 2.0 pair in our fmpy master, same run | us/step | / noise-free |",
        "|---|---|---|",
        f"| noise-free | {n['native_noise_free_master_us']:.1f} | 1.00 |",
        f"| with noise (thermal, comparator, pulse; docs/model.md §11) | "
        f"{n['native_noise_master_us']:.1f} | {n['ratio_noise_to_noise_free']:.2f} |",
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
        *compiled_lines(r["compiled"], n),
        "",
        *platform_lines(r["platforms"]),
    ]
    return "\n".join(lines)


def compiled_lines(cm: dict, n: dict) -> list[str]:
    """The table of bench/compiled_bench.py, beside the fmpy master and the C host."""
    st = cm["study"]
    return [
        f"## The compiled master, M = 2, {cm['steps']} steps (pythonfmu: "
        f"{cm['pythonfmu_steps']}) (us/step)",
        "",
        "The same calls in the same order as the fmpy master, from C (docs/design.md §5); "
        "a run of N steps less a run of 0 steps, the best of "
        f"{cm['repeat']}. \"the C host's calls\": record_every = N, the loop makes the C "
        "host's calls and records nothing in between.",
        "",
        "| FMUs | compiled master | our fmpy master | fmpy / compiled | C host |",
        "| --- | --- | --- | --- | --- |",
        f"| native FMI 2.0, recording every output | {cm['native_compiled_us']:.3f} | "
        f"{n['native_master_us']:.1f} | {n['native_master_us'] / cm['native_compiled_us']:.0f} "
        f"| {n['native_c_host_us']:.3f} |",
        f"| native FMI 2.0, the C host's calls | {cm['native_compiled_lean_us']:.3f} | | | "
        f"{n['native_c_host_us']:.3f} (compiled / C host "
        f"{cm['native_compiled_lean_us'] / n['native_c_host_us']:.2f}) |",
        f"| native FMI 3.0 plain | {cm['native3_compiled_us']:.3f} | "
        f"{n['native3_master_us']:.1f} | "
        f"{n['native3_master_us'] / cm['native3_compiled_us']:.0f} | — |",
        f"| native FMI 3.0 clocked | {cm['native3_clocked_compiled_us']:.3f} | "
        f"{n['native3_clocked_master_us']:.1f} | "
        f"{n['native3_clocked_master_us'] / cm['native3_clocked_compiled_us']:.0f} | — |",
        f"| pythonfmu FMI 2.0 (its Python dominates) | {cm['pythonfmu_compiled_us']:.1f} | "
        f"{n['pythonfmu_master_us']:.1f} | "
        f"{n['pythonfmu_master_us'] / cm['pythonfmu_compiled_us']:.1f} | — |",
        "",
        f"Study with the FMU engine ({st['spec']}): {st['samples']} native samples x "
        f"{st['steps']} steps, M = {st['n_modes']}, one worker (run_chunk serially): "
        f"{st['seconds']:.2f} s, {st['samples_per_s']:.1f} samples/s "
        f"({st['samples'] / st['cpu_seconds']:.1f} per CPU second).",
    ]


def platform_lines(pl: dict) -> list[str]:
    """The table of bench/platform_bench.py (information: no target)."""
    lines = [f"## The native pair on each platform, M = 2, {pl['steps']} steps (us/step)", "",
             "The C host of the tests (tests/c_host/platform_host.c) built for each platform, "
             "its own timing of the loop (best of "
             f"{pl['repeat']}); information, not a target (docs/platforms.md).", "",
             "| platform (how) | FMI 2.0 | FMI 3.0 | FMI 3.0 clocked |",
             "| --- | --- | --- | --- |"]
    for name, us in pl["us_per_step"].items():
        lines.append(f"| {name} ({pl['how'][name]}) | {us['fmi2']:.2f} | "
                     f"{us['fmi3']:.2f} | {us['fmi3-clocked']:.2f} |")
    lines += [f"| {name} | not run: {why} | | |" for name, why in pl["unavailable"].items()]
    return [*lines, ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results.json"))
    ap.add_argument("--quick", action="store_true", help="tiny sizes: check the script runs")
    args = ap.parse_args()
    q = args.quick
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

    mp = map_bench.run(q, repeat)
    for key in ("single_trajectory", "batch", "f1_sweep", "study"):
        results[key] = mp.pop(key)
    results["map"] = mp  # the kernel and the C reference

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
    # the compiled master (its own process: it loads FMUs), beside the figures above
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("compiled_bench.py")),
                           *(str(v) for v in ((200_000, 500, 2, 4, 2_000) if q else
                                              (1_000_000, 5_000, 3, 40, 200_000)))],
                          capture_output=True, text=True, check=True)
    results["compiled"] = json.loads(proc.stdout.strip().splitlines()[-1])
    # quick: this machine's platform only (no cross build: the script runs, in seconds)
    results["platforms"] = platform_bench.run(
        2_000 if q else 200_000, 1 if q else 3,
        platform_bench.RUN[:1] if q else platform_bench.RUN)
    results["targets"] = targets(results)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    md = args.out.with_suffix(".md")
    md.write_text(markdown(results))
    s, b, w = results["single_trajectory"], results["batch"], results["f1_sweep"]
    st, ref = results["study"], results["map"]["reference"]
    print(f"map kernel: {results['map']['kernel']}; plain C loop: "
          f"{ref['single_steps_per_s']:.3g} steps/s (one run), "
          f"{ref['batch_mode_steps_per_s']:.3g} mode-steps/s (batch)")
    print(f"single trajectory (M=2): {s['steps_per_s']:.3g} steps/s "
          f"({s['ratio_to_reference']:.2f} x the C loop)")
    print(f"batch ({b['sets']} sets, M=2): {b['mode_steps_per_s']:.3g} mode-steps/s in one "
          f"process ({b['ratio_to_reference']:.2f} x the C loop), "
          f"{b['mode_steps_per_s_2_workers']:.3g} with 2 workers")
    print(f"f1 sweep {w['points']} x {w['starts']} starts x {w['steps']} steps: "
          f"{w['seconds']:.2f} s")
    print(f"study {st['samples']} x {st['steps']} steps: {st['seconds_1_worker']:.1f} s on 1 "
          f"worker, {st['seconds_2_workers']:.1f} s on 2 (efficiency {st['efficiency']:.2f})")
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
    cm = results["compiled"]
    print(f"compiled master, us/step: native {cm['native_compiled_us']:.3f} (the C host's calls "
          f"{cm['native_compiled_lean_us']:.3f}, C host {nb['native_c_host_us']:.3f}), FMI 3.0 "
          f"plain {cm['native3_compiled_us']:.3f}, clocked {cm['native3_clocked_compiled_us']:.3f}"
          f", pythonfmu {cm['pythonfmu_compiled_us']:.1f}; study with the FMU engine "
          f"{cm['study']['samples_per_s']:.1f} samples/s on one worker")
    print(f"native FMI 2.0 pair with noise on: {nb['native_noise_master_us']:.1f} us/step, "
          f"{nb['ratio_noise_to_noise_free']:.2f} x the noise-free "
          f"{nb['native_noise_free_master_us']:.1f} (same run)")
    for name, us in results["platforms"]["us_per_step"].items():
        print(f"native pair on {name} ({results['platforms']['how'][name]}), us/step: "
              + ", ".join(f"{variant} {value:.2f}" for variant, value in us.items()))
    for t in results["targets"]:
        print(f"  target {t['what']}: {t['measured']:.3g} {t['unit']} "
              f"({t['relation']} {t['target']:g}): {'met' if t['met'] else 'NOT met'}")
    print(f"written to {args.out} and {md}")


if __name__ == "__main__":
    main()
