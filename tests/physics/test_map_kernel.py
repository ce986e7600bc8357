"""The compiled map kernel (pdo_fmu/physics/_kernel.c) = the numpy loop of pdo_map, bit for bit.

The numpy loop (``kernel="numpy"``) is the reference: every output of the compiled kernel
(bits, x, v, x_max, x_min, the recorded tails) must have the same bytes, for both paths of
the map (eq. (13); the affine finite-pulse / offset loop of docs/model.md §10). No timing is
asserted here (the throughput figures are ``make bench``'s).
"""

import itertools
import os
import subprocess
import sys
import zipfile
from importlib.util import module_from_spec, spec_from_file_location
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch
from pdo_fmu.physics import pdo_map

ROOT = Path(__file__).resolve().parents[2]
CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

if pdo_map.KERNEL != "compiled":
    if CI:  # a fresh install on CI must have built the extension: its absence is a failure
        pytest.fail(f"the compiled map kernel is not in use under CI=true: {pdo_map.KERNEL_INFO}",
                    pytrace=False)
    pytestmark = pytest.mark.skip(reason=f"no compiled kernel: {pdo_map.KERNEL_INFO}")


def same(a, b) -> bool:
    """Same dtype, shape and bytes (so -0.0 ≠ +0.0 and NaN payloads count)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_batch_same(got, ref):
    for name in ("x", "v", "x_max", "x_min", "x_tail", "v_tail", "bits_tail"):
        assert same(getattr(got, name), getattr(ref, name)), name
    assert got.window_start == ref.window_start


def assert_traj_same(got, ref):
    for name in ("t", "x", "v", "bits", "impulse"):
        assert same(getattr(got, name), getattr(ref, name)), name
    assert same(got.v_pre(), ref.v_pre())


# M = 1 … 5 × L = 0 … 3, σ = ±1, b_pre ∈ {−1, 0, 1}, off-tip ξs/ξa, per-mode γ, δ, y₀
SINGLE = [
    dict(n_modes=m, L=lag, sigma=s, b_pre=b, f1=f1, xi_s=xs, xi_a=xa)
    for (m, lag), s, b, (f1, xs, xa) in zip(
        itertools.product(range(1, 6), range(4)),
        itertools.cycle([1, -1]), itertools.cycle([-1, 0, 1]),
        itertools.cycle([(0.19, 1.0, 1.0), (0.36, 0.8, 0.6), (0.11, 0.7, 0.45),
                         (0.27, 0.9, 0.75), (0.05, 0.55, 1.0)]),
        strict=False)
]
EXTRA = {
    "plain": {},
    "finite_pulse": dict(pulse_width=0.3),
    "offset": dict(offset=2e-5),
    "pulse_offset_gamma": dict(pulse_width=0.6, offset=-1e-5),
}


def _with_gamma(kw: dict) -> dict:
    return dict(kw, gamma=tuple(0.01 * (1 + i) for i in range(kw["n_modes"])))


@pytest.mark.parametrize("extra", EXTRA)
@pytest.mark.parametrize("case", range(len(SINGLE)), ids=lambda i: "M{n_modes}_L{L}".format(
    **SINGLE[i]))
def test_single_trajectory_bit_identical(case, extra):
    kw = dict(SINGLE[case], **EXTRA[extra])
    if extra == "pulse_offset_gamma":
        kw = _with_gamma(kw)
    p = PDOParams(**kw)
    ref = iterate_map(p, 3000, kernel="numpy")
    got = iterate_map(p, 3000, kernel="compiled")
    assert_traj_same(got, ref)
    assert got.x.flags.c_contiguous and got.v.flags.c_contiguous


def test_the_cases_have_real_bitstreams():
    """The comparison above means something: most cases toggle both bits."""
    toggling = sum(len(set(iterate_map(PDOParams(**kw), 3000).bits.tolist())) == 2
                   for kw in SINGLE)
    assert toggling >= 0.75 * len(SINGLE)


@pytest.mark.parametrize("n_modes", [8, 9, 12])
def test_single_trajectory_many_modes_pairwise_sum(n_modes):
    """B = 1: numpy sums the modes pairwise (8 accumulators for M ≥ 8), the kernel too."""
    p = PDOParams(n_modes=n_modes, f1=0.13, xi_s=0.83, xi_a=0.61, pulse_width=0.2)
    assert_traj_same(iterate_map(p, 2000, kernel="compiled"), iterate_map(p, 2000, kernel="numpy"))
    res = [iterate_map_batch([p], 2000, window=700, record_last=5, kernel=k)
           for k in ("compiled", "numpy")]
    assert_batch_same(*res)


def _mixed_sets(n: int, n_modes: int, lag: int, general: bool, seed: int) -> list[PDOParams]:
    rng = np.random.default_rng(seed)
    sets = []
    for k in range(n):
        kw = dict(n_modes=n_modes, L=lag, f1=float(rng.uniform(0.005, 0.495)),
                  sigma=int(rng.choice([-1, 1])), b_pre=int(rng.choice([-1, 0, 1])),
                  xi_s=float(rng.uniform(0.3, 1.0)), xi_a=float(rng.uniform(0.3, 1.0)),
                  F0=float(rng.uniform(5e-4, 2e-3)),
                  x0=[float(v) for v in rng.normal(0.0, 1e-3, n_modes)])
        if k % 3 == 1:
            kw["gamma"] = tuple(float(g) for g in rng.uniform(0.005, 0.05, n_modes))
        if general and k % 2:
            kw["pulse_width"] = float(rng.uniform(0.0, 0.9))
        if general and k % 4 in (1, 2):
            kw["offset"] = float(rng.normal(0.0, 1e-4))
        sets.append(PDOParams(**kw))
    return sets


@pytest.mark.parametrize("general", [False, True], ids=["plain", "pulse_offset"])
@pytest.mark.parametrize(("n_modes", "lag", "n_sets"), [
    (1, 0, 2), (2, 0, 7), (2, 1, 63), (3, 2, 65), (4, 3, 129), (5, 1, 3), (2, 3, 200),
])
def test_batch_bit_identical_mixed_sets_odd_sizes(n_modes, lag, n_sets, general):
    """Odd batch sizes: the kernel's narrow (4) and wide (64) blocks with padded tails."""
    sets = _mixed_sets(n_sets, n_modes, lag, general, seed=100 * n_modes + n_sets)
    for opts in (dict(), dict(window=1, record_last=4, bits_last=9),
                 dict(window=1501, record_last=1501), dict(record_last=0, bits_last=17)):
        got = iterate_map_batch(sets, 1500, kernel="compiled", **opts)
        ref = iterate_map_batch(sets, 1500, kernel="numpy", **opts)
        assert_batch_same(got, ref)


def test_batch_of_one_is_each_set_alone_and_the_kernel_agrees():
    sets = _mixed_sets(5, 2, 1, True, seed=7)
    whole = iterate_map_batch(sets, 800, record_last=3, kernel="compiled")
    for k, p in enumerate(sets):
        alone = iterate_map_batch([p], 800, record_last=3, kernel="numpy")
        assert same(whole.x[k], alone.x[0]) and same(whole.bits_tail[:, k], alone.bits_tail[:, 0])


def test_two_workers_and_progress():
    sets = _mixed_sets(9, 3, 0, True, seed=3)
    seen = []
    got = iterate_map_batch(sets, 5000, kernel="compiled", workers=2, record_last=2)
    one = iterate_map_batch(sets, 5000, kernel="compiled", progress=seen.append, record_last=2)
    ref = iterate_map_batch(sets, 5000, kernel="numpy", record_last=2)
    assert_batch_same(got, ref)
    assert_batch_same(one, ref)
    assert seen and seen[-1] == 5000 and seen == sorted(seen)


@settings(max_examples=25, deadline=None)
@given(n_modes=st.integers(1, 5), lag=st.integers(0, 3), n_sets=st.integers(1, 70),
       general=st.booleans(), seed=st.integers(0, 2**31), n=st.integers(0, 400))
def test_batch_bit_identical_random(n_modes, lag, n_sets, general, seed, n):
    sets = _mixed_sets(n_sets, n_modes, lag, general, seed)
    k = min(3, n + 1)
    got = iterate_map_batch(sets, n, record_last=k, kernel="compiled")
    ref = iterate_map_batch(sets, n, record_last=k, kernel="numpy")
    assert_batch_same(got, ref)


def test_signed_zeros_at_rest_as_numpy():
    """From rest with b_pre = 0 and L = 3 the state is ±0 for L steps (0·rot gives both
    signs): the kernel keeps numpy's signs, and x_max/x_min numpy's choice between
    equal +0 and −0 (np.maximum/np.minimum return the second operand on x86)."""
    sets = [PDOParams(n_modes=3, L=3, b_pre=0, x0=[0.0] * 3, f1=f) for f in
            np.linspace(0.02, 0.48, 11)]
    res = [iterate_map_batch(sets, 3, window=4, record_last=4, kernel=k)
           for k in ("compiled", "numpy")]
    assert_batch_same(*res)
    ref = res[1]
    assert np.signbit(ref.x_tail).any() and (~np.signbit(ref.x_tail)).any()
    assert np.all(ref.x_tail == 0.0)


def test_wrong_multiply_variant_changes_the_bits():
    """The test can fail: the other complex-multiply rounding gives different states."""
    c = pdo_map._stack(_mixed_sets(6, 2, 0, False, seed=11))
    ref = pdo_map._run(c, 0, 200, 0, 0, kernel="numpy")
    ok = pdo_map._run_compiled(c, 0, 200, 0, 0)
    wrong = pdo_map._run_compiled(c, 0, 200, 0, 0, fused=1 - pdo_map._FUSED)
    assert all(same(a, b) for a, b in zip(ok, ref, strict=True))
    assert not same(wrong[0], ref[0])


def test_kernel_argument_checked():
    p = PDOParams()
    with pytest.raises(ValueError, match="kernel = 'fortran' is invalid"):
        iterate_map(p, 10, kernel="fortran")
    with pytest.raises(ValueError, match="kernel = 'C' is invalid"):
        iterate_map_batch([p], 10, kernel="C")


def test_kernel_refuses_wrong_buffers():
    c = pdo_map._stack([PDOParams()])
    z = c["z0"].copy()
    args = [c["rot"], c["zeta"], c["psi_s"], None, None, z, np.ones((1, 1)), np.zeros(1),
            np.zeros((2, 1)), np.zeros((2, 1)), np.empty((0, 2, 1), complex),
            np.empty((0, 1), np.int8), 2, 1, 0, 0, 5, 10, 11, 11, 11, 1]
    bad = list(args)
    bad[7] = np.zeros(3)
    with pytest.raises(ValueError, match="prev has 24 bytes: allowed exactly 8"):
        pdo_map._kernel.run(*bad)
    bad = list(args)
    bad[16] = 12  # n_hi > n_steps + 1
    with pytest.raises(ValueError, match="invalid sizes"):
        pdo_map._kernel.run(*bad)
    bad = list(args)
    bad[5] = z.copy()
    bad[5].flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):  # numpy refuses a writable buffer
        pdo_map._kernel.run(*bad)
    pdo_map._kernel.run(*args)  # the good call runs


def _probe(env: dict[str, str]) -> subprocess.CompletedProcess:
    code = ("from pdo_fmu.physics import pdo_map as m; from pdo_fmu import PDOParams, "
            "iterate_map; print(m.KERNEL); print(m.KERNEL_INFO); "
            "t = iterate_map(PDOParams(pulse_width=0.2, offset=1e-5), 2000); "
            "print(t.x.tobytes().hex()[:64], int(t.bits.sum()))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=120)


def test_env_switch_selects_the_numpy_fallback_with_the_same_results():
    numpy_run, default_run = _probe({"PDO_FMU_KERNEL": "numpy"}), _probe({"PDO_FMU_KERNEL": ""})
    assert numpy_run.returncode == 0 and default_run.returncode == 0, numpy_run.stderr
    n_lines, d_lines = numpy_run.stdout.splitlines(), default_run.stdout.splitlines()
    assert n_lines[0] == "numpy" and "PDO_FMU_KERNEL=numpy" in n_lines[1]
    assert d_lines[0] == "compiled" and "_kernel" in d_lines[1]
    assert n_lines[2] == d_lines[2]  # same states and bits from either loop
    bad = _probe({"PDO_FMU_KERNEL": "fast"})
    assert bad.returncode != 0 and "PDO_FMU_KERNEL = 'fast' is invalid" in bad.stderr


def test_missing_extension_falls_back_or_fails_on_request(tmp_path):
    """Without the extension (blocked import) the numpy loop runs; =compiled refuses."""
    block = tmp_path / "sitecustomize.py"
    block.write_text(
        "import importlib.abc, sys\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'pdo_fmu.physics._kernel':\n"
        "            raise ImportError('blocked by the test')\n"
        "sys.meta_path.insert(0, Block())\n")
    env = {"PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    fallback = _probe({**env, "PDO_FMU_KERNEL": ""})
    assert fallback.returncode == 0, fallback.stderr
    lines = fallback.stdout.splitlines()
    assert lines[0] == "numpy" and "not built" in lines[1] and "blocked by the test" in lines[1]
    assert lines[2] == _probe({"PDO_FMU_KERNEL": "compiled"}).stdout.splitlines()[2]
    refused = _probe({**env, "PDO_FMU_KERNEL": "compiled"})
    assert refused.returncode != 0 and "PDO_FMU_KERNEL=compiled but" in refused.stderr


@pytest.mark.slow
def test_a_fresh_wheel_build_compiles_the_extension(tmp_path):
    """pip builds the package from the sources (isolated, as a fresh install does): the wheel
    carries the compiled kernel, and that binary passes the bit-for-bit self-check."""
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(tmp_path / "wheel"), str(ROOT)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    (whl,) = (tmp_path / "wheel").glob("pdo_fmu-*.whl")
    with zipfile.ZipFile(whl) as z:
        (so,) = [n for n in z.namelist() if n.startswith("pdo_fmu/physics/_kernel.")
                 and not n.endswith(".c")]
        z.extract(so, tmp_path / "x")
    spec = spec_from_file_location("_kernel", tmp_path / "x" / so)
    fresh = module_from_spec(spec)
    spec.loader.exec_module(fresh)
    saved = pdo_map._kernel
    try:
        pdo_map._kernel = fresh
        assert pdo_map._self_check(pdo_map._FUSED)
    finally:
        pdo_map._kernel = saved


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
@pytest.mark.parametrize("kw", [dict(), dict(L=3, b_pre=-1, sigma=-1), dict(L=2, b_pre=0)])
def test_trajectory_times_and_impulses(kernel, kw):
    """t = n·Ts and Jₙ = −σF₀ b₍ₙ₋L₋₁₎ (b_pre before the start, J₀ = 0), written out here."""
    p = PDOParams(n_modes=2, f1=0.19, **kw)
    for n in (0, 1, 2, 3, 4, 10, 500):
        tr = iterate_map(p, n, kernel=kernel)
        expect = [0.0] + [-p.sigma * p.F0 * (p.b_pre if k - p.L - 1 < 0 else
                                             float(tr.bits[k - p.L - 1]))
                          for k in range(1, n + 1)]
        assert same(tr.impulse, np.array(expect)), n
        assert same(tr.t, np.array([k * p.Ts for k in range(n + 1)])), n
