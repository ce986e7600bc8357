"""The beam core (pdo_fmu.core.beam) that the ModalBeam FMU adapts, without any FMU."""

import numpy as np
import pytest

from pdo_fmu import PDOParams
from pdo_fmu.core.beam import BeamModel
from pdo_fmu.core.modes import mode_shapes
from pdo_fmu.core.oscillator import propagate


def test_step_is_kick_then_exact_free_motion():
    b = BeamModel(2, 0.05, 0.8, 0.6, [1e-3, 0.0], [0.0, 2e-3])
    omega0 = np.array(b.omega0)
    psi_a = mode_shapes(0.6, 2)
    x_ref, xd_ref = propagate([1e-3, 0.0], np.array([0.0, 2e-3]) + psi_a * 0.01, 0.3,
                              omega0, 0.05)
    b.step(0.01, 0.3)
    assert np.allclose(b.x, x_ref, rtol=1e-14) and np.allclose(b.xdot, xd_ref, rtol=1e-14)


def test_outputs():
    b = BeamModel(3, 0.005, 0.7, 1.0, [1e-3, -2e-4, 5e-5], [0.0, 0.0, 0.0])
    assert b.y == pytest.approx(mode_shapes(0.7, 3) @ np.array(b.x), rel=1e-14)
    assert b.u_tip == pytest.approx(2e-3 + 4e-4 + 1e-4, rel=1e-12)
    assert b.profile()[0] == pytest.approx(0.0, abs=1e-18) and len(b.profile()) == 11
    p = PDOParams(n_modes=3, x0=b.x, xdot0=b.xdot)
    assert np.allclose([b.v(i) for i in range(3)], p.initial_map_state()[1], rtol=1e-14)


def test_energy_balance_over_many_kicked_steps():
    rng = np.random.default_rng(3)
    b = BeamModel(3, 0.2, 1.0, 0.9, [1e-2, 0, 0], [0, 0, 0])
    e0 = b.energy
    for _ in range(5000):
        b.step(float(rng.normal()) * 1e-3, 0.37)
    balance = (b.energy - e0) - (b.energy_injected - b.energy_dissipated)
    assert abs(balance) < 1e-12 * b.energy_dissipated


def test_state_round_trip():
    b = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0], [0, 0])
    b.step(1e-3, 0.3)
    s = b.get_state()
    b.step(-1e-3, 0.3)
    after = (list(b.x), list(b.xdot))
    b.set_state(s)
    b.step(-1e-3, 0.3)
    assert (b.x, b.xdot) == after


@pytest.mark.parametrize(("kw", "text"), [({"gamma": -1.0}, "gamma = -1.0"),
                                          ({"xi_s": 2.0}, "xi_s = 2.0"),
                                          ({"x0": [1.0]}, r"x0 = \[1.0\] has 1 elements")])
def test_bad_parameters(kw, text):
    args = dict(n_modes=2, gamma=0.005, xi_s=1.0, xi_a=1.0, x0=[0, 0], xdot0=[0, 0]) | kw
    with pytest.raises(ValueError, match=text):
        BeamModel(**args)
