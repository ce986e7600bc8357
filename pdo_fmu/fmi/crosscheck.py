"""Reference results in the layout of the FMI cross-check rules (``pdo-fmu crosscheck``).

For each FMU, in ``<out>/fmus/2.0/cs/linux64/pdo-fmu/<version>/<Model>/``:
the FMU itself, ``<Model>_in.csv`` (its inputs over time), ``<Model>_ref.csv``
(≤ 10 key variables), ``<Model>_ref.opt`` (start, stop, step, tolerance) and
a ``ReadMe.txt``. The inputs come from the closed loop run by our master (the
paper's Fig. 4 case): the beam's impulse train, the controller's sensed signal.
Each FMU run alone from its ``_in.csv`` with the step of ``_ref.opt`` reproduces
its ``_ref.csv`` (the communication points are the sampling instants; an input
applies at the start of the step from its time).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .. import __version__
from ..physics.params import PDOParams
from .master import CoSimResult, cosimulate

__all__ = ["write_crosscheck", "BEAM_REF", "CONTROLLER_REF"]

BEAM_REF = ("y", "u_tip", "x[1]", "x[2]", "v[1]", "v[2]", "energy")
CONTROLLER_REF = ("impulse", "b")


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    lines = [",".join(f'"{n}"' for n in names)]
    for row in zip(*columns.values(), strict=True):
        lines.append(",".join(repr(int(v)) if isinstance(v, np.integer) else repr(float(v))
                              for v in row))
    path.write_text("\n".join(lines) + "\n")


def _readme(model: str, p: PDOParams, n: int, inputs: str, outputs: tuple[str, ...]) -> str:
    return (
        f"{model} (pdo-fmu {__version__}), FMI 2.0 co-simulation, linux64, built with "
        "pythonfmu 0.7 (needs Python 3 with numpy on the host).\n\n"
        f"Reference run: the closed loop of ModalBeam and PulseController for the paper's "
        f"Fig. 4 case (gamma = {p.gamma}, f1 = {p.f1}, Ts = {p.Ts!r}, xi_s = xi_a = 1, "
        f"sigma = {p.sigma:+d}, L = {p.L}, F0 = {p.F0}, x0 = {list(p.x0)}), {n} sampling "
        f"periods, simulated with the pdo-fmu master on fmpy. The FMU's parameters keep "
        f"their start values (this case).\n\n"
        f"{model}_in.csv holds the input {inputs} at every sampling instant; run the FMU alone "
        f"with the step of {model}_ref.opt, applying each input at the start of the step "
        f"from its time. {model}_ref.csv holds {', '.join(outputs)} at the communication "
        "points (dimensionless, eq. (3) of the source paper; outputs before the pulse of "
        "that instant).\n")


def write_crosscheck(out: str | Path, beam_fmu: str | Path, controller_fmu: str | Path,
                     n_samples: int = 2000, params: PDOParams | None = None) -> dict[str, Path]:
    """Write the cross-check folders of both FMUs; return model name → folder."""
    p = params or PDOParams()
    cosim: CoSimResult = cosimulate(p, n_samples, beam_fmu, controller_fmu)
    root = Path(out) / "fmus" / "2.0" / "cs" / "linux64" / "pdo-fmu" / __version__
    folders = {}
    opt = (f"StartTime,0.0\nStopTime,{float(cosim.t[-1])!r}\nStepSize,{p.Ts!r}\n"
           "RelTol,1e-12\n")
    cols = {"y": cosim.y, "u_tip": cosim.u_tip, "x[1]": cosim.x[:, 0], "x[2]": cosim.x[:, 1],
            "v[1]": cosim.v[:, 0], "v[2]": cosim.v[:, 1], "energy": cosim.energy}
    for model, fmu, inputs, outputs in (
        ("ModalBeam", beam_fmu, {"impulse": cosim.impulse}, {k: cols[k] for k in BEAM_REF}),
        ("PulseController", controller_fmu, {"y": cosim.y},
         {"impulse": cosim.impulse, "b": cosim.b}),
    ):
        folder = root / model
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(fmu, folder / f"{model}.fmu")
        _write_csv(folder / f"{model}_in.csv", {"time": cosim.t, **inputs})
        _write_csv(folder / f"{model}_ref.csv", {"time": cosim.t, **outputs})
        (folder / f"{model}_ref.opt").write_text(opt)
        (folder / "ReadMe.txt").write_text(
            _readme(model, p, n_samples, ", ".join(inputs), tuple(outputs)))
        folders[model] = folder
    return folders
