"""Noise on the FMUs (docs/model.md §11.4): every backend gives the map's bits for the same seed.

The FMUs of every backend — pythonfmu FMI 2.0, native FMI 2.0, native FMI 3.0 plain and
clocked — run in our master (pdo_fmu.fmi.master.cosimulate, in a child process) with
k = 1: the thermal increment of beam step m, the comparator noise of instant n and the
pulse noise of pulse n are the map's draws, so the bitstream equals iterate_map's bit for
bit and the states agree within 1e−9 (pdo_fmu.fmi.verify), for M = 1, 2, 3, with each
source alone and all together. The reference is the map (physics/pdo_map, its own noisy
loop in the complex coordinates); the check that the noise acts: the noise-free map
disagrees with every run. State rollback replays identical bits (FMI 2.0 both backends,
FMI 3.0 plain and clocked). With k > 1 the beam draws the exact increment of each shorter
step: another realisation (the map disagrees) of the same process (equipartition holds on
the FMUs).
"""

from __future__ import annotations

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.fmi.verify import compare
from tests.harness.isolated import run_isolated

N = 300
#: each source alone and all together (with a finite pulse: its rest carries the amplitude);
#: sizes that change bits or states within N samples (the loop grows from 1e-3)
SOURCES = {
    "thermal": dict(kT=1e-8),
    "comparator": dict(comparator_noise=1e-3),
    "pulse": dict(pulse_noise=0.2),
    "all, finite pulse, L = 1": dict(kT=1e-8, comparator_noise=1e-3, pulse_noise=0.2,
                                     pulse_width=0.3, L=1),
}
SEED = 2**31 - 1  # the FMUs' largest seed (docs/design.md §2)
VARIANTS = ("pythonfmu", "native", "native3", "native3-clocked")


def _built(variant, n_modes, python_fmus, native_fmus, fmi3_fmus):
    if variant == "pythonfmu":
        return python_fmus(n_modes)
    if variant == "native":
        return native_fmus(n_modes)
    return fmi3_fmus(n_modes, variant == "native3-clocked")


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("m", [1, 2, 3])
def test_every_backend_gives_the_maps_bits_with_the_same_seed(variant, m, python_fmus,
                                                              native_fmus, fmi3_fmus):
    built = _built(variant, m, python_fmus, native_fmus, fmi3_fmus)
    cases = [(dict(n_modes=m, seed=SEED, **kw), N, 1) for kw in SOURCES.values()]
    results = run_isolated("tests.cases.noise_cases:run_cases", str(built.beam),
                           str(built.controller), cases)
    for (kw, _, _), cosim in zip(cases, results, strict=True):
        p = PDOParams(**kw)
        r = compare(cosim, iterate_map(p, N))
        assert r.ok and r.bit_mismatches == 0 and r.impulse_mismatches == 0, (
            variant, kw, r.report())
        assert r.max_rel_dx <= 1e-9 and r.max_rel_dv <= 1e-9, (variant, kw, r.report())
        # the noise acts: the noise-free map, and another seed, disagree
        clean = p.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0)
        assert not compare(cosim, iterate_map(clean, N)).ok, (variant, kw)
        assert not compare(cosim, iterate_map(p.replace(seed=SEED - 1), N)).ok, (variant, kw)


@pytest.mark.parametrize("variant", ["pythonfmu", "native"])
@pytest.mark.parametrize("k", [1, 3])
def test_fmi2_state_rollback_with_noise_replays_the_same_bits(variant, k, python_fmus,
                                                              native_fmus):
    built = (python_fmus if variant == "pythonfmu" else native_fmus)(2)
    kw = dict(SOURCES["all, finite pulse, L = 1"], seed=77)
    r = run_isolated("tests.cases.fmu_cases:state_round_trips", str(built.beam),
                     str(built.controller), kw, k)
    assert r["first"] == r["again"]  # get/set state: bit for bit
    assert r["first"] == r["restored"]  # deserialised into fresh noise-free instances
    if variant == "pythonfmu":  # the controller's counter: the instants passed, in its state
        assert r["state_json"]["model"]["n"] == (37 * k + 1) // k


@pytest.mark.parametrize("k", [1, 3])
def test_fmi3_state_rollback_with_noise_replays_the_same_bits(k, fmi3_fmus):
    built = fmi3_fmus(2, False)
    kw = dict(SOURCES["all, finite pulse, L = 1"], seed=77)
    r = run_isolated("tests.cases.noise_cases:state_round_trips3", str(built.beam),
                     str(built.controller), kw, k)
    assert r["first"] == r["again"] == r["restored"]
    if k == 1:  # and the replay is the noisy loop: its bits are the map's (from instant 38)
        bits = [row[0] for row in r["first"]]
        ref = iterate_map(PDOParams(**kw), 38 + len(bits)).bits[38:38 + len(bits)]
        assert np.array_equal(bits, ref)


@pytest.mark.parametrize("k", [1, 3])
def test_fmi3_clocked_state_rollback_with_noise_replays_the_same_bits(k, fmi3_fmus):
    built = fmi3_fmus(2, True)
    kw = dict(SOURCES["all, finite pulse, L = 1"], seed=77)
    r = run_isolated("tests.cases.noise_cases:state_round_trips3_clocked", str(built.beam),
                     str(built.controller), kw, k)
    assert r["first"] == r["again"] == r["restored"]
    if k == 1:  # the replay is the noisy loop: the map's bits from tick 37
        bits = [row[0] for row in r["first"]]
        assert np.array_equal(bits, iterate_map(PDOParams(**kw), 37 + len(bits)).bits[37:-1])


def test_substeps_draw_another_realisation_of_the_same_process(native_fmus):
    """k = 4: the exact increment of each step Ts/4 — not the map's draws, but the same
    stationary statistics: equipartition Omega^4<x^2> = <xdot^2> = kT on a loop whose pulses
    are negligible (F0 = 1e-300), within 10 % (16 seeds x 4000 samples, gamma = 0.2: a standard
    error of ~2 % per ratio, docs/model.md §11.2)."""
    built = native_fmus(1)
    kw = dict(n_modes=1, gamma=0.2, F0=1e-300, x0=(0.0,), kT=1e-6)
    k1, k4 = (run_isolated("tests.cases.noise_cases:thermal_averages", str(built.beam),
                           str(built.controller), kw, list(range(16)), 4000, k, 200)
              for k in (1, 4))
    for runs in (k1, k4):
        pot = np.mean([r[0][0] for r in runs]) / 1e-6
        kin = np.mean([r[1][0] for r in runs]) / 1e-6
        assert abs(pot - 1.0) < 0.1 and abs(kin - 1.0) < 0.1, (pot, kin)
    cases = [(dict(kw, seed=3), 300, k) for k in (1, 4)]
    one, four = run_isolated("tests.cases.noise_cases:run_cases", str(built.beam),
                             str(built.controller), cases)
    ref = iterate_map(PDOParams(**cases[0][0]), 300)
    assert compare(one, ref).ok and not compare(four, ref).ok


def test_crosscheck_files_of_a_noisy_loop_state_its_noise(tmp_path, native_fmus):
    built = native_fmus(2)
    kw = dict(kT=1e-8, comparator_noise=1e-3, pulse_noise=0.2, seed=9)
    readmes, bits = run_isolated("tests.cases.noise_cases:crosscheck_noise", str(built.beam),
                                 str(built.controller), str(tmp_path), kw, 200)
    assert np.array_equal(bits, iterate_map(PDOParams(**kw), 200).bits)  # the map's bits
    for model, names in (("ModalBeam", ("kT", "seed")),
                         ("PulseController", ("comparator_noise", "pulse_noise", "seed"))):
        for name in names:  # the parameters to set, named in the ReadMe
            assert name in readmes[model], (model, name, readmes[model])
