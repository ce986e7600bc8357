"""Several closed loops stepped at once from threads of one process (run in a child process)."""

from __future__ import annotations


def loops_in_threads(beam_path: str, ctrl_path: str, cases: list[dict], n: int) -> list[list]:
    """One thread per case: load a pair, run ``n`` samples, return its bits (list per case)."""
    import threading

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    bits: list[list | BaseException] = [[] for _ in cases]
    start = threading.Barrier(len(cases))

    def run(k: int) -> None:
        try:
            p = PDOParams(**cases[k])
            with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
                beam.initialize(beam_parameters(p))
                ctrl.initialize(controller_parameters(p))
                start.wait()  # every thread steps at the same time
                for j in range(n + 1):
                    y = beam.fmu.getReal([beam.vr["y"]])
                    ctrl.fmu.setReal([ctrl.vr["y"]], y)
                    bits[k].append(ctrl.fmu.getInteger([ctrl.vr["b"]])[0])
                    beam.fmu.setReal([beam.vr["impulse"]],
                                     ctrl.fmu.getReal([ctrl.vr["impulse"]]))
                    if j < n:
                        beam.fmu.doStep(j * p.Ts, p.Ts)
                        ctrl.fmu.doStep(j * p.Ts, p.Ts)
        except BaseException as err:  # reported to the test, not lost in the thread
            bits[k] = err

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(cases))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for b in bits:
        if isinstance(b, BaseException):
            raise b
    return bits  # type: ignore[return-value]
