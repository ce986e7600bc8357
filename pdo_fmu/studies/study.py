"""Design studies at scale: Monte Carlo over tolerances and grids, on dask.distributed.

:func:`run_study` runs a validated spec (:mod:`pdo_fmu.studies.spec`) in tasks of
``run.chunk`` samples each:

* ``workers=None``: a :class:`dask.distributed.LocalCluster` of worker processes
  sized to the machine (one thread each); ``scheduler="tcp://HOST:PORT"``: an
  existing Dask cluster (its workers must import pdo_fmu and, for the FMU engine,
  see ``DIR/fmus``); ``workers=0``: serially, in this process.
* Each chunk's results are written atomically as it arrives
  (``DIR/chunks/chunk_000123.npz``: a temporary file, then :func:`os.replace`), with a
  header (format, spec hash, sample range) and a sha256 over its content, so an
  interrupted study continues with ``resume=True`` where it stopped: the spec must
  equal the stored one (``DIR/study.json``), finished chunks that verify are not
  recomputed (any other is), and the results are assembled only when every sample is
  there, each exactly once.
* The study owns ``DIR`` while it runs (``DIR/.study.lock``, :data:`LOCK_NAME`): a
  second study or resume there is refused naming the holder, a killed study's lock is
  taken over, and a new study refuses a folder holding files it did not write
  (docs/robustness.md, "What a study promises").
* A sample's result depends on (spec, sample index) only: its random draws on
  (seed, index, parameter name) (:class:`~pdo_fmu.studies.spec.Varied`), and the
  batch map treats every run of a batch on its own (elementwise operations; a chunk
  is split by the map's code path, L, δ > 0, y₀ ≠ 0, so no sample's path depends on
  its neighbours). So the results are bit-identical whatever the worker count, the
  chunking of the execution and a resume.

Per sample (docs/design.md §4): the amplitudes Aᵢ (half peak-to-peak of xᵢ over the
final ``window`` samples n = N − window + 1 … N), the loop state (:func:`~pdo_fmu.
studies.analysis.loop_state` on the bits of the same window), the dominant mode (0 =
none: the loop does not oscillate), the oscillation frequency read from the bits
(the peak of their Welch spectrum, :func:`~pdo_fmu.studies.bitstream.spectrum`, in
cycles per sample 0 … ½ — the alias of the oscillating mode's sample ratio fᵢ of
eq. (13)), and pass/fail against the criterion.

Results in ``DIR``: ``samples.csv`` and ``samples.npz`` (one row per sample, in index
order), ``summary.json`` (yield with its Wilson 95 % interval, the parameters ranked by
the Spearman rank correlation of their value with failure, yield below/above the
median of each), and the figures ``yield.png`` (yield vs each parameter),
``histograms.png`` and ``failures.png`` (the failures in the plane of the two most
influential parameters).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import logging
import math
import os
import signal
import socket
import sys
import time
import zipfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .files import atomic_write as _atomic_write
from .spec import STATES, SpecError, Study, load_spec, parse_spec

__all__ = ["run_study", "run_chunk", "wilson_interval", "spearman", "summarise",
           "default_workers", "StudyBusy", "OWNED", "LOCK_NAME"]

Array = NDArray[np.float64]
#: the format of DIR/study.json and of the chunk files (2: chunks carry their own check)
FORMAT = 2
#: the lock file of a running study (docs/robustness.md, "What a study promises")
LOCK_NAME = ".study.lock"
#: the names a study writes into its folder (anything else there is not the study's)
OWNED = ("study.json", "chunks", "fmus", "samples.csv", "samples.npz", "summary.json",
         "yield.png", "histograms.png", "failures.png", LOCK_NAME)
_Z95 = 1.959963984540054  # the 97.5 % quantile of the standard normal


# --------------------------------------------------------------------------- per sample
def _bit_frequency(bits: NDArray[Any]) -> float:
    """Peak of the bitstream's Welch spectrum, cycles per sample (NaN: too few or constant bits).

    The peak bin is refined by a parabola through it and its neighbours.
    """
    from .bitstream import spectrum

    b = np.asarray(bits, dtype=float)
    if b.size < 16 or np.all(b == b[0]):
        return math.nan
    freq, power = spectrum(b, segment=min(4096, b.size))
    k = int(np.argmax(power[1:])) + 1
    f = float(freq[k])
    if 1 <= k < power.size - 1:
        a, c, e = power[k - 1], power[k], power[k + 1]
        den = a - 2.0 * c + e
        if den < 0.0:
            f += 0.5 * float((a - e) / den) * float(freq[1] - freq[0])
    return f


def _classify(study: Study, rows: Array, params: list[Any], amp: Array,
              bits: list[NDArray[Any]]) -> dict[str, NDArray[Any]]:
    """State, dominant mode, bit frequency and pass/fail of simulated samples."""
    from .analysis import loop_state

    n = len(params)
    crit = study.criterion
    codes = {name: k for k, name in enumerate(STATES)}
    state = np.array([codes[loop_state(amp[j], params[j].zeta, bits[j])] for j in range(n)],
                     dtype=np.int8)
    dominant = np.where(state == codes["oscillating"], np.argmax(amp, axis=1) + 1, 0)
    f_bits = np.array([_bit_frequency(bits[j]) for j in range(n)])
    passed = state == codes[crit.state]
    if crit.mode is not None:
        passed &= dominant == crit.mode
        a = amp[:, crit.mode - 1]
        if crit.amplitude is not None:
            passed &= (a >= crit.amplitude[0]) & (a <= crit.amplitude[1])
        if crit.amplitude_m is not None:
            lengths = np.array([study.length_m(r) for r in rows])
            am = a * lengths
            passed &= (am >= crit.amplitude_m[0]) & (am <= crit.amplitude_m[1])
    out = {"state": state, "dominant": dominant.astype(np.int16), "f_bits": f_bits,
           "passed": passed, "f1": np.array([p.f1 for p in params])}
    if study.si:
        out["amplitude_m"] = amp * np.array([study.length_m(r) for r in rows])[:, None]
        out["f_bits_hz"] = f_bits * np.array([study.fs_hz(r) for r in rows])
    return out


def _map_chunk(study: Study, rows: Array, params: list[Any]
               ) -> tuple[Array, list[NDArray[Any]]]:
    """Amplitudes and window bits from the batch map, eq. (13), one batch per code path."""
    from ..physics.pdo_map import iterate_map_batch

    n, m = len(params), study.n_modes
    amp = np.empty((n, m))
    bits: list[NDArray[Any]] = [np.empty(0)] * n
    groups: dict[tuple[int, bool, bool], list[int]] = {}
    for j, p in enumerate(params):  # the batch map's code path depends on the whole batch
        groups.setdefault((p.L, p.pulse_width > 0.0, p.offset != 0.0), []).append(j)
    for members in groups.values():
        batch = [params[j] for j in members]
        # numpy rounds a batch of one differently from a batch of two or more (its complex
        # multiply of a one-element array is not fused; a one-column sum over many modes is
        # pairwise): a lone sample runs beside a copy of itself, so that its result is that
        # of any batch, whatever the chunking
        res = iterate_map_batch(batch * 2 if len(batch) == 1 else batch, study.steps,
                                window=study.window, bits_last=study.window)
        for col, j in enumerate(members):
            amp[j] = res.amplitude[col]
            bits[j] = res.bits_tail[:, col].copy()
    return amp, bits


def _fmu_chunk(study: Study, rows: Array, params: list[Any], fmus: tuple[str, str]
               ) -> tuple[Array, list[NDArray[Any]]]:
    """Amplitudes and window bits from one FMU co-simulation per sample (docs/design.md §3),
    by the compiled master where it is built (the fmpy master's results, bit for bit), the
    two files read and extracted once per chunk."""
    from ..fmi.compiled import reuse_extractions
    from ..fmi.master import cosimulate

    n, m, w = len(params), study.n_modes, study.window
    amp = np.empty((n, m))
    bits: list[NDArray[Any]] = []
    with reuse_extractions():
        for j, p in enumerate(params):
            res = cosimulate(p, study.steps, fmus[0], fmus[1])
            x = np.asarray(res.x)[res.samples()]  # rows at τ₀ … τ_N (before the impulse)
            b = np.asarray(res.b)[res.samples()]
            amp[j] = 0.5 * (x[-w:].max(axis=0) - x[-w:].min(axis=0))
            bits.append(b[-w:].astype(np.int8))
    assert amp.shape == (n, m)
    return amp, bits


def run_chunk(study: Study, k: int, fmus: tuple[str, str] | None = None) -> dict[str, Any]:
    """Simulate chunk ``k`` of a study (the task a worker runs); arrays, one row per sample."""
    idx = study.chunk_indices(k)
    rows = study.inputs(idx)
    params = study.sample_params(idx, rows)
    if study.engine.kind == "map":
        amp, bits = _map_chunk(study, rows, params)
    else:
        if fmus is None:
            raise ValueError("fmus = None is invalid for engine kind = 'fmu': allowed the "
                             "paths of the beam and controller FMUs")
        amp, bits = _fmu_chunk(study, rows, params, fmus)
    out = {"chunk": np.int64(k), "index": np.arange(idx.start, idx.stop, dtype=np.int64),
           "inputs": rows, "amplitude": amp}
    out.update(_classify(study, rows, params, amp, bits))
    return out


# --------------------------------------------------------------------------- statistics
def wilson_interval(k: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (default 95 %)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    # exact ends for 0/n and n/n (the formula gives them up to rounding)
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def _ranks(x: Array) -> Array:
    """Ranks 1 … n, ties averaged."""
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(1, x.size + 1)
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    sums = np.bincount(inverse, weights=ranks)
    return (sums / counts)[inverse]


def spearman(x: Array, y: Array) -> float | None:
    """Spearman rank correlation of x and y (None if either is constant)."""
    rx, ry = _ranks(x), _ranks(y)
    sx, sy = rx.std(), ry.std()
    if sx == 0.0 or sy == 0.0:
        return None
    return float(np.mean((rx - rx.mean()) * (ry - ry.mean())) / (sx * sy))


def summarise(study: Study, data: dict[str, NDArray[Any]]) -> dict[str, Any]:
    """Yield with its Wilson interval and the parameters ranked by their influence on failure."""
    passed = np.asarray(data["passed"], dtype=bool)
    n, k = passed.size, int(passed.sum())
    lo, hi = wilson_interval(k, n)
    params = []
    for col, v in enumerate(study.varied):
        x = data["inputs"][:, col]
        rho = spearman(x, (~passed).astype(float))
        med = float(np.median(x))
        below, above = passed[x < med], passed[x >= med]
        _, ys, _, _ = _binned_yield(x, passed, v.kind == "grid")
        params.append({
            "name": v.name, "distribution": v.describe(), "nominal": v.nominal,
            "min": float(x.min()), "max": float(x.max()),
            "spearman_with_failure": rho, "median": med,
            "yield_below_median": float(below.mean()) if below.size else None,
            "yield_at_or_above_median": float(above.mean()) if above.size else None,
            "yield_by_bin": ys.tolist(),
            "yield_range": float(ys.max() - ys.min()),
        })
    # influence: the spread of the yield over the deciles of the parameter (catches a
    # two-sided window, e.g. an amplitude band, that a rank correlation averages out);
    # ties by |Spearman|
    ranking = sorted(params, key=lambda q: (-q["yield_range"],
                                            -abs(q["spearman_with_failure"] or 0.0)))
    states = {s: int(np.sum(data["state"] == c)) for c, s in enumerate(STATES)}
    dom = {str(m): int(np.sum(data["dominant"] == m)) for m in range(1, study.n_modes + 1)}
    return {
        "n_samples": n, "n_passed": k, "yield": k / n, "yield_ci95": [lo, hi],
        "ci_method": "Wilson score, 95 %",
        "criterion": study.criterion.describe(),
        "parameters": params,
        "ranking": [q["name"] for q in ranking],
        "influence_measure": "ranked by yield_range, the largest minus the smallest yield "
                             "over the parameter's deciles (grid: its values); "
                             "spearman_with_failure: the rank correlation of the value with "
                             "failure (+: larger values fail more); yield below/above the "
                             "median",
        "states": states, "dominant_mode": dom,
        "engine": study.canonical["engine"], "steps": study.steps, "window": study.window,
        "seed": study.seed,
    }


# --------------------------------------------------------------------------- files
class StudyBusy(ValueError):
    """The study folder is held by another running study (its lock file names it)."""


def _chunk_path(out: Path, k: int) -> Path:
    return out / "chunks" / f"chunk_{k:06d}.npz"


def _spec_hash(study: Study) -> str:
    return hashlib.sha256(json.dumps(study.canonical, sort_keys=True).encode()).hexdigest()


def _digest(arrays: dict[str, Any], header: dict[str, Any]) -> str:
    """sha256 over a chunk's header and its arrays (names, dtypes, shapes, bytes)."""
    h = hashlib.sha256(json.dumps(header, sort_keys=True).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _chunk_header(study: Study, k: int) -> dict[str, Any]:
    idx = study.chunk_indices(k)
    return {"format": FORMAT, "spec_sha256": _spec_hash(study), "chunk": k,
            "start": idx.start, "stop": idx.stop}


def _write_chunk(study: Study, out: Path, res: dict[str, Any]) -> None:
    """The chunk's arrays and ``check``: its header (format, spec hash, sample range) and
    the sha256 over header and arrays, verified by :func:`_read_chunk`."""
    header = _chunk_header(study, int(res["chunk"]))
    check = json.dumps({**header, "sha256": _digest(res, header)})
    _atomic_write(_chunk_path(out, header["chunk"]),
                  lambda f: np.savez(f, **res, check=np.array(check.encode())))


#: a chunk file larger than this is not one of ours (a chunk of 10⁴ samples is ~1 MB)
_CHUNK_MAX_BYTES = 1 << 30


def _read_chunk(study: Study, out: Path, k: int) -> dict[str, NDArray[Any]] | None:
    """A finished chunk file that verifies, or None (missing, unreadable, another spec's or
    chunk's, or its content changed): computed again.

    The members are read whole first (zipfile checks their CRC-32), so a flipped byte is
    found before numpy parses a header from it; then the header and the sha256 over the
    arrays must match this study and chunk.
    """
    path = _chunk_path(out, k)
    try:
        if not path.is_file() or path.stat().st_size > _CHUNK_MAX_BYTES:
            return None
        with zipfile.ZipFile(path) as zf:
            raw = {}
            for info in zf.infolist():
                if info.file_size > _CHUNK_MAX_BYTES or not info.filename.endswith(".npy"):
                    return None
                raw[info.filename[:-4]] = zf.read(info)
        data = {name: np.lib.format.read_array(io.BytesIO(b), allow_pickle=False)
                for name, b in raw.items()}
        check = json.loads(bytes(data.pop("check")[()]).decode())
        header = _chunk_header(study, k)
        if ({key: check.get(key) for key in header} != header
                or check.get("sha256") != _digest(data, header)):
            return None
    except Exception:  # any damage (whatever the parser makes of it): not a finished chunk
        return None
    idx = study.chunk_indices(k)
    if not np.array_equal(data.get("index"), np.arange(idx.start, idx.stop)):
        return None
    return data


def _first_difference(a: Any, b: Any, path: str = "") -> tuple[str, Any, Any] | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            sub = f"{path}.{key}" if path else key
            if key not in a or key not in b:
                return sub, a.get(key), b.get(key)
            d = _first_difference(a[key], b[key], sub)
            if d:
                return d
        return None
    return None if a == b else (path, a, b)


def _foreign(out: Path) -> list[str]:
    """The entries of ``out`` a new study did not write: all but its lock, an empty
    chunks/ folder and its own temporary files (of a killed run)."""
    found = []
    for entry in sorted(out.iterdir()):
        name = entry.name
        if name == LOCK_NAME or _is_own_tmp(name):
            continue
        if name == "chunks" and entry.is_dir() and not any(entry.iterdir()):
            continue
        found.append(name)
    return found


def _is_own_tmp(name: str) -> bool:
    """A temporary file of :func:`_atomic_write` for one of the study's files."""
    parts = name.split(".")
    return (len(parts) >= 4 and parts[0] == "" and parts[-1] == "tmp" and parts[-2].isdigit()
            and ".".join(parts[1:-2]) in OWNED)


def _remove_stale_tmp(out: Path) -> None:
    """Temporary files of an interrupted or killed run (the lock is ours: none is in use)."""
    for folder in (out, out / "chunks"):
        if folder.is_dir():
            for stale in folder.glob(".*.tmp"):
                if folder != out or _is_own_tmp(stale.name):
                    stale.unlink(missing_ok=True)


def _prepare(study: Study, out: Path, resume: bool) -> bool:
    """DIR/study.json: written for a new study (returns True), compared with the spec on
    resume (returns False). A new study refuses a folder holding files it did not write."""
    meta = out / "study.json"
    _remove_stale_tmp(out)
    if meta.exists():
        try:
            stored = json.loads(meta.read_text())
            if not isinstance(stored, dict) or not isinstance(stored.get("spec"), dict):
                raise ValueError("no spec")
        except (OSError, ValueError, UnicodeDecodeError):
            raise ValueError(f"--out = {str(out)!r} is invalid: its study.json is not a "
                             "pdo-fmu study's; allowed a new or empty folder, or the folder "
                             "of a study") from None
        if not resume:
            raise ValueError(f"--out = {str(out)!r} is invalid: allowed a folder without a "
                             "study, or --resume to continue the one it holds")
        diff = _first_difference(study.canonical, stored.get("spec", {}))
        if diff:
            key, here, there = diff
            raise SpecError(key, here, f"the stored study's value {there!r} (--resume "
                            f"continues the spec in {meta}; another spec needs another --out)")
        (out / "chunks").mkdir(exist_ok=True)
        return False
    if (out / "chunks").is_dir() and any((out / "chunks").glob("chunk_*.npz")):
        raise ValueError(f"--out = {str(out)!r} is invalid: it holds chunk files but no "
                         "study.json")
    foreign = _foreign(out)
    if foreign:  # never replace a user's file (a demo's summary.json, say)
        shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise ValueError(f"--out = {str(out)!r} is invalid: allowed a new or empty folder, or "
                         f"the folder of a study (with --resume); it holds {len(foreign)} "
                         f"entr{'y' if len(foreign) == 1 else 'ies'} this study did not write "
                         f"({shown})")
    (out / "chunks").mkdir(exist_ok=True)
    meta_text = json.dumps({"format": FORMAT, "spec": study.canonical}, indent=1)
    _atomic_write(meta, lambda f: f.write(meta_text), mode="w")
    return True


def _discard(out: Path) -> None:
    """Undo a new study that failed before any chunk finished: nothing to resume, and a
    plain rerun must find a folder without a study (the study.json of this run and the
    empty chunks/ folder; run_study then removes ``out`` when it created it)."""
    (out / "study.json").unlink(missing_ok=True)
    with contextlib.suppress(OSError):  # not empty: someone else's files stay
        (out / "chunks").rmdir()


# --------------------------------------------------------------------------- the lock
def _lock_info() -> dict[str, Any]:
    return {"pid": os.getpid(), "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""}


def _holder(info: dict[str, Any]) -> str:
    return (f"pid {info.get('pid', '?')} on {info.get('host', '?')}, started "
            f"{info.get('started', '?')}: {info.get('command') or '?'}")


def _read_lock(fd: int) -> dict[str, Any]:
    try:
        info = json.loads(os.pread(fd, 65536, 0).decode())
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def _pid_running(pid: Any) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # someone else's process: it exists
        return True
    return True


def _try_lock(fd: int, info: dict[str, Any]) -> bool:
    """Take the lock on ``fd``: an flock (released by the kernel when its holder dies, also
    by SIGKILL); without fcntl, a lock whose holder on this host no longer runs is stale."""
    def by_pid() -> bool:
        return not (info.get("host") == socket.gethostname() and _pid_running(info.get("pid")))

    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return by_pid()
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:  # pragma: no cover - a file system without flock (ENOLCK)
        return by_pid()
    return True


@contextlib.contextmanager
def _study_lock(out: Path) -> Iterator[None]:
    """Hold ``out/.study.lock`` (holder pid, host, start time, command) while the block runs.

    A second study (or a ``--resume``) on the same folder is refused with
    :class:`StudyBusy` naming the holder; the lock of a study that was killed is stale
    and taken over, with a note on stderr.
    """
    path = out / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        previous = _read_lock(fd)
        if not _try_lock(fd, previous):
            for _ in range(40):  # the holder may not have written its name yet
                if previous:
                    break
                time.sleep(0.05)
                previous = _read_lock(fd)
            os.close(fd)
            raise StudyBusy(f"--out = {str(out)!r} is invalid: a study is running in it "
                            f"({_holder(previous)}; lock file {path}); allowed another --out, "
                            "or --resume once that study has ended")
        try:  # the holder may have ended and removed the file between open and lock
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    if previous.get("pid") not in (None, os.getpid()):
        print(f"note: --out {str(out)!r}: the lock of a study that is no longer running "
              f"({_holder(previous)}) is stale; taken over", file=sys.stderr)
    mine = json.dumps(_lock_info()).encode()
    os.ftruncate(fd, 0)
    os.pwrite(fd, mine, 0)
    os.fsync(fd)
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


def _token(study: Study) -> str:
    return hashlib.sha256(json.dumps(study.canonical, sort_keys=True).encode()).hexdigest()[:12]


def _build_fmus(study: Study, out: Path) -> tuple[str, str]:
    """The engine's FMUs, built once into DIR/fmus (kept for a resume)."""
    e = study.engine
    folder = out / "fmus"
    beam, ctrl = folder / "ModalBeam.fmu", folder / "PulseController.fmu"
    stamp = folder / "variant.json"
    want = {"backend": e.backend, "fmi": e.fmi, "clocks": e.clocks, "n_modes": study.n_modes}
    if not (beam.exists() and ctrl.exists() and stamp.exists()
            and json.loads(stamp.read_text()) == want):
        from ..fmi.builds import build

        built = build(folder, study.n_modes, backend=e.backend, fmi=e.fmi, clocks=e.clocks)
        beam, ctrl = Path(built.beam), Path(built.controller)
        stamp.write_text(json.dumps(want))
    return str(beam.resolve()), str(ctrl.resolve())


def default_workers() -> int:
    """Worker processes of the default LocalCluster: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the block runs (main thread only; elsewhere a no-op).

    Worker processes started inside inherit the ignored SIGINT (through exec, and
    Python and asyncio then leave it alone): Ctrl-C in a terminal reaches the whole
    process group, and the study's own process stops the cluster; the workers would
    each print a KeyboardInterrupt traceback of their own.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


#: How long the address given as ``scheduler`` has to answer as a Dask scheduler (s)
SCHEDULER_TIMEOUT_S = 10.0


def _not_a_scheduler(address: str, why: str) -> ValueError:
    return ValueError(f"scheduler = {address!r} is invalid: allowed the address of a running "
                      f"Dask scheduler, tcp://HOST:PORT ({why})")


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Ask ``address`` who it is, within ``timeout`` seconds (default
    :data:`SCHEDULER_TIMEOUT_S`, or dask's connect timeout if shorter), before dask's
    Client does.

    The Client waits without limit for a handshake that a silent listener never sends,
    and reads a garbage frame's length as an allocation (MemoryError); here either is a
    ValueError naming the address. Run in a thread of its own: any caller, also one
    inside an event loop.
    """
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    if timeout is None:
        import dask.config
        from dask.utils import parse_timedelta

        connect = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), "s")
        timeout = min(SCHEDULER_TIMEOUT_S, float(connect or SCHEDULER_TIMEOUT_S))

    def ask() -> Any:
        return asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))

    try:
        with ThreadPoolExecutor(1) as pool:
            info = pool.submit(ask).result()
    except TimeoutError:
        raise _not_a_scheduler(address, f"nothing answered as one within {timeout:g} s"
                               ) from None
    except Exception as err:  # garbage from the other side (a frame length allocated:
        # MemoryError), whatever the parser made of it
        raise _not_a_scheduler(address, f"{type(err).__name__}: {err}") from None
    kind = info.get("type") if isinstance(info, dict) else None
    if kind != "Scheduler":
        raise _not_a_scheduler(address, f"it answered as {kind or 'something else'!s}, not "
                               "as a scheduler")


def _execute(study: Study, todo: list[int], fmus: tuple[str, str] | None,
             workers: int | None, scheduler: str | None,
             on_result: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    """Run the chunks ``todo``: serially (workers = 0) or as dask tasks; each result to
    ``on_result`` as it arrives. Returns how it ran."""
    if workers == 0 and scheduler is None:
        for k in todo:
            on_result(run_chunk(study, k, fmus))
        return {"mode": "serial", "workers": 0}
    from dask.distributed import Client, LocalCluster, as_completed

    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            _probe_scheduler(scheduler)
            try:
                client = stack.enter_context(Client(scheduler, set_as_default=False,
                                                    timeout=SCHEDULER_TIMEOUT_S))
            except (OSError, ValueError, TypeError) as err:  # unreachable, or no address
                raise _not_a_scheduler(scheduler, f"{type(err).__name__}: {err}") from None
            how = {"mode": "scheduler", "scheduler": scheduler,
                   "workers": len(client.scheduler_info().get("workers", {}))}
        else:
            n = default_workers() if workers is None else workers
            with _sigint_ignored():  # inherited by the worker processes spawned here
                cluster = stack.enter_context(LocalCluster(
                    # ":0": the scheduler's HTTP server on a free port (None still takes
                    # 8787, and a second study or a notebook's cluster may hold it)
                    n_workers=n, threads_per_worker=1, processes=True,
                    dashboard_address=":0", silence_logs=logging.ERROR))
            client = stack.enter_context(Client(cluster, set_as_default=False))
            how = {"mode": "local cluster", "workers": n}
        token = _token(study)
        futures = [client.submit(run_chunk, study, k, fmus, key=f"pdo-study-{token}-{k}",
                                 pure=False) for k in todo]
        for fut in as_completed(futures, loop=client.loop):
            on_result(fut.result())
            fut.release()
    return how


# --------------------------------------------------------------------------- the study
def run_study(spec: str | Path | dict[str, Any] | Study, out: str | Path, *,
              workers: int | None = None, scheduler: str | None = None, resume: bool = False,
              progress: bool = True) -> dict[str, Any]:
    """Run a design study and write its results into ``out``.

    Parameters
    ----------
    spec : path, TOML text, dict or Study
        The study spec (:mod:`pdo_fmu.studies.spec`); a path is read, a str holding
        a ``[`` table and a newline is parsed as TOML text, a dict as parsed TOML.
    out : path
        Output folder (created): study.json, chunks/, samples.csv/npz, summary.json, PNGs.
    workers : int, optional
        Worker processes of a LocalCluster (default: the machine's CPUs; more than
        :func:`default_workers` are capped to it, with a note on stderr); 0 runs
        serially in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``) instead.
    resume : bool
        Continue the study stored in ``out`` (the spec must equal it); finished chunks
        are kept.
    progress : bool
        Show a tqdm bar (samples done, rate, ETA) on stderr.

    Returns
    -------
    dict
        The summary (as written to summary.json) with the output files.

    Raises
    ------
    SpecError
        A bad spec, an invalid sample, or on resume a spec that differs from the stored one.
    ValueError
        Bad arguments (``workers``, an ``out`` that holds another study without ``resume``,
        or files this study did not write); :class:`StudyBusy`: another study runs in
        ``out``.
    OSError
        A file that cannot be written (a full disk), naming it; finished chunks stay.
    """
    if isinstance(spec, Study):
        study = spec
    elif isinstance(spec, dict) or (isinstance(spec, str) and "[" in spec and "\n" in spec):
        study = parse_spec(spec)
    else:
        study = load_spec(spec)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or not 0 <= workers <= 1024):
        raise ValueError(f"workers = {workers!r} is invalid: allowed 0 <= workers <= 1024 "
                         "(0 = serial, in this process)")
    if scheduler is not None and workers is not None:
        raise ValueError(f"workers = {workers!r} is invalid with scheduler = {scheduler!r}: "
                         "allowed one of them (the cluster has its own workers)")
    cpus = default_workers()
    if workers is not None and workers > cpus:  # more processes than CPUs only cost
        print(f"note: workers = {workers} is more than the {cpus} CPUs this process may use: "
              f"{cpus} worker processes instead (each more is a process of its own, its "
              "start-up and memory, and no faster; a --scheduler cluster has its own "
              "workers)", file=sys.stderr)
        workers = cpus
    out = Path(out)
    study.check_samples()  # the samples' loops are valid, before anything runs
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    discarded = False
    try:
        with _study_lock(out):
            new = _prepare(study, out, resume)
            try:
                return _run(study, out, workers, scheduler, progress)
            except Exception:  # an interrupted study (KeyboardInterrupt) stays, to be resumed
                if new and not any((out / "chunks").glob("chunk_*.npz")):
                    _discard(out)
                    discarded = True
                raise
    finally:
        if discarded and created:  # this run made the folder: empty again, it goes
            with contextlib.suppress(OSError):
                out.rmdir()


def _run(study: Study, out: Path, workers: int | None, scheduler: str | None,
         progress: bool) -> dict[str, Any]:
    """The chunks not yet in ``out``, then the results of all of them (run_study)."""
    done = {k for k in range(study.n_chunks) if _read_chunk(study, out, k) is not None}
    todo = [k for k in range(study.n_chunks) if k not in done]
    fmus = _build_fmus(study, out) if study.engine.kind == "fmu" and todo else None
    from tqdm import tqdm

    n_done = sum(len(study.chunk_indices(k)) for k in done)
    t0 = time.perf_counter()
    with tqdm(total=study.n_samples, initial=n_done, unit="sample", disable=not progress,
              desc="study", smoothing=0.1) as bar:
        def on_result(res: dict[str, Any]) -> None:
            _write_chunk(study, out, res)
            bar.update(len(res["index"]))

        how = _execute(study, todo, fmus, workers, scheduler, on_result) if todo else {
            "mode": "nothing to do", "workers": 0}
    elapsed = time.perf_counter() - t0
    data = _assemble(study, out)
    summary = summarise(study, data)
    files = _write_results(study, out, data, summary)
    summary["run"] = {**how, "chunks": study.n_chunks, "chunks_resumed": len(done),
                      "elapsed_s": elapsed}
    summary["files"] = files
    text = json.dumps(summary, indent=1)
    _atomic_write(out / "summary.json", lambda f: f.write(text), mode="w")
    return summary


def _assemble(study: Study, out: Path) -> dict[str, NDArray[Any]]:
    """Every chunk's rows in sample-index order; each sample exactly once."""
    parts = []
    for k in range(study.n_chunks):
        part = _read_chunk(study, out, k)
        if part is None:
            raise RuntimeError(f"chunk {k} is missing from {out / 'chunks'} after the run")
        parts.append(part)
    data = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]
            if name != "chunk"}
    if not np.array_equal(data["index"], np.arange(study.n_samples)):
        raise RuntimeError("the chunks do not hold every sample exactly once")
    return data


def _columns(study: Study, data: dict[str, NDArray[Any]]) -> list[tuple[str, NDArray[Any]]]:
    cols: list[tuple[str, NDArray[Any]]] = [("index", data["index"])]
    cols += [(name, data["inputs"][:, c]) for c, name in enumerate(study.names)]
    if "f1" not in study.names:  # the sample ratio of mode 1 each sample ran at (eq. (14))
        cols.append(("f1", data["f1"]))
    cols += [(f"A{i + 1}", data["amplitude"][:, i]) for i in range(study.n_modes)]
    if study.si:
        cols += [(f"A{i + 1}_m", data["amplitude_m"][:, i]) for i in range(study.n_modes)]
    cols += [("dominant", data["dominant"]),
             ("state", np.array(STATES, dtype=object)[data["state"]]),
             ("f_bits", data["f_bits"])]
    if study.si:
        cols.append(("f_bits_hz", data["f_bits_hz"]))
    cols.append(("passed", data["passed"].astype(np.int8)))
    return cols


def _cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "nan" if math.isnan(v) else repr(float(v))
    return str(v)


def _write_results(study: Study, out: Path, data: dict[str, NDArray[Any]],
                   summary: dict[str, Any]) -> dict[str, str]:
    cols = _columns(study, data)
    names = [c[0] for c in cols]

    def write_csv(f: Any) -> None:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(names)
        for row in zip(*(c[1] for c in cols), strict=True):
            w.writerow([_cell(v) for v in row])

    _atomic_write(out / "samples.csv", write_csv, mode="w")
    arrays = {k: v for k, v in data.items()}
    arrays["names"] = np.array(study.names)
    arrays["state_names"] = np.array(STATES)
    _atomic_write(out / "samples.npz", lambda f: np.savez(f, **arrays))
    files = {"samples_csv": str(out / "samples.csv"), "samples_npz": str(out / "samples.npz"),
             "summary": str(out / "summary.json")}
    if study.varied:
        files.update(plot_study(study, data, summary, out))
    return files


# --------------------------------------------------------------------------- figures
def _label(study: Study, name: str) -> str:
    units = {"length": "m", "width": "m", "thickness": "m", "E": "Pa", "density": "kg/m³",
             "c": "N·s/m²", "fs": "Hz", "impulse": "N·s", "force": "N",
             "pulse_duration": "s"}
    return f"{name} ({units[name]})" if name in units else f"{name} (dimensionless)"


def plot_study(study: Study, data: dict[str, NDArray[Any]], summary: dict[str, Any],
               out: Path) -> dict[str, str]:
    """yield.png, histograms.png, failures.png (Agg, fixed metadata: reproducible)."""
    from .figures import _figure, _save

    passed = np.asarray(data["passed"], dtype=bool)
    x_all = data["inputs"]
    p = len(study.varied)
    title = (f"{summary['n_samples']} samples, yield {summary['yield']:.1%} "
             f"[{summary['yield_ci95'][0]:.1%}, {summary['yield_ci95'][1]:.1%}] (95 %); "
             f"pass: {summary['criterion']}")
    files = {}

    fig = _figure(figsize=(3.6 * p, 3.4), layout="constrained")
    for c, v in enumerate(study.varied):
        ax = fig.add_subplot(1, p, c + 1)
        x = x_all[:, c]
        centres, ys, lo, hi = _binned_yield(x, passed, v.kind == "grid")
        ax.errorbar(centres, ys, yerr=[ys - lo, hi - ys], fmt="o-", ms=3, capsize=2,
                    color="tab:blue")
        ax.axvline(v.nominal, color="0.5", ls="--", lw=0.8)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(_label(study, v.name))
        ax.set_ylabel("yield (Wilson 95 %)" if c == 0 else "")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
    fig.suptitle(title, fontsize=8)
    files["yield_png"] = str(_save(fig, out / "yield.png"))

    fig = _figure(figsize=(3.6 * p, 3.4), layout="constrained")
    for c, v in enumerate(study.varied):
        ax = fig.add_subplot(1, p, c + 1)
        x = x_all[:, c]
        edges = np.histogram_bin_edges(x, bins=min(30, max(1, np.unique(x).size)))
        ax.hist([x[passed], x[~passed]], bins=edges, stacked=True,
                color=["tab:blue", "tab:red"], label=["pass", "fail"])
        ax.set_xlabel(_label(study, v.name))
        ax.set_ylabel("samples" if c == 0 else "")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
        if c == 0:
            ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=8)
    files["histograms_png"] = str(_save(fig, out / "histograms.png"))

    ranking = summary["ranking"]
    cols = [study.names.index(n) for n in ranking[:2]]
    fig = _figure(figsize=(5.6, 4.6), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    if len(cols) == 2:
        xs, ys_ = x_all[:, cols[0]], x_all[:, cols[1]]
        ax.set_ylabel(_label(study, ranking[1]))
    else:
        mode = study.criterion.mode or 1
        xs, ys_ = x_all[:, cols[0]], data["amplitude"][:, mode - 1]
        ax.set_ylabel(f"A{mode} (dimensionless, half peak-to-peak)")
    crit = study.criterion
    regime = data["state"] == STATES.index(crit.state)  # the intended state and mode
    if crit.mode is not None:
        regime &= data["dominant"] == crit.mode
    band = ~passed & regime  # only the amplitude band failed
    ax.scatter(xs[passed], ys_[passed], s=4, color="0.75", label=f"pass ({passed.sum()})")
    ax.scatter(xs[~regime], ys_[~regime], s=7, color="tab:red",
               label=f"fail: state/mode ({(~regime).sum()})")
    if band.any():
        ax.scatter(xs[band], ys_[band], s=7, color="tab:orange",
                   label=f"fail: amplitude band ({band.sum()})")
    ax.set_xlabel(_label(study, ranking[0]))
    ax.ticklabel_format(style="sci", scilimits=(-3, 4))
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"failures in the two most influential parameters\n{summary['n_samples']} "
                 f"samples, yield {summary['yield']:.1%} [{summary['yield_ci95'][0]:.1%}, "
                 f"{summary['yield_ci95'][1]:.1%}] (95 %)\npass: {summary['criterion']}",
                 fontsize=7)
    files["failures_png"] = str(_save(fig, out / "failures.png"))
    return files


def _binned_yield(x: Array, passed: NDArray[np.bool_], grid: bool, bins: int = 10
                  ) -> tuple[Array, Array, Array, Array]:
    """Yield and its Wilson interval per bin of x (grid: per value; else quantile bins)."""
    if grid or np.unique(x).size <= bins:
        groups: Iterable[NDArray[np.bool_]] = [x == u for u in np.unique(x)]
    else:
        edges = np.quantile(x, np.linspace(0.0, 1.0, bins + 1))
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        groups = [which == b for b in range(bins)]
    centres, ys, lo, hi = [], [], [], []
    for g in groups:
        if not g.any():
            continue
        k, n = int(passed[g].sum()), int(g.sum())
        a, b = wilson_interval(k, n)
        centres.append(float(np.mean(x[g])))
        ys.append(k / n)
        lo.append(a)
        hi.append(b)
    return np.array(centres), np.array(ys), np.array(lo), np.array(hi)
