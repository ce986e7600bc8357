"""The compiled kernel's noise loop = the numpy noise loop, bit for bit (docs/model.md §11).

As tests/physics/test_map_kernel.py does for the noise-free loops: every output (bits, x, v, x_max,
x_min, the recorded tails, impulses, v_pre) must have the same bytes, for each noise source
alone and together, with the finite pulse and the offset, single trajectories and batches of
odd sizes (the kernel's one-run, narrow and wide blocks), and kernel calls split at odd
steps (the draws computed ahead per chunk restart there).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch
from pdo_fmu.physics import pdo_map

pytestmark = pytest.mark.skipif(pdo_map._kernel is None,
                                reason=f"no compiled kernel: {pdo_map.KERNEL_INFO}")


def same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_traj_same(got, ref):
    for name in ("t", "x", "v", "bits", "impulse"):
        assert same(getattr(got, name), getattr(ref, name)), name
    assert (got.pulse is None) == (ref.pulse is None)
    if ref.pulse is not None:
        assert same(got.pulse, ref.pulse)
    assert same(got.v_pre(), ref.v_pre())


def assert_batch_same(got, ref):
    for name in ("x", "v", "x_max", "x_min", "x_tail", "v_tail", "bits_tail"):
        assert same(getattr(got, name), getattr(ref, name)), name


SOURCES = {
    "thermal": dict(kT=3e-8),
    "comparator": dict(comparator_noise=5e-5),
    "pulse": dict(pulse_noise=0.1),
    "all": dict(kT=3e-8, comparator_noise=5e-5, pulse_noise=0.1),
    "all_pulse_offset": dict(kT=3e-8, comparator_noise=5e-5, pulse_noise=0.1, pulse_width=0.4,
                             offset=2e-5),
    "open_loop": dict(kT=1e-6, F0=0.0, x0=None),
}
CASES = [dict(n_modes=m, L=lag, sigma=s, b_pre=b, f1=f1, xi_s=xs, xi_a=xa)
         for (m, lag), s, b, (f1, xs, xa) in zip(
             [(1, 0), (2, 1), (3, 0), (4, 2), (5, 3)], itertools.cycle([1, -1]),
             itertools.cycle([-1, 0, 1]),
             itertools.cycle([(0.19, 1.0, 1.0), (0.36, 0.8, 0.6), (0.11, 0.7, 0.45)]),
             strict=False)]


@pytest.mark.parametrize("source", SOURCES)
@pytest.mark.parametrize("case", range(len(CASES)), ids=lambda i: "M{n_modes}_L{L}".format(
    **CASES[i]))
def test_single_trajectory_bit_identical_with_noise(case, source):
    kw = {k: v for k, v in dict(CASES[case], **SOURCES[source]).items() if v is not None}
    p = PDOParams(seed=1000 + case, **kw)
    ref = iterate_map(p, 2500, kernel="numpy")
    got = iterate_map(p, 2500, kernel="compiled")
    assert_traj_same(got, ref)
    assert len(set(ref.bits.tolist())) == 2


@pytest.mark.parametrize("n_modes", [8, 9])
def test_many_modes_pairwise_sum_with_noise(n_modes):
    p = PDOParams(n_modes=n_modes, f1=0.13, xi_s=0.83, xi_a=0.61, seed=5,
                  **SOURCES["all_pulse_offset"])
    assert_traj_same(iterate_map(p, 1500, kernel="compiled"), iterate_map(p, 1500,
                                                                         kernel="numpy"))
    res = [iterate_map_batch([p], 1500, window=600, record_last=4, kernel=k)
           for k in ("compiled", "numpy")]
    assert_batch_same(*res)


def _mixed(n: int, n_modes: int, lag: int, seed: int) -> list[PDOParams]:
    """Mixed sets: some without noise, each source alone or with others, δ, y₀, γᵢ."""
    rng = np.random.default_rng(seed)
    sets = []
    for k in range(n):
        kw = dict(n_modes=n_modes, L=lag, f1=float(rng.uniform(0.005, 0.495)),
                  sigma=int(rng.choice([-1, 1])), b_pre=int(rng.choice([-1, 0, 1])),
                  xi_s=float(rng.uniform(0.3, 1.0)), xi_a=float(rng.uniform(0.3, 1.0)),
                  seed=int(rng.integers(0, 2**63)),
                  x0=[float(v) for v in rng.normal(0.0, 1e-3, n_modes)])
        if k % 5 != 0:
            kw["kT"] = float(rng.choice([0.0, 1e-9, 1e-7]))
            kw["comparator_noise"] = float(rng.choice([0.0, 1e-5]))
            kw["pulse_noise"] = float(rng.choice([0.0, 0.05, 0.5]))
        if k % 3 == 1:
            kw["gamma"] = tuple(float(g) for g in rng.uniform(0.0, 0.05, n_modes))
        if k % 2:
            kw["pulse_width"] = float(rng.uniform(0.0, 0.9))
        if k % 4 in (1, 2):
            kw["offset"] = float(rng.normal(0.0, 1e-4))
        sets.append(PDOParams(**kw))
    return sets


@pytest.mark.parametrize(("n_modes", "lag", "n_sets"), [
    (1, 0, 2), (2, 0, 7), (2, 1, 63), (3, 2, 65), (2, 3, 129), (1, 1, 200),
])
def test_batch_bit_identical_with_noise_odd_sizes(n_modes, lag, n_sets):
    sets = _mixed(n_sets, n_modes, lag, seed=10 * n_modes + n_sets)
    assert any(p.noisy for p in sets) and not all(p.noisy for p in sets)
    for opts in (dict(), dict(window=1, record_last=3, bits_last=7),
                 dict(window=1201, record_last=1201)):
        got = iterate_map_batch(sets, 1200, kernel="compiled", **opts)
        ref = iterate_map_batch(sets, 1200, kernel="numpy", **opts)
        assert_batch_same(got, ref)


@settings(max_examples=20, deadline=None)
@given(n_modes=st.integers(1, 4), lag=st.integers(0, 2), n_sets=st.integers(1, 70),
       seed=st.integers(0, 2**31), n=st.integers(0, 300))
def test_batch_bit_identical_with_noise_random(n_modes, lag, n_sets, seed, n):
    sets = _mixed(n_sets, n_modes, lag, seed)
    k = min(3, n + 1)
    assert_batch_same(iterate_map_batch(sets, n, record_last=k, kernel="compiled"),
                      iterate_map_batch(sets, n, record_last=k, kernel="numpy"))


@pytest.mark.parametrize("n_batch", [1, 5, 130])
def test_kernel_calls_split_at_odd_steps_give_the_same_bits(n_batch):
    """The loop calls the kernel in chunks of steps; with noise each call restarts the
    draws computed ahead (and the one-normal streams at an odd sample): splitting one run
    at 1, 333 and 1001 changes nothing."""
    sets = _mixed(n_batch, 2, 1, seed=n_batch)
    sets = [p.replace(comparator_noise=1e-5, pulse_noise=0.1, kT=1e-8) for p in sets]
    c = pdo_map._stack(sets)
    n = 1600
    whole = pdo_map._run_compiled(c, 1, n, 0, 0)
    ref = pdo_map._run(c, 1, n, 0, 0, kernel="numpy")
    assert all(same(a, b) for a, b in zip(whole, ref, strict=True))
    # the same call sequence _run_compiled makes, with other bounds
    z = np.array(c["z0"], dtype=np.complex128, order="C")
    ring = np.empty((2, n_batch))
    ring[:] = c["b_pre"]
    prev = np.zeros(n_batch)
    x_max = np.full((2, n_batch), -np.inf)
    x_min = np.full((2, n_batch), np.inf)
    z_rec = np.empty((n + 1, 2, n_batch), dtype=complex)
    bits = np.empty((n + 1, n_batch), dtype=np.int8)
    noise = tuple(np.ascontiguousarray(c[k]) for k in (
        "thermal_keys", "thermal_factor", "comparator_keys", "comparator_sd", "pulse_keys",
        "pulse_sd"))
    corr = np.ascontiguousarray(c["corr"]) if "corr" in c else None
    off = np.ascontiguousarray(c["offset"]) if "offset" in c else None
    flags = pdo_map._FUSED | 32 | 64 | 128 | (2 if corr is not None else 0) | (
        4 if off is not None else 0)
    for lo, hi in ((0, 1), (1, 333), (333, 1001), (1001, n + 1)):
        pdo_map._kernel.run(*(np.ascontiguousarray(c[k]) for k in ("rot", "zeta", "psi_s")),
                            corr, off, z, ring, prev, x_max, x_min, z_rec, bits, 2, n_batch, 1,
                            lo, hi, n, 0, 0, 0, flags, noise)
    assert same(z, ref[0]) and same(z_rec, ref[1]) and same(bits, ref[2])
    assert same(x_max, ref[3]) and same(x_min, ref[4])


def test_workers_and_progress_with_noise():
    sets = _mixed(9, 3, 0, seed=4)
    seen = []
    got = iterate_map_batch(sets, 3000, kernel="compiled", workers=2, record_last=2)
    one = iterate_map_batch(sets, 3000, kernel="compiled", progress=seen.append, record_last=2)
    ref = iterate_map_batch(sets, 3000, kernel="numpy", record_last=2)
    assert_batch_same(got, ref)
    assert_batch_same(one, ref)
    assert seen and seen[-1] == 3000


def test_the_noise_self_check_ran_and_passed():
    iterate_map(PDOParams(kT=1e-9), 10)
    assert pdo_map._NOISE_CHECKED is True
    assert "noise loop does not reproduce" not in pdo_map.KERNEL_INFO


def test_kernel_refuses_a_missing_noise_tuple():
    c = pdo_map._stack([PDOParams(kT=1e-8)])
    args = [c["rot"], c["zeta"], c["psi_s"], None, None, c["z0"].copy(), np.zeros((1, 1)),
            np.zeros(1), np.zeros((2, 1)), np.zeros((2, 1)), np.empty((0, 2, 1), complex),
            np.empty((0, 1), np.int8), 2, 1, 0, 0, 5, 10, 11, 11, 11, 32]
    with pytest.raises(ValueError, match="noise must be a tuple of 6 arrays"):
        pdo_map._kernel.run(*args)
    with pytest.raises(ValueError, match="th_fac has 8 bytes: allowed exactly 48"):
        pdo_map._kernel.run(*args, (c["thermal_keys"], np.zeros(1), None, None, None, None))
