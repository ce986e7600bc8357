"""The FMU commands: ``build``, ``simulate``, ``verify``, ``crosscheck``.

:func:`build_fmus` is the one place the CLI builds FMUs (every command that needs
them calls it): FMI 2.0 pythonfmu or native C, FMI 3.0 plain or clocked (native only).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ...core.limits import DEFAULTS
from ...core.validation import check_int, check_real
from ...physics.params import PDOParams
from ...studies.files import atomic_path
from ..options import (
    CLOCKS_HELP,
    CROSSCHECK_STEPS,
    FMI_HELP,
    MAP_STEPS,
    PLATFORMS_HELP,
    add_json,
    add_loop_options,
    count,
    loop_params,
    platform_list,
)
from .summary import check_record, loop_summary

if TYPE_CHECKING:
    from ...fmi.packaging import BuiltFMUs

__all__ = ["build_fmus", "build_options", "build", "simulate_options", "simulate",
           "verify_options", "verify", "crosscheck_options", "crosscheck"]


def build_fmus(out: str | Path, n_modes: int, *, fmi: int = 2, clocks: bool = False,
               native: bool = False, platforms: Sequence[str] | None = None,
               counter: bool = False) -> BuiltFMUs:
    """The two FMUs (and for FMI 2.0 the SSP) of one variant, built into ``out``.

    FMI 3.0 (plain or clocked) is native only; FMI 2.0 is pythonfmu unless ``native``.
    The one place the CLI builds FMUs (``beam``, ``controller``, ``n_modes``, FMI 2.0
    also ``ssp``); ``platforms``: the FMI 3.0 tuples of the binaries (default the host's);
    ``counter``: also the read-out FrequencyCounter (FMI 2.0: and PDOCounter.ssp).
    """
    from ...fmi.builds import build

    backend = "native" if native or fmi == 3 else "pythonfmu"
    return build(out, n_modes, backend=backend, fmi=fmi, clocks=clocks, platforms=platforms,
                 counter=counter)


def _check_clocks(args: argparse.Namespace) -> None:
    """--clocks is the clocked FMI 3.0 variant: refused without --fmi 3."""
    if args.clocks and args.fmi != 3:
        given = "without --fmi" if args.fmi is None else f"with --fmi {args.fmi}"
        raise ValueError(f"--clocks is invalid {given}: allowed only with --fmi 3 (clocks are "
                         "an FMI 3.0 feature)")


def _variant_flags(fmi: int, clocks: bool) -> str:
    return f"--fmi {fmi}" + (" --clocks" if clocks else "")


# --- build ---------------------------------------------------------------------------------
def build_options(b: argparse.ArgumentParser) -> None:
    """``build``'s options: --modes, --out, --native, --fmi, --clocks, --platforms,
    --counter."""
    b.add_argument("--modes", type=count, default=DEFAULTS["n_modes"],
                   help="number of beam modes M (default %(default)s)")
    b.add_argument("--out", type=Path, default=Path("build"),
                   help="output folder (default %(default)s)")
    b.add_argument("--native", action="store_true",
                   help="self-contained FMUs compiled from C (no Python in the host); "
                   "implied by --fmi 3")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help=FMI_HELP + " (default %(default)s)")
    b.add_argument("--clocks", action="store_true", help=CLOCKS_HELP)
    b.add_argument("--platforms", type=platform_list, metavar="LIST", help=PLATFORMS_HELP)
    b.add_argument("--counter", action="store_true",
                   help="also the read-out FMU FrequencyCounter (the bitstream's frequency per "
                   "gate) and, for FMI 2.0, PDOCounter.ssp (beam -> controller -> counter); "
                   "not with --clocks")
    add_json(b)


def build(args: argparse.Namespace) -> dict[str, object]:
    """Build the FMUs of the variant asked for and name the files written."""
    from ...fmi.platforms import host_platform

    _check_clocks(args)
    native = bool(args.native) or args.fmi == 3
    platforms = args.platforms or (host_platform(),)
    if not native and platforms != (host_platform(),):
        raise ValueError(f"--platforms = {','.join(platforms)!r} is invalid without --native: "
                         f"allowed only this machine's {host_platform()} for the pythonfmu "
                         "FMUs (they run the host's Python); --native or --fmi 3 build the "
                         "native FMUs for every platform")
    if args.counter and args.clocks:
        raise ValueError("--counter is invalid with --clocks: allowed with FMI 2.0 and the "
                         "plain FMI 3.0 build (the counter has no clock)")
    built = build_fmus(args.out, args.modes, fmi=args.fmi, clocks=args.clocks, native=native,
                       platforms=platforms, counter=args.counter)
    ssp = getattr(built, "ssp", None)
    for path in (built.beam, built.controller, ssp, built.counter, built.ssp_counter):
        if path is not None:
            print(f"wrote {path}")
    if args.platforms is not None:
        print(f"binaries for {', '.join(platforms)}")
    return {"command": "build", "native": native, "fmi": args.fmi,
            "clocks": bool(args.clocks), "n_modes": built.n_modes, "beam": str(built.beam),
            "controller": str(built.controller), "ssp": None if ssp is None else str(ssp),
            "platforms": list(platforms),
            **({"counter": str(built.counter), "ssp_counter": None if built.ssp_counter is None
                else str(built.ssp_counter)} if args.counter else {})}


# --- simulate and verify -------------------------------------------------------------------
def _cosim_options(c: argparse.ArgumentParser) -> None:
    add_loop_options(c, MAP_STEPS, noise=True)
    c.add_argument("--substeps", type=count, default=1,
                   help="communication steps per sampling period k (step Ts/k; "
                   "default %(default)s)")
    c.add_argument("--fmu-dir", type=Path,
                   help="use the FMUs in this folder (default: build them afresh)")
    c.add_argument("--fmi", type=int, choices=(2, 3),
                   help=FMI_HELP + "; default: the version of the FMUs in --fmu-dir, "
                   "else 2 (pythonfmu FMUs built afresh); --fmi 3 without --fmu-dir "
                   "builds native FMI 3.0 FMUs afresh, with --fmu-dir it requires them")
    c.add_argument("--clocks", action="store_true", help=CLOCKS_HELP)
    c.add_argument("--master", choices=("compiled", "fmpy"),
                   help="who runs the loop: the compiled master (the default where it is "
                   "built) or fmpy; the same results, bit for bit")
    c.add_argument("--csv", type=Path,
                   help="write the recorded trajectory to this CSV (folder must exist)")
    add_json(c)


def simulate_options(c: argparse.ArgumentParser) -> None:
    """``simulate``'s options: the loop, the FMUs, --csv, --plot, --gif."""
    _cosim_options(c)
    c.add_argument("--plot", type=Path,
                   help="PNG of u_tip(tau) over the last --plot-samples, pulses marked")
    c.add_argument("--plot-samples", type=count, default=12,
                   help="sampling periods shown by --plot and --gif (default "
                   "%(default)s)")
    c.add_argument("--gif", type=Path,
                   help="animated GIF of the beam profile, one frame per "
                   "communication step of the last --plot-samples")


def verify_options(c: argparse.ArgumentParser) -> None:
    """``verify``'s options: the loop, the FMUs, --csv, --tol."""
    _cosim_options(c)
    c.add_argument("--tol", type=float, default=1e-9,
                   help="largest accepted relative state deviation (default "
                   "%(default)s)")


def _fmus(args: argparse.Namespace, tmp: str) -> tuple[Path, Path]:
    """The two FMUs of simulate/verify: from --fmu-dir (checked against --fmi/--clocks when
    given; without --fmi the master reads their variant), else built afresh (FMI 2.0
    pythonfmu, or the requested FMI 3.0 variant). Sets ``args.fmu_variant`` (None: read
    from --fmu-dir after the run)."""
    from ...fmi.instance import FMUVariant
    from ...fmi.master import check_pair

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
    built = build_fmus(tmp, args.modes, fmi=fmi, clocks=args.clocks)
    args.fmu_variant = FMUVariant(f"{fmi}.0", bool(args.clocks))
    return built.beam, built.controller


def _check_fmu_loop(p: PDOParams) -> None:
    """What the FMUs do not take is refused, never dropped: seeds above 2³¹ − 1 (FMI 2.0's
    Integer, docs/design.md §2) and the open loop F0 = 0."""
    from ...core.limits import FMU_SEED_MAX

    if p.seed > FMU_SEED_MAX:
        raise ValueError(f"--seed = {p.seed} is invalid with the FMUs: allowed 0 <= --seed <= "
                         f"{FMU_SEED_MAX} (the FMUs' seed is a 32-bit Integer; the map takes "
                         "seeds up to 2**64 - 1)")
    if p.F0 == 0.0:
        raise ValueError("--F0 = 0.0 is invalid with the FMUs: allowed 0 < F0 <= 1e+100 "
                         "(the open loop F0 = 0 is the map's, pdo-fmu map)")


def _cosim_summary(args: argparse.Namespace, p: PDOParams, cosim,
                   extra: dict[str, object]) -> dict[str, object]:
    from ...fmi.master import check_pair

    s = cosim.samples()
    variant = args.fmu_variant or check_pair(args.fmu_dir / "ModalBeam.fmu",
                                             args.fmu_dir / "PulseController.fmu")
    print(f"FMUs: {variant}")
    return loop_summary(args, p, cosim.x[s], cosim.b[s],
                        {"n_samples": len(cosim.b[s]) - 1, "substeps": cosim.substeps,
                         "fmi": variant.fmi_version, "clocks": variant.clocked, **extra})


def cosim_bytes_per_sample(n_modes: int, substeps: int) -> int:
    """Bytes a co-simulation records per sample: ``substeps`` rows of the recorded outputs,
    the bit and the impulse (fmi/recording.py), and again in the result's arrays."""
    from ...fmi.recording import record_names

    return 2 * max(1, substeps) * (8 * len(record_names(n_modes)) + 9)


def _check_cosim_record(args: argparse.Namespace, p: PDOParams, map_too: bool) -> None:
    per = cosim_bytes_per_sample(p.n_modes, args.substeps)
    if map_too:  # verify also records the map's trajectory (see loop.csv_bytes_per_sample)
        per += 8 * (2 * p.n_modes + 3) + 1
    check_record(args, per, f"with --modes {p.n_modes} and --substeps {args.substeps}")


def simulate(args: argparse.Namespace) -> dict[str, object]:
    """Co-simulate the FMUs; the loop report, the CSV and the figures asked for."""
    from ...fmi.master import cosimulate

    p = loop_params(args)
    _check_fmu_loop(p)
    _check_cosim_record(args, p, map_too=False)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        beam, ctrl = _fmus(args, tmp)
        cosim = cosimulate(p, args.steps, beam, ctrl, substeps=args.substeps,
                           master=args.master)
    summary = _cosim_summary(args, p, cosim, {"command": "simulate"})
    if args.csv:
        with atomic_path(args.csv) as tmp:  # whole or not at all (Ctrl-C, a full disk)
            cosim.to_csv(tmp)
        print(f"trajectory (outputs before each pulse) written to {args.csv}")
    if args.plot or args.gif:
        from ...studies.figures import animate_profile, case_label, plot_tip_motion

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


def verify(args: argparse.Namespace) -> dict[str, object]:
    """Co-simulate the FMUs against the map; exit status 1 on disagreement."""
    from ...fmi.verify import verify as verify_pair

    p = loop_params(args)
    _check_fmu_loop(p)
    _check_cosim_record(args, p, map_too=True)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        beam, ctrl = _fmus(args, tmp)
        tol = check_real("--tol", args.tol, 0.0, 1.0)
        result, cosim = verify_pair(p, args.steps, beam, ctrl, substeps=args.substeps,
                                    master=args.master,
                                    tol=tol)
    summary = _cosim_summary(args, p, cosim,
                             {"command": "verify", "verification": result.to_dict()})
    print(result.report())
    if args.csv:
        with atomic_path(args.csv) as tmp:  # whole or not at all (Ctrl-C, a full disk)
            cosim.to_csv(tmp)
    summary["exit_status"] = 0 if result.ok else 1
    return summary


# --- crosscheck ----------------------------------------------------------------------------
def crosscheck_options(cc: argparse.ArgumentParser) -> None:
    """``crosscheck``'s options: --out, --steps."""
    cc.add_argument("--out", type=Path, default=Path("crosscheck"),
                    help="output folder (default %(default)s)")
    cc.add_argument("--steps", type=count, default=CROSSCHECK_STEPS,
                    help="sampling periods (default %(default)s)")
    add_json(cc)


def crosscheck(args: argparse.Namespace) -> dict[str, object]:
    """Write the FMI cross-check reference files of both FMUs."""
    from ...fmi.crosscheck import write_crosscheck

    n = check_int("--steps", args.steps, 1, 10**7)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_fmus_") as tmp:
        built = build_fmus(tmp, 2)
        folders = write_crosscheck(args.out, built.beam, built.controller, n)
    for model, folder in folders.items():
        print(f"{model}: {folder}")
    return {"command": "crosscheck", **{k: str(v) for k, v in folders.items()}}
