"""The comparison of pdo_fmu.fmi.verify, on synthetic co-simulation records (no FMU needed)
and on real ones (the FMUs run in a child process, tests/harness/isolated.py)."""

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.fmi.recording import CoSimResult
from pdo_fmu.fmi.verify import compare
from tests.harness.isolated import run_isolated


def fake_cosim(traj, k=1):
    """A record as the FMUs would give it: outputs before each pulse, k rows per sample."""
    n = len(traj.bits)
    rows = (n - 1) * k + 1
    pick = np.repeat(np.arange(n), k)[:rows]
    impulse = np.zeros(rows)
    impulse[::k] = traj.impulse
    zeros = np.zeros(rows)
    return CoSimResult(params=traj.params, substeps=k, t=np.arange(rows) * traj.params.Ts / k,
                       y=traj.y[pick], b=traj.bits[pick].copy(), impulse=impulse,
                       x=traj.x[pick].copy(), xdot=np.zeros_like(traj.x[pick]),
                       v=traj.v_pre()[pick].copy(), u_tip=zeros, energy=zeros,
                       energy_injected=zeros, energy_dissipated=zeros)


def test_identical_records_agree():
    traj = iterate_map(PDOParams(), 500)
    r = compare(fake_cosim(traj, 3), traj)
    assert r.ok and r.bit_mismatches == 0 and r.max_rel_dx == 0.0 and r.n_samples == 500


def test_a_flipped_bit_a_stray_pulse_and_a_drift_are_each_caught():
    traj = iterate_map(PDOParams(), 500)
    c = fake_cosim(traj)
    c.b[123] *= -1
    r = compare(c, traj)
    assert not r.ok and r.bit_mismatches == 1 and r.first_bit_mismatch == 123
    c = fake_cosim(traj, 2)
    c.impulse[7] = 1e-3  # a pulse between two sampling instants
    assert compare(c, traj).impulse_mismatches == 1
    c = fake_cosim(traj)
    c.v[-1] *= 1 + 1e-6
    r = compare(c, traj)
    assert not r.ok and 1e-7 < r.max_rel_dv < 1e-5
    assert "DISAGREE" in r.report()


@pytest.mark.parametrize("k, every", [(4, 2), (4, 4), (6, 3), (2, 1)])
def test_records_kept_every_r_th_row_agree(k, every):
    """Synthetic: keep every r-th row of a k-substep record, as cosimulate does."""
    traj = iterate_map(PDOParams(), 200)
    full = fake_cosim(traj, k)
    rows = slice(None, None, every)
    kept = CoSimResult(params=full.params, substeps=k, t=full.t[rows], y=full.y[rows],
                       b=full.b[rows], impulse=full.impulse[rows], x=full.x[rows],
                       xdot=full.xdot[rows], v=full.v[rows], u_tip=full.u_tip[rows],
                       energy=full.energy[rows], energy_injected=full.energy_injected[rows],
                       energy_dissipated=full.energy_dissipated[rows], record_every=every)
    r = compare(kept, traj)
    assert r.ok and r.impulse_mismatches == 0 and r.n_samples == 200, r.report()
    kept.impulse[1] = 1e-3  # a pulse between two sampling instants is still caught
    assert compare(kept, traj).impulse_mismatches == 1


def test_a_real_cosimulation_with_record_every_agrees_with_the_map(fmu_dirs):
    """k = 4 substeps, every 2nd point recorded, 200 samples, through the FMUs."""
    built = fmu_dirs(2)
    p = PDOParams()
    cosim = run_isolated("pdo_fmu.fmi.master:cosimulate", p, 200, str(built.beam),
                         str(built.controller), kwargs={"substeps": 4, "record_every": 2})
    assert len(cosim.t) == 401 and cosim.record_every == 2
    r = compare(cosim, iterate_map(p, 200))
    assert r.impulse_mismatches == 0 and r.bit_mismatches == 0, r.report()
    assert r.ok and "AGREE" in r.report()
