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

from .app import build_parser, main, run

__all__ = ["main", "build_parser", "run"]
