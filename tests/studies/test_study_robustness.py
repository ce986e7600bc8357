"""A study owns its folder, verifies its chunks and survives a failing environment.

The concurrent cases run the CLI in child processes of their own sessions (two studies at
once, a ``--resume`` beside a running study, a SIGKILL, a file size limit set by
``ulimit -f`` in a child shell); the chunk-damage cases flip every byte of a small chunk
file. References are a plain serial run of the same spec (bit-identical by design,
docs/design.md §4), never the code under test's own output after the damage.
"""

from __future__ import annotations

import io
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu.cli import run
from pdo_fmu.studies import study as study_module
from pdo_fmu.studies.spec import parse_spec
from pdo_fmu.studies.study import run_study

ROOT = Path(__file__).resolve().parents[2]
#: the lock file of a running study, as docs/robustness.md names it
LOCK_NAME = ".study.lock"

#: a study that runs for some seconds, one chunk per sample, γ ∈ [lo, hi]
SLOW_SPEC = """
[base]
n_modes = 2
f1 = 0.19
[vary.gamma]
dist = "uniform"
low = {lo}
high = {hi}
[run]
samples = {samples}
seed = 3
steps = {steps}
window = 2000
chunk = 1
"""


def slow_spec(tmp_path: Path, name: str, lo: float = 0.001, hi: float = 0.002,
              samples: int = 12, steps: int = 150_000) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(SLOW_SPEC.format(lo=lo, hi=hi, samples=samples, steps=steps))
    return path


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "pdo_fmu.cli", *args]


def start(*args: str) -> subprocess.Popen:
    """The CLI in a session of its own (its process group is what a kill takes)."""
    return subprocess.Popen(cli(*args), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def wait_for(condition, proc: subprocess.Popen | None = None, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(("ended too early", proc.returncode, proc.communicate()))
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.02)


def chunks(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk_*.npz")) if (out / "chunks").is_dir() else []


def stop(proc: subprocess.Popen) -> None:
    """SIGKILL to the session of ``proc`` if it still runs; its pipes closed."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()


def load(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "samples.npz") as z:
        return {k: z[k] for k in z.files}


def assert_same(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


# --------------------------------------------------------------------------- ownership
def test_two_studies_on_one_folder_one_runs_the_other_is_refused_naming_it(tmp_path):
    # before: one died with FileNotFoundError (the other removed its temporary chunk), or
    # both ended 0 with the chunks of two specs mixed (a yield that was not its own)
    # started together: the two overlap (the winner holds the folder until its figures
    # are written), so the other is refused by the lock, never by a finished study.json
    a = slow_spec(tmp_path, "a", 0.001, 0.002, samples=4, steps=5 * 10**6)
    b = slow_spec(tmp_path, "b", 0.3, 0.6, samples=4, steps=5 * 10**6)
    out = tmp_path / "out"
    procs = [start("study", str(s), "--out", str(out), "--workers", "0", "--no-progress",
                   "--json") for s in (a, b)]  # started together
    try:
        results = [p.communicate(timeout=300) for p in procs]
    finally:
        for p in procs:
            stop(p)
    codes = [p.returncode for p in procs]
    assert sorted(codes) == [0, 2], (codes, results)
    winner = codes.index(0)
    err = results[1 - winner][1]
    assert re.search(r"error: --out = '.*' is invalid: a study is running in it \(pid "
                     rf"{procs[winner].pid} on ", err), err
    assert "internal error" not in err
    lo, hi = ((0.001, 0.002), (0.3, 0.6))[winner]
    gamma = load(out)["inputs"][:, 0]
    assert gamma.size == 4 and lo <= gamma.min() and gamma.max() <= hi  # its own samples
    ref = tmp_path / "ref"
    run_study((a, b)[winner], ref, workers=0, progress=False)
    assert_same(load(out), load(ref))
    assert not (out / LOCK_NAME).exists() and not temporaries(out)


def test_a_second_study_and_a_resume_beside_a_running_study_are_refused(tmp_path):
    # before: the --resume removed the running study's temporary chunk file and the
    # running study died (1-3 of 3 trials). The running study's first chunk is a run of
    # 10⁹ steps (tens of seconds): it still runs while both are refused, then Ctrl-C
    a = slow_spec(tmp_path, "a", samples=3, steps=10**9)
    out = tmp_path / "out"
    first = start("study", str(a), "--out", str(out), "--workers", "0", "--no-progress")
    try:
        wait_for(lambda: (out / LOCK_NAME).exists() and (out / "study.json").exists(), first)
        for extra in ([], ["--resume"]):
            r = subprocess.run(cli("study", str(a), "--out", str(out), "--workers", "0",
                                   "--no-progress", *extra), cwd=ROOT, capture_output=True,
                               text=True, timeout=120)
            assert r.returncode == 2, r.stderr
            assert f"a study is running in it (pid {first.pid} on {socket.gethostname()}" \
                in r.stderr, r.stderr
            assert "study " + str(a) in r.stderr  # the holder's command line
            assert first.poll() is None  # still running, untouched
        os.killpg(first.pid, signal.SIGINT)
        _, err = first.communicate(timeout=120)
        assert (first.returncode, err) == (130, "pdo-fmu study: interrupted; resume with "
                                                "--resume\n"), err
    finally:
        stop(first)
    assert (out / "study.json").exists() and not (out / LOCK_NAME).exists()
    assert not temporaries(out)


def test_the_lock_of_a_killed_study_is_stale_and_taken_over(tmp_path, capsys):
    a = slow_spec(tmp_path, "a")
    out = tmp_path / "out"
    proc = start("study", str(a), "--out", str(out), "--workers", "0", "--no-progress")
    try:
        wait_for(lambda: len(chunks(out)) >= 2, proc)
    finally:
        stop(proc)  # SIGKILL: no clean-up of its own
    held = json.loads((out / LOCK_NAME).read_text())
    assert held["pid"] == proc.pid and held["host"] == socket.gethostname()
    assert "study" in held["command"] and held["started"]
    done = len(chunks(out))
    assert run(["study", str(a), "--out", str(out), "--resume", "--workers", "0",
                "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"the lock of a study that is no longer running (pid {proc.pid} on" in err
    assert "stale; taken over" in err
    s = json.loads((out / "summary.json").read_text())
    assert s["run"]["chunks_resumed"] == done and s["n_samples"] == 12
    assert not (out / LOCK_NAME).exists() and not temporaries(out)


def test_a_study_never_writes_into_a_folder_of_other_results(tmp_path, capsys):
    # before: `study --out D` into a folder of a demo's results replaced its summary.json
    out = tmp_path / "results"
    assert run(["sweep", "--points", "3", "--steps", "2000", "--out", str(out)]) == 0
    (out / "summary.json").write_text('{"mine": true}\n')
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    spec = slow_spec(tmp_path, "a", samples=2, steps=2000)
    capsys.readouterr()
    for extra in ([], ["--resume"]):
        assert run(["study", str(spec), "--out", str(out), "--workers", "0",
                    "--no-progress", *extra]) == 2
        err = capsys.readouterr().err
        assert "allowed a new or empty folder, or the folder of a study" in err, err
        assert "summary.json" in err and "sweep.csv" in err
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # a study.json that is not a study's is not taken for one
    (out / "study.json").write_text("[1, 2]")
    assert run(["study", str(spec), "--out", str(out), "--workers", "0", "--no-progress",
                "--resume"]) == 2
    assert "its study.json is not a pdo-fmu study's" in capsys.readouterr().err


# --------------------------------------------------------------------------- chunks
def _small_study(tmp_path: Path):
    spec = {"base": {"n_modes": 1, "f1": 0.19},
            "vary": {"f1": {"dist": "normal", "sd": 0.01, "relative": True}},
            "run": {"samples": 3, "seed": 5, "steps": 300, "window": 100, "chunk": 2}}
    out = tmp_path / "small"
    run_study(spec, out, workers=0, progress=False)
    return parse_spec(spec), spec, out


def _members(data: bytes) -> dict[str, tuple[int, int]]:
    """Where each member's bytes (its .npy header and array) are in a zip file."""
    spans = {}
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for info in zf.infolist():
            h = info.header_offset  # local header: 30 bytes, then the name and the extra
            start = h + 30 + int.from_bytes(data[h + 26:h + 28], "little") + int.from_bytes(
                data[h + 28:h + 30], "little")
            spans[info.filename] = (start, start + info.compress_size)
    return spans


def test_every_byte_flip_of_a_chunk_is_recomputed_never_an_internal_error(tmp_path):
    # before: some flips ended in NotImplementedError, RuntimeError "encrypted", KeyError
    # 'inputs' (an internal error), others were accepted with changed numbers. A flip is
    # either refused (computed again) or in a byte no reader uses (the data unchanged)
    study, _, out = _small_study(tmp_path)
    path = chunks(out)[1]  # chunk 1: sample 2 alone
    good = path.read_bytes()
    ref = study_module._read_chunk(study, out, 1)
    assert ref is not None and 1000 < len(good) < 20_000
    content = {p for span in _members(good).values() for p in range(*span)}
    assert len(content) > len(good) // 2
    # a stated sample: every second byte position (each mask over a third of them: one
    # bit, the top bit, all bits), ~1400 flips of a 2.7 kB file
    for pos in range(0, len(good), 2):
        for mask in ((0x01, 0x80, 0xFF)[(pos // 2) % 3],):
            damaged = bytearray(good)
            damaged[pos] ^= mask
            path.write_bytes(bytes(damaged))
            got = study_module._read_chunk(study, out, 1)
            if got is not None:  # a byte no reader looks at (a local header's time stamp)
                assert pos not in content, pos
                assert sorted(got) == sorted(ref), pos
                for k in ref:
                    assert np.array_equal(got[k], ref[k], equal_nan=True), (pos, k)
    # the chunk of another spec or of another place (a copied file) does not verify either
    path.write_bytes(chunks(out)[0].read_bytes())
    assert study_module._read_chunk(study, out, 1) is None
    other = parse_spec({**{"base": {"n_modes": 1, "f1": 0.19}}, "vary": {"f1": {
        "dist": "normal", "sd": 0.01, "relative": True}}, "run": {
        "samples": 3, "seed": 6, "steps": 300, "window": 100, "chunk": 2}})
    path.write_bytes(good)
    assert study_module._read_chunk(study, out, 1) is not None
    assert study_module._read_chunk(other, out, 1) is None  # its spec hash differs


def test_resume_recomputes_flipped_chunks_and_ends_with_the_reference(tmp_path):
    study, spec, out = _small_study(tmp_path)
    ref = tmp_path / "ref"
    run_study(spec, ref, workers=0, progress=False)
    files = chunks(out)
    for k, member in ((0, "amplitude.npy"), (1, "inputs.npy")):  # a number in an array
        b = bytearray(files[k].read_bytes())
        b[_members(bytes(b))[member][1] - 3] ^= 0x10
        files[k].write_bytes(bytes(b))
    s = run_study(spec, out, workers=0, resume=True, progress=False)
    assert s["run"]["chunks_resumed"] == 0
    assert_same(load(out), load(ref))


# --------------------------------------------------------------------------- the environment
BIG_SPEC = SLOW_SPEC.format(lo=0.004, hi=0.006, samples=300, steps=300).replace(
    "window = 2000", "window = 100").replace("chunk = 1", "chunk = 50")


@pytest.mark.parametrize("limit_kib, fails", [(4, "chunk_000000.npz"), (20, "samples.csv"),
                                              (36, "failures.png")],
                         ids=["a chunk", "the table", "a figure"])
def test_a_full_disk_is_named_and_leaves_no_temporary_file(tmp_path, limit_kib, fails):
    # before: "internal error ... OSError: File too large", a truncated failures.png, and a
    # temporary file left behind. `ulimit -f` (KiB) in a child shell: EFBIG on the write
    # that crosses it (Python ignores SIGXFSZ)
    spec = tmp_path / "big.toml"
    spec.write_text(BIG_SPEC)
    out = tmp_path / "out"
    command = " ".join(cli("study", str(spec), "--out", str(out), "--workers", "0",
                           "--no-progress"))
    r = subprocess.run(["bash", "-c", f"ulimit -f {limit_kib}; exec {command}"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert re.search(r"pdo-fmu study: error: \S*" + re.escape(fails) + r": File too large "
                     r"\(EFBIG\)", r.stderr), r.stderr
    assert "internal error" not in r.stderr and not temporaries(out)
    assert not any(p.suffix == ".png" and p.stat().st_size == limit_kib * 1024
                   for p in out.iterdir())  # no figure cut at the limit
    assert run(["study", str(spec), "--out", str(out), "--workers", "0", "--no-progress",
                "--resume"]) == 0
    assert not temporaries(out) and not (out / LOCK_NAME).exists()
    ref = tmp_path / "ref"
    run_study(spec, ref, workers=0, progress=False)
    assert_same(load(out), load(ref))


def test_no_space_left_is_named_with_the_file(tmp_path, monkeypatch, capsys):
    import errno

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    spec = slow_spec(tmp_path, "a", samples=2, steps=2000)
    monkeypatch.setattr(np, "savez", full)
    out = tmp_path / "out"
    assert run(["study", str(spec), "--out", str(out), "--workers", "0", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert f"error: {out / 'chunks' / 'chunk_000000.npz'}: No space left on device (ENOSPC)" \
        in err, err
    assert not temporaries(out)


def _listener(send: bytes):
    """A TCP listener on a free port that sends ``send`` and then nothing, to everyone."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns: list[socket.socket] = []

    def serve() -> None:
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if send:
                c.sendall(send)

    threading.Thread(target=serve, daemon=True).start()
    return srv, conns


@pytest.mark.parametrize("send", [b"", b"\x01\x00\x00\x00\x00\x00\x00\x00" + b"\xff" * 8
                                  + b"HTTP/1.1 400\r\n\r\n"], ids=["silent", "garbage"])
def test_a_scheduler_address_where_something_else_listens_is_refused_in_time(tmp_path, send):
    # before: a listener that never answers made the study hang; garbage made dask
    # allocate exabytes (an internal MemoryError)
    srv, conns = _listener(send)
    try:
        spec = slow_spec(tmp_path, "a", samples=2, steps=2000)
        address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
        env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "3s"}
        t0 = time.monotonic()
        r = subprocess.run(cli("study", str(spec), "--out", str(tmp_path / "out"),
                               "--scheduler", address, "--no-progress"), cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=90)
        assert time.monotonic() - t0 < 60
    finally:
        srv.close()
        for c in conns:
            c.close()
    assert r.returncode == 2, r.stderr
    assert f"error: scheduler = '{address}' is invalid: allowed the address of a running " \
        "Dask scheduler" in r.stderr, r.stderr
    assert "internal error" not in r.stderr and "MemoryError" not in r.stderr


def test_workers_above_the_cpu_count_are_capped_with_a_note(tmp_path, monkeypatch, capsys):
    # before: --workers 64 started 64 processes on 2 CPUs (a 20-sample study: 152 s, not 1.6)
    import dask.distributed

    started: list[int] = []

    class Stop(Exception):
        pass

    def cluster(*args, n_workers, **kwargs):
        started.append(n_workers)
        raise Stop

    monkeypatch.setattr(dask.distributed, "LocalCluster", cluster)
    spec = slow_spec(tmp_path, "a", samples=2, steps=2000)
    with pytest.raises(Stop):
        run_study(spec, tmp_path / "out", workers=64, progress=False)
    cpus = study_module.default_workers()
    assert started == [cpus]
    assert f"note: workers = 64 is more than the {cpus} CPUs" in capsys.readouterr().err


# --------------------------------------------------------------------------- degenerate specs
@pytest.mark.parametrize("vary", ['[vary.f1]\ndist = "normal"\nsd = 0.01\nrelative = true',
                                  "[vary.L]\ngrid = [1]"], ids=["one sample", "one-value grid"])
def test_a_study_of_one_sample_reports_what_is_not_defined(tmp_path, vary, capsys):
    # before: the files were written, then an internal error (a None statistic formatted)
    spec = tmp_path / "one.toml"
    spec.write_text(f"[base]\nn_modes = 2\nf1 = 0.19\n{vary}\n[run]\nsamples = 1\nseed = 3\n"
                    "steps = 2000\nwindow = 500\n")
    assert run(["study", str(spec), "--out", str(tmp_path / "o"), "--workers", "0",
                "--no-progress", "--json"]) == 0
    out = capsys.readouterr().out
    s = json.loads(out.strip().splitlines()[-1])
    q = s["parameters"][0]
    assert s["n_samples"] == 1 and q["spearman_with_failure"] is None
    assert q["yield_below_median"] is None  # no sample below the median of one
    assert re.search(r"Spearman with failure -, yield below/above median -/1\.000", out), out


def test_a_deeply_nested_valid_toml_spec_is_a_clear_error(tmp_path, capsys):
    # before: RecursionError (an internal error)
    spec = tmp_path / "deep.toml"
    spec.write_text("[base]\nn_modes = 2\nx = " + "[" * 5000 + "]" * 5000 + "\n[run]\n"
                    "samples = 2\n")
    assert run(["study", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert f"SPEC = '{spec}' is invalid: allowed a TOML file of arrays and tables nested a " \
        "few levels deep" in err, err
