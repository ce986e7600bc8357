"""The ``pdo-fmu`` command line (argparse).

Sub-commands: ``map`` (the closed-form map of eq. (13)), ``build`` (the two
FMUs and PDO.ssp; ``--fmi 3 [--clocks]`` for the native FMI 3.0 variants),
``simulate`` (FMU co-simulation), ``verify`` (co-simulation against the map;
exit 1 on disagreement; both with ``--fmi 3 [--clocks]``), ``sweep`` (mode dominance over f₁),
``spectrum`` (the bitstream), ``crosscheck``, ``demo`` (the paper's two
cases), ``fidelity`` (the M-mode map against a beam PDE: finite elements and
a Galerkin model) and ``study`` (Monte Carlo / grid studies from a TOML spec
on Dask). ``--json`` prints a machine-readable summary as the last line of output.
``pdo-fmu`` alone prints the list of commands (exit 0), ``--version`` the
version; a mistyped command or option gets the closest one suggested (options are
never abbreviated: ``--step`` is not ``--steps``).

Defaults: every loop default shown in ``--help`` comes from
:data:`pdo_fmu.core.limits.DEFAULTS` (and ``default_x0``); counts (``--steps``,
``--points``, ``--tail`` …) accept integer-valued floats such as ``1e5``.

Exit status and messages:

* 0 — done; 1 — verification disagreement, an FMU error or an internal error;
  2 — bad input (a message naming the parameter, its value and the allowed
  range), including an output path that cannot be written (checked before the
  work starts; missing parent folders of ``--csv``/``--plot``/``--gif`` are not
  created, ``--out`` folders are).
* ``FMU error``: fmpy's ``FMICallException`` or an error raised while fmpy
  loads an FMU; printed with the FMU's own log lines.
* ``internal error``: any other exception — a bug in pdo-fmu. One line with
  the exception, and a hint to report it; the traceback is printed only when
  the environment variable ``PDO_FMU_DEBUG`` is set (to anything but ``0``).
* 130 — interrupted (Ctrl-C, SIGINT): one line, ``pdo-fmu NAME: interrupted``
  (``study``: ``interrupted; resume with --resume``), whatever the interrupt hit (an
  FMU that caught it, a half-removed folder); every temporary folder of the command
  lives in one scratch folder, removed however the command ends.

Commands that load FMUs end their process with ``os._exit`` after flushing
their output: a process that loaded an FMU with pythonfmu 0.7's own binary
(another tool's, or ours before this release) can abort at exit
(docs/design.md §2), which must not change the exit status.

Modules: :mod:`.options` (argument types, the parser class, the loop options from
the interface table), :mod:`.outputs` (output paths checked before the work),
:mod:`.app` (the command registry, :func:`run`, :func:`main`, the exit statuses) and
:mod:`.commands` (one module per command or group).
"""

from .app import build_parser, main, run

__all__ = ["main", "build_parser", "run"]
