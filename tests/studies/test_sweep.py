"""Mode-dominance sweeps (pdo_fmu.studies.sweep) and the sweep command."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.studies.analysis import steady_amplitude
from pdo_fmu.studies.sweep import STATES, sweep

REST, SMALL = [0.0, 0.0], [1e-3, 0.0]


@pytest.fixture(scope="module")
def paper_sweep():
    calls = []
    res = sweep([0.024, 0.19, 0.3], PDOParams(), [REST, SMALL], 150_000, window=30_000,
                progress=calls.append)
    return res, calls


def test_amplitudes_equal_single_trajectories(paper_sweep):
    res, _ = paper_sweep
    for s, x0 in enumerate([REST, SMALL]):
        for j, f in enumerate(res.f1):
            traj = iterate_map(PDOParams(f1=float(f), x0=x0), 150_000)
            ref = steady_amplitude(traj.x, tail=30_000 / 150_001)
            assert np.array_equal(res.amplitude[s, j], ref)


def test_dominance_and_bistability_of_the_paper_cases(paper_sweep):
    res, _ = paper_sweep
    # f₁ = 0.024 (Fig. 5): mode 2 from rest, mode 1 from x₀ = (1e−3, 0): bistable
    assert res.dominant[:, 0].tolist() == [2, 1] and not res.agree[0]
    # f₁ = 0.19 (Fig. 4) and 0.3: mode 1 from either start
    assert res.dominant[:, 1:].tolist() == [[1, 1], [1, 1]] and res.agree[1:].all()
    assert (res.state == STATES.index("oscillating")).all()


def test_gains_are_the_energy_rule(paper_sweep):
    res, _ = paper_sweep
    # by hand at the tip (ψᵢ(1)² = 4), L = 0, σ = +1: 4·sin(2πfᵢ) with fᵢ = ω_d,ᵢTs/(2π)
    for j, f in enumerate(res.f1):
        p = PDOParams(f1=float(f))
        assert np.allclose(res.growth[j], 4 * np.sin(2 * np.pi * p.f), rtol=1e-12)


def test_decay_times_covered(paper_sweep):
    res, _ = paper_sweep
    # 1/(1 − α) with α = exp(−γTs/2): by hand for f₁ = 0.19, Ts = 0.339534: 1178.6 samples
    assert res.decay_times[1] == pytest.approx(150_000 / 1178.6, rel=1e-3)
    assert res.summary()["min_decay_times"] == pytest.approx(res.decay_times[0])


def test_progress_reaches_the_end(paper_sweep):
    _, calls = paper_sweep
    assert calls == sorted(calls) and calls[-1] == 150_000 and len(calls) > 10


def test_the_loop_state_follows_the_energy_rule_for_the_other_sign():
    # σ = −1: at f₁ = 0.024 and 0.19 both modes have negative linear gain (no oscillation);
    # at f₁ = 0.3, f₂ ≈ 1.88 gives mode 2 positive gain, and mode 2 is what oscillates
    res = sweep([0.024, 0.19, 0.3], PDOParams(sigma=-1), [SMALL], 60_000)
    assert (res.growth[:2] < 0).all() and res.growth[2, 1] > 0 > res.growth[2, 0]
    assert res.state[0, 0] != 0 and res.state[0, 1] != 0
    assert STATES[res.state[0, 2]] == "oscillating" and res.dominant[0, 2] == 2
    # the two quiet points have no dominant mode, and the summary counts states first
    assert res.dominant[0, :2].tolist() == [0, 0]
    summary = res.summary()
    assert summary["states_first_start"]["oscillating"] == 1
    assert sum(summary["states_first_start"].values()) == 3
    assert summary["dominant_counts_oscillating_first_start"] == {"mode_1": 0, "mode_2": 1}
    assert "dominant_counts_first_start" not in summary  # the old key counted quiet points


def test_outputs(paper_sweep, tmp_path):
    res, _ = paper_sweep
    data = np.load(res.to_npz(tmp_path / "s.npz"))
    assert data["amplitude"].shape == (2, 3, 2) and data["agree"].tolist() == [False, True, True]
    rows = (tmp_path / "s.csv")
    res.to_csv(rows)
    lines = rows.read_text().splitlines()
    assert len(lines) == 1 + 6 and lines[0].startswith("start,x0,f1,A1,A2,A2_over_A1")


def test_csv_has_no_dominant_mode_where_the_loop_is_quiet(tmp_path):
    res = sweep([0.024, 0.3], PDOParams(sigma=-1), [SMALL], 60_000)
    rows = list(csv.DictReader(res.to_csv(tmp_path / "q.csv").read_text().splitlines()))
    assert [r["loop_state"] for r in rows][1] == "oscillating"
    assert rows[0]["loop_state"] != "oscillating" and rows[0]["dominant_mode"] == "-"
    assert rows[1]["dominant_mode"] == "2"


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"f1 = -0.1 is invalid"):
        sweep([0.1, -0.1], PDOParams(), [REST])
    with pytest.raises(ValueError, match=r"starts = \[\] is invalid"):
        sweep([0.1], PDOParams(), [])
    with pytest.raises(ValueError, match=r"x0 = \[0, 0, 0\] has 3 elements"):
        sweep([0.1], PDOParams(), [[0, 0, 0]])


def test_sweep_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "sweep", "--points", "20",
                        "--steps", "20000", "--f1-min", "0.01", "--f1-max", "0.45",
                        "--out", str(tmp_path), "--json"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["points"] == 20 and len(summary["starts"]) == 2
    for name in ("sweep.csv", "sweep.npz", "sweep.png"):
        assert (tmp_path / name).stat().st_size > 1000
    bad = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "sweep", "--f1-min", "0.3",
                          "--f1-max", "0.1"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--f1-max = 0.1 is invalid" in bad.stderr
