"""Throughput of the closed-form map, eq. (13) (part of ``make bench``; bench/run_bench.py).

Every figure also as a ratio to the machine's reference measured in the same run: a plain
scalar C loop of the same map (bench/ref_map.c, compiled here with ``cc -O2
-fno-tree-vectorize -ffp-contract=off``, the runs one after the other, the modes innermost).

* single trajectory: :func:`~pdo_fmu.iterate_map`, M = 2 (every state recorded), steps/s,
  against the reference's steps/s of one run;
* batch: :func:`~pdo_fmu.iterate_map_batch`, M = 2, one process, mode-steps/s, against the
  reference's mode-steps/s on the same sets; and with noise (docs/model.md §11) on the same
  sets — thermal noise on every mode, and every source (thermal, comparator, pulse) —
  against the noise-free batch measured interleaved with them (target ≥ 0.5×);
* the paper's f₁ sweep: :func:`pdo_fmu.studies.sweep.sweep`, 500 f₁ × 200 000 steps from
  the CLI's two default starts (1000 runs, amplitudes, dominant mode and loop state);
* a design study: 10 000 map samples × 200 000 steps (examples/tolerance.toml's loop and
  tolerances) through :func:`pdo_fmu.studies.study.run_study` on a LocalCluster of 1 and of
  2 worker processes (wall time including the cluster's start; efficiency t₁ / (2 t₂)).

Each loop is run by the kernel :data:`pdo_fmu.physics.pdo_map.KERNEL` (the compiled one
when built); the numpy loop's figures are given beside it. Measured, never asserted.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch
from pdo_fmu.physics import pdo_map
from pdo_fmu.studies.sweep import default_starts, sweep

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def compile_reference(work: Path) -> Path:
    """bench/ref_map.c compiled on this machine (scalar, no contraction)."""
    cc = shutil.which("cc") or shutil.which("gcc") or "cc"
    exe = work / "ref_map"
    subprocess.run([cc, "-O2", "-fno-tree-vectorize", "-ffp-contract=off", "-o", str(exe),
                    str(HERE / "ref_map.c")], check=True, capture_output=True, text=True)
    return exe


def reference(exe: Path, work: Path, params: list[PDOParams], n_steps: int, window: int,
              repeat: int) -> dict[str, float]:
    """The plain C loop on the constants of ``params`` (the same map, the same sets)."""
    c = pdo_map._stack(params)
    blob = np.concatenate([c["rot"].real.ravel(), c["rot"].imag.ravel(), c["zeta"].ravel(),
                           c["psi_s"].ravel(), c["z0"].real.ravel(), c["z0"].imag.ravel(),
                           c["b_pre"]])
    path = work / "constants.bin"
    blob.astype("<f8").tofile(path)
    out = subprocess.run([str(exe), str(path), str(params[0].n_modes), str(len(params)),
                          str(n_steps), str(params[0].L), str(window), str(repeat)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def noise_floor(free_mode_steps_per_s: float) -> dict[str, float]:
    """What a normal pair costs at least here (bench/noise_floor.c), and the ceiling it puts
    on the noisy / noise-free batch ratio with thermal noise (one pair per mode-step).

    The least work of an exact pair: its two words and one division and one square root
    (the polar method has two divisions and an ln besides, Box–Muller an ln and a sin/cos);
    a ziggurat's fast path instead: a word, a table lookup (a gather), a multiply and a
    compare per normal. ``ceiling`` = t_free / (t_free + t_pair) per mode-step.
    """
    cc = shutil.which("cc") or shutil.which("gcc") or "cc"
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "noise_floor"
        subprocess.run([cc, "-O3", "-march=native", "-ffp-contract=off", "-fno-math-errno",
                        "-o", str(exe), str(HERE / "noise_floor.c"), "-lm"], check=True,
                       capture_output=True, text=True)
        ns = json.loads(subprocess.run([str(exe)], check=True, capture_output=True,
                                       text=True).stdout)
    free_ns = 1e9 / free_mode_steps_per_s
    least = ns["words_ns"] + ns["div_sqrt_ns"]
    return {**ns, "free_mode_step_ns": free_ns, "least_pair_ns": least,
            "ceiling_least_pair": free_ns / (free_ns + least),
            "ceiling_polar_try0": free_ns / (free_ns + ns["pair_ns"]),
            "ceiling_table": free_ns / (free_ns + 2 * ns["table_ns"])}


def _study_spec(samples: int, steps: int, window: int, chunk: int) -> dict:
    spec = tomllib.loads((ROOT / "examples" / "tolerance.toml").read_text())
    spec["run"].update(samples=samples, steps=steps, window=window, chunk=chunk)
    return spec


def study_scaling(samples: int, steps: int, window: int, chunk: int) -> dict[str, object]:
    """The design study of ``samples`` map samples on 1 and on 2 worker processes."""
    from pdo_fmu.studies.study import run_study

    spec = _study_spec(samples, steps, window, chunk)
    seconds, yields, rows = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            out = Path(tmp) / f"w{workers}"
            t0 = time.perf_counter()
            summary = run_study(spec, out, workers=workers, progress=False)
            seconds[workers] = time.perf_counter() - t0
            yields[workers] = summary.get("yield")
            rows[workers] = (out / "samples.csv").read_bytes()
    same = rows[1] == rows[2]
    n_modes = int(spec["base"]["n_modes"])
    return {
        "samples": samples, "steps": steps, "window": window, "chunk": chunk,
        "n_modes": n_modes, "spec": "examples/tolerance.toml (run.samples/steps/window/chunk "
                                    "replaced)",
        "seconds_1_worker": seconds[1], "seconds_2_workers": seconds[2],
        "samples_per_s_2_workers": samples / seconds[2],
        "mode_steps_per_s_2_workers": samples * steps * n_modes / seconds[2],
        "speedup": seconds[1] / seconds[2], "efficiency": seconds[1] / (2 * seconds[2]),
        "same_samples_csv_1_and_2_workers": same, "yield": yields[2],
    }


def run(quick: bool, repeat: int) -> dict[str, object]:
    """All figures of the map (a dict for bench/results.json)."""
    single_steps, numpy_single_steps = (2_000, 2_000) if quick else (200_000, 20_000)
    batch_sets, batch_steps = (20, 500) if quick else (500, 20_000)
    sweep_points, sweep_steps = (20, 1_000) if quick else (500, 200_000)
    study = (40, 2_000, 500, 10) if quick else (10_000, 200_000, 50_000, 250)
    info = pdo_map.KERNEL_INFO.replace(str(ROOT) + "/", "")  # no machine path in the results
    r: dict[str, object] = {"kernel": pdo_map.KERNEL, "kernel_info": info}

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        exe = compile_reference(work)
        p = PDOParams(n_modes=2, f1=0.19)
        ref_single = reference(exe, work, [p], 100 * single_steps, 1, repeat)
        sets = [PDOParams(n_modes=2, f1=f) for f in np.linspace(0.001, 0.499, batch_sets)]
        ref_batch = reference(exe, work, sets, batch_steps, max(1, (batch_steps + 1) // 4),
                              repeat)
    r["reference"] = {
        "what": "plain scalar C loop of the same map (bench/ref_map.c, cc -O2 "
                "-fno-tree-vectorize -ffp-contract=off), M = 2",
        "single_steps_per_s": ref_single["steps_per_s"], "single_steps": 100 * single_steps,
        "batch_mode_steps_per_s": ref_batch["mode_steps_per_s"], "batch_sets": batch_sets,
        "batch_steps": batch_steps,
    }

    t = best_of(lambda: iterate_map(p, single_steps), repeat)
    tn = best_of(lambda: iterate_map(p, numpy_single_steps, kernel="numpy"), min(repeat, 3))
    r["single_trajectory"] = {
        "n_modes": 2, "steps": single_steps, "seconds": t, "steps_per_s": single_steps / t,
        "ratio_to_reference": single_steps / t / ref_single["steps_per_s"],
        "numpy_steps_per_s": numpy_single_steps / tn, "target_steps_per_s": 3e7,
        "target_ratio": 0.15,
    }

    t = best_of(lambda: iterate_map_batch(sets, batch_steps), repeat)
    tn = best_of(lambda: iterate_map_batch(sets, batch_steps, kernel="numpy"), min(repeat, 3))
    t2 = best_of(lambda: iterate_map_batch(sets, batch_steps, workers=2), repeat)
    # today's numpy δ = 0 path against the frozen pre-finite-pulse loop (bench/legacy_map.py),
    # interleaved in this run: the extensions of model §10 must not slow the δ = 0 path
    import legacy_map

    win = max(1, (batch_steps + 1) // 4)
    old, new = float("inf"), float("inf")
    for _ in range(min(repeat, 3)):
        old = min(old, best_of(lambda: legacy_map._run(
            legacy_map._stack(sets), 0, batch_steps, batch_steps + 1, batch_steps + 1 - win,
            batch_steps + 1), 1))
        new = min(new, best_of(lambda: iterate_map_batch(sets, batch_steps, kernel="numpy"), 1))
    mode_steps = 2 * batch_sets * batch_steps
    r["batch"] = {
        "n_modes": 2, "sets": batch_sets, "steps": batch_steps,
        "seconds": t, "mode_steps_per_s": mode_steps / t,
        "ratio_to_reference": mode_steps / t / ref_batch["mode_steps_per_s"],
        "numpy_mode_steps_per_s": mode_steps / tn,
        "numpy_legacy_mode_steps_per_s": mode_steps / old,
        "ratio_numpy_today_to_legacy": old / new,
        "seconds_2_workers": t2, "mode_steps_per_s_2_workers": mode_steps / t2,
        "target_mode_steps_per_s": 5e8, "target_ratio": 1.0,
    }

    # noise on (docs/model.md §11): the same sets, timed interleaved with the noise-free batch
    thermal = [p.replace(kT=1e-8, seed=k) for k, p in enumerate(sets)]
    every = [p.replace(kT=1e-8, comparator_noise=1e-5, pulse_noise=0.01, seed=k)
             for k, p in enumerate(sets)]
    iterate_map_batch(thermal[:2], 10)  # the noise loop's one-time self-check, not timed
    free = th = al = float("inf")
    for _ in range(repeat):
        free = min(free, best_of(lambda: iterate_map_batch(sets, batch_steps), 1))
        th = min(th, best_of(lambda: iterate_map_batch(thermal, batch_steps), 1))
        al = min(al, best_of(lambda: iterate_map_batch(every, batch_steps), 1))
    r["batch"].update({
        "noise_what": "the same sets with thermal noise on every mode (kT = 1e-8), and with "
                      "every source (kT, comparator_noise = 1e-5, pulse_noise = 0.01)",
        "noise_thermal_mode_steps_per_s": mode_steps / th,
        "noise_thermal_ratio_to_noise_free": free / th,
        "noise_all_mode_steps_per_s": mode_steps / al,
        "noise_all_ratio_to_noise_free": free / al,
        "noise_target_ratio": 0.5,
        "noise_floor": noise_floor(mode_steps / free),
    })

    f1 = np.linspace(0.001, 0.499, sweep_points)
    base = PDOParams(n_modes=2)
    starts = default_starts(2)
    t = best_of(lambda: sweep(f1, base, starts, sweep_steps), min(repeat, 3))
    r["f1_sweep"] = {
        "points": sweep_points, "starts": len(starts), "steps": sweep_steps, "seconds": t,
        "what": "pdo_fmu.studies.sweep.sweep, M = 2, the CLI's two default starts",
        "target_seconds": 1.0,
    }
    r["study"] = study_scaling(*study)
    return r


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    print(json.dumps(run(quick, 1 if quick else 5), indent=2))
