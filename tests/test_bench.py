"""The benchmark script runs and writes its figures (no timing is asserted here)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_quick_writes_results(tmp_path):
    out = tmp_path / "results.json"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "run_bench.py"), "--quick",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["quick"] is True
    assert res["batch"]["mode_steps_per_s"] > 0 and res["f1_sweep"]["seconds"] > 0
    assert res["cosim"]["ours_us_per_step"] > 0 and res["cosim"]["trivial_us_per_step"] > 0
    assert res["native"]["native_c_host_us"] > 0 and res["native"]["native_libcosim_us"] > 0
