"""FMUs loaded, freed and reloaded in any order in one process (run in a child process).

pythonfmu 0.7 runs every FMU of a process in one interpreter and reuses modules
already imported; each of our FMUs bundles the core under a hashed package name
(docs/design.md §2). These sequences free an FMU (fmpy deletes its unpack folder)
before the next one is instantiated, the case where a package imported from the
first FMU's (deleted) folder must still serve the next one.
"""

from __future__ import annotations


def load_in_order(paths: list[str], steps: int = 3) -> list[str]:
    """Instantiate, initialise, step and free each FMU of ``paths`` in turn; their model names."""
    from pdo_fmu.fmi.instance import LoadedFMU

    names = []
    for path in paths:
        with LoadedFMU(path) as fmu:
            fmu.initialize({})
            for j in range(steps):
                fmu.fmu.doStep(currentCommunicationPoint=j * 0.1, communicationStepSize=0.1)
            names.append(fmu.md.modelName)
    return names


def simulate_each(paths: list[str]) -> list[int]:
    """fmpy's own simulate_fmu on each FMU in turn, with its defaults (rows of each result)."""
    from fmpy import simulate_fmu

    return [len(simulate_fmu(path)) for path in paths]


def _text(message) -> str:
    return message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)


def simulate_off_grid(path: str, step: float) -> dict[str, object]:
    """simulate_fmu of the controller with a step that does not divide Ts."""
    from fmpy import simulate_fmu

    messages = []
    result = simulate_fmu(path, output_interval=step, stop_time=20 * step,
                          logger=lambda *args: messages.append(args[-1]))
    return {"last_time": float(result["time"][-1]), "rows": len(result),
            "messages": [_text(m) for m in messages]}


def simulate_with_defaults(path: str) -> dict[str, object]:
    """fmpy's simulate_fmu with no options: the FMU's DefaultExperiment decides."""
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(path)
    messages = []
    result = simulate_fmu(path, logger=lambda *args: messages.append(args[-1]))
    ex = md.defaultExperiment
    return {"last_time": float(result["time"][-1]), "rows": len(result),
            "start": float(ex.startTime), "stop": float(ex.stopTime),
            "step": float(ex.stepSize), "messages": [_text(m) for m in messages]}
