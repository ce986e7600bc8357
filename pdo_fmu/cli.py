"""The ``pdo-fmu`` command line (argparse).

Sub-commands: ``map`` (the closed-form map of eq. (13)), ``build`` (the two
FMUs and PDO.ssp; ``--fmi 3 [--clocks]`` for the native FMI 3.0 variants),
``simulate`` (FMU co-simulation), ``verify`` (co-simulation against the map;
exit 1 on disagreement; both with ``--fmi 3 [--clocks]``), ``sweep`` (mode dominance over f₁),
``spectrum`` (the bitstream), ``crosscheck``, ``demo`` (the paper's two
cases), ``fidelity`` (the M-mode map against a beam PDE: finite elements and
a Galerkin model) and ``study`` (Monte Carlo / grid studies from a TOML spec
on Dask). ``--json`` prints a machine-readable summary as the last line of output.
``pdo-fmu`` alone prints the list of commands (exit 2), ``--version`` the
version; a mistyped command or option gets the closest one suggested.

Defaults: every loop default shown in ``--help`` comes from
:data:`pdo_fmu.core.limits.DEFAULTS` (and ``default_x0``); counts (``--steps``,
``--points``, ``--tail`` …) accept integer-valued floats such as ``1e5``.

Exit status and messages:

* 0 — done; 1 — verification disagreement, an FMU error or an internal error;
  2 — bad input (a message naming the parameter, its value and the allowed
  range), including an output path that cannot be written (checked before the
  work starts; missing parent folders of ``--csv``/``--plot``/``--gif`` are not
  created, ``--out`` folders are), and a missing prerequisite of an FMU build (a C
  compiler, the Python headers: the message says what to install).
* ``FMU error``: fmpy's ``FMICallException`` or an error raised while fmpy
  loads an FMU; printed with the FMU's own log lines.
* ``internal error``: any other exception — a bug in pdo-fmu. One line with
  the exception, and a hint to report it; the traceback is printed only when
  the environment variable ``PDO_FMU_DEBUG`` is set (to anything but ``0``).

Commands that load FMUs end their process with ``os._exit`` after flushing
their output: a process that loaded an FMU with pythonfmu 0.7's own binary
(another tool's, or ours before this release) can abort at exit
(docs/design.md §2), which must not change the exit status.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import re
import sys
import tempfile
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._version import __version__
from .core.interface import TABLE, Variable
from .core.limits import DEFAULTS, LIMITS
from .core.validation import check_int, check_real
from .fmi.packaging import PrerequisiteError
from .physics.params import PDOParams
from .physics.units import SI_DERIVED as _SI_DERIVED  # a physical beam determines them
from .physics.units import SI_KEYS as _SI  # the SI options, one per key
from .studies.analysis import bit_string, dominant_mode, loop_state, steady_amplitude
from .studies.sweep import DEFAULT_F1_MAX, DEFAULT_F1_MIN, DEFAULT_POINTS, default_starts
from .studies.sweep import DEFAULT_STEPS as SWEEP_STEPS

if TYPE_CHECKING:  # PhysicalBeam in annotations only
    from .physics.units import PhysicalBeam

__all__ = ["main", "build_parser"]


#: samples of map/simulate/verify, spectrum and crosscheck when --steps is not given
MAP_STEPS, SPECTRUM_STEPS, CROSSCHECK_STEPS = 10_000, 100_000, 2000
#: environment variable that makes internal errors print their traceback
DEBUG_ENV = "PDO_FMU_DEBUG"


def _count(text: str) -> int:
    """A count given as an integer or an integer-valued float ('1e5' -> 100000)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value != int(value):
        raise argparse.ArgumentTypeError(
            f"{text!r} is invalid: allowed a whole number (e.g. 100000 or 1e5)")
    return int(value)


#: What each FMU variant is for (the help texts of --fmi and --clocks).
_FMI_HELP = ("FMI version of the FMUs: 2 = FMI 2.0 (pythonfmu, or C with --native; what "
             "most importers run) or 3 = FMI 3.0 (native C only, --native implied: array "
             "variables x, xdot, v, u, M as a structural parameter)")
_CLOCKS_HELP = ("with --fmi 3 only: the clocked FMI 3.0 variant (the controller's sampling "
                "instants as a periodic input clock, b and impulse clocked, the beam's kick a "
                "discrete state change in Event Mode), for importers with FMI 3 clocks; "
                "without it the FMI 3.0 FMUs run in plain Step Mode with the FMI 2.0 "
                "semantics, for importers without clock support")


def _csv_numbers(values: Sequence[float]) -> str:
    return ",".join(f"{v:g}" for v in values)


class _Parser(argparse.ArgumentParser):
    """argparse with a "did you mean" for mistyped choices (commands, --source …)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = [c.strip().strip("'\"") for c in m.group(2).split(",")]
            close = difflib.get_close_matches(m.group(1), choices, n=1, cutoff=0.5)
            if close:
                message += f"; did you mean '{close[0]}'?"
        super().error(message)


def _floats(text: str) -> list[float]:
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers (e.g. 1e-3,0)"
        ) from None



def _loop_rows() -> list[Variable]:
    """The parameter rows of both FMUs' interface table: one CLI option each.

    Except the beam's ``pulse_duration`` (δ·Ts as a time): the loop gives the pulse
    as ``--pulse-width`` δ, a physical beam as the SI ``--pulse-duration`` (seconds).
    """
    return [row for model in TABLE for row in TABLE[model]
            if row.causality == "parameter" and row.name != "pulse_duration"]


def _one_or_per_mode(text: str) -> float | tuple[float, ...]:
    """One number (every mode) or a comma-separated list (one per mode), e.g. --gamma."""
    values = _floats(text)
    return values[0] if len(values) == 1 else tuple(values)


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _loop_option(g: argparse._ActionsContainer, row: Variable, sweep: bool) -> None:
    """One option from a table row: type, help and announced default from the row."""
    text = row.description.replace("{i}", "i")
    allowed = row.allowed.describe(row.name) if row.allowed else ""
    if row.shape == "modes" and row.name not in ("x0", "xdot0"):  # gamma: one or per mode
        g.add_argument(_flag(row.name), type=_one_or_per_mode, default=None,
                       help=f"{text}; one value for every mode or one per mode, comma-"
                       f"separated; allowed {allowed} (default "
                       f"{row.start(1)[0]})")  # type: ignore[operator]
        return
    if row.shape == "modes":
        if sweep and row.name == "x0":
            g.add_argument("--x0", type=_floats,
                           help="initial modal positions of one more start (like --start)")
        elif sweep:
            g.add_argument(_flag(row.name), type=_floats,
                           help="refused by sweep: every start begins with zero velocities")
        else:
            g.add_argument(_flag(row.name), type=_floats,
                           help=f"{text}, comma-separated, one per mode (default "
                           f"{_csv_numbers(row.start(3))},...)")  # type: ignore[operator]
        return
    kind = _count if row.type == "Integer" else float
    shown = f"{row.start:+d}" if row.name == "sigma" else row.start
    # what a physical beam determines defaults to None (PDOParams fills in the default)
    default = None if row.name in _SI_DERIVED else row.start
    g.add_argument(_flag(row.name), type=kind, default=default,
                   help=f"{text}; allowed {allowed} (default {shown})")


def _add_loop_options(p: argparse.ArgumentParser, steps: int, sweep: bool = False) -> None:
    """The loop options, one per parameter row of the interface table (core/interface.py).

    Types, help texts and announced defaults come from the table, the values from
    ``PDOParams`` (core/limits.py ``DEFAULTS``); ``--f1`` is the alternative to ``--Ts``
    (Ts = 2π f₁/ω_d,₁, eq. (14)) and ``--modes`` gives M (docs/design.md §1).
    """
    g = p.add_argument_group("loop parameters (dimensionless, eq. (3))")
    rate = g.add_mutually_exclusive_group()
    no = " (refused by sweep: it varies f1 over --f1-min ... --f1-max)" if sweep else ""
    rate.add_argument("--f1", type=float, help="sample ratio of mode 1, Ts = 2 pi f1/omega_d1 "
                      + (no or f"(default {DEFAULTS['f1']})"))
    g.add_argument("--modes", type=_count, default=DEFAULTS["n_modes"],
                   help="number of modes M (default %(default)s)")
    for row in _loop_rows():
        if row.name == "Ts":
            rate.add_argument("--Ts", type=float, help="sampling period in tau (instead of "
                              "--f1)" + (no or f"; allowed {LIMITS['Ts'].describe('Ts')}"))
        else:
            _loop_option(g, row, sweep)
    g.add_argument("--pulse-width", type=float, default=None,
                   help="pulse width delta as a fraction of Ts: the force J/(delta*Ts) on "
                   "[tau_n, tau_n + delta*Ts), impulse J (0 = the paper's kick; with a "
                   "physical beam give --pulse-duration in s instead); allowed "
                   f"{LIMITS['pulse_width'].describe('pulse_width')} (default "
                   f"{DEFAULTS['pulse_width']})")
    g.add_argument("--steps", type=_count, default=steps,
                   help="number of samples (default %(default)s)")
    si = p.add_argument_group(
        "physical beam in SI units (instead of --gamma, --f1/--Ts, --F0; eq. (3))")
    si.add_argument("--length", type=float, help="beam length l (m)")
    si.add_argument("--width", type=float, help="beam width b (m)")
    si.add_argument("--thickness", type=float, help="beam thickness h (m)")
    si.add_argument("--E", type=float, help="Young's modulus (Pa)")
    si.add_argument("--density", type=float, help="density (kg/m^3)")
    si.add_argument("--c", type=float, help="viscous damping per length (N*s/m^2)")
    si.add_argument("--Q", type=_q_factors,
                    help="quality factor of mode 1 (gamma = Omega_1^2/Q for every mode), or "
                    "one per mode, comma-separated (gamma_i = Omega_i^2/Q_i; as many as "
                    "--modes); instead of --c")
    si.add_argument("--fs", type=float, help="sampling frequency (Hz)")
    si.add_argument("--impulse", type=float, help="impulse per pulse (N*s)")
    si.add_argument("--force", type=float, help="pulse force (N), with --pulse-duration "
                    "(impulse force*duration)")
    si.add_argument("--pulse-duration", type=float,
                    help="pulse duration d (s), 0 <= d < 1/fs: a finite pulse of width "
                    "delta = d*fs, the force impulse/d for the time d (without it: the "
                    "paper's kick)")


def _q_factors(text: str) -> float | tuple[float, ...]:
    """--Q: one quality factor (mode 1) or one per mode, comma-separated."""
    values = _floats(text)
    return values[0] if len(values) == 1 else tuple(values)


def _physical_beam(args: argparse.Namespace) -> PhysicalBeam | None:
    from .physics.units import PhysicalBeam

    if all(getattr(args, k, None) is None for k in _SI):
        return None
    missing = [k for k in ("length", "width", "thickness", "E", "density", "fs")
               if getattr(args, k) is None]
    if missing:
        raise ValueError(f"--{missing[0].replace('_', '-')} = None is invalid: a physical "
                         "beam needs --length, --width, --thickness, --E, --density, --fs, "
                         "--c or --Q, and --impulse (or --force and --pulse-duration)")
    if isinstance(args.Q, tuple) and len(args.Q) != args.modes:
        raise ValueError(f"--Q = {_csv_numbers(args.Q)} is invalid: allowed one quality factor "
                         f"or one per mode ({args.modes} with --modes {args.modes}), not "
                         f"{len(args.Q)}")
    clash = [k for k in _SI_DERIVED if getattr(args, k) is not None]
    if clash:
        raise ValueError(f"--{clash[0]} = {getattr(args, clash[0])!r} is invalid with a "
                         "physical beam: allowed only one of the SI and the dimensionless form")
    return PhysicalBeam(args.length, args.width, args.thickness, args.E, args.density,
                        damping=args.c, q_factor=args.Q)


def _params(args: argparse.Namespace) -> PDOParams:
    """The PDOParams of the loop options (a table row each) or of the physical beam."""
    given = {row.name: getattr(args, row.name) for row in _loop_rows()}
    loop = {k: v for k, v in given.items() if v is not None and k not in _SI_DERIVED}
    loop["n_modes"] = args.modes
    if getattr(args, "pulse_width", None) is not None:
        loop["pulse_width"] = args.pulse_width
    beam = _physical_beam(args)
    args.physical_beam = beam
    if beam is not None:
        return beam.pdo_params(args.fs, impulse=args.impulse, force=args.force,
                               pulse_duration=args.pulse_duration, **loop)
    rate = {k: getattr(args, k) for k in _SI_DERIVED if getattr(args, k) is not None}
    return PDOParams(**loop, **rate)


def _si_block(args: argparse.Namespace, p: PDOParams, amp: np.ndarray) -> dict[str, object]:
    """The results back in SI units, when the loop was given as a physical beam."""
    beam = getattr(args, "physical_beam", None)
    if beam is None:
        return {}
    block = {**beam.summary(p.n_modes), "sampling_period_s": beam.to_seconds(p.Ts),
             "pulse_duration_s": beam.to_seconds(p.pulse_width * p.Ts),
             "amplitudes_m": [float(beam.to_metres(a)) for a in amp],
             "F0": p.F0, "warnings": _validity(args, beam, p, amp)}
    gamma = np.atleast_1d(np.asarray(beam.gamma, dtype=float))
    print(f"physical beam: T = {beam.time_scale:.6g} s per unit of tau, gamma = "
          f"{_csv_numbers(gamma.round(12).tolist())}, f_modes = "
          f"{np.array2string(beam.natural_frequencies_hz(p.n_modes), precision=6)} Hz; "
          f"amplitudes {np.array2string(np.array(block['amplitudes_m']), precision=4)} m")
    return {"si": block}


def _validity(args: argparse.Namespace, beam: PhysicalBeam, p: PDOParams,
              amp: np.ndarray) -> list[str]:
    """The model-validity warnings of an SI run (physics/units.py), each printed as a line.

    The tip amplitude is bounded by Σ|ψᵢ(1)|Aᵢ of the modal amplitudes (eq. (4)).
    """
    import warnings

    from .core.modes import mode_shapes

    tip = float(np.abs(mode_shapes(1.0, p.n_modes)) @ np.asarray(amp, dtype=float))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = beam.check_validity(p, n_steps=getattr(args, "steps", None),
                                    tip_amplitude=tip)
    del caught  # printed here instead, one line each
    for text in found:
        print(f"warning: {text}", file=sys.stderr)
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pdo-fmu",
        description="MEMS cantilever in a Pulsed Digital Oscillator: closed-form map, "
        "FMUs and figures.",
        epilog="pdo-fmu COMMAND --help shows the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"pdo-fmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parser.commands = sub.choices  # type: ignore[attr-defined]  # for "did you mean"
    m = sub.add_parser("map", help="iterate the closed-form map, eq. (13)")
    _add_loop_options(m, MAP_STEPS)
    m.add_argument("--csv", type=Path,
                   help="write the trajectory to this CSV file (folder must exist)")
    m.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    b = sub.add_parser("build", help="build ModalBeam.fmu, PulseController.fmu and PDO.ssp")
    b.add_argument("--modes", type=_count, default=DEFAULTS["n_modes"],
                   help="number of beam modes M (default %(default)s)")
    b.add_argument("--out", type=Path, default=Path("build"),
                   help="output folder (default %(default)s)")
    b.add_argument("--native", action="store_true",
                   help="self-contained FMUs compiled from C (no Python in the host); "
                   "implied by --fmi 3")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help=_FMI_HELP + " (default %(default)s)")
    b.add_argument("--clocks", action="store_true", help=_CLOCKS_HELP)
    b.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    for name, text in (("simulate", "co-simulate the FMUs with fmpy"),
                       ("verify", "co-simulation vs closed-form map (exit 1 on disagreement)")):
        c = sub.add_parser(name, help=text)
        _add_loop_options(c, MAP_STEPS)
        c.add_argument("--substeps", type=_count, default=1,
                       help="communication steps per sampling period k (step Ts/k; "
                       "default %(default)s)")
        c.add_argument("--fmu-dir", type=Path,
                       help="use the FMUs in this folder (default: build them afresh)")
        c.add_argument("--fmi", type=int, choices=(2, 3),
                       help=_FMI_HELP + "; default: the version of the FMUs in --fmu-dir, "
                       "else 2 (pythonfmu FMUs built afresh); --fmi 3 without --fmu-dir "
                       "builds native FMI 3.0 FMUs afresh, with --fmu-dir it requires them")
        c.add_argument("--clocks", action="store_true", help=_CLOCKS_HELP)
        c.add_argument("--csv", type=Path,
                       help="write the recorded trajectory to this CSV (folder must exist)")
        c.add_argument("--json", action="store_true", help="print a JSON summary as last line")
        if name == "simulate":
            c.add_argument("--plot", type=Path,
                           help="PNG of u_tip(tau) over the last --plot-samples, pulses marked")
            c.add_argument("--plot-samples", type=_count, default=12,
                           help="sampling periods shown by --plot and --gif (default "
                           "%(default)s)")
            c.add_argument("--gif", type=Path,
                           help="animated GIF of the beam profile, one frame per "
                           "communication step of the last --plot-samples")
        if name == "verify":
            c.add_argument("--tol", type=float, default=1e-9,
                           help="largest accepted relative state deviation (default "
                           "%(default)s)")
    w = sub.add_parser("sweep", help="mode dominance over f1, from the batch map")
    _add_loop_options(w, SWEEP_STEPS, sweep=True)
    w.add_argument("--f1-min", type=float, default=DEFAULT_F1_MIN,
                   help="smallest f1 (default %(default)s)")
    w.add_argument("--f1-max", type=float, default=DEFAULT_F1_MAX,
                   help="largest f1 (default %(default)s)")
    w.add_argument("--points", type=_count, default=DEFAULT_POINTS,
                   help="number of f1 values (default %(default)s)")
    w.add_argument("--start", type=_floats, action="append", dest="starts",
                   help="initial modal positions of one start, velocities 0 (repeatable; "
                   "--x0 adds one more; default without either: rest and "
                   f"{_csv_numbers(default_starts(3)[1])},...)")
    w.add_argument("--offset-fractions", type=_floats,
                   help="the comparator-offset study instead: offsets y0 = each fraction "
                   "(comma-separated, e.g. 0,0.001,0.01,0.1,0.3) of the sensed amplitude at "
                   "y0 = 0 of every f1, from the first start and from the running "
                   "oscillation; writes offset_sweep.png and offset_sweep.json")
    w.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder (default %(default)s)")
    w.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    cc = sub.add_parser("crosscheck", help="FMI cross-check reference files for both FMUs")
    cc.add_argument("--out", type=Path, default=Path("crosscheck"),
                    help="output folder (default %(default)s)")
    cc.add_argument("--steps", type=_count, default=CROSSCHECK_STEPS,
                    help="sampling periods (default %(default)s)")
    cc.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    sp = sub.add_parser("spectrum", help="bitstream spectrum and limit-cycle period")
    _add_loop_options(sp, SPECTRUM_STEPS)
    sp.add_argument("--tail", type=_count, default=32_768,
                    help="analyse the last TAIL bits (default %(default)s; the steady state)")
    sp.add_argument("--source", choices=("map", "fmu"), default="map",
                    help="bits from the closed-form map (default) or the FMU co-simulation")
    sp.add_argument("--out", type=Path, default=Path("out"),
                    help="output folder (default %(default)s)")
    sp.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    d = sub.add_parser("demo", help="the paper's two cases (Figs. 4, 5), figures into --out")
    d.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder (default %(default)s)")
    d.add_argument("--scale", type=float, default=1.0,
                   help="factor on the samples per case (default %(default)s = the counts of "
                   "studies.demo.PAPER_CASES)")
    d.add_argument("--fmu-dir", type=Path, help="use the FMUs in this folder (default: build)")
    d.add_argument("--json", action="store_true", help="print a JSON summary as last line")
    _add_fidelity_parser(sub)
    _add_study_parser(sub)
    return parser


def _cmd_map(args: argparse.Namespace) -> dict[str, object]:
    from .physics.pdo_map import iterate_map

    p = _params(args)
    traj = iterate_map(p, args.steps)
    print(f"Ts = {p.Ts:.6g}, f = {np.array2string(p.f, precision=5)}, "
          f"alpha = {p.alpha[0]:.8f}, zeta = {np.array2string(p.zeta, precision=4)}")
    summary = _loop_summary(args, p, traj.x, traj.bits, {"command": "map",
                                                         "n_steps": args.steps})
    if args.csv:
        cols = [traj.t, traj.y, traj.bits, traj.impulse, *traj.x.T, *traj.v.T]
        names = ["t", "y", "b", "impulse"] + [f"x{i + 1}" for i in range(p.n_modes)] + [
            f"v{i + 1}" for i in range(p.n_modes)]
        np.savetxt(args.csv, np.column_stack(cols), delimiter=",", header=",".join(names),
                   comments="", fmt="%.17g")
        print(f"trajectory (post-pulse states) written to {args.csv}")
    return summary


def _check_clocks(args: argparse.Namespace) -> None:
    """--clocks is the clocked FMI 3.0 variant: refused without --fmi 3."""
    if args.clocks and args.fmi != 3:
        given = "without --fmi" if args.fmi is None else f"with --fmi {args.fmi}"
        raise ValueError(f"--clocks is invalid {given}: allowed only with --fmi 3 (clocks are "
                         "an FMI 3.0 feature)")


def _variant_flags(fmi: int, clocks: bool) -> str:
    return f"--fmi {fmi}" + (" --clocks" if clocks else "")


def _build(out: str | Path, n_modes: int, fmi: int, clocks: bool, native: bool):
    """The FMUs of one variant: FMI 3.0 (plain or clocked) is native only."""
    from .fmi.builds import build

    backend = "native" if native or fmi == 3 else "pythonfmu"
    return build(out, n_modes, backend=backend, fmi=fmi, clocks=clocks)


def _cmd_build(args: argparse.Namespace) -> dict[str, object]:
    _check_clocks(args)
    native = bool(args.native) or args.fmi == 3
    built = _build(args.out, args.modes, args.fmi, args.clocks, native)
    ssp = getattr(built, "ssp", None)
    for path in (built.beam, built.controller, ssp):
        if path is not None:
            print(f"wrote {path}")
    return {"command": "build", "native": native, "fmi": args.fmi,
            "clocks": bool(args.clocks), "n_modes": built.n_modes, "beam": str(built.beam),
            "controller": str(built.controller), "ssp": None if ssp is None else str(ssp)}


def _fmus(args: argparse.Namespace, tmp: str) -> tuple[Path, Path]:
    """The two FMUs of simulate/verify: from --fmu-dir (checked against --fmi/--clocks when
    given; without --fmi the master reads their variant), else built afresh (FMI 2.0
    pythonfmu, or the requested FMI 3.0 variant). Sets ``args.fmu_variant`` (None: read
    from --fmu-dir after the run)."""
    from .fmi.instance import FMUVariant
    from .fmi.master import check_pair

    _check_clocks(args)
    if args.fmu_dir is not None:
        beam, ctrl = args.fmu_dir / "ModalBeam.fmu", args.fmu_dir / "PulseController.fmu"
        for path in (beam, ctrl):
            if not path.is_file():
                raise ValueError(f"--fmu-dir = {str(args.fmu_dir)!r} is invalid: allowed a "
                                 f"folder with ModalBeam.fmu and PulseController.fmu "
                                 f"(pdo-fmu build --out DIR); {path.name} is missing")
        args.fmu_variant = None
        if args.fmi is not None:
            found = check_pair(beam, ctrl)
            wanted = FMUVariant(f"{args.fmi}.0", bool(args.clocks))
            if found != wanted:
                flags = _variant_flags(args.fmi, args.clocks)
                raise ValueError(f"--fmu-dir = {str(args.fmu_dir)!r} is invalid with {flags}: "
                                 f"allowed a folder of {wanted} FMUs (pdo-fmu build {flags} "
                                 f"--out DIR); its FMUs are {found}")
            args.fmu_variant = found
        return beam, ctrl
    fmi = args.fmi or 2
    built = _build(tmp, args.modes, fmi, args.clocks, native=False)
    args.fmu_variant = FMUVariant(f"{fmi}.0", bool(args.clocks))
    return built.beam, built.controller


def _loop_summary(args: argparse.Namespace, p: PDOParams, x: np.ndarray, bits: np.ndarray,
                  extra: dict[str, object]) -> dict[str, object]:
    """Loop state, amplitudes, dominant mode and last bits of a run, printed and returned.

    The loop state comes first: a latched or chattering loop has no dominant
    mode (``None`` in the JSON, "-" in the text; docs/design.md §4).
    """
    amp = steady_amplitude(x)
    window = max(1, len(bits) // 4)
    state = loop_state(amp, p.zeta, bits[-window:])
    summary = {
        **extra,
        "params": p.summary(),
        "loop_state": state,
        "amplitudes": amp.tolist(),
        "dominant_mode": dominant_mode(amp, state),
        "bits_last_64": bit_string(bits[-64:]),
    }
    summary |= _si_block(args, p, amp)
    dom = summary["dominant_mode"]
    print(f"loop {state}; amplitudes (half peak-to-peak, last quarter): "
          f"{np.array2string(amp, precision=5)}; dominant mode {'-' if dom is None else dom}")
    print(f"last bits: {summary['bits_last_64']}")
    return summary


def _cosim_summary(args: argparse.Namespace, p: PDOParams, cosim,
                   extra: dict[str, object]) -> dict[str, object]:
    from .fmi.master import check_pair

    s = cosim.samples()
    variant = args.fmu_variant or check_pair(args.fmu_dir / "ModalBeam.fmu",
                                             args.fmu_dir / "PulseController.fmu")
    print(f"FMUs: {variant}")
    return _loop_summary(args, p, cosim.x[s], cosim.b[s],
                         {"n_samples": len(cosim.b[s]) - 1, "substeps": cosim.substeps,
                          "fmi": variant.fmi_version, "clocks": variant.clocked, **extra})


def _cmd_simulate(args: argparse.Namespace) -> dict[str, object]:
    from .fmi.master import cosimulate

    p = _params(args)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        beam, ctrl = _fmus(args, tmp)
        cosim = cosimulate(p, args.steps, beam, ctrl, substeps=args.substeps)
    summary = _cosim_summary(args, p, cosim, {"command": "simulate"})
    if args.csv:
        cosim.to_csv(args.csv)
        print(f"trajectory (outputs before each pulse) written to {args.csv}")
    if args.plot or args.gif:
        from .studies.figures import animate_profile, case_label, plot_tip_motion

        rows = min(len(cosim.t), check_int("--plot-samples", args.plot_samples, 1, 10**6)
                   * cosim.substeps + 1)
        tail = slice(len(cosim.t) - rows, None)
        what = f"{case_label(p)}, step Ts/{cosim.substeps}"
        if args.plot:
            summary["plot"] = str(plot_tip_motion(cosim.t[tail], cosim.u_tip[tail],
                                                  cosim.impulse[tail], args.plot,
                                                  f"tip motion between pulses: {what}"))
            print(f"plot: {args.plot}")
        if args.gif:
            from tqdm import tqdm

            with tqdm(total=rows, unit="frame", desc="gif", disable=None,
                      file=sys.stderr) as bar:
                summary["gif"] = str(animate_profile(
                    cosim.t[tail], cosim.x[tail], args.gif, f"beam profile: {what}",
                    progress=lambda done, _total: bar.update(done - bar.n)))
            print(f"animation: {args.gif}")
    return summary


def _cmd_crosscheck(args: argparse.Namespace) -> dict[str, object]:
    from .fmi.build_pythonfmu import build_fmus
    from .fmi.crosscheck import write_crosscheck

    n = check_int("--steps", args.steps, 1, 10**7)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        built = build_fmus(tmp, 2)
        folders = write_crosscheck(args.out, built.beam, built.controller, n)
    for model, folder in folders.items():
        print(f"{model}: {folder}")
    return {"command": "crosscheck", **{k: str(v) for k, v in folders.items()}}


def _cmd_spectrum(args: argparse.Namespace) -> dict[str, object]:
    from .studies.bitstream import alias, bit_period, spectrum
    from .studies.figures import case_label, plot_spectrum

    p = _params(args)
    tail = check_int("--tail", args.tail, 16, 10**8)
    if args.source == "map":
        from .physics.pdo_map import iterate_map

        bits = iterate_map(p, args.steps).bits
    else:
        from .fmi.build_pythonfmu import build_fmus
        from .fmi.master import cosimulate

        with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
            built = build_fmus(tmp, p.n_modes)
            bits = cosimulate(p, args.steps, built.beam, built.controller).b
    bits = bits[-tail:]
    freq, power = spectrum(bits)
    aliases = alias(p.f)
    period = bit_period(bits, min(10_000, len(bits) // 2))
    order = np.argsort(power)[::-1]
    peaks: list[float] = []
    for k in order:  # the strongest distinct peaks (at least 3 bins apart)
        if all(abs(freq[k] - q) > 3 * freq[1] for q in peaks):
            peaks.append(float(freq[k]))
        if len(peaks) == 5:
            break
    at_modes = [float(power[int(np.argmin(np.abs(freq - a)))]) for a in aliases]
    x0 = _csv_numbers(p.x0)
    png = plot_spectrum(freq, power, aliases, p.f, args.out / "spectrum.png",
                        f"{case_label(p)}, x0 = ({x0}):\n"
                        f"last {len(bits)} of {args.steps} bits "
                        f"({'closed-form map' if args.source == 'map' else 'FMU co-simulation'})"
                        f"; period {period if period else 'none found'}")
    summary = {"command": "spectrum", "params": p.summary(), "source": args.source,
               "n_bits": int(len(bits)), "period": period, "peak_frequencies": peaks,
               "mode_aliases": aliases.tolist(), "power_at_mode_aliases": at_modes,
               "figure": str(png)}
    print(f"bit-pattern period: {period if period else 'none within the window'}; "
          f"strongest peaks {np.array2string(np.array(peaks), precision=4)} cycles/sample; "
          f"mode aliases {np.array2string(aliases, precision=4)}")
    print(f"figure: {png}")
    return summary


def _cmd_verify(args: argparse.Namespace) -> dict[str, object]:
    from .fmi.verify import verify

    p = _params(args)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        beam, ctrl = _fmus(args, tmp)
        tol = check_real("--tol", args.tol, 0.0, 1.0)
        result, cosim = verify(p, args.steps, beam, ctrl, substeps=args.substeps, tol=tol)
    summary = _cosim_summary(args, p, cosim,
                             {"command": "verify", "verification": result.to_dict()})
    print(result.report())
    if args.csv:
        cosim.to_csv(args.csv)
    summary["exit_status"] = 0 if result.ok else 1
    return summary


def _cmd_sweep(args: argparse.Namespace) -> dict[str, object]:
    import time

    from tqdm import tqdm

    from .studies.figures import case_label, plot_sweep
    from .studies.sweep import sweep

    for opt in ("f1", "Ts"):  # the sweep sets f1 itself: refuse rather than ignore
        if getattr(args, opt) is not None:
            raise ValueError(f"--{opt} = {getattr(args, opt)!r} is invalid with sweep: allowed "
                             "only --f1-min, --f1-max and --points (the sweep varies f1)")
    if args.xdot0 is not None:
        raise ValueError(f"--xdot0 = {_csv_numbers(args.xdot0)!r} is invalid with sweep: "
                         "allowed only starts at zero velocity (--start or --x0 positions)")
    base = _params(args)
    if args.physical_beam is not None:  # fs gives only f1, which the sweep replaces
        print(f"note: --fs = {args.fs!r} Hz sets f1 = {base.f1:.6g}; the sweep replaces it "
              "by --f1-min ... --f1-max (the beam still sets gamma and F0)", file=sys.stderr)
    lo = check_real("--f1-min", args.f1_min, 0.0, 1e6, lo_open=True)
    hi = check_real("--f1-max", args.f1_max, lo, 1e6)
    points = check_int("--points", args.points, 1, 100_000)
    m = base.n_modes
    starts = ([args.x0] if args.x0 is not None else []) + (args.starts or [])
    starts = starts or default_starts(m)
    f1 = np.linspace(lo, hi, points)
    if args.offset_fractions is not None:
        return _offset_study(args, base, f1, starts)
    t0 = time.perf_counter()
    with tqdm(total=args.steps, unit="step", desc=f"sweep {points} x {len(starts)} sets",
              disable=None, file=sys.stderr) as bar:
        result = sweep(f1, base, starts, args.steps,
                       progress=lambda n: bar.update(n - bar.n))
    seconds = time.perf_counter() - t0
    csv_path = result.to_csv(args.out / "sweep.csv")
    npz_path = result.to_npz(args.out / "sweep.npz")
    png = plot_sweep(result, args.out / "sweep.png",
                     f"{case_label(base, with_f1=False)}: {points} values of f₁, "
                     f"{args.steps} samples each (closed-form map)")
    summary = {"command": "sweep", "params": base.summary(), "seconds": seconds,
               **result.summary(), "csv": str(csv_path), "npz": str(npz_path),
               "figure": str(png)}
    states = ", ".join(f"{k} {v}" for k, v in summary["states_first_start"].items())
    modes = ", ".join(f"{k} {v}" for k, v in
                      summary["dominant_counts_oscillating_first_start"].items())
    print(f"{points} x {len(starts)} runs of {args.steps} samples in {seconds:.1f} s")
    print(f"loop states (first start): {states}; dominant mode where it oscillates: {modes}; "
          f"starts disagree at {summary['disagreeing_points']} points")
    if summary["f1_with_fewer_than_5_decay_times"]:
        print(f"note: {summary['f1_with_fewer_than_5_decay_times']} values of f1 ran for fewer "
              "than 5 decay times 1/(1-alpha) (small f1): raise --steps there")
    print(f"wrote {csv_path}, {npz_path}, {png}")
    return summary


def _offset_study(args: argparse.Namespace, base: PDOParams, f1: np.ndarray,
                  starts: list) -> dict[str, object]:
    """``sweep --offset-fractions``: studies.sweep.offset_sweep, its figure and JSON."""
    import time

    from .studies.figures import case_label, plot_offset_sweep
    from .studies.sweep import offset_sweep

    if base.offset != 0.0:
        raise ValueError(f"--offset = {base.offset!r} is invalid with --offset-fractions: "
                         "allowed only 0 (the study sets the offset of every point)")
    t0 = time.perf_counter()
    print(f"offset study: {len(args.offset_fractions)} fractions x {len(f1)} values of f1 "
          f"x 2 starts, {args.steps} samples each ...", file=sys.stderr)
    result = offset_sweep(f1, base, args.offset_fractions, starts[:1], args.steps)
    seconds = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    png = plot_offset_sweep(result, args.out / "offset_sweep.png",
                            f"comparator offset y₀: {case_label(base, with_f1=False)}, "
                            f"{len(f1)} values of f₁, {args.steps} samples each")
    summary = {"command": "sweep", "study": "offset", "params": base.summary(),
               "seconds": seconds, **result.summary(),
               "f1": result.f1.tolist(), "sensed_amplitude": result.sensed_amplitude.tolist(),
               "rest_latch_offset": result.rest_latch.tolist(), "figure": str(png)}
    path = args.out / "offset_sweep.json"
    path.write_text(json.dumps(summary, indent=1))
    for row in summary["rows"]:  # type: ignore[union-attr]
        states = ", ".join(f"{k} {v}" for k, v in row["states"].items())
        print(f"y0 = {row['fraction']:g} x amplitude, {row['start']}: {states}")
    print(f"wrote {png}, {path}")
    summary["json"] = str(path)
    return summary


def _cmd_demo(args: argparse.Namespace) -> dict[str, object]:
    from .studies.demo import run_demo

    scale = check_real("--scale", args.scale, 0.0, 100.0, lo_open=True)
    summary = run_demo(args.out, scale, args.fmu_dir)
    for name, case in summary.items():
        c = case  # type: ignore[assignment]
        amp = np.array2string(np.array(c["amplitudes"]), precision=4)
        ver = c["verification"]
        dom = "-" if c["dominant_mode"] is None else c["dominant_mode"]
        print(f"{name}: f1 = {c['params']['f1']}, {c['n_samples']} samples through the FMUs: "
              f"loop {c['loop_state']}, A = {amp}, dominant mode {dom}")
        print(f"  vs map: bit mismatches {ver['bit_mismatches']}, max rel. deviation "
              f"x {ver['max_rel_dx']:.2e}, v {ver['max_rel_dv']:.2e}"
              f" -> {'AGREE' if ver['ok'] else 'DISAGREE'}")
        alt = c["from_x0_1e-3_map"]
        alt_dom = "-" if alt["dominant_mode"] is None else alt["dominant_mode"]
        print(f"  (from x0 = (1e-3, 0) instead: loop {alt['loop_state']}, dominant mode "
              f"{alt_dom}, map)")
        print(f"  figure: {c['figure']}")
    print(f"summary: {Path(args.out) / 'summary.json'}")
    ok = all(c["verification"]["ok"] for c in summary.values())  # type: ignore[index]
    return {"command": "demo", **summary, "exit_status": 0 if ok else 1}


_COMMANDS = {"map": _cmd_map, "sweep": _cmd_sweep, "spectrum": _cmd_spectrum,
             "build": _cmd_build, "simulate": _cmd_simulate, "verify": _cmd_verify,
             "crosscheck": _cmd_crosscheck, "demo": _cmd_demo}
_LOADS_FMUS = {"simulate", "verify", "demo", "spectrum", "crosscheck"}


# --- fidelity: the M-mode map against the beam PDE (issue #12 point 4) --------------------
def _add_fidelity_parser(sub: argparse._SubParsersAction) -> None:
    """``pdo-fmu fidelity``: loop options as for simulate, the models' sizes, --accuracy."""
    from .studies.fidelity import DEFAULT_ELEMENTS, DEFAULT_GALERKIN_MODES, MAP_MODES

    f = sub.add_parser("fidelity", help="modal truncation measured: the M-mode map against "
                       "a Galerkin (hundreds of modes) and a finite-element beam model")
    _add_loop_options(f, MAP_STEPS)
    f.add_argument("--accuracy", type=float, default=1e-3,
                   help="requested open-loop tip accuracy, relative to the tip amplitude: "
                   "report the M it needs (default %(default)s)")
    f.add_argument("--map-modes", type=_floats, default=tuple(MAP_MODES),
                   help="truncations M of the map, comma-separated (default "
                   f"{_csv_numbers(MAP_MODES)})")
    f.add_argument("--galerkin-modes", type=_count, default=DEFAULT_GALERKIN_MODES,
                   help="modes K of the reference Galerkin model (default %(default)s)")
    f.add_argument("--elements", type=_count, default=DEFAULT_ELEMENTS,
                   help="cubic Hermite elements of the FE model (default %(default)s)")
    f.add_argument("--bits", choices=("reference", "map"), default="reference",
                   help="open-loop bitstream: the reference's own closed loop or the map's "
                   "(default %(default)s)")
    f.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder for fidelity.json and fidelity.png (default "
                   "%(default)s)")
    f.add_argument("--json", action="store_true", help="print a JSON summary as last line")


def _cmd_fidelity(args: argparse.Namespace) -> dict[str, object]:
    import time

    from tqdm import tqdm

    from .studies.fidelity import fidelity, plot_fidelity
    from .studies.figures import case_label

    p = _params(args)
    modes = []
    for m in args.map_modes:
        if m != int(m):
            raise ValueError(f"--map-modes = {_csv_numbers(args.map_modes)!r} is invalid: "
                             "allowed whole numbers 1 ... 100")
        modes.append(int(m))
    bars: dict[str, tqdm] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            for bar in bars.values():
                bar.close()
            bars[stage] = tqdm(total=total, unit="step", desc=stage, disable=None,
                               file=sys.stderr)
        bars[stage].update(done - bars[stage].n)

    t0 = time.perf_counter()
    try:
        result = fidelity(p, args.steps, map_modes=modes, galerkin_modes=args.galerkin_modes,
                          elements=args.elements, accuracy=args.accuracy,
                          bits_from=args.bits, progress=progress)
    except ModuleNotFoundError as err:  # scipy missing: a set-up problem, not a bug (exit 2)
        raise ValueError(str(err)) from None
    finally:
        for bar in bars.values():
            bar.close()
    seconds = time.perf_counter() - t0
    result["seconds"] = seconds
    json_path = args.out / "fidelity.json"
    json_path.write_text(json.dumps(result, indent=1) + "\n")
    png = plot_fidelity(result, args.out / "fidelity.png",
                        f"{case_label(p)}\n{args.steps} samples, open loop, the bits of "
                        f"the {args.bits}; window: the last quarter")
    ol = result["open_loop"]
    print(f"{args.steps} samples in {seconds:.1f} s; reference {result['reference']}, "
          f"{result['fe']}; tip amplitude {ol['tip_amplitude']:.6g}")
    print("open-loop tip error / amplitude (max over the last quarter):")
    for m, e in ol["map"].items():
        print(f"  M = {m:>3}: {e['max_rel']:.3e} (rms {e['rms_rel']:.3e})")
    slope = ol["slope_rms_rel"]
    fit = "-" if slope is None else f"M^{slope:.2f}"
    print(f"  {result['fe']} vs {result['reference']}: {ol['fe_vs_reference']['max_rel']:.3e}"
          f"; fitted decay (rms, 10 <= M <= K/4): {fit}")
    for top in ol["strongest_modes_above_10"][:1]:
        print(f"  largest mode above 10: {top['mode']} (alias {top['alias']:.4f} of the "
              f"sampling, {top['over_white']:.2g} x its white-bit level, rms "
              f"{top['rms_rel']:.2e})")
    cl = result["closed_loop"]
    print("closed loop (own bits): tip amplitude, bit agreement with the reference (window):")
    for name, c in cl.items():
        print(f"  {name:>16}: {c['tip_amplitude']:.6g} ({c['tip_amplitude_rel_error']:+.2e}),"
              f" bits {c['bits']['fraction_window']:.4f}")
    needed = result["modes_needed"]
    if needed is None:
        print(f"no M <= {args.galerkin_modes} reaches the accuracy {args.accuracy:g}")
    else:
        note = "" if result["modes_needed_resolved"] else (
            f" (above K/4 = {args.galerkin_modes / 4:g}: near the reference's own "
            "truncation, raise --galerkin-modes)")
        print(f"modes needed for a tip accuracy {args.accuracy:g}: M = {needed}{note}")
    print(f"wrote {json_path}, {png}")
    return {"command": "fidelity", "json": str(json_path), "figure": str(png),
            **{k: result[k] for k in ("n_samples", "reference", "fe", "accuracy",
                                      "modes_needed", "modes_needed_resolved", "seconds")},
            "open_loop_max_rel": {m: e["max_rel"] for m, e in ol["map"].items()},
            "fe_vs_reference_max_rel": ol["fe_vs_reference"]["max_rel"],
            "slope_rms_rel": ol["slope_rms_rel"],
            "closed_loop": {k: {"tip_amplitude": c["tip_amplitude"],
                                "bit_agreement": c["bits"]["fraction_window"]}
                            for k, c in cl.items()}}


_COMMANDS["fidelity"] = _cmd_fidelity


# --- study: design studies at scale on Dask (issue #13 points 1-3) -----------------------
def _add_study_parser(sub: argparse._SubParsersAction) -> None:
    """``pdo-fmu study SPEC.toml --out DIR [--workers N] [--scheduler ADDR] [--resume]``."""
    s = sub.add_parser("study", help="Monte Carlo / grid design study from a TOML spec, on "
                       "dask.distributed (resumable)")
    s.add_argument("spec", type=Path, metavar="SPEC.toml",
                   help="the study spec (pdo_fmu/studies/spec.py; examples/tolerance.toml)")
    s.add_argument("--out", type=Path, required=True,
                   help="output folder: study.json, chunks/, samples.csv/npz, summary.json, "
                   "yield.png, histograms.png, failures.png")
    s.add_argument("--workers", type=_count, default=None,
                   help="worker processes of a local Dask cluster (default: the machine's "
                   "CPUs); 0 = serially in this process")
    s.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster instead (its workers must import "
                   "pdo_fmu and, for the FMU engine, see --out)")
    s.add_argument("--resume", action="store_true",
                   help="continue the study in --out (same spec; finished chunks are kept)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--json", action="store_true", help="print a JSON summary as last line")


def _cmd_study(args: argparse.Namespace) -> dict[str, object]:
    from .studies.study import run_study

    s = run_study(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                  resume=args.resume, progress=not args.no_progress)
    lo, hi = s["yield_ci95"]
    print(f"{s['n_samples']} samples ({s['run']['mode']}, {s['run']['chunks_resumed']} of "
          f"{s['run']['chunks']} chunks resumed, {s['run']['elapsed_s']:.1f} s): "
          f"yield {s['yield']:.4f} [{lo:.4f}, {hi:.4f}] (Wilson 95 %), pass = {s['criterion']}")
    for q in s["parameters"]:
        rho = q["spearman_with_failure"]
        print(f"  {q['name']}: Spearman with failure "
              f"{'-' if rho is None else f'{rho:+.3f}'}, yield below/above median "
              f"{q['yield_below_median']:.3f}/{q['yield_at_or_above_median']:.3f}")
    print(f"most influential: {', '.join(s['ranking'][:2]) or '-'}")
    for path in s["files"].values():
        print(f"wrote {path}")
    return {"command": "study", **s}


_COMMANDS["study"] = _cmd_study
_LOADS_FMUS.add("study")  # the FMU engine may load FMUs in this process (--workers 0)


def _suggest_options(sub: argparse.ArgumentParser, unknown: Sequence[str]) -> str:
    """ "; did you mean '--gamma'?" for the first unknown option with a close match."""
    known = [o for action in sub._actions for o in action.option_strings]
    for tok in unknown:
        if tok.startswith("-"):
            close = difflib.get_close_matches(tok.split("=", 1)[0], known, n=1, cutoff=0.6)
            if close:
                return f"; did you mean '{close[0]}'?"
    return ""


def _probe(option: str, path: Path, folder: Path) -> None:
    """ValueError unless a file can be created in ``folder`` (works for root too)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        raise ValueError(f"{option} = {str(path)!r} is invalid: allowed a writable location; "
                         f"cannot write into {str(folder)!r} ({err.strerror})") from None
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{option} = {str(path)!r} is invalid: allowed a writable file; "
                         "this one is read-only")


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse unwritable output paths before any work starts (exit 2).

    Files (``--csv``, ``--plot``, ``--gif``) must go into an existing folder;
    ``--out`` folders are created (with their parents) when missing.
    """
    for dest in ("csv", "plot", "gif"):
        path = getattr(args, dest, None)
        if path is None:
            continue
        option, folder = f"--{dest}", path.parent
        if path.is_dir():
            raise ValueError(f"{option} = {str(path)!r} is invalid: allowed a file name; "
                             "this is a folder")
        if not folder.is_dir():
            what = "is not a folder" if folder.exists() else "does not exist"
            raise ValueError(f"{option} = {str(path)!r} is invalid: allowed a file in an "
                             f"existing folder; {str(folder)!r} {what}")
        _probe(option, path, folder)
    out = getattr(args, "out", None)
    if out is not None:
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out = {str(out)!r} is invalid: allowed a folder; this is a file")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ValueError(f"--out = {str(out)!r} is invalid: allowed a folder that can be "
                             f"created; {err.strerror}") from None
        _probe("--out", out, out)


def _is_fmu_error(err: BaseException) -> bool:
    """fmpy's FMICallException, or an exception raised inside fmpy (loading an FMU)."""
    try:
        import fmpy
        from fmpy.fmi1 import FMICallException
    except ImportError:  # pragma: no cover - fmpy is a dependency
        return False
    if isinstance(err, FMICallException):
        return True
    root = os.path.dirname(os.path.abspath(fmpy.__file__)) + os.sep
    return any(os.path.abspath(f.filename).startswith(root)
               for f in traceback.extract_tb(err.__traceback__))


def run(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its exit status (0 ok, 1 disagreement/FMU/internal error,
    2 bad input)."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # no command: list the commands
        parser.print_help()
        return 2
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        sub = parser.commands[args.command]  # type: ignore[attr-defined]
        sub.error(f"unrecognized arguments: {' '.join(unknown)}"
                  + _suggest_options(sub, unknown))
    try:
        _check_outputs(args)
        summary = _COMMANDS[args.command](args)
    except (ValueError, PrerequisiteError) as err:  # bad input, or a tool to install
        print(f"pdo-fmu {args.command}: error: {err}", file=sys.stderr)
        return 2
    except Exception as err:
        if _is_fmu_error(err):  # an FMU call or load failed: report it with the FMU's log
            from .fmi.instance import fmu_messages

            print(f"pdo-fmu {args.command}: FMU error: {err}", file=sys.stderr)
            for status, _category, message in fmu_messages():
                if status >= 2:
                    print(f"  FMU log: {message}", file=sys.stderr)
            return 1
        print(f"pdo-fmu {args.command}: internal error (a bug in pdo-fmu, please report it "
              f"with the command line): {type(err).__name__}: {err}", file=sys.stderr)
        if os.environ.get(DEBUG_ENV, "0") not in ("", "0"):
            traceback.print_exc()
        else:
            print(f"  (set {DEBUG_ENV}=1 for the traceback)", file=sys.stderr)
        return 1
    if getattr(args, "json", False):
        print(json.dumps(summary))
    return int(summary.get("exit_status", 0))  # type: ignore[call-overload]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pdo-fmu``; commands that load FMUs end the process with os._exit."""
    status = run(argv)
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in _LOADS_FMUS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
