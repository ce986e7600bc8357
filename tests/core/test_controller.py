"""The controller core (pdo_fmu.core.controller), and beam + controller stepped like the master."""

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.core.beam import BeamModel
from pdo_fmu.core.controller import PulseControllerModel, quantise


def loop(p, n, k=1, h_of=None):
    """docs/design.md §3 order, in pure Python: the FMUs' physics without the FMI layer."""
    beam = BeamModel(p.n_modes, p.gamma, p.xi_s, p.xi_a, p.x0, p.xdot0)
    ctrl = PulseControllerModel(p.Ts, p.L, p.sigma, p.F0, p.b_pre)
    bits, xs = [], []
    for j in range(n * k + 1):
        ctrl.y = beam.y
        if j % k == 0:
            bits.append(ctrl.b)
            xs.append(list(beam.x))
        h = p.Ts / k if h_of is None else h_of(j)
        imp = ctrl.impulse
        if j < n * k:
            assert ctrl.check_step(h) is None
            beam.step(imp, h)
            ctrl.step(h)
    return np.array(bits), np.array(xs)


@pytest.mark.parametrize("k", [1, 3])
def test_pure_python_loop_matches_the_map(k):
    p = PDOParams(n_modes=3, f1=0.27, L=2, sigma=-1, xi_s=0.9, b_pre=1)
    bits, xs = loop(p, 3000, k)
    traj = iterate_map(p, 3000)
    assert np.array_equal(bits, traj.bits)
    assert np.max(np.abs(xs - traj.x)) <= 1e-11 * np.max(np.abs(traj.x))


def test_nanosecond_rounded_steps_count_sampling_instants():
    # libcosim steps in whole nanoseconds of an assumed 1 s time unit: h differs from Ts
    p = PDOParams(f1=0.19)
    h_ns = round(p.Ts * 1e9) * 1e-9
    assert h_ns != p.Ts
    bits, _ = loop(p, 2000, 1, h_of=lambda j: h_ns)  # controller's Ts stays p.Ts
    # the reference: the map sampled at exactly the step the engine takes
    assert np.array_equal(bits, iterate_map(p.replace(Ts=h_ns), 2000).bits)


def test_impulse_sequence_and_delay_line():
    c = PulseControllerModel(1.0, 2, 1, 0.5, -1)
    seq = []
    for y in [1.0, -1.0, 0.0, 2.0, -3.0, 1.0]:
        c.y = y
        seq.append(c.impulse)
        c.step(1.0)
    # J_0 = 0, J_1, J_2 from b_pre = −1, then J_n = −σF₀ b_{n−3}: b = +, −, +(sgn 0), …
    assert seq == [0.0, 0.5, 0.5, -0.5, 0.5, -0.5]


def test_substeps_output_zero_between_instants_and_refuse_jumps():
    c = PulseControllerModel(1.0, 0, 1, 0.5, 0)
    c.y = 1.0
    c.step(0.5)
    assert not c.at_sample and c.impulse == 0.0
    assert "jumps across the next sampling instant" in c.check_step(0.6)
    assert c.check_step(0.5) is None
    assert "step size h = 0.0 is invalid" in c.check_step(0.0)


def test_quantiser_sign_of_zero():
    assert [quantise(v) for v in (0.0, -0.0, 1e-300, -1e-300)] == [1, 1, 1, -1]
