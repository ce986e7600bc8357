"""Regenerate the gallery of docs/index.md (``make gallery``): every PNG here, from the CLI.

Each figure is made by the ``pdo-fmu`` command listed in :data:`FIGURES` (the
commands docs/tour.md and docs/commands.md show), run in a child process (commands
that load pythonfmu FMUs end with ``os._exit``, docs/design.md §2), with the FMUs
built once into a temporary folder. The figures are deterministic (Agg, no
"Software" metadata, docs/design.md §4), so ``tests/docs/test_gallery.py`` can
check that the committed images are what this script produces.

Usage::

    python docs/gallery/make_gallery.py [--out DIR]     # default: this folder
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: the SI sensor example (README, docs/sensor.md): 200 x 20 x 2 um silicon, Q = 1000,
#: fs = 360 kHz, 0.2 fN*s pulses, 300 K, 2e6 samples (5.6 s)
SI_EXAMPLE = ["--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
              "--density", "2330", "--Q", "1000", "--fs", "3.6e5", "--impulse", "2e-16",
              "--temperature", "300", "--seed", "1", "--steps", "2000000"]

#: gallery file -> (pdo-fmu arguments, the file the command writes); {tmp} is a scratch
#: folder, {fmus} the folder with the FMUs built by the first step
FIGURES: dict[str, tuple[list[str], str]] = {
    "fig4.png": (["demo", "--out", "{tmp}/demo", "--fmu-dir", "{fmus}"], "demo/fig4.png"),
    "fig5.png": (["demo", "--out", "{tmp}/demo", "--fmu-dir", "{fmus}"], "demo/fig5.png"),
    "sweep.png": (["sweep", "--out", "{tmp}/sweep"], "sweep/sweep.png"),
    "spectrum_fig5.png": (["spectrum", "--f1", "0.024", "--x0", "0,0", "--steps", "150000",
                           "--out", "{tmp}/spectrum"], "spectrum/spectrum.png"),
    "tip_motion.png": (["simulate", "--fmu-dir", "{fmus}", "--substeps", "16", "--steps", "20000",
                        "--plot", "{tmp}/tip_motion.png"], "tip_motion.png"),
    "fidelity_fig4.png": (["fidelity", "--f1", "0.19", "--x0", "1e-3,0", "--steps", "10000",
                           "--out", "{tmp}/fidelity4"], "fidelity4/fidelity.png"),
    "fidelity_fig5.png": (["fidelity", "--f1", "0.024", "--x0", "0,0", "--steps", "60000",
                           "--out", "{tmp}/fidelity5"], "fidelity5/fidelity.png"),
    "offset_sweep.png": (["sweep", "--offset-fractions",
                          "0,0.001,0.002,0.005,0.01,0.02,0.05,0.1,0.2,0.3,0.4,0.45,0.55",
                          "--start", "0,0", "--f1-min", "0.01", "--f1-max", "0.49",
                          "--points", "66", "--steps", "150000", "--out", "{tmp}/offset"],
                         "offset/offset_sweep.png"),
    "sensor_staircase.png": (["sensor", "--f1", "0.4123", "--steps", "40000", "--staircase",
                              "0.30,0.48,721", "--out", "{tmp}/sensor"], "sensor/staircase.png"),
    # the SI example of README: a 200 um silicon cantilever at 300 K (docs/sensor.md)
    "sensor_allan.png": (["sensor", *SI_EXAMPLE, "--gate", "360", "--taus",
                          "360,720,1800,3600,7200,18000,36000,72000",
                          "--out", "{tmp}/sensor_si"], "sensor_si/allan.png"),
}


def _pdo_fmu(args: list[str]) -> None:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], check=True,
                   stdout=subprocess.DEVNULL)
    print(f"  pdo-fmu {' '.join(args)}  ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)


def make_gallery(out: str | Path = HERE, only: list[str] | None = None) -> list[Path]:
    """Run the commands of :data:`FIGURES` and copy their PNGs into ``out``; the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(FIGURES) if only is None else only
    written = []
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_gallery_") as tmp:
        fmus = Path(tmp) / "fmus"
        _pdo_fmu(["build", "--out", str(fmus)])
        done: set[tuple[str, ...]] = set()
        for name in names:
            argv, made = FIGURES[name]
            argv = [a.format(tmp=tmp, fmus=fmus) for a in argv]
            if tuple(argv) not in done:  # the demo makes two figures at once
                _pdo_fmu(argv)
                done.add(tuple(argv))
            target = out / name
            shutil.copyfile(Path(tmp) / made, target)
            written.append(target)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=HERE, help="folder (default: docs/gallery)")
    parser.add_argument("names", nargs="*", choices=[*FIGURES, []], metavar="NAME",
                        help=f"only these figures (default all: {', '.join(FIGURES)})")
    args = parser.parse_args()
    for path in make_gallery(args.out, args.names or None):
        print(path)


if __name__ == "__main__":
    main()
