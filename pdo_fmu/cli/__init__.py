"""The ``pdo-fmu`` command line (argparse).

The commands, their options and the exit statuses are on docs/commands.md; the CLI's
conventions (suggestions for a mistyped name, no abbreviated options, counts such as
``1e5``, which paths are created, Ctrl-C) are docs/design.md §5, decision 17. Every
loop default of ``--help`` comes from :data:`pdo_fmu.core.limits.DEFAULTS`. Commands
that load FMUs end their process with ``os._exit`` after flushing their output, so that
an exit-time abort of pythonfmu 0.7's binary cannot change the exit status
(docs/design.md §2).

Modules: :mod:`.options` (argument types, the parser class, the loop options from
the interface table), :mod:`.outputs` (output paths checked before the work),
:mod:`.app` (the command registry, :func:`run`, :func:`main`, the exit statuses) and
:mod:`.commands` (one module per command or group).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["main", "build_parser", "run"]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pdo-fmu``: :func:`pdo_fmu.cli.app.main`.

    The command modules take a second or more to import (numpy, matplotlib, dask); a
    Ctrl-C in that time is an interrupted command too (one line, exit 130), not a
    KeyboardInterrupt traceback, so this module imports them only here.
    """
    def interrupted(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGINT, interrupted)
    except ValueError:  # not the main thread: signals are not ours to handle
        previous = None
    try:
        try:
            from .app import main as app_main
        except KeyboardInterrupt:
            args = sys.argv[1:] if argv is None else list(argv)
            name = f" {args[0]}" if args and not args[0].startswith("-") else ""
            print(f"pdo-fmu{name}: interrupted", file=sys.stderr)
            return 130
        return app_main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def __getattr__(name: str) -> Any:
    """``build_parser`` and ``run`` from :mod:`.app`, imported on first use (PEP 562)."""
    if name in ("build_parser", "run"):
        from . import app

        return getattr(app, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
