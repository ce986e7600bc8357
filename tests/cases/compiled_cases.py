"""Child-process cases of tests/fmi/test_compiled_master.py: the compiled master against the
fmpy master (pdo_fmu.fmi.master.cosimulate with master="compiled" / "fmpy")."""

from __future__ import annotations

import re

#: every field of a CoSimResult that a run fills
FIELDS = ("t", "y", "b", "impulse", "x", "xdot", "v", "u_tip", "energy", "energy_injected",
          "energy_dissipated")
MASTERS = ("fmpy", "compiled")
_NAME = re.compile(r"\b(ModalBeam|PulseController)_\d+\b")


def _bits(a) -> tuple:
    """An array as (dtype, shape, bytes): equal means equal bit for bit (NaNs included)."""
    import numpy as np

    a = np.asarray(a)
    return (a.dtype.str, a.shape, a.tobytes())


def unnamed(text: str) -> str:
    """A text with the instance names (model and counter) written as the model only."""
    return _NAME.sub(lambda m: m.group(1), text)


def compare(beam: str, ctrl: str, cases: list) -> list[dict]:
    """Each case (PDOParams keywords, N, k, record_every) run by both masters: the fields
    that differ, whether the result's messages differ, and what the run did."""
    import numpy as np

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    out = []
    for kwargs, n, k, every in cases:
        p = PDOParams(**kwargs)
        r = {m: cosimulate(p, n, beam, ctrl, substeps=k, record_every=every, master=m)
             for m in MASTERS}
        a, b = r["fmpy"], r["compiled"]
        msgs = [[(unnamed(name), *rest) for name, *rest in x.messages] for x in (a, b)]
        out.append({
            "differs": [f for f in FIELDS if _bits(getattr(a, f)) != _bits(getattr(b, f))],
            "other": [a.params == b.params, a.substeps == b.substeps,
                      a.record_every == b.record_every],
            "messages_differ": msgs[0] != msgs[1],
            "rows": len(b.t), "ones": int(np.count_nonzero(b.b > 0)),
            "pulses": int(np.count_nonzero(b.impulse)),
        })
    return out


def refusals(beam: str, ctrl: str, cases: list) -> list[dict]:
    """Each case (beam parameter overrides, controller overrides, N, k) run by both masters
    with the interface table's values overridden: what each raised (type, text) and the
    FMU log it left (pdo_fmu.fmi.instance.fmu_messages, instance names dropped)."""
    from unittest import mock

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi import instance, master

    out = []
    for beam_over, ctrl_over, n, k in cases:
        p = PDOParams()
        bvals = {**master.beam_parameters(p), **beam_over}
        cvals = {**master.controller_parameters(p), **ctrl_over}
        got = {}
        for m in MASTERS:
            instance.clear_messages()
            with mock.patch.object(master, "beam_parameters", lambda _p, v=bvals: v), \
                    mock.patch.object(master, "controller_parameters", lambda _p, v=cvals: v):
                try:
                    master.cosimulate(p, n, beam, ctrl, substeps=k, master=m)
                    raised = None
                except Exception as err:  # the case is what it raises
                    raised = (type(err).__name__, unnamed(str(err)))
            got[m] = {"raised": raised,
                      "log": [(s, c, unnamed(t)) for s, c, t in instance.fmu_messages()],
                      "live": instance.live_instances()}
        out.append(got)
    return out


def cli(argv: list[str], beam_over: dict, ctrl_over: dict) -> tuple[int, str, str]:
    """``pdo-fmu ARGV`` (pdo_fmu.cli.app.run: the exit status, no os._exit) with the
    parameters overridden: (status, stdout, stderr), instance names and temporary folders
    dropped."""
    import contextlib
    import io
    from unittest import mock

    from pdo_fmu.cli.app import run
    from pdo_fmu.fmi import master

    real_b, real_c = master.beam_parameters, master.controller_parameters
    out, err = io.StringIO(), io.StringIO()
    with mock.patch.object(master, "beam_parameters", lambda p: {**real_b(p), **beam_over}), \
            mock.patch.object(master, "controller_parameters",
                              lambda p: {**real_c(p), **ctrl_over}), \
            contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = run(argv)

    def clean(text: str) -> str:
        return re.sub(r"/tmp/\S*pdo_fmu_\w+", "TMP", unnamed(text))

    return status, clean(out.getvalue()), clean(err.getvalue())


def gil_released(beam: str, ctrl: str, n: int) -> dict:
    """A long native run of the compiled master in a thread: the longest the main thread
    waited between two of its iterations meanwhile (the GIL is released during the loop),
    and the run's seconds."""
    import threading
    import time

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    p = PDOParams()
    cosimulate(p, 10, beam, ctrl, master="compiled")  # imports and caches first
    done = {}

    def work():
        t0 = time.perf_counter()
        r = cosimulate(p, n, beam, ctrl, record_every=n, master="compiled")
        done["seconds"] = time.perf_counter() - t0
        done["rows"] = len(r.t)

    th = threading.Thread(target=work)
    last = time.perf_counter()
    gap = 0.0
    th.start()
    while th.is_alive():
        now = time.perf_counter()
        gap = max(gap, now - last)
        last = now
        time.sleep(0.001)
    th.join()
    return {"gap": gap, **done}


def in_threads(beam: str, ctrl: str, cases: list) -> list[list[str]]:
    """The cases of :func:`compare`, the compiled master run in two threads at once next to
    the main thread: the fields that differ from the fmpy master's run of each."""
    import threading

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    ref = [cosimulate(PDOParams(**kw), n, beam, ctrl, substeps=k, master="fmpy")
           for kw, n, k, _ in cases]
    got: dict[int, object] = {}

    def work(i, kw, n, k):
        got[i] = cosimulate(PDOParams(**kw), n, beam, ctrl, substeps=k, master="compiled")

    threads = [threading.Thread(target=work, args=(i, kw, n, k))
               for i, (kw, n, k, _) in enumerate(cases)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return [[f for f in FIELDS if _bits(getattr(ref[i], f)) != _bits(getattr(got[i], f))]
            for i in range(len(cases))]


def interrupted(beam: str, ctrl: str) -> dict:
    """SIGINT half a second into a long compiled run: what it raised, how soon, and the
    live instances afterwards."""
    import os
    import signal
    import threading
    import time

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import live_instances
    from pdo_fmu.fmi.master import cosimulate

    n = 10**9  # minutes of work: only the signal ends it
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        cosimulate(PDOParams(), n, beam, ctrl, record_every=n, master="compiled")
        raised = None
    except KeyboardInterrupt:
        raised = "KeyboardInterrupt"
    return {"raised": raised, "seconds": time.perf_counter() - t0, "live": live_instances()}


def without_extension(beam: str, ctrl: str) -> dict:
    """The package with the extension made unimportable: the default master, why, a run
    (the fmpy master's), and what master="compiled" raises."""
    import sys

    sys.modules["pdo_fmu.fmi._master"] = None  # type: ignore[assignment]  # import fails
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi import compiled
    from pdo_fmu.fmi.master import check_master, cosimulate

    r = cosimulate(PDOParams(), 50, beam, ctrl)
    try:
        check_master("compiled")
        raised = None
    except ValueError as err:
        raised = str(err)
    return {"default": compiled.DEFAULT_MASTER, "info": compiled.MASTER_INFO,
            "rows": len(r.t), "raised": raised}
