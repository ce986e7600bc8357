"""The compiled master (pdo_fmu.fmi.compiled, docs/design.md §5): µs per closed-loop step for
native FMI 2.0, FMI 3.0 plain and clocked and pythonfmu FMUs, and a study with the FMU
engine (run by run_bench.py, which sets these beside the fmpy master and the C host of the
same run; ends with os._exit).

Per step: a run of N steps less a run of 0 steps (loading, instantiating and freeing), the
best of ``repeat``, as for the fmpy master (native_bench.py). "recording": every output at
every point (what cosimulate returns by default, as the fmpy master's figure); "calls of the
C host": record_every = N, so that between the end points the loop makes the C host's calls
(y, the controller's b and impulse, the beam's impulse, two steps) and records nothing.
The study: the worker's task (pdo_fmu.studies.study.run_chunk) on FMUs built beforehand,
serially in this process: samples per second of one worker.

Usage: python bench/compiled_bench.py N_NATIVE N_PYTHONFMU REPEAT STUDY_SAMPLES STUDY_STEPS
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the repository root


def _per_step(run, n: int, repeat: int) -> float:
    """µs per step: best run of n steps less best run of 0 steps."""
    best = {0: float("inf"), n: float("inf")}
    for _ in range(repeat):
        for steps in (0, n):
            t0 = time.perf_counter()
            run(steps)
            best[steps] = min(best[steps], time.perf_counter() - t0)
    return (best[n] - best[0]) / n * 1e6


def study_rate(folder: Path, samples: int, steps: int) -> dict[str, object]:
    """Samples/s of one worker: run_chunk over a study of native FMU samples."""
    import tomllib

    from pdo_fmu.studies.spec import parse_spec
    from pdo_fmu.studies.study import _build_fmus, run_chunk

    spec = tomllib.loads((HERE.parent / "examples" / "tolerance.toml").read_text())
    spec["engine"] = {"kind": "fmu", "backend": "native"}
    window = min(30_000, steps // 4)
    spec["run"].update(samples=samples, steps=steps, window=window, chunk=max(1, samples // 2))
    study = parse_spec(spec)
    fmus = _build_fmus(study, folder)
    run_chunk(study, 0, fmus)  # warm-up: imports, caches
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(study.n_chunks):
        run_chunk(study, k, fmus)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"samples": samples, "steps": steps, "window": window, "n_modes": study.n_modes,
            "seconds": seconds, "cpu_seconds": cpu, "samples_per_s": samples / seconds,
            "spec": "examples/tolerance.toml, engine kind = 'fmu', backend = 'native' "
                    "(run.samples/steps/window/chunk replaced)"}


def main() -> None:
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi import compiled
    from pdo_fmu.fmi.build_native import build_native_fmus
    from pdo_fmu.fmi.build_pythonfmu import build_fmus
    from pdo_fmu.fmi.master import cosimulate

    n, n_py, repeat, samples, steps = (int(a) for a in sys.argv[1:6])
    p = PDOParams()
    out: dict[str, object] = {"steps": n, "pythonfmu_steps": n_py, "repeat": repeat,
                              # no machine path in the results
                              "info": compiled.MASTER_INFO.replace(str(HERE.parent) + "/", "")}
    with tempfile.TemporaryDirectory() as tmp:
        builds = {"native": build_native_fmus(Path(tmp) / "nat", 2),
                  "native3": build_native_fmus(Path(tmp) / "nat3", 2, fmi=3),
                  "native3_clocked": build_native_fmus(Path(tmp) / "nat3c", 2, fmi=3,
                                                       clocks=True),
                  "pythonfmu": build_fmus(Path(tmp) / "py", 2)}
        for b in builds.values():  # warm-up
            cosimulate(p, 10, b.beam, b.controller, master="compiled")
        for name, b in builds.items():
            steps_here = n_py if name == "pythonfmu" else n
            out[f"{name}_compiled_us"] = _per_step(
                lambda s, b=b: cosimulate(p, s, b.beam, b.controller, master="compiled"),
                steps_here, repeat)
        nat = builds["native"]
        out["native_compiled_lean_us"] = _per_step(
            lambda s: cosimulate(p, s, nat.beam, nat.controller, record_every=max(s, 1),
                                 master="compiled"), n, repeat)
        out["study"] = study_rate(Path(tmp) / "study", samples, steps)
    print(json.dumps(out))
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
