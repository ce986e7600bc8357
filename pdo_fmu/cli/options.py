"""The options of ``pdo-fmu``: argument types, the parser class and the loop options.

The loop options are generated from the parameter rows of the interface table
(:data:`pdo_fmu.core.interface.TABLE`): one option per row, its type, help text and
announced default from the row, the ranges from :data:`pdo_fmu.core.limits.LIMITS`
and the defaults from :data:`~pdo_fmu.core.limits.DEFAULTS` (through ``PDOParams``).
The SI options of a physical beam are the inputs of
:data:`pdo_fmu.physics.units.SI_INPUTS`. :func:`loop_params` turns the parsed options
into the ``PDOParams`` of the run (docs/design.md §1, §5).
"""

from __future__ import annotations

import argparse
import difflib
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.interface import LOOP_MODELS, TABLE, Variable
from ..core.limits import DEFAULTS, LIMITS, MAP_LIMITS, check_seed
from ..core.validation import check_int
from ..fmi.platforms import PLATFORM_TUPLES
from ..physics.params import PDOParams
from ..physics.pdo_map import MAX_STEPS
from ..physics.units import SI_DERIVED, SI_INPUTS

if TYPE_CHECKING:
    from ..physics.units import PhysicalBeam

__all__ = ["Parser", "count", "floats", "per_mode", "csv_numbers", "flag", "add_loop_options",
           "add_json", "out_option", "check_steps", "loop_params", "physical_beam",
           "seed_value", "NOISE_OPTIONS", "noise_given",
           "suggest_options", "platform_list", "FMI_HELP", "CLOCKS_HELP", "PLATFORMS_HELP",
           "MAP_STEPS", "SPECTRUM_STEPS", "CROSSCHECK_STEPS"]

#: samples of map/simulate/verify (and fidelity), spectrum and crosscheck without --steps
MAP_STEPS, SPECTRUM_STEPS, CROSSCHECK_STEPS = 10_000, 100_000, 2000


def count(text: str) -> int:
    """A count given as an integer or an integer-valued float ('1e5' -> 100000)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value != int(value):
        raise argparse.ArgumentTypeError(
            f"{text!r} is invalid: allowed a whole number (e.g. 100000 or 1e5)")
    return int(value)


def floats(text: str) -> list[float]:
    """A comma-separated list of numbers ('1e-3,0')."""
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers (e.g. 1e-3,0)"
        ) from None


def per_mode(text: str) -> float | tuple[float, ...]:
    """One number (every mode) or a comma-separated list (one per mode): --gamma, --Q."""
    values = floats(text)
    return values[0] if len(values) == 1 else tuple(values)


def csv_numbers(values: Sequence[float]) -> str:
    """Numbers as the options take them: comma-separated, ``%g``."""
    return ",".join(f"{v:g}" for v in values)


def platform_list(text: str) -> tuple[str, ...]:
    """``--platforms``: comma-separated FMI 3.0 platform tuples or ``all``, in table order
    (:func:`pdo_fmu.fmi.platforms.parse_platforms`, docs/platforms.md)."""
    from ..fmi.platforms import parse_platforms

    try:
        return parse_platforms(text)
    except ValueError as err:  # argparse's own message: "argument --platforms: ..."
        raise argparse.ArgumentTypeError(str(err)) from None


def seed_value(text: str) -> int:
    """``--seed``: a whole number, read exactly (``count`` goes through a float: 53 bits)."""
    try:
        return int(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is invalid: allowed an integer 0 ... 2**64 - 1 (e.g. 2026)") from None


def flag(name: str) -> str:
    """The option of a parameter name: ``xi_s`` -> ``--xi-s``."""
    return "--" + name.replace("_", "-")


#: What each FMU variant is for (the help texts of --fmi and --clocks).
FMI_HELP = ("FMI version of the FMUs: 2 = FMI 2.0 (pythonfmu, or C with --native; what "
            "most importers run) or 3 = FMI 3.0 (native C only, --native implied: array "
            "variables x, xdot, v, u, M as a structural parameter)")
CLOCKS_HELP = ("with --fmi 3 only: the clocked FMI 3.0 variant (the controller's sampling "
               "instants as a periodic input clock, b and impulse clocked, the beam's kick a "
               "discrete state change in Event Mode), for importers with FMI 3 clocks; "
               "without it the FMI 3.0 FMUs run in plain Step Mode with the FMI 2.0 "
               "semantics, for importers without clock support")
PLATFORMS_HELP = ("the platforms the FMUs get binaries for, as comma-separated FMI 3.0 "
                  f"platform tuples: {', '.join(PLATFORM_TUPLES)}, or all (default: this "
                  "machine's only); others than this machine's: native FMUs only (--native "
                  "or --fmi 3), cross-built by zig cc (pip install 'pdo-fmu[platforms]')")


class Parser(argparse.ArgumentParser):
    """argparse with a "did you mean" for mistyped choices (commands, --source …).

    No prefix matching (``allow_abbrev=False``, also for every sub-parser): ``--step 100``
    is an unknown option with "did you mean '--steps'?", not ``--steps 100``.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = [c.strip().strip("'\"") for c in m.group(2).split(",")]
            close = difflib.get_close_matches(m.group(1), choices, n=1, cutoff=0.5)
            if close:
                message += f"; did you mean '{close[0]}'?"
        super().error(message)


def suggest_options(sub: argparse.ArgumentParser, unknown: Sequence[str]) -> str:
    """ "; did you mean '--gamma'?" for the first unknown option with a close match."""
    known = [o for action in sub._actions for o in action.option_strings]
    for tok in unknown:
        if tok.startswith("-"):
            close = difflib.get_close_matches(tok.split("=", 1)[0], known, n=1, cutoff=0.6)
            if close:
                return f"; did you mean '{close[0]}'?"
    return ""


def add_json(p: argparse.ArgumentParser) -> None:
    """``--json``: the summary as the last line of output (docs/design.md §4)."""
    p.add_argument("--json", action="store_true", help="print a JSON summary as last line")


# --- the loop options ------------------------------------------------------------------------
def _loop_rows() -> list[Variable]:
    """The parameter rows of the loop's FMUs (LOOP_MODELS): one CLI option each.

    Except the beam's ``pulse_duration`` (δ·Ts as a time): the loop gives the pulse
    as ``--pulse-width`` δ, a physical beam as the SI ``--pulse-duration`` (seconds).
    """
    return [row for model in LOOP_MODELS for row in TABLE[model]
            if row.causality == "parameter" and row.name != "pulse_duration"
            and row.name not in NOISE_OPTIONS]


def _loop_option(g: argparse._ActionsContainer, row: Variable, sweep: bool) -> None:
    """One option from a table row: type, help and announced default from the row."""
    text = row.description.replace("{i}", "i")
    # the map's range where it is wider than the FMUs' (F0 = 0: the open loop, model §11)
    limit = MAP_LIMITS.get(row.name, row.allowed)
    allowed = limit.describe(row.name) if limit else ""
    if row.shape == "modes" and row.name not in ("x0", "xdot0"):  # gamma: one or per mode
        g.add_argument(flag(row.name), type=per_mode, default=None,
                       help=f"{text}; one value for every mode or one per mode, comma-"
                       f"separated; allowed {allowed} (default "
                       f"{row.start(1)[0]})")  # type: ignore[operator]
        return
    if row.shape == "modes":
        if sweep and row.name == "x0":
            g.add_argument("--x0", type=floats,
                           help="initial modal positions of one more start (like --start)")
        elif sweep:
            g.add_argument(flag(row.name), type=floats,
                           help="refused by sweep: every start begins with zero velocities")
        else:
            g.add_argument(flag(row.name), type=floats,
                           help=f"{text}, comma-separated, one per mode (default "
                           f"{csv_numbers(row.start(3))},...)")  # type: ignore[operator]
        return
    kind = count if row.type == "Integer" else float
    shown = f"{row.start:+d}" if row.name == "sigma" else row.start
    # what a physical beam determines defaults to None (PDOParams fills in the default)
    default = None if row.name in SI_DERIVED else row.start
    g.add_argument(flag(row.name), type=kind, default=default,
                   help=f"{text}; allowed {allowed} (default {shown})")


#: The help texts of the SI options, one per input of physics/units.py SI_INPUTS.
_SI_HELP = {
    "length": "beam length l (m)",
    "width": "beam width b (m)",
    "thickness": "beam thickness h (m)",
    "E": "Young's modulus (Pa)",
    "density": "density (kg/m^3)",
    "c": "viscous damping per length (N*s/m^2)",
    "Q": "quality factor of mode 1 (gamma = Omega_1^2/Q for every mode), or one per mode, "
         "comma-separated (gamma_i = Omega_i^2/Q_i; as many as --modes); instead of --c",
    "fs": "sampling frequency (Hz)",
    "impulse": "impulse per pulse (N*s)",
    "force": "pulse force (N), with --pulse-duration (impulse force*duration)",
    "pulse_duration": "pulse duration d (s), 0 <= d < 1/fs: a finite pulse of width delta = "
                      "d*fs, the force impulse/d for the time d (without it: the paper's kick)",
    "temperature": "temperature (K) of the thermomechanical noise: kT = k_B*T*l/(EI) in the "
                   "units of the energy (docs/model.md section 11.2); instead of --kT",
}

#: The noise options (docs/model.md §11), the map's parameters of core/limits.MAP_LIMITS;
#: none by default (PDOParams' defaults: the noise-free loop, today's bits).
NOISE_OPTIONS = ("kT", "comparator_noise", "pulse_noise", "seed")
_NOISE_HELP = {
    "kT": "thermal energy of the force noise on every mode, in the units of the energy "
          "output (<xdot_i^2> = kT, Omega_i^4 <x_i^2> = kT; docs/model.md section 11.2)",
    "comparator_noise": "standard deviation of the Gaussian noise added to the sensed "
                        "deflection before the comparator (section 11.3)",
    "pulse_noise": "relative standard deviation of each pulse's strength F0 (section 11.3)",
    "seed": "seed of the noise: the draws of sample n depend only on (seed, source, n) "
            "(section 11.1)",
}


def _noise_options(p: argparse.ArgumentParser) -> None:
    """``--kT``, ``--comparator-noise``, ``--pulse-noise``, ``--seed`` (docs/model.md §11)."""
    g = p.add_argument_group("noise (docs/model.md section 11; none by default)")
    for name in NOISE_OPTIONS:
        allowed = ("0 <= seed <= 2**64 - 1" if name == "seed"
                   else MAP_LIMITS[name].describe(name))
        g.add_argument(flag(name), type=seed_value if name == "seed" else float,
                       default=None, help=f"{_NOISE_HELP[name]}; allowed {allowed} "
                       f"(default {DEFAULTS[name]})")


def noise_given(args: argparse.Namespace) -> list[str]:
    """The noise options given a non-zero value (``--temperature`` counts as ``--kT``)."""
    given = [flag(n) for n in NOISE_OPTIONS[:3] if getattr(args, n, None)]
    if getattr(args, "temperature", None):
        given.append("--temperature")
    return given


def add_loop_options(p: argparse.ArgumentParser, steps: int, sweep: bool = False,
                     noise: bool = False) -> None:
    """The loop options, one per parameter row of the interface table (core/interface.py).

    Types, help texts and announced defaults come from the table, the values from
    ``PDOParams`` (core/limits.py ``DEFAULTS``); ``--f1`` is the alternative to ``--Ts``
    (Ts = 2π f₁/ω_d,₁, eq. (14)) and ``--modes`` gives M (docs/design.md §1). ``noise``:
    also the noise options and ``--temperature`` (docs/model.md §11).
    """
    g = p.add_argument_group("loop parameters (dimensionless, eq. (3))")
    rate = g.add_mutually_exclusive_group()
    no = " (refused by sweep: it varies f1 over --f1-min ... --f1-max)" if sweep else ""
    rate.add_argument("--f1", type=float, help="sample ratio of mode 1, Ts = 2 pi f1/omega_d1 "
                      + (no or f"(default {DEFAULTS['f1']})"))
    g.add_argument("--modes", type=count, default=DEFAULTS["n_modes"],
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
    g.add_argument("--steps", type=count, default=steps,
                   help="number of samples (default %(default)s)")
    si = p.add_argument_group(
        "physical beam in SI units (instead of --gamma, --f1/--Ts, --F0; eq. (3))")
    for name in SI_INPUTS:
        if name == "temperature" and not noise:
            continue
        si.add_argument(flag(name), type=per_mode if name == "Q" else float,
                        help=_SI_HELP[name])
    if noise:
        _noise_options(p)


def check_steps(args: argparse.Namespace) -> None:
    """``--steps``: 1 ... MAX_STEPS samples (the map's longest run, as a study's run.steps).

    A run of no steps has no loop state to report (the start alone is not a latched loop).
    """
    if getattr(args, "steps", None) is not None:
        check_int("--steps", args.steps, 1, MAX_STEPS)


def physical_beam(args: argparse.Namespace) -> PhysicalBeam | None:
    """The physical beam of the SI options, or None when none is given."""
    from ..physics.units import PhysicalBeam

    beam_keys = [k for k in SI_INPUTS if k != "temperature"]
    if all(getattr(args, k, None) is None for k in beam_keys):
        if getattr(args, "temperature", None) is not None:
            raise ValueError(f"--temperature = {args.temperature!r} is invalid without a "
                             "physical beam: allowed only with the SI options (--length, "
                             "--width, --thickness, --E, --density, --fs, --c or --Q, "
                             "--impulse); the dimensionless loop takes --kT")
        return None
    missing = [k for k in ("length", "width", "thickness", "E", "density", "fs")
               if getattr(args, k) is None]
    if missing:
        raise ValueError(f"{flag(missing[0])} = None is invalid: a physical "
                         "beam needs --length, --width, --thickness, --E, --density, --fs, "
                         "--c or --Q, and --impulse (or --force and --pulse-duration)")
    if isinstance(args.Q, tuple) and len(args.Q) != args.modes:
        raise ValueError(f"--Q = {csv_numbers(args.Q)} is invalid: allowed one quality factor "
                         f"or one per mode ({args.modes} with --modes {args.modes}), not "
                         f"{len(args.Q)}")
    clash = [k for k in SI_DERIVED if getattr(args, k) is not None]
    if clash:
        raise ValueError(f"--{clash[0]} = {getattr(args, clash[0])!r} is invalid with a "
                         "physical beam: allowed only one of the SI and the dimensionless form")
    return PhysicalBeam(args.length, args.width, args.thickness, args.E, args.density,
                        damping=args.c, q_factor=args.Q)


def loop_params(args: argparse.Namespace) -> PDOParams:
    """The PDOParams of the loop options (a table row each) or of the physical beam.

    Sets ``args.physical_beam`` (None without SI options) for the SI report. The noise
    options are checked here, naming the option (docs/model.md §11).
    """
    given = {row.name: getattr(args, row.name) for row in _loop_rows()}
    loop = {k: v for k, v in given.items() if v is not None and k not in SI_DERIVED}
    loop["n_modes"] = args.modes
    if getattr(args, "pulse_width", None) is not None:
        loop["pulse_width"] = args.pulse_width
    loop.update(_noise_values(args))
    temperature = getattr(args, "temperature", None)
    if temperature is not None:
        SI_INPUTS["temperature"].check("--temperature", temperature)
        if "kT" in loop:
            raise ValueError(f"--kT = {loop['kT']!r} is invalid with --temperature = "
                             f"{temperature!r}: allowed one of them (--temperature gives "
                             "kT = k_B*T*l/(EI) of the physical beam)")
    beam = physical_beam(args)
    args.physical_beam = beam
    if beam is not None:
        return beam.pdo_params(args.fs, impulse=args.impulse, force=args.force,
                               pulse_duration=args.pulse_duration, temperature=temperature,
                               **loop)
    rate = {k: getattr(args, k) for k in SI_DERIVED if getattr(args, k) is not None}
    return PDOParams(**loop, **rate)


def _noise_values(args: argparse.Namespace) -> dict[str, float | int]:
    """The noise options given, each checked against core/limits.MAP_LIMITS by its flag."""
    out: dict[str, float | int] = {}
    for name in NOISE_OPTIONS:
        value = getattr(args, name, None)
        if value is None:
            continue
        out[name] = (check_seed(value, flag(name)) if name == "seed"
                     else MAP_LIMITS[name].check(flag(name), value))
    return out


class _StoreOut(argparse.Action):
    """``--out``, remembering that it was given (``args.out_given``)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        namespace.out_given = True


def out_option(p: argparse.ArgumentParser, default: str, text: str = "output folder") -> None:
    """``--out DIR`` (created when missing, docs/design.md §5); ``args.out_given`` says
    whether it was given or is the default."""
    p.add_argument("--out", type=Path, default=Path(default), action=_StoreOut,
                   help=f"{text} (default %(default)s)")
    p.set_defaults(out_given=False)
