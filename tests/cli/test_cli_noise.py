"""The noise options of pdo-fmu (docs/model.md §11): --kT, --temperature, --comparator-noise,
--pulse-noise, --seed on map, simulate, verify, sweep; the noise keys of a study spec."""

import json

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.cli import build_parser, run
from pdo_fmu.studies.spec import SpecError, parse_spec

NOISE = ["--kT", "1e-9", "--comparator-noise", "2e-5", "--pulse-noise", "0.05"]
SEED_MAX = 2**64 - 1
BEAM = ["--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
        "--density", "2330", "--Q", "1000", "--fs", "1e6", "--impulse", "1e-12"]


def _last_json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


@pytest.mark.parametrize("command", ["map", "simulate", "verify", "sweep"])
def test_every_loop_command_takes_the_noise_options(command):
    text = " ".join(build_parser().commands[command].format_help().split())
    for option in ("--kT", "--temperature", "--comparator-noise", "--pulse-noise", "--seed"):
        assert option in text, (command, option)
    assert "0 <= pulse_noise <= 1" in text and "(default 0)" in text


@pytest.mark.parametrize("seed", ["7", str(SEED_MAX)])
def test_map_with_noise_is_the_api_with_the_same_seed(tmp_path, capsys, seed):
    out = tmp_path / "t.csv"
    assert run(["map", *NOISE, "--seed", seed, "--steps", "400", "--csv", str(out),
                "--json"]) == 0
    summary = _last_json(capsys)
    assert summary["params"]["seed"] == int(seed)  # read exactly, not through a float
    data = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    ref = iterate_map(PDOParams(kT=1e-9, comparator_noise=2e-5, pulse_noise=0.05,
                                seed=int(seed)), 400)
    assert np.array_equal(data["b"], ref.bits) and np.array_equal(data["x[1]"], ref.x[:, 0])
    noise_free = iterate_map(PDOParams(), 400)
    assert not np.array_equal(ref.x, noise_free.x)  # the noise acts


def test_without_noise_options_map_gives_todays_bits(tmp_path):
    out = tmp_path / "t.csv"
    assert run(["map", "--steps", "300", "--seed", "99", "--csv", str(out)]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    ref = iterate_map(PDOParams(), 300)  # a seed alone draws nothing
    assert np.array_equal(data["b"], ref.bits) and np.array_equal(data["x[1]"], ref.x[:, 0])


def test_F0_zero_opens_the_loop(tmp_path):
    out = tmp_path / "t.csv"
    assert run(["map", "--F0", "0", "--steps", "200", "--csv", str(out)]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    p = PDOParams(F0=0.0)
    # the free damped oscillator from x0 at rest: x(t) = e^{-gt/2}(x0 cos wt + g x0/(2w) sin wt)
    t, g, w, x0 = p.Ts * np.arange(201), p.gamma, p.omega_d[0], 1e-3
    free = np.exp(-g * t / 2) * (x0 * np.cos(w * t) + g * x0 / (2 * w) * np.sin(w * t))
    assert np.allclose(data["x[1]"], free, rtol=0, atol=1e-14)


@pytest.mark.parametrize(("args", "needle"), [
    (["--kT=-1e-9"], "--kT = -1e-09 is invalid: allowed 0 <= --kT <= 1e+100"),
    (["--kT", "nan"], "--kT = nan is invalid: allowed 0 <= --kT <= 1e+100"),
    (["--comparator-noise", "inf"], "--comparator-noise = inf is invalid: allowed 0 <= "),
    (["--pulse-noise", "1.5"], "--pulse-noise = 1.5 is invalid: allowed 0 <= --pulse-noise <= 1"),
    (["--seed=-1"], f"--seed = -1 is invalid: allowed 0 <= --seed <= {SEED_MAX}"),
    (["--seed", str(2**64)], f"--seed = {2**64} is invalid: allowed 0 <= --seed <= {SEED_MAX}"),
    (["--temperature", "300"], "--temperature = 300.0 is invalid without a physical beam"),
    ([*BEAM, "--temperature", "300", "--kT", "1e-9"],
     "--kT = 1e-09 is invalid with --temperature = 300.0: allowed one of them"),
    ([*BEAM, "--temperature=-3"], "--temperature = -3.0 is invalid: allowed 0 <= "),
])
@pytest.mark.parametrize("command", ["map", "sweep"])
def test_bad_noise_values_exit_2_naming_option_value_and_range(capsys, tmp_path, command,
                                                                args, needle):
    assert run([command, *args, "--steps", "10", "--out", str(tmp_path)]
               if command == "sweep" else [command, *args, "--steps", "10"]) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.parametrize("text", ["1.5", "abc", "1e3"])
def test_a_seed_that_is_not_an_integer_is_an_argument_error(capsys, text):
    with pytest.raises(SystemExit) as exc:
        run(["map", "--seed", text])
    assert exc.value.code == 2
    assert f"argument --seed: {text!r} is invalid: allowed an integer 0" in capsys.readouterr().err


def test_temperature_gives_the_thermal_energy_of_the_physical_beam(capsys):
    assert run(["map", *BEAM, "--temperature", "300", "--steps", "50", "--json"]) == 0
    kT = _last_json(capsys)["params"]["kT"]
    # independent check, equipartition of mode 1 at the tip: <w_tip^2> = 0.9707 k_B T/k with
    # the static stiffness k = 3EI/l^3 (Butt & Jaschke 1995); the model's tip variance of
    # mode 1 is l^2 psi_1(1)^2 kT/Omega_1^4, psi_1(1) = 2, Omega_1 = 1.8751040687
    length, ei, kb_t = 200e-6, 169e9 * 20e-6 * (2e-6) ** 3 / 12, 1.380649e-23 * 300
    tip_var = length**2 * 4.0 * kT / 1.8751040687**4
    assert tip_var == pytest.approx(0.9707 * kb_t / (3 * ei / length**3), rel=2e-4)


@pytest.mark.parametrize("command", ["simulate", "verify"])
@pytest.mark.parametrize(("args", "needle"), [
    (["--seed", str(2**31)], f"--seed = {2**31} is invalid with the FMUs: allowed 0 <= --seed "
     f"<= {2**31 - 1}"),
    (["--F0", "0"], "--F0 = 0.0 is invalid with the FMUs: allowed 0 < F0"),
])
def test_the_fmu_commands_refuse_what_their_fmus_do_not_take(capsys, command, args, needle):
    assert run([command, *args, "--steps", "10"]) == 2
    assert needle in capsys.readouterr().err


def test_verify_with_noise_agrees_with_the_map_through_the_fmus(capsys):
    # the FMUs take the noise (docs/model.md §11.4): the same seed gives the map's bits
    status = run(["verify", "--kT", "1e-8", "--comparator-noise", "1e-3", "--pulse-noise",
                  "0.2", "--seed", "5", "--steps", "300", "--json"])
    summary = _last_json(capsys)
    assert status == 0 and summary["verification"]["bit_mismatches"] == 0, summary
    assert summary["params"]["comparator_noise"] == 1e-3 and summary["params"]["seed"] == 5


def test_sweep_passes_the_noise_on(tmp_path):
    outs = {}
    for name, extra in (("clean", []), ("noisy", ["--comparator-noise", "3e-4",
                                                   "--seed", "5"])):
        out = tmp_path / name
        assert run(["sweep", "--points", "2", "--steps", "3000", "--out", str(out),
                    *extra]) == 0
        outs[name] = np.load(out / "sweep.npz")
    clean, noisy = outs["clean"], outs["noisy"]
    assert any(not np.array_equal(clean[k], noisy[k]) for k in clean.files
               if clean[k].dtype.kind == "f" and k != "f1")


# --- study specs ---------------------------------------------------------------------------
_RUN = {"run": {"samples": 1, "steps": 100}}


def test_a_spec_takes_the_noise_keys():
    study = parse_spec({"base": {"kT": 1e-9, "comparator_noise": 1e-5, "pulse_noise": 0.1,
                                 "seed": SEED_MAX, "F0": 0.0}, **_RUN})
    p = study.params()
    assert (p.kT, p.comparator_noise, p.pulse_noise, p.seed, p.F0) == (
        1e-9, 1e-5, 0.1, SEED_MAX, 0.0)
    varied = parse_spec({"base": {"kT": 1e-9}, "vary": {"kT": {"grid": [0.0, 1e-8]}}, **_RUN})
    assert [p.kT for p in varied.sample_params(range(2), varied.inputs(range(2)))] == [0.0, 1e-8]


def test_an_fmu_study_takes_the_noise_with_a_32_bit_seed():
    study = parse_spec({"base": {"kT": 1e-9, "pulse_noise": 0.1, "seed": 2**31 - 1},
                        "engine": {"kind": "fmu"}, **_RUN})
    assert (study.params().kT, study.params().seed) == (1e-9, 2**31 - 1)


def test_a_spec_temperature_is_the_cli_temperature():
    base = {"length": 200e-6, "width": 20e-6, "thickness": 2e-6, "E": 169e9, "density": 2330.0,
            "Q": 1000.0, "fs": 1e6, "impulse": 1e-12, "temperature": 300.0}
    from pdo_fmu.physics.units import PhysicalBeam

    beam = PhysicalBeam(200e-6, 20e-6, 2e-6, 169e9, 2330.0, q_factor=1000.0)
    assert parse_spec({"base": base, **_RUN}).params().kT == beam.kT_from_temperature(300.0)


@pytest.mark.parametrize(("spec", "key", "needle"), [
    ({"base": {"kT": -1.0}}, "base.kT", "0 <= kT <= 1e+100"),
    ({"base": {"pulse_noise": 2.0}}, "base.pulse_noise", "0 <= pulse_noise <= 1"),
    ({"base": {"seed": 2**64}}, "base.seed", "0 <= seed <="),
    ({"base": {"seed": 1.5}}, "base.seed", "an integer"),
    ({"base": {"temperature": 300.0}}, "base.temperature", "a physical beam"),
    ({"base": {"seed": 3}, "vary": {"seed": {"grid": [1, 2]}}}, "vary.seed",
     "unknown parameter"),
    ({"base": {"seed": 2**31}, "engine": {"kind": "fmu"}}, "base.seed",
     f"0 <= seed <= {2**31 - 1} with engine.kind = 'fmu'"),
    ({"base": {"F0": 0.0}, "engine": {"kind": "fmu"}}, "base.F0", "engine.kind = 'fmu'"),
])
def test_a_spec_refuses_bad_noise_keys_naming_them(spec, key, needle):
    with pytest.raises(SpecError) as exc:
        parse_spec({**spec, **_RUN})
    assert str(exc.value).startswith(key) and needle in str(exc.value), str(exc.value)
