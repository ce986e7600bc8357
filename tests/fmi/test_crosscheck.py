"""The FMI cross-check reference files of pdo_fmu.fmi.crosscheck for any loop parameters:
the reference columns follow M, the ReadMe states the actual parameters (and says "the
paper's Fig. 4 case" only for that case), and each FMU replayed alone with fmpy from its
files and the parameters its ReadMe lists reproduces its reference."""

import numpy as np
import pytest

from pdo_fmu import PDOParams
from pdo_fmu.fmi.crosscheck import beam_ref, is_fig4_case
from pdo_fmu.physics.params import paper_params
from tests.harness.isolated import run_isolated


def test_the_fig4_case_is_the_papers():
    assert is_fig4_case(paper_params(0.19)) and is_fig4_case(PDOParams())
    assert not is_fig4_case(paper_params(0.024))  # Fig. 5
    assert not is_fig4_case(PDOParams(gamma=0.01)) and not is_fig4_case(PDOParams(L=1))
    assert not is_fig4_case(PDOParams(n_modes=1)) and not is_fig4_case(PDOParams(xi_s=0.5))
    assert not is_fig4_case(PDOParams(F0=2e-3)) and not is_fig4_case(PDOParams(b_pre=1))


def test_reference_columns_follow_the_mode_count():
    assert beam_ref(1) == ("y", "u_tip", "x[1]", "v[1]", "energy")
    assert beam_ref(2) == beam_ref(5) == ("y", "u_tip", "x[1]", "x[2]", "v[1]", "v[2]",
                                          "energy")


def _replay_matches(case):
    for model, r in case.items():
        ref, got = r["ref"], r["got"]
        assert len(got["time"]) == len(ref["time"]), model
        for name in r["ref_names"][1:]:
            if name == "b":  # direct feedthrough: fmpy's b of row n+1 is sgn(y_n)
                assert np.array_equal(np.array(got["b"])[1:], np.array(ref["b"])[:-1])
                continue
            diff = np.max(np.abs(np.array(got[name]) - np.array(ref[name])))
            assert diff <= 1e-12 * np.max(np.abs(ref[name])), (model, name, diff)


@pytest.mark.parametrize("n_modes", [1, 3])
def test_other_loops_get_their_columns_and_their_parameters_in_the_readme(
        fmu_dirs, tmp_path, n_modes):
    built = fmu_dirs(n_modes)
    kwargs = dict(n_modes=n_modes, gamma=0.02, f1=0.3, L=2, sigma=-1, xi_s=0.8, F0=2e-3,
                  b_pre=1, x0=[1e-3] + [0.0] * (n_modes - 1))
    case = run_isolated("tests.cases.fmu_cases:crosscheck_and_replay",
                        str(tmp_path), str(built.beam),
                        str(built.controller), 200, kwargs)
    beam, ctrl = case["ModalBeam"], case["PulseController"]
    assert beam["ref_names"] == ["time", *beam_ref(n_modes)]
    assert ctrl["ref_names"] == ["time", "impulse", "b"]
    for r in (beam, ctrl):
        text = r["readme"]
        assert "Fig. 4" not in text
        for stated in (f"M = {n_modes}", "gamma = 0.02", "f1 = 0.3", "L = 2", "sigma = -1",
                       "xi_s = 0.8", "F0 = 0.002", "b_pre = 1", "200 sampling periods"):
            assert stated in text, (stated, text)
    assert beam["starts"] == {**{f"gamma[{i + 1}]": 0.02 for i in range(n_modes)}, "xi_s": 0.8}
    assert set(ctrl["starts"]) == {"Ts", "L", "sigma", "F0", "b_pre"}
    assert ctrl["starts"]["Ts"] == PDOParams(**kwargs).Ts
    _replay_matches(case)


def test_the_default_run_says_it_is_the_fig4_case(python_fmus, tmp_path):
    built = python_fmus(2)
    case = run_isolated("tests.cases.fmu_cases:crosscheck_and_replay",
                        str(tmp_path), str(built.beam),
                        str(built.controller), 100, {})
    for r in case.values():
        assert "for the paper's Fig. 4 case (M = 2, gamma = 0.005, f1 = 0.19" in r["readme"]
        assert "keep their start values in this run" in r["readme"] and r["starts"] == {}
    _replay_matches(case)
