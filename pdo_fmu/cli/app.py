"""The command registry, the parser, :func:`run` and :func:`main` of ``pdo-fmu``.

:data:`COMMANDS` is the one list of the commands: name, help line, the functions that
add the options and run the command (:mod:`pdo_fmu.cli.commands`), and whether the
command may load FMUs into this process. :func:`run` maps every outcome to an exit
status in one place (:func:`_failure`; the statuses: docs/commands.md).
"""

from __future__ import annotations

import _thread
import argparse
import contextlib
import errno
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from .commands import demo, fidelity, fmus, loop, sensor, study, sweeps
from .options import Parser, check_steps, suggest_options
from .outputs import check_outputs

__all__ = ["COMMANDS", "Command", "build_parser", "run", "main", "DEBUG_ENV", "INTERRUPTED"]

#: environment variable that makes internal errors print their traceback
DEBUG_ENV = "PDO_FMU_DEBUG"
#: exit status of an interrupted command (128 + SIGINT, as a shell reports it)
INTERRUPTED = 130


@dataclass(frozen=True)
class Command:
    """One sub-command: its options, what it does, and how it ends."""

    name: str
    help: str
    options: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], dict[str, object]]
    #: may load an FMU into this process: the process ends with os._exit (docs/design.md §2)
    loads_fmus: bool = False
    #: the line after "pdo-fmu NAME: " when Ctrl-C stops it
    interrupted: str = "interrupted"


#: The commands, in the order ``pdo-fmu`` lists them.
COMMANDS: tuple[Command, ...] = (
    Command("map", "iterate the closed-form map, eq. (13)", loop.map_options,
            loop.map_command),
    Command("build", "build ModalBeam.fmu, PulseController.fmu and PDO.ssp",
            fmus.build_options, fmus.build),
    Command("simulate", "co-simulate the FMUs (compiled master or fmpy)", fmus.simulate_options,
            fmus.simulate, loads_fmus=True),
    Command("verify", "co-simulation vs closed-form map (exit 1 on disagreement)",
            fmus.verify_options, fmus.verify, loads_fmus=True),
    Command("sweep", "mode dominance over f1, from the batch map", sweeps.sweep_options,
            sweeps.sweep),
    Command("crosscheck", "FMI cross-check reference files for both FMUs",
            fmus.crosscheck_options, fmus.crosscheck, loads_fmus=True),
    Command("sensor", "the bitstream's frequency, locking and Allan deviation (the PDO as a "
            "sensor)", sensor.sensor_options, sensor.sensor),
    Command("spectrum", "bitstream spectrum and limit-cycle period", loop.spectrum_options,
            loop.spectrum, loads_fmus=True),
    Command("demo", "the paper's two cases (Figs. 4, 5), figures into --out",
            demo.demo_options, demo.demo, loads_fmus=True),
    Command("fidelity", "modal truncation measured: the M-mode map against a Galerkin "
            "(hundreds of modes) and a finite-element beam model", fidelity.fidelity_options,
            fidelity.fidelity),
    # the FMU engine may load FMUs in this process (--workers 0)
    Command("study", "Monte Carlo / grid design study from a TOML spec, on "
            "dask.distributed (resumable)", study.study_options, study.study,
            loads_fmus=True, interrupted="interrupted; resume with --resume"),
)
_BY_NAME = {c.name: c for c in COMMANDS}


def build_parser() -> argparse.ArgumentParser:
    """The ``pdo-fmu`` parser with one sub-parser per entry of :data:`COMMANDS`."""
    parser = Parser(
        prog="pdo-fmu",
        description="MEMS cantilever in a Pulsed Digital Oscillator: closed-form map, "
        "FMUs and figures.",
        epilog="pdo-fmu COMMAND --help shows the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"pdo-fmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parser.commands = sub.choices  # type: ignore[attr-defined]  # for "did you mean"
    for command in COMMANDS:
        command.options(sub.add_parser(command.name, help=command.help))
    return parser


def _is_fmu_error(err: BaseException) -> bool:
    """fmpy's FMICallException, an exception raised inside fmpy (loading an FMU), or the
    compiled master's FMULoadError (the same texts)."""
    try:
        import fmpy
        from fmpy.fmi1 import FMICallException
    except ImportError:  # pragma: no cover - fmpy is a dependency
        return False
    from ..fmi.compiled import FMULoadError

    if isinstance(err, FMICallException | FMULoadError):
        return True
    root = os.path.dirname(os.path.abspath(fmpy.__file__)) + os.sep
    return any(os.path.abspath(f.filename).startswith(root)
               for f in traceback.extract_tb(err.__traceback__))


def _failure(name: str, err: Exception) -> int:
    """The message and exit status of a command that raised ``err``."""
    from ..fmi.packaging import PrerequisiteError

    if isinstance(err, ValueError | PrerequisiteError):  # bad input, or a missing tool
        print(f"pdo-fmu {name}: error: {err}", file=sys.stderr)
        return 2
    if isinstance(err, OSError) and err.filename is not None and not _is_fmu_error(err):
        # the environment failed (a full disk, a file size limit, a folder gone): the file
        # and the reason, not a bug; a study keeps what it finished (--resume continues)
        code = errno.errorcode.get(err.errno or 0, "")
        print(f"pdo-fmu {name}: error: {err.filename}: {err.strerror or err}"
              f"{f' ({code})' if code else ''}", file=sys.stderr)
        return 1
    if _is_fmu_error(err):  # an FMU call or load failed: report it with the FMU's log
        from ..fmi.instance import fmu_messages

        print(f"pdo-fmu {name}: FMU error: {err}", file=sys.stderr)
        for status, _category, message in fmu_messages():
            if status >= 2:
                print(f"  FMU log: {message}", file=sys.stderr)
        return 1
    print(f"pdo-fmu {name}: internal error (a bug in pdo-fmu, please report it "
          f"with the command line): {type(err).__name__}: {err}", file=sys.stderr)
    if os.environ.get(DEBUG_ENV, "0") not in ("", "0"):
        traceback.print_exception(err)
    else:
        print(f"  (set {DEBUG_ENV}=1 for the traceback)", file=sys.stderr)
    return 1


class _Interrupt:
    """SIGINT (Ctrl-C) while pdo-fmu runs: a KeyboardInterrupt, as Python's own handler
    raises it, and a flag that stays set. The flag decides the outcome: an FMU or a library
    may catch the KeyboardInterrupt and fail otherwise (an FMU error, an OSError of a
    half-removed folder), and that is still an interrupted run."""

    def __init__(self) -> None:
        self.seen = False
        self.command: Command | None = None
        self._active = False

    def __call__(self, signum: int, frame: object) -> None:
        self.seen = True
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def redelivered(self) -> Iterator[None]:
        """A KeyboardInterrupt that Python could only print (it hit a weakref callback or
        a ``__del__``, e.g. an import's module lock) is delivered again 50 ms later, once
        back in ordinary code, instead of being printed and lost."""
        previous = sys.unraisablehook

        def hook(unraisable: sys.UnraisableHookArgs) -> None:
            if self._active and issubclass(unraisable.exc_type, KeyboardInterrupt):
                timer = threading.Timer(0.05, self._again)
                timer.daemon = True  # never keeps the process alive
                timer.start()
            else:
                previous(unraisable)

        sys.unraisablehook, self._active = hook, True
        try:
            yield
        finally:
            sys.unraisablehook, self._active = previous, False

    def _again(self) -> None:
        if self._active:  # still inside run(): our handler gets it
            _thread.interrupt_main()

    def message(self) -> str:
        if self.command is None:
            return "pdo-fmu: interrupted"
        return f"pdo-fmu {self.command.name}: {self.command.interrupted}"


@contextlib.contextmanager
def _sigint(handler: Callable[[int, object], None] | int) -> Iterator[None]:
    """SIGINT handled by ``handler`` inside the block (in the main thread only)."""
    try:
        previous = signal.signal(signal.SIGINT, handler)  # type: ignore[arg-type]
    except ValueError:  # not the main thread: signals are not ours to handle
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _scratch() -> Iterator[Path]:
    """One folder for every temporary file of the command, removed when it ends.

    The default folder of :mod:`tempfile` (and TMPDIR, for child processes such as the
    compiler and Dask workers) points into it while the command runs, so the FMU builds,
    fmpy's unpacked FMUs and the workers' scratch space go there, and nothing stays behind
    when a layer's own clean-up is cut short by Ctrl-C.
    """
    root = Path(tempfile.mkdtemp(prefix="pdo_fmu_run_"))
    saved = tempfile.tempdir, os.environ.get("TMPDIR")
    tempfile.tempdir = os.environ["TMPDIR"] = str(root)
    try:
        yield root
    finally:
        with _sigint(signal.SIG_IGN):  # a second Ctrl-C does not cut the clean-up short
            tempfile.tempdir = saved[0]
            if saved[1] is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = saved[1]
            for _ in range(50):  # a child process may still write into it for a moment
                shutil.rmtree(root, ignore_errors=True)
                if not root.exists():
                    break
                time.sleep(0.1)


def _run(argv: Sequence[str] | None, interrupt: _Interrupt) -> int | None:
    """Parse and run one command; None when it was interrupted."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv:  # a Ctrl-C while the parser is built is this command's too
        interrupt.command = _BY_NAME.get(argv[0])
    parser = build_parser()
    if not argv:  # no command: list the commands (what the user asked for)
        parser.print_help()
        return 0
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        sub = parser.commands[args.command]  # type: ignore[attr-defined]
        sub.error(f"unrecognized arguments: {' '.join(unknown)}"
                  + suggest_options(sub, unknown))
    command = interrupt.command = _BY_NAME[args.command]
    with _scratch():
        try:
            check_steps(args)
            check_outputs(args)
            summary = command.run(args)
        except Exception as err:
            return None if interrupt.seen else _failure(command.name, err)
    if interrupt.seen:
        return None
    if getattr(args, "json", False):
        print(json.dumps(summary))
    return int(summary.get("exit_status", 0))  # type: ignore[call-overload]


def run(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its exit status (0 ok, 1 disagreement/FMU/internal error,
    2 bad input, 130 interrupted: one line, the temporary folders removed)."""
    interrupt = _Interrupt()
    with _sigint(interrupt), interrupt.redelivered():
        try:
            status = _run(argv, interrupt)
        except KeyboardInterrupt:
            status = None
    if status is not None and not interrupt.seen:
        return status
    with _sigint(signal.SIG_IGN):
        print(interrupt.message(), file=sys.stderr)
    return INTERRUPTED


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pdo-fmu``; commands that load FMUs end the process with os._exit."""
    status = run(argv)
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in _BY_NAME and _BY_NAME[args[0]].loads_fmus:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status
