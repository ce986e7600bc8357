"""The benchmark script runs and writes its figures (no timing is asserted here)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_quick_writes_results(tmp_path):
    out = tmp_path / "results.json"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "run_bench.py"), "--quick",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["quick"] is True
    assert res["batch"]["mode_steps_per_s"] > 0 and res["f1_sweep"]["seconds"] > 0
    c, n = res["cosim"], res["native"]
    assert c["ours_us_per_step"] > 0 and c["trivial_us_per_step"] > 0
    assert c["ratio"] == c["ours_us_per_step"] / c["trivial_us_per_step"]  # same run
    assert n["native_c_host_us"] > 0 and n["native_libcosim_us"] > 0
    assert n["ratio_master_native_to_pythonfmu"] == (n["native_master_us"]
                                                     / n["pythonfmu_master_us"])
    targets = {t["what"]: t for t in res["targets"]}
    assert len(targets) == 18
    # the compiled master's rows, each beside the fmpy master / C host of the same run
    cm = res["compiled"]
    assert cm["native_compiled_us"] > 0 and cm["pythonfmu_compiled_us"] > 0
    assert cm["study"]["samples_per_s"] > 0
    host = targets["native pair, compiled master (the C host's calls) / C host"]
    assert host["measured"] == cm["native_compiled_lean_us"] / n["native_c_host_us"]
    assert host["target"] == 2.0
    fmpy3 = targets["native FMI 3.0 plain pair, our fmpy master / compiled master"]
    assert fmpy3["measured"] == n["native3_master_us"] / cm["native3_compiled_us"]
    assert fmpy3["target"] == 30.0
    # the noisy batch beside the noise-free one of the same run, and the pair's least cost
    f = res["batch"]["noise_floor"]
    assert f["free_mode_step_ns"] > 0 and f["words_ns"] > 0 and f["div_sqrt_ns"] > 0
    assert f["least_pair_ns"] == f["words_ns"] + f["div_sqrt_ns"]
    assert 0 < f["ceiling_least_pair"] < 1
    # the map's figures, each beside the plain scalar C loop measured in the same run
    ref, s, b = res["map"]["reference"], res["single_trajectory"], res["batch"]
    assert res["map"]["kernel"] in ("compiled", "numpy")
    assert ref["single_steps_per_s"] > 0 and ref["batch_mode_steps_per_s"] > 0
    assert s["ratio_to_reference"] == s["steps_per_s"] / ref["single_steps_per_s"]
    assert b["ratio_to_reference"] == b["mode_steps_per_s"] / ref["batch_mode_steps_per_s"]
    ratio_t = targets["batch map / plain scalar C loop"]
    assert ratio_t["measured"] == b["ratio_to_reference"] and ratio_t["target"] == 1.0
    assert targets["single trajectory / plain scalar C loop"]["target"] == 0.15
    st = res["study"]
    assert st["samples"] > 0 and st["seconds_1_worker"] > 0 and st["seconds_2_workers"] > 0
    assert st["efficiency"] == st["seconds_1_worker"] / (2 * st["seconds_2_workers"])
    assert st["same_samples_csv_1_and_2_workers"] is True  # determinism across workers
    clocked = targets["native FMI 3.0 pair, clocked / plain, our fmpy master"]
    assert clocked["measured"] == n["native3_clocked_master_us"] / n["native3_master_us"]
    assert clocked["target"] == 2.0
    ratio = targets["pythonfmu pair / do-nothing pythonfmu pair, our fmpy master"]
    assert ratio["measured"] == c["ratio"] and ratio["target"] == 1.5
    assert ratio["met"] == (c["ratio"] <= 1.5)
    # the noisy native pair beside the noise-free one of the same run (information, no target)
    assert n["ratio_noise_to_noise_free"] == (n["native_noise_master_us"]
                                              / n["native_noise_free_master_us"])
    native = targets["native pair, our fmpy master"]
    assert native["measured"] == n["native_master_us"] and native["target"] == 10.0
    md = (tmp_path / "results.md").read_text()  # the human-readable copy
    assert md.startswith("# Benchmark results") and "Quick run" in md
    # information rows, no target: a quick run times this machine's platform only
    pl = res["platforms"]
    assert list(pl["us_per_step"]) == ["x86_64-linux"] and pl["unavailable"] == {}
    us = pl["us_per_step"]["x86_64-linux"]
    assert list(us) == ["fmi2", "fmi3", "fmi3-clocked"] and min(us.values()) > 0
    assert (f"| x86_64-linux (run natively) | {us['fmi2']:.2f} | {us['fmi3']:.2f} | "
            f"{us['fmi3-clocked']:.2f} |") in md
    assert f"| ratio ours / do-nothing | {c['ratio']:.2f}" in md
    assert f"{n['native_noise_master_us']:.1f} | {n['ratio_noise_to_noise_free']:.2f} |" in md
    for t in res["targets"]:
        assert f"| {t['what']} | {t['measured']:.3g} {t['unit']} |" in md
