"""Two FMUs of one build, of two builds or of two pdo-fmu versions, in one process, any order."""

import pytest

from tests.harness.isolated import run_isolated


@pytest.fixture(scope="module")
def other_version(tmp_path_factory):
    """A pythonfmu build as another pdo-fmu version would make it (another bundle hash)."""
    return run_isolated(f"{__name__}:_build_as_version", str(tmp_path_factory.mktemp("v")))


def _build_as_version(out):
    import pdo_fmu
    from pdo_fmu.fmi import build_pythonfmu as build

    build.__version__ = "0.0.0+other"  # the version enters the bundle's hash
    built = build.build_fmus(out, 2)
    assert pdo_fmu.__version__ != build.__version__
    return str(built.beam), str(built.controller)


def test_beam_then_controller_after_the_beam_is_freed(python_fmus):
    b = python_fmus(2)
    names = run_isolated("tests.cases.bundling_cases:load_in_order",
                         [str(b.beam), str(b.controller)])
    assert names == ["ModalBeam", "PulseController"]


def test_any_order_of_one_build(python_fmus):
    b = python_fmus(2)
    seq = [b.controller, b.beam, b.beam, b.controller, b.controller, b.beam]
    names = run_isolated("tests.cases.bundling_cases:load_in_order", [str(p) for p in seq])
    assert names == ["PulseController", "ModalBeam", "ModalBeam", "PulseController",
                     "PulseController", "ModalBeam"]


def test_two_builds_and_two_versions_interleaved(python_fmus, other_version):
    b2, b3 = python_fmus(2), python_fmus(3)
    ob, oc = other_version
    seq = [b2.beam, b3.controller, ob, b3.beam, oc, b2.controller, ob]
    names = run_isolated("tests.cases.bundling_cases:load_in_order", [str(p) for p in seq])
    assert names == ["ModalBeam", "PulseController", "ModalBeam", "ModalBeam",
                     "PulseController", "PulseController", "ModalBeam"]


def test_simulate_fmu_on_each_in_turn(python_fmus):
    b = python_fmus(2)
    rows = run_isolated("tests.cases.bundling_cases:simulate_each",
                        [str(b.beam), str(b.controller)])
    assert rows == [101, 101]  # each DefaultExperiment: 100 sampling periods, step Ts
