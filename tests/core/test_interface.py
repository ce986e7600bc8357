"""The interface table (pdo_fmu.core.interface) and what is generated from it."""

from pathlib import Path

import pytest

from pdo_fmu import PDOParams
from pdo_fmu.core.interface import LOOP_MODELS, MODELS, TABLE, expand
from pdo_fmu.core.limits import DEFAULTS, FMU_NOISE_LIMITS, LIMITS, default_Ts
from pdo_fmu.fmi.interface import markdown_table, parameter_values, update_readme

# the variable tables live on the FMU page of the documentation site
PAGE = Path(__file__).resolve().parents[2] / "docs" / "fmus.md"


def test_docs_variable_tables_are_the_interface_table():
    text = PAGE.read_text()
    assert update_readme(text) == text, (
        "docs/fmus.md's variable tables differ from the interface table: run "
        "`.venv/bin/python -m pdo_fmu.fmi.interface docs/fmus.md`")


def test_docs_table_check_can_fail():
    text = PAGE.read_text()
    first = markdown_table("PulseController").splitlines()[2]
    assert first in text
    assert update_readme(text.replace(first, first.replace("fixed", "tunable"))) != text.replace(
        first, first.replace("fixed", "tunable"))


@pytest.mark.parametrize("m", [1, 2, 7])
def test_expanded_beam_variables_are_contiguous_per_array(m):
    names = [v.name for v in expand("ModalBeam", m)]
    # independent count: 3 scalar parameters (xi_s, xi_a, pulse_duration), 3 arrays of M
    # parameters (gamma, x0, xdot0), n_modes, impulse, y, u_tip, 3 arrays of M outputs,
    # 3 energies, 11 profile points, then the noise parameters kT and seed
    assert len(names) == 3 + 3 * m + 1 + 1 + 2 + 3 * m + 3 + 11 + 2
    assert names[-2:] == ["kT", "seed"]
    for base in ("gamma", "x0", "xdot0", "x", "xdot", "v"):
        refs = [names.index(f"{base}[{i + 1}]") for i in range(m)]
        assert refs == list(range(refs[0], refs[0] + m))
    assert [v.value_reference for v in expand("ModalBeam", m)] == list(range(len(names)))


def test_parameter_rows_are_pdoparams_fields_with_its_defaults():
    p = PDOParams()
    for model in LOOP_MODELS:
        for row in TABLE[model]:
            if row.causality != "parameter":
                continue
            assert row.limit in LIMITS or row.limit in FMU_NOISE_LIMITS, row.name
            start = row.start(p.n_modes) if callable(row.start) else row.start
            if row.name == "gamma":  # per mode in the FMUs: PDOParams' one γ for every mode
                assert start == (p.gamma,) * p.n_modes == (DEFAULTS["gamma"],) * p.n_modes
                continue
            if row.name == "pulse_duration":  # the FMUs' δ·Ts (docs/model.md §10.1)
                assert start == p.pulse_width * p.Ts == DEFAULTS["pulse_duration"]
                continue
            expected = getattr(p, row.name)
            assert start == expected, row.name
            if row.name in DEFAULTS:
                assert start == DEFAULTS[row.name]
    assert dict(parameter_values("PulseController", p))["Ts"] == default_Ts() == p.Ts
    # the read-out's rows: its own defaults, Ts that of the loop
    assert set(TABLE) - set(LOOP_MODELS) == {"FrequencyCounter"}
    counter = parameter_values("FrequencyCounter", p)
    assert counter == {"Ts": p.Ts, "gate": DEFAULTS["gate"], "estimator": DEFAULTS["estimator"]}


def test_parameter_values_by_fmi_name():
    p = PDOParams(n_modes=3, x0=(1.0, 2.0, 3.0), L=4, sigma=-1)
    beam = parameter_values("ModalBeam", p)
    assert beam["x0[3]"] == 3.0 and beam["xdot0[1]"] == 0.0 and "n_modes" not in beam
    assert parameter_values("PulseController", p)["L"] == 4


def test_unknown_model_is_refused_by_name():
    with pytest.raises(ValueError, match="model = 'Beam' is invalid: allowed one of ModalBeam"):
        expand("Beam", 2)


@pytest.mark.parametrize("m", [1, 3])
def test_model_description_is_the_table(fmu_dirs, m):
    from fmpy import read_model_description

    built = fmu_dirs(m)
    for model, path in (("ModalBeam", built.beam), ("PulseController", built.controller)):
        md = read_model_description(str(path))
        got = [(v.name, v.valueReference, v.type, v.causality, v.variability)
               for v in md.modelVariables]
        want = [(v.name, v.value_reference, v.row.type, v.row.causality, v.row.variability)
                for v in expand(model, m)]
        assert got == want
        starts = {v.name: v.start for v in md.modelVariables}
        units = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
        assert set(units.values()) == {"1"} and [u.name for u in md.unitDefinitions] == ["1"]
        descriptions = {v.name: v.description for v in md.modelVariables}
        for v in expand(model, m):
            if v.row.causality in ("parameter", "input"):
                assert float(starts[v.name]) == v.start, v.name
            assert descriptions[v.name] == v.description, v.name
        assert md.description == MODELS[model]


def test_every_parameter_row_is_a_cli_option():
    # the CLI's loop options are generated from the table: one per parameter row
    from pdo_fmu.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["map"]
    dests = {a.dest: a for a in sub._actions}
    assert "gate" not in dests and "estimator" not in dests  # the read-out's are no loop options
    for model in LOOP_MODELS:
        for row in TABLE[model]:
            if row.causality == "parameter":
                assert row.name in dests, row.name
                assert row.description.split(" ")[0] in (dests[row.name].help or "") or (
                    row.name == "Ts"), row.name


# ------------------------------------------------ the core models: built and read by table name
def test_every_parameter_row_is_a_keyword_of_its_core_model():
    import inspect

    from pdo_fmu.core.models import MODEL_TYPES

    for model, cls in MODEL_TYPES.items():
        keywords = set(inspect.signature(cls).parameters) - {"n_modes"}
        rows = {row.name for row in TABLE[model] if row.causality == "parameter"}
        assert keywords == rows, model


@pytest.mark.parametrize("m", [1, 3])
def test_core_models_are_built_from_every_parameter_value(m):
    from pdo_fmu.core.interface import parameter_starts
    from pdo_fmu.core.models import build_model

    starts = parameter_starts("ModalBeam", m)
    assert starts == {var.base: var.start for var in expand("ModalBeam", m)
                      if var.row.causality == "parameter" and var.index is None} | {
        base: [v.start for v in expand("ModalBeam", m) if v.base == base]
        for base in ("gamma", "x0", "xdot0")}
    # a value other than the start reaches the model for every parameter (none dropped)
    beam = build_model("ModalBeam", m, {**starts, "gamma": [0.01] * m, "xi_s": 0.7, "xi_a": 0.6,
                                        "x0": [2e-3] * m, "xdot0": [1e-4] * m,
                                        "pulse_duration": 0.05})
    assert (beam.n_modes, beam.gamma, beam.xi_s, beam.xi_a, beam.x, beam.xdot,
            beam.pulse_duration) == (m, [0.01] * m, 0.7, 0.6, [2e-3] * m, [1e-4] * m, 0.05)
    ctrl = build_model("PulseController", m, {"Ts": 0.5, "L": 2, "sigma": -1, "F0": 3e-3,
                                              "b_pre": 1, "offset": 1e-4})
    assert (ctrl.Ts, ctrl.L, ctrl.sigma, ctrl.F0, ctrl.b_pre, ctrl.offset) == (
        0.5, 2, -1, 3e-3, 1, 1e-4)
    with pytest.raises(ValueError, match="offset = 1e\\+300 is invalid"):
        build_model("PulseController", m, {**parameter_starts("PulseController"),
                                           "offset": 1e300})


def test_every_output_is_read_by_its_table_name():
    from pdo_fmu.core.interface import parameter_starts
    from pdo_fmu.core.limits import PROFILE_POINTS
    from pdo_fmu.core.models import build_model, output_reader
    from pdo_fmu.core.modes import mode_shapes

    m = 2
    starts = {**parameter_starts("ModalBeam", m), "x0": [3e-3, -1e-3], "xdot0": [2e-4, 5e-5]}
    beam = build_model("ModalBeam", m, starts)
    read = {var.name: output_reader("ModalBeam", var.base, var.index)(beam)
            for var in expand("ModalBeam", m) if var.row.causality == "output"}
    # independent: the deflection u(xi) = sum psi_i(xi) x_i of eq. (4)
    for k, xi in enumerate(PROFILE_POINTS):
        assert read[f"u[{k + 1}]"] == pytest.approx(float(mode_shapes(xi, m) @ [3e-3, -1e-3]),
                                                     rel=1e-13, abs=1e-18)
    assert read["x[2]"] == -1e-3 and read["xdot[1]"] == 2e-4 and read["y"] == beam.y
    assert read["v[2]"] == beam.v(1)

    class Holder:  # owner: the slaves read self.model.<output>
        model = beam

    assert output_reader("ModalBeam", "u", 10, owner="model")(Holder) == read["u[11]"]
    assert output_reader("ModalBeam", "x", 0, owner="model")(Holder) == 3e-3
    with pytest.raises(ValueError, match="output = 'gamma' is invalid for ModalBeam: allowed "
                       "one of y, u_tip, x, xdot, v, energy"):
        output_reader("ModalBeam", "gamma")


def test_the_native_output_starts_are_the_default_core_models_outputs():
    from pdo_fmu.core.beam import BeamModel
    from pdo_fmu.core.controller import PulseControllerModel
    from pdo_fmu.core.limits import default_x0, default_xdot0
    from pdo_fmu.fmi.interface import default_outputs

    beam = BeamModel(3, DEFAULTS["gamma"], DEFAULTS["xi_s"], DEFAULTS["xi_a"], default_x0(3),
                     default_xdot0(3), DEFAULTS["pulse_duration"])
    out = default_outputs("ModalBeam", 3)
    assert out["y"] == beam.y and out["v[3]"] == beam.v(2) and out["energy"] == beam.energy
    assert out["u[6]"] == beam.deflection_at(beam.psi_profile[5])
    ctrl = PulseControllerModel(default_Ts(), DEFAULTS["L"], DEFAULTS["sigma"], DEFAULTS["F0"],
                                DEFAULTS["b_pre"], DEFAULTS["offset"])
    assert default_outputs("PulseController", 3) == {"impulse": ctrl.impulse, "b": ctrl.b}
