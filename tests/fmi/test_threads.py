"""Instances stepped concurrently from several threads stay independent (issue #10)."""

from pdo_fmu import PDOParams, iterate_map
from tests.harness.isolated import run_isolated

CASES = [dict(f1=0.19), dict(f1=0.024, x0=(0.0, 0.0)), dict(f1=0.31, sigma=-1, L=1),
         dict(f1=0.11, xi_s=0.7, b_pre=1)]


def test_closed_loops_in_threads_give_the_maps_bits(fmu_dirs):
    built = fmu_dirs(2)
    n = 400
    got = run_isolated("tests.cases.thread_cases:loops_in_threads",
                       str(built.beam), str(built.controller),
                       CASES, n)
    for case, bits in zip(CASES, got, strict=True):
        # the reference: the closed-form map of eq. (13), same parameters
        assert bits == iterate_map(PDOParams(**case), n).bits.tolist(), case
