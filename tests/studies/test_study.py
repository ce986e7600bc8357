"""Design studies on Dask: the spec, determinism, resume, killed workers.

References are independent of the code under test: the amplitudes of a sample are
recomputed with the single-trajectory map (``iterate_map``, a different code path from
the batch map the study runs) and ``steady_amplitude``; the Wilson interval and the
Spearman correlation are checked against textbook values and scipy.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu.studies.spec import SpecError, parse_spec
from pdo_fmu.studies.study import run_study, spearman, wilson_interval

ROOT = Path(__file__).resolve().parents[2]

#: a tiny dimensionless study: 3 varied parameters (normal, uniform, lognormal) and a grid
SPEC = {
    "base": {"n_modes": 2, "gamma": 0.005, "f1": 0.19, "xi_a": 0.95, "xi_s": 0.97,
             "F0": 1e-3},
    "vary": {
        "f1": {"dist": "normal", "sd": 0.05, "relative": True, "truncate": [0.15, 0.23]},
        "xi_a": {"dist": "uniform", "half_width": 0.02},
        "gamma": {"dist": "lognormal", "sd": 0.3},
        "L": {"grid": [0, 1]},
    },
    "run": {"samples": 9, "seed": 11, "steps": 3000, "window": 800, "chunk": 4},
    "criterion": {"mode": 1, "amplitude": [0.3, 0.42]},
}


def spec(**changes: dict) -> dict:
    """SPEC with some tables updated (a deep copy)."""
    s = copy.deepcopy(SPEC)
    for table, values in changes.items():
        s.setdefault(table, {}).update(values)
    return s


def load(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "samples.npz") as z:
        return {k: z[k] for k in z.files}


def assert_same(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        if a[k].dtype.kind == "f":
            assert np.array_equal(a[k], b[k], equal_nan=True), k
        else:
            assert np.array_equal(a[k], b[k]), k


# --------------------------------------------------------------------------- the spec
def _set(d: dict, path: str, value: object) -> dict:
    *head, last = path.split(".")
    for k in head:
        d = d.setdefault(k, {})
    if value is _DELETE:
        del d[last]
    else:
        d[last] = value
    return d


_DELETE = object()

SI_BASE = {"n_modes": 2, "length": 200e-6, "width": 20e-6, "thickness": 2e-6, "E": 169e9,
           "density": 2330.0, "Q": 1000.0, "fs": 2.6e6, "impulse": 9.1654e-15}

MISTAKES = [
    # (key path set, value, the key the error must name, a word of what is allowed)
    ("runs", {}, "runs", "unknown key"),
    ("base.gama", 0.01, "base.gama", "unknown key"),
    ("base.f1", "0.19", "base.f1", "number"),
    ("base.xi_s", 1.5, "base.xi_s", "0 < xi_s <= 1"),
    ("base.L", 1.5, "base.L", "integer"),
    ("base.gamma", [0.1, 0.2, 0.3], "base.gamma", "n_modes = 2"),
    ("vary.f1.sd", _DELETE, "vary.f1.sd", "required"),
    ("vary.f1.half_width", 0.1, "vary.f1.half_width", "unknown key"),
    ("vary.f1.sd", -0.05, "vary.f1.sd", "sd > 0"),
    ("vary.f1.truncate", [0.2, 0.23], "vary.f1.truncate", "around the nominal"),
    ("vary.f1.truncate", [0.23, 0.15], "vary.f1.truncate", "lo < hi"),
    ("vary.f1.dist", "cauchy", "vary.f1.dist", "'normal'"),
    ("vary.xi_a", {"dist": "normal", "sd": 0.02}, "vary.xi_a.truncate", "truncation"),
    ("vary.xi_a", {"dist": "normal", "sd": 0.01, "truncate": [0.9, 1.1]},
     "vary.xi_a.truncate", "0 < xi_a <= 1"),
    ("vary.xi_a", {"dist": "uniform", "half_width": 0.1}, "vary.xi_a.half_width",
     "0 < xi_a <= 1"),
    ("vary.xi_a", {"dist": "uniform", "low": 0.9}, "vary.xi_a.high", "low and high"),
    ("vary.offset", {"dist": "normal", "sd": 0.1, "relative": True},
     "vary.offset.relative", "nominal offset is 0"),
    ("vary.thickness", {"dist": "normal", "sd": 0.02}, "vary.thickness", "unknown parameter"),
    ("vary.n_modes", {"grid": [1, 2]}, "vary.n_modes", "unknown parameter"),
    ("vary.L", {"dist": "normal", "sd": 1.0}, "vary.L", "grid"),
    ("vary.L", {"grid": [0, 1.5]}, "vary.L.grid[1]", "integer"),
    ("vary.L", {"grid": []}, "vary.L.grid", "non-empty"),
    ("vary.Ts", {"dist": "normal", "sd": 0.01}, "vary.Ts", "rate the base gives"),
    ("run.samples", 0, "run.samples", "1 <= samples"),
    ("run.samples", 10**7, "run.samples", "samples <= 5000000"),
    ("run.samples", _DELETE, "run.samples", "required"),
    ("run.seed", -1, "run.seed", "0 <= seed"),
    ("run.window", 5000, "run.window", "window <= 3001"),
    ("run.chunk", 0, "run.chunk", "1 <= chunk"),
    ("engine.kind", "spice", "engine.kind", "'map'"),
    ("engine.backend", "native", "engine.backend", "kind = 'fmu'"),
    ("engine.threads", 4, "engine.threads", "unknown key"),
    ("criterion.mode", 3, "criterion.mode", "mode <= 2"),
    ("criterion.state", "dancing", "criterion.state", "'oscillating'"),
    ("criterion.amplitude", [0.5, 0.4], "criterion.amplitude", "lo < hi"),
    ("criterion.amplitude_m", [1e-6, 2e-6], "criterion.amplitude_m", "SI beam"),
    ("criterion.colour", "red", "criterion.colour", "unknown key"),
]


@pytest.mark.parametrize("path, value, key, allowed", MISTAKES,
                         ids=[f"{m[0]}={m[1]!r}"[:40] for m in MISTAKES])
def test_each_mistake_is_refused_naming_its_key(path, value, key, allowed):
    s = spec()
    _set(s, path, value)
    with pytest.raises(SpecError) as err:
        parse_spec(s)
    assert err.value.key == key
    text = str(err.value)
    assert text.startswith(f"{key} = "), text
    assert "is invalid: allowed" in text and allowed in text, text
    if value is not _DELETE and not isinstance(value, dict):
        assert repr(value) in text or str(value) in text, text


def test_a_distribution_outside_the_limit_shows_the_spec_value_and_the_end():
    # xi_a = 0.95 +- 0.1: the error names half_width with the value the spec gives (0.1),
    # the end it leads to (1.05) in the text - not the end as if it were the key's value
    s = spec()
    s["vary"]["xi_a"] = {"dist": "uniform", "half_width": 0.1}
    with pytest.raises(SpecError) as err:
        parse_spec(s)
    text = str(err.value)
    assert text.startswith("vary.xi_a.half_width = 0.1 is invalid: allowed"), text
    assert "upper end 1.05" in text, text


ENGINE_MISTAKES = [
    ({"kind": "fmu", "backend": "java"}, "engine.backend", "'native'"),
    ({"kind": "fmu", "fmi": 4}, "engine.fmi", "2 or 3"),
    ({"kind": "fmu", "backend": "pythonfmu", "fmi": 3}, "engine.backend", "native only"),
    ({"kind": "fmu", "clocks": True}, "engine.clocks", "FMI 3.0"),
    ({"kind": "fmu", "clocks": "yes"}, "engine.clocks", "true or false"),
]


@pytest.mark.parametrize("engine, key, allowed", ENGINE_MISTAKES)
def test_engine_options_that_do_not_exist_are_refused(engine, key, allowed):
    s = spec()
    s["engine"] = engine
    with pytest.raises(SpecError, match=allowed) as err:
        parse_spec(s)
    assert err.value.key == key


def test_criteria_that_cannot_be_evaluated_are_refused():
    for crit, key in (({"state": "latched", "mode": 1}, "criterion.mode"),
                      ({"amplitude": [0.1, 0.2]}, "criterion.amplitude"),
                      ({"mode": 1, "amplitude": [-0.1, 0.2]}, "criterion.amplitude")):
        s = spec()
        s["criterion"] = crit
        with pytest.raises(SpecError) as err:
            parse_spec(s)
        assert err.value.key == key, crit


def test_si_spec_mistakes():
    good = {"base": dict(SI_BASE), "vary": {"thickness": {"dist": "normal", "sd": 0.02,
                                                          "relative": True}},
            "run": {"samples": 4, "steps": 100},
            "criterion": {"mode": 1, "amplitude_m": [1e-6, 3e-6]}}
    study = parse_spec(good)
    assert study.si and study.params().n_modes == 2
    for path, value, key in (("base.gamma", 0.01, "base.gamma"),
                             ("base.fs", _DELETE, "base.fs"),
                             ("base.c", 1e-6, "base.Q"),
                             ("base.density", -1.0, "base.density"),
                             ("vary.Q", {"dist": "lognormal", "sd": 0}, "vary.Q.sd"),
                             ("vary.f1", {"dist": "normal", "sd": 0.01}, "vary.f1"),
                             ("criterion.amplitude", [0.1, 0.2], "criterion.amplitude_m")):
        s = copy.deepcopy(good)
        _set(s, path, value)
        with pytest.raises(SpecError) as err:
            parse_spec(s)
        assert err.value.key == key, (path, str(err.value))


def test_toml_text_and_a_sample_that_gives_no_valid_loop(tmp_path):
    # each parameter is within its range, but some drawn fs make the pulse longer than 1/fs:
    # refused before anything runs (no chunk folder), naming the varied keys and the sample
    text = """
[base]
length = 2e-4
width = 2e-5
thickness = 2e-6
E = 169e9
density = 2330.0
Q = 1000.0
fs = 2.6e6
force = 1e-9
pulse_duration = 3.8e-7
[vary.fs]
dist = "uniform"
low = 2.0e6
high = 3.0e6
[run]
samples = 50
steps = 100
"""
    study = parse_spec(text)
    with pytest.raises(SpecError, match=r"^vary = \{fs = .*sample \d+ gives pulse_duration"):
        run_study(study, tmp_path / "out", workers=0, progress=False)
    assert not (tmp_path / "out").exists()
    with pytest.raises(SpecError) as err:
        parse_spec("[base]\nn_modes = 2\n[run\n")
    assert err.value.key == "SPEC"


def test_example_spec_is_valid():
    from pdo_fmu.studies.spec import load_spec

    study = load_spec(ROOT / "examples" / "tolerance.toml")
    assert study.si and study.n_samples == 4000 and study.engine.kind == "map"
    assert set(study.names) == {"thickness", "E", "Q", "xi_a", "xi_s"}
    study.check_samples(range(200))


# --------------------------------------------------------------------------- the draws
def test_draws_depend_on_seed_index_and_name_only():
    study = parse_spec(spec(run={"samples": 60}))
    full = study.inputs(range(120))
    assert np.array_equal(study.inputs(range(37, 80)), full[37:80])
    assert np.array_equal(study.inputs([5, 3]), full[[5, 3]])
    # adding/removing another parameter does not change this one's draws
    fewer = copy.deepcopy(SPEC)
    del fewer["vary"]["xi_a"]
    other = parse_spec(fewer | {"run": dict(SPEC["run"], samples=60)}).inputs(range(120))
    assert np.array_equal(other[:, 0], full[:, 0])  # f1
    assert np.array_equal(other[:, 1], full[:, 2])  # gamma
    # the grid: sample i is grid point i // samples
    assert np.array_equal(full[:, 3], np.repeat([0.0, 1.0], 60))
    # another seed, other draws
    reseeded = parse_spec(spec(run={"samples": 60, "seed": 12})).inputs(range(120))
    assert not np.any(reseeded[:, 0] == full[:, 0])


def test_distributions_have_their_moments_and_bounds():
    s = {"base": {"n_modes": 1, "f1": 0.2, "xi_a": 0.9, "gamma": 0.01, "offset": 0.0},
         "vary": {"f1": {"dist": "normal", "sd": 0.03, "relative": True},
                  "xi_a": {"dist": "uniform", "half_width": 0.05},
                  "gamma": {"dist": "lognormal", "sd": 0.2},
                  "offset": {"dist": "normal", "sd": 1e-3, "truncate": [-1e-3, 5e-4]}},
         "run": {"samples": 4000, "steps": 10}}
    x = parse_spec(s).inputs(range(4000))
    f1, xi, g, off = x.T
    se = 1 / math.sqrt(4000)
    assert abs(f1.mean() - 0.2) < 4 * 0.006 * se and abs(f1.std() / 0.006 - 1) < 4 * se
    assert xi.min() >= 0.85 and xi.max() <= 0.95 and abs(xi.mean() - 0.9) < 4 * 0.029 * se
    assert abs(np.median(np.log(g / 0.01))) < 4 * 0.2 * se * 1.26
    assert abs(np.log(g).std() / 0.2 - 1) < 4 * se
    assert off.min() >= -1e-3 and off.max() <= 5e-4
    # truncated normal N(0, 1) on [-1, 0.5]: mean (phi(-1) - phi(0.5))/(Phi(0.5) - Phi(-1))
    phi = [math.exp(-t * t / 2) / math.sqrt(2 * math.pi) for t in (-1.0, 0.5)]
    cdf = [0.5 * (1 + math.erf(t / math.sqrt(2))) for t in (-1.0, 0.5)]
    mean = (phi[0] - phi[1]) / (cdf[1] - cdf[0]) * 1e-3
    assert abs(off.mean() - mean) < 4 * 1e-3 * se


# --------------------------------------------------------------------------- statistics
def test_wilson_interval_textbook_values():
    # Newcombe (1998), Table I: 0/10 -> (0, 0.2775); 5/10 -> (0.2366, 0.7634); 81/263
    assert np.allclose(wilson_interval(0, 10), (0.0, 0.2775), atol=5e-5)
    assert np.allclose(wilson_interval(5, 10), (0.2366, 0.7634), atol=5e-5)
    assert np.allclose(wilson_interval(81, 263), (0.2553, 0.3662), atol=5e-5)
    assert wilson_interval(10, 10)[1] == 1.0


def test_spearman_against_scipy():
    from scipy.stats import spearmanr

    rng = np.random.default_rng(0)
    x = rng.normal(size=200)
    y = (x + rng.normal(size=200) > 0.3).astype(float)  # ties, as pass/fail has
    assert spearman(x, y) == pytest.approx(spearmanr(x, y).statistic, rel=1e-12)
    assert spearman(x, np.ones(200)) is None


# --------------------------------------------------------------------------- running
def test_serial_results_against_the_single_trajectory_map(tmp_path):
    from pdo_fmu.physics.pdo_map import iterate_map
    from pdo_fmu.studies.analysis import loop_state, steady_amplitude

    s = run_study(spec(), tmp_path / "a", workers=0, progress=False)
    study = parse_spec(spec())
    data = load(tmp_path / "a")
    assert np.array_equal(data["index"], np.arange(18))
    for i in (0, 7, 13):
        p = study.params(data["inputs"][i])
        traj = iterate_map(p, study.steps)
        amp = steady_amplitude(traj.x, tail=study.window / (study.steps + 1))
        assert np.allclose(data["amplitude"][i], amp, rtol=1e-9, atol=1e-15)
        state = loop_state(amp, p.zeta, traj.bits[-study.window:])
        assert ("oscillating", "latched", "chattering")[data["state"][i]] == state
        dom = int(np.argmax(amp)) + 1 if state == "oscillating" else 0
        assert data["dominant"][i] == dom
        ok = state == "oscillating" and dom == 1 and 0.3 <= amp[0] <= 0.42
        assert bool(data["passed"][i]) == ok
        # the bit frequency: mode 1's sample ratio (in the band 0 ... 1/2) to the resolution
        assert data["f_bits"][i] == pytest.approx(p.f[0], abs=2 / 800)
    assert s["n_samples"] == 18 and s["n_passed"] == int(data["passed"].sum())
    assert s["yield_ci95"] == list(wilson_interval(s["n_passed"], 18))
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["ranking"] and set(summary["ranking"]) == {"f1", "xi_a", "gamma", "L"}
    rows = (tmp_path / "a" / "samples.csv").read_text().splitlines()
    assert rows[0].split(",")[:5] == ["index", "f1", "xi_a", "gamma", "L"]
    assert len(rows) == 19 and [int(r.split(",")[0]) for r in rows[1:]] == list(range(18))
    for name in ("yield.png", "histograms.png", "failures.png"):
        assert (tmp_path / "a" / name).stat().st_size > 1000


@pytest.mark.slow
def test_local_cluster_map_engine_is_bit_identical_to_serial(tmp_path):
    run_study(spec(), tmp_path / "serial", workers=0, progress=False)
    # another chunking and 2 worker processes: the same bits
    s = run_study(spec(run={"chunk": 3}), tmp_path / "dask", workers=2, progress=False)
    assert s["run"]["mode"] == "local cluster" and s["run"]["workers"] == 2
    assert s["run"]["chunks"] == 6
    assert_same(load(tmp_path / "serial"), load(tmp_path / "dask"))
    for name in ("samples.csv", "yield.png", "histograms.png", "failures.png"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


FMU_SPEC = {
    "base": {"n_modes": 2, "f1": 0.19, "gamma": 0.01, "xi_s": 0.95},
    "vary": {"xi_a": {"dist": "uniform", "low": 0.9, "high": 1.0},
             "sigma": {"grid": [1, -1]}},
    "run": {"samples": 3, "seed": 5, "steps": 300, "window": 100, "chunk": 2},
    "engine": {"kind": "fmu", "backend": "native", "fmi": 2},
    "criterion": {"state": "oscillating"},
}


@pytest.mark.slow
def test_local_cluster_fmu_engine_native_fmi2(tmp_path):
    s = run_study(FMU_SPEC, tmp_path / "dask", workers=2, progress=False)
    assert s["run"]["workers"] == 2 and s["n_samples"] == 6
    assert (tmp_path / "dask" / "fmus" / "ModalBeam.fmu").exists()
    run_study(FMU_SPEC, tmp_path / "serial", workers=0, progress=False)
    fmu = load(tmp_path / "dask")
    assert_same(fmu, load(tmp_path / "serial"))
    # the FMUs against the map engine on the same samples: the map to rounding
    mapped = copy.deepcopy(FMU_SPEC)
    mapped["engine"] = {"kind": "map"}
    run_study(mapped, tmp_path / "map", workers=0, progress=False)
    ref = load(tmp_path / "map")
    assert np.array_equal(fmu["inputs"], ref["inputs"])
    assert np.allclose(fmu["amplitude"], ref["amplitude"], rtol=1e-9, atol=1e-15)
    for k in ("state", "dominant", "passed", "f_bits"):
        assert np.array_equal(fmu[k], ref[k], equal_nan=True), k


def test_resume_refuses_another_spec_and_reuse_without_resume(tmp_path):
    run_study(spec(), tmp_path / "a", workers=0, progress=False)
    with pytest.raises(ValueError, match="--resume"):
        run_study(spec(), tmp_path / "a", workers=0, progress=False)
    with pytest.raises(SpecError) as err:
        run_study(spec(run={"seed": 12}), tmp_path / "a", workers=0, progress=False,
                  resume=True)
    assert err.value.key == "run.seed" and "12" in str(err.value) and "11" in str(err.value)
    with pytest.raises(SpecError) as err:
        changed = spec()
        changed["vary"]["f1"]["sd"] = 0.04
        run_study(changed, tmp_path / "a", workers=0, progress=False, resume=True)
    assert err.value.key == "vary.f1.sd"
    # the same spec: nothing recomputed
    s = run_study(spec(), tmp_path / "a", workers=0, progress=False, resume=True)
    assert s["run"]["chunks_resumed"] == s["run"]["chunks"] == 5


KILL_SPEC = """
[base]
n_modes = 2
f1 = 0.19
[vary.f1]
dist = "normal"
sd = 0.01
relative = true
[run]
samples = 14
seed = 3
steps = 40000
window = 5000
chunk = 1
"""


def _chunk_files(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk_*.npz")) if (out / "chunks").exists() else []


@pytest.mark.slow
def test_killed_study_resumes_with_every_sample_once(tmp_path, capsys):
    spec_file = tmp_path / "kill.toml"
    spec_file.write_text(KILL_SPEC)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "pdo_fmu.cli", "study", str(spec_file), "--out", str(out),
           "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(_chunk_files(out)) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
            assert proc.poll() is None, "the study ended before it was killed"
    finally:  # the CLI, its scheduler and worker processes: the session it started
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = _chunk_files(out)
    assert 3 <= len(done) < 14 and not (out / "samples.npz").exists()
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in done}
    from pdo_fmu.cli import run

    assert run(["study", str(spec_file), "--out", str(out), "--resume", "--workers", "0",
                "--no-progress"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["run"]["chunks_resumed"] == len(done) and s["n_samples"] == 14
    # finished chunks were not recomputed (the files are the same, untouched)
    assert all((out / "chunks" / n).stat().st_ino == ino
               and (out / "chunks" / n).stat().st_mtime_ns == mt
               for n, (ino, mt) in stamps.items())
    assert not list((out / "chunks").glob(".*"))
    ref = tmp_path / "ref"
    run_study(spec_file, ref, workers=0, progress=False)
    data = load(out)
    assert np.array_equal(data["index"], np.arange(14))
    assert_same(data, load(ref))


@pytest.mark.slow
def test_killed_worker_process_is_rescheduled(tmp_path):
    import logging

    from dask.distributed import Client, LocalCluster

    out = tmp_path / "worker"
    killed: list[int] = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster, set_as_default=False) as client:
        pids = list(client.run(os.getpid).values())
        assert len(pids) == 2

        def kill_one() -> None:
            deadline = time.monotonic() + 60
            while not _chunk_files(out) and time.monotonic() < deadline:
                time.sleep(0.01)
            os.kill(pids[0], signal.SIGKILL)  # a worker process this test started
            killed.append(len(_chunk_files(out)))

        spec_file = tmp_path / "kill.toml"
        spec_file.write_text(KILL_SPEC)
        t = threading.Thread(target=kill_one)
        t.start()
        s = run_study(spec_file, out, scheduler=cluster.scheduler_address, progress=False)
        t.join()
    assert killed and killed[0] < 14  # killed while the study ran
    assert s["run"]["mode"] == "scheduler" and s["n_samples"] == 14
    ref = tmp_path / "ref"
    run_study(spec_file, ref, workers=0, progress=False)
    data = load(out)
    assert np.array_equal(data["index"], np.arange(14))
    assert_same(data, load(ref))


@pytest.mark.parametrize("address", ["nonsense", "tcp://127.0.0.1:1"])
def test_a_scheduler_that_cannot_be_reached_is_refused_by_name(tmp_path, address):
    # before: "missing port number in address 'nonsense'" (no key), and for a closed port
    # an OSError the CLI reported as an internal error (a bug in pdo-fmu). The CLI in a
    # process of its own: one dask Client per process, as a user runs it (a second failing
    # Client in one process can trip over distributed's loop runner)
    spec_file = tmp_path / "s.toml"
    spec_file.write_text(KILL_SPEC)
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "study", str(spec_file),
                        "--out", str(tmp_path / "out"), "--scheduler", address,
                        "--no-progress"], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert re.search(r"error: scheduler = '" + re.escape(address) + r"' is invalid: allowed "
                     r"the address of a running Dask scheduler", r.stderr), r.stderr
    assert "internal error" not in r.stderr


def test_resume_recomputes_a_corrupted_chunk_file(tmp_path):
    # a chunk file cut short (or overwritten) is not a finished chunk: --resume computes it
    # again instead of stopping with numpy's BadZipFile (the old code: an internal error)
    spec_file = tmp_path / "s.toml"
    spec_file.write_text(KILL_SPEC.replace("steps = 40000", "steps = 2000")
                         .replace("window = 5000", "window = 500"))
    ref, out = tmp_path / "ref", tmp_path / "out"
    run_study(spec_file, ref, workers=0, progress=False)
    run_study(spec_file, out, workers=0, progress=False)
    files = _chunk_files(out)
    files[1].write_bytes(files[1].read_bytes()[:50])  # a zip header and nothing else
    files[2].write_bytes(b"not a chunk")
    s = run_study(spec_file, out, workers=0, resume=True, progress=False)
    assert s["run"]["chunks_resumed"] == len(files) - 2
    data = load(out)
    assert np.array_equal(data["index"], np.arange(14))
    assert_same(data, load(ref))


def test_cli_study_smoke(tmp_path, capsys):
    from pdo_fmu.cli import run

    spec_file = tmp_path / "s.toml"
    spec_file.write_text(KILL_SPEC.replace("steps = 40000", "steps = 2000")
                         .replace("window = 5000", "window = 500").replace("chunk = 1",
                                                                           "chunk = 5"))
    assert run(["study", str(spec_file), "--out", str(tmp_path / "o"), "--workers", "0",
                "--no-progress", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["command"] == "study" and summary["n_samples"] == 14
    assert any(line.startswith("14 samples (serial") for line in lines)
    # a bad spec: exit 2, the key named
    bad = tmp_path / "bad.toml"
    bad.write_text(KILL_SPEC.replace("sd = 0.01", "sd = -0.01"))
    assert run(["study", str(bad), "--out", str(tmp_path / "b"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "vary.f1.sd = -0.01 is invalid: allowed sd > 0" in err
    assert not _chunk_files(tmp_path / "b")
    # a used --out without --resume: exit 2
    assert run(["study", str(spec_file), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--resume" in capsys.readouterr().err
    out = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "study", "--help"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    for flag in ("--out", "--workers", "--scheduler", "--resume"):
        assert flag in out


@pytest.mark.slow
def test_an_invalid_sample_found_in_a_task_is_reported_with_its_key(tmp_path, monkeypatch):
    # beyond the samples checked up front, a task's own check raises the same SpecError,
    # across the process boundary of a Dask worker (picklable with its key)
    import pickle

    from pdo_fmu.studies import spec as spec_module

    err = SpecError("vary.f1.sd", -1.0, "sd > 0")
    back = pickle.loads(pickle.dumps(err))
    assert back.key == "vary.f1.sd" and str(back) == str(err)
    text = KILL_SPEC.replace("chunk = 1", "chunk = 7").replace(
        '[vary.f1]\ndist = "normal"\nsd = 0.01\nrelative = true',
        '[vary.xi_a]\ndist = "uniform"\nlow = 0.5\nhigh = 1.5')
    with pytest.raises(SpecError) as caught:  # high = 1.5 > 1: refused by the support check
        parse_spec(text)
    assert caught.value.key == "vary.xi_a.high"
    study = parse_spec(text.replace("high = 1.5", "high = 1.0"))
    object.__setattr__(study.varied[0], "high", 1.5)  # a loop the spec check cannot see
    monkeypatch.setattr(spec_module, "CHECKED_SAMPLES", 0)  # nothing checked up front
    with pytest.raises(SpecError, match=r"^vary = \{xi_a = 1\.\d+\}.*sample \d+ gives xi_a"):
        run_study(study, tmp_path / "o", workers=1, progress=False)


def test_a_lone_sample_in_its_batch_gives_the_same_bits_as_in_a_larger_batch(tmp_path):
    # numpy rounds a batch of one differently (an unfused complex multiply of a one-element
    # array for M = 1): chunks of one sample must still give the results of larger chunks
    s = spec(base={"n_modes": 1}, vary={"f1": SPEC["vary"]["f1"]},
             criterion={"mode": 1, "amplitude": [0.1, 1.0]})
    s.setdefault("run", {}).update(samples=5, steps=2000, window=500)
    one = dict(s, run=dict(s["run"], chunk=1))
    five = dict(s, run=dict(s["run"], chunk=5))
    run_study(one, tmp_path / "one", workers=0, progress=False)
    run_study(five, tmp_path / "five", workers=0, progress=False)
    assert_same(load(tmp_path / "one"), load(tmp_path / "five"))


def test_a_study_runs_while_the_dask_dashboard_port_is_taken(tmp_path):
    # dask's default dashboard port 8787 held by someone else (another study, a notebook's
    # cluster): the study's LocalCluster takes a free port instead of failing to start
    import socket

    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        holder.bind(("0.0.0.0", 8787))
        holder.listen(1)
    except OSError:
        pass  # already taken by another process: the same situation
    try:
        s = spec(run={"samples": 4, "chunk": 2})
        run_study(s, tmp_path / "out", workers=1, progress=False)
        index = load(tmp_path / "out")["index"]
        assert len(index) > 0 and np.array_equal(index, np.arange(len(index)))
    finally:
        holder.close()
