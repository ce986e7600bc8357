"""The counter-based noise generator (docs/model.md §11.1): numpy = C bit for bit, its ln,
and its statistical quality.

pdo_fmu/core/noise.py and pdo_fmu/core/noise.h must give the same bits for every key and
counter (the C twin through the map kernel's ``noise_pairs`` and a standalone C99 build).
The statistics are checked on fixed samples of 10⁶ pairs with tolerances of 4.5 standard
errors per statistic (a two-sided probability of 7·10⁻⁶ for a truly random sequence; with
the ~25 statistics below, a false alarm below 2·10⁻⁴ — and the samples are fixed, so the
outcome is reproducible, not flaky): a gross defect of the mixer or the polar method
(a wrong constant, a lost bit, correlated words or streams) moves them by far more.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from pdo_fmu.core import noise
from pdo_fmu.physics import pdo_map

HEADER = Path(noise.__file__).with_name("noise.h")
N = 10**6  # pairs per statistical sample
Z = 4.5  # standard errors allowed per statistic

compiled = pytest.mark.skipif(pdo_map._kernel is None,
                              reason=f"no compiled kernel: {pdo_map.KERNEL_INFO}")


def c_pairs(keys, counters) -> tuple[np.ndarray, np.ndarray]:
    """pdo_noise_pair of noise.h for every key × counter (the kernel's noise_pairs)."""
    keys = np.ascontiguousarray(keys, dtype=np.uint64)
    counters = np.ascontiguousarray(counters, dtype=np.uint64)
    out = np.empty((2, keys.size, counters.size))
    pdo_map._kernel.noise_pairs(keys, counters, out)
    return out[0], out[1]


# ------------------------------------------------------------------ the same bits
@compiled
def test_c_and_numpy_give_the_same_bits_over_many_counters():
    seeds = [0, 1, 2026, 2**32 + 7, 2**63, 2**64 - 1]
    streams = [noise.STREAM_COMPARATOR, noise.STREAM_PULSE, noise.thermal_stream(1),
               noise.thermal_stream(100), 0, 2**64 - 1]
    keys = np.array([noise.stream_key(s, t) for s in seeds for t in streams], dtype=np.uint64)
    counters = np.concatenate([np.arange(20000, dtype=np.uint64), np.array(
        [2**32 - 1, 2**32, 2**53 + 1, 2**63, 2**64 - 2, 2**64 - 1], dtype=np.uint64)])
    c1, c2 = c_pairs(keys, counters)
    p1, p2 = noise.normal_pairs(keys[:, None], counters[None, :])
    assert c1.tobytes() == p1.tobytes() and c2.tobytes() == p2.tobytes()
    assert np.isfinite(p1).all() and np.isfinite(p2).all()


def test_rejections_happen_and_are_replayed_by_counter():
    """The polar method rejects ~21.5 % of first tries (1 − π/4), a few reject several
    (the C and numpy paths must agree there too: covered above); the draws do not depend on
    how many counters are drawn at once."""
    key = np.uint64(noise.stream_key(5, 1))
    x = noise.counter_words(key, np.arange(N, dtype=np.uint64))
    _, _, s0 = noise._try(x, 0)
    rejected = ~((s0 > 0) & (s0 < 1))
    assert abs(rejected.mean() - (1 - math.pi / 4)) < Z * math.sqrt(0.17 / N)
    _, _, s1 = noise._try(x[rejected], 1)
    assert (~((s1 > 0) & (s1 < 1))).sum() > 1000  # two rejections in a row: exercised
    z1, z2 = noise.normal_pairs(key, np.arange(3000))
    for lo, hi in ((0, 1), (17, 18), (1234, 3000)):
        a, b = noise.normal_pairs(key, np.arange(lo, hi))
        assert a.tobytes() == z1[lo:hi].tobytes() and b.tobytes() == z2[lo:hi].tobytes()


@compiled
def test_the_kernels_header_self_test_passes():
    assert pdo_map._kernel.noise_self_test() == 0


def test_the_header_states_numpys_constants_and_known_draws():
    text = HEADER.read_text()
    assert f"UINT64_C(0x{noise.GOLDEN:016X})" in text
    for c in (noise._M1, noise._M2):
        assert f"UINT64_C(0x{c:016X})" in text
    coeffs = re.findall(r"p = p \* w \+ ([0-9.e+-]+);", text)
    first = re.search(r"double p = ([0-9.e+-]+);", text)[1]
    assert [float(first)] + [float(c) for c in coeffs] == list(noise._LOG_COEFFS[::-1])
    for name, value in (("COMPARATOR", noise.STREAM_COMPARATOR), ("PULSE", noise.STREAM_PULSE),
                        ("THERMAL", noise.STREAM_THERMAL)):
        assert re.search(rf"#define PDO_NOISE_STREAM_{name} {value}\b", text), name
    # the self-test's known values are numpy's draws
    streams = [int(v) for v in re.search(r"stream\[16\] = \{([^}]*)\}", text)[1].split(",")]
    counters = [int(v.strip().removeprefix("UINT64_C(").removesuffix(")"))
                for v in re.search(r"counter\[16\] = \{([^}]*)\}", text)[1].split(",")]
    want = [int(v, 16) for v in re.findall(r"UINT64_C\(0x([0-9A-F]{16})\)",
                                             re.search(r"want\[32\] = \{([^}]*)\}", text)[1])]
    got = []
    for st, n in zip(streams, counters, strict=True):
        z = noise.normal_pairs(np.uint64(noise.stream_key(2026, st)), np.array([n]))
        got += [int(z[0].view(np.uint64)[0]), int(z[1].view(np.uint64)[0])]
    assert got == want
    assert 14 in counters and 141 in counters  # counters whose first tries are rejected


def _cc() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


PROGRAM = r"""
#include <stdio.h>
#include "noise.h"
int main(void)
{
    printf("%d\n", pdo_noise_self_test());
    for (uint64_t n = 0; n < 2000; n++) {
        double a, b;
        pdo_noise_pair(pdo_noise_key(99, PDO_NOISE_STREAM_THERMAL + 2), n, &a, &b);
        printf("%a %a\n", a, b);
    }
    return 0;
}
"""


def _run_c(tmp_path: Path, flags: list[str]) -> list[str] | None:
    src = tmp_path / "main.c"
    src.write_text(PROGRAM)
    exe = tmp_path / "main"
    build = subprocess.run([_cc(), *flags, "-I", str(HEADER.parent), str(src), "-o", str(exe),
                            "-lm"], capture_output=True, text=True)
    if build.returncode != 0:
        return None
    return subprocess.run([str(exe)], capture_output=True, text=True,
                          check=True).stdout.split("\n")


def _python_lines() -> list[str]:
    z1, z2 = noise.normal_pairs(np.uint64(noise.stream_key(99, noise.thermal_stream(2))),
                                np.arange(2000))
    return [f"{float(a).hex()} {float(b).hex()}" for a, b in zip(z1, z2, strict=True)]


def _same_hex(c_lines: list[str], py_lines: list[str]) -> bool:
    # C's %a and Python's float.hex spell the same number differently: compare values
    return all([float.fromhex(v) for v in c.split()] == [float.fromhex(v) for v in p.split()]
               for c, p in zip(c_lines, py_lines, strict=True))


@pytest.mark.skipif(_cc() is None, reason="no C compiler")
def test_the_header_alone_is_strict_c99_and_gives_numpys_bits(tmp_path):
    out = _run_c(tmp_path, ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2",
                            "-ffp-contract=off"])
    assert out is not None, "noise.h does not build as strict C99"
    assert out[0] == "0"
    assert _same_hex(out[1:2001], _python_lines())


@pytest.mark.skipif(_cc() is None, reason="no C compiler")
def test_the_self_test_catches_a_contracted_build(tmp_path):
    """Built with fused multiply-adds allowed (where the machine has FMA), the draws change
    and pdo_noise_self_test says so: it guards the native FMUs' builds."""
    out = _run_c(tmp_path, ["-std=gnu99", "-O2", "-ffp-contract=fast", "-mfma"])
    if out is None:
        pytest.skip("the compiler does not take -mfma")
    if _same_hex(out[1:2001], _python_lines()):
        pytest.skip("contraction changed no draw here")
    assert out[0] != "0"


# ------------------------------------------------------------------------ ln
def test_log_is_within_two_ulp():
    rng = np.random.default_rng(3)
    s = np.concatenate([rng.random(10**6), np.exp(-rng.uniform(0.0, 70.0, 10**6)),
                        1.0 - rng.random(10**5) * 1e-6, 1.0 - np.arange(1, 2000) * 2.0**-53,
                        2.0 ** -np.arange(1, 103), [2.0**-102, np.nextafter(1.0, 0.0)]])
    s = s[(s > 0.0) & (s < 1.0)]
    got = noise.log_positive(s)
    if np.finfo(np.longdouble).eps < np.finfo(np.float64).eps:  # an independent wider log
        ref = np.log(s.astype(np.longdouble))
        err = np.abs(got.astype(np.longdouble) - ref) / np.spacing(np.abs(got))
        assert float(err.max()) <= 2.0
    err = np.abs(got - np.log(s)) / np.spacing(np.abs(np.log(s)))
    assert err.max() <= 2.5  # libm's own ≤ 1 ulp error on top
    k = np.arange(1, 103, dtype=float)  # powers of two: e·ln 2 from its two parts, ≤ 1 ulp
    at_powers = noise.log_positive(2.0**-k)
    assert np.all(np.abs(at_powers + k * math.log(2.0)) <= np.spacing(k * math.log(2.0)))
    assert np.all(got < 0.0)


# ---------------------------------------------------------------- statistics
def _sample(seed: int, stream: int, n: int = N, start: int = 0) -> tuple[np.ndarray, ...]:
    key = np.uint64(noise.stream_key(seed, stream))
    return noise.normal_pairs(key, np.arange(start, start + n, dtype=np.uint64))


def test_uniform_words_are_uniform():
    """The 52 bits the uniforms take: χ² of 256 bins of the top byte and of the lowest byte
    used (bits 12–19), p > 10⁻⁵."""
    w = noise.counter_words(np.uint64(noise.stream_key(8, 1)), np.arange(N, dtype=np.uint64))
    w = np.concatenate([w, noise.word(w, 1)])
    for shift in (56, 12):
        counts = np.bincount(((w >> np.uint64(shift)) & np.uint64(255)).astype(np.int64),
                             minlength=256)
        assert stats.chisquare(counts).pvalue > 1e-5, shift
    u = noise.uniform(w)
    assert u.min() >= -1.0 and u.max() < 1.0
    assert np.all((u + 3.0) * 2.0**51 % 1.0 == 0.0)  # the grid 2⁻⁵¹, exactly


def test_normals_are_standard_normal():
    z1, z2 = _sample(11, noise.thermal_stream(1))
    z = np.concatenate([z1, z2])
    n = z.size
    assert stats.kstest(z, "norm").pvalue > 1e-5
    assert abs(z.mean()) < Z / math.sqrt(n)
    assert abs(z.var() - 1.0) < Z * math.sqrt(2.0 / n)
    assert abs(stats.skew(z)) < Z * math.sqrt(6.0 / n)
    assert abs(stats.kurtosis(z)) < Z * math.sqrt(24.0 / n)
    # χ² of 200 equiprobable bins of Φ(z), and the tails beyond 3σ and 4σ
    counts = np.bincount(np.minimum((stats.norm.cdf(z) * 200).astype(int), 199), minlength=200)
    assert stats.chisquare(counts).pvalue > 1e-5
    for t in (3.0, 4.0):
        p = 2.0 * stats.norm.sf(t)
        assert abs((np.abs(z) > t).mean() - p) < Z * math.sqrt(p * (1 - p) / n), t
    assert np.abs(z).max() < 7.0  # no value from a broken ln or radius


def test_normals_are_uncorrelated_between_components_counters_streams_and_seeds():
    """|r| < 4.5/√N for: z₁ with z₂; lag 1 and 2 (successive counters); two streams of one
    seed; two neighbouring seeds; the thermal streams of two modes; z² with z² (dependence
    beyond correlation) — every pairing the map relies on being independent."""
    z1, z2 = _sample(11, noise.thermal_stream(1))
    pairs = {
        "z1-z2": (z1, z2), "lag1": (z1[:-1], z1[1:]), "lag2": (z2[:-2], z2[2:]),
        "z1^2-z2^2": (z1**2, z2**2),
        "stream": (z1, _sample(11, noise.thermal_stream(2))[0]),
        "seed": (z1, _sample(12, noise.thermal_stream(1))[0]),
        "comparator-pulse": (_sample(11, noise.STREAM_COMPARATOR)[0],
                             _sample(11, noise.STREAM_PULSE)[0]),
        "seed0-seed1": (_sample(0, 1)[0], _sample(1, 1)[0]),
    }
    for name, (a, b) in pairs.items():
        r = np.corrcoef(a, b)[0, 1]
        assert abs(r) < Z / math.sqrt(a.size), (name, r)


def test_single_normals_interleave_the_pairs():
    """The streams of one normal per sample (comparator, pulse): z₁ of pair ⌊n/2⌋ for even
    n, z₂ for odd n — standard normal and serially uncorrelated like the pairs."""
    key = np.uint64(noise.stream_key(4, noise.STREAM_PULSE))
    z1, z2 = noise.normal_pairs(key, np.arange(500))
    single = noise.single_normals(key, np.arange(1000))
    assert single[0::2].tobytes() == z1.tobytes() and single[1::2].tobytes() == z2.tobytes()
    for lo, hi in ((0, 1000), (1, 2), (7, 999), (998, 1000)):
        assert noise.single_normal_run(key, lo, hi).tobytes() == single[lo:hi].tobytes()
    assert noise.normals(4, noise.STREAM_PULSE, np.arange(1000)).tobytes() == single.tobytes()
    z = noise.single_normals(key, np.arange(2 * N))
    assert stats.kstest(z, "norm").pvalue > 1e-5
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < Z / math.sqrt(z.size)


def test_stream_keys_are_distinct_and_seed_sensitive():
    keys = {noise.stream_key(seed, stream) for seed in range(64) for stream in
            [1, 2, *range(257, 357)]}
    assert len(keys) == 64 * 102
    # one flipped seed bit changes about half of the key's bits (the mixer's avalanche)
    flips = [bin(noise.stream_key(1 << b, 1) ^ noise.stream_key(0, 1)).count("1")
             for b in range(64)]
    assert 24 < np.mean(flips) < 40 and min(flips) > 12
