"""The commands of ``pdo-fmu``, one module per command or group (registered in ../app.py).

Each command is a pair of functions: ``NAME_options(parser)`` adds its options and
``NAME(args)`` runs it, prints its text report and returns its JSON summary. The work
and the result files belong to the studies layer (``pdo_fmu.studies``: ``run_sweep``,
``run_offset_sweep``, ``run_fidelity``, ``run_spectrum``, ``run_demo``, ``run_study``)
and the FMI layer; the commands parse, call and report.

* :mod:`.loop` — ``map``, ``spectrum``
* :mod:`.fmus` — ``build``, ``simulate``, ``verify``, ``crosscheck`` and
  :func:`~.fmus.build_fmus`, the one place the CLI builds FMUs
* :mod:`.sweeps` — ``sweep`` (and ``--offset-fractions``)
* :mod:`.demo`, :mod:`.fidelity`, :mod:`.study` — one command each
* :mod:`.summary` — the report of one loop run (map, simulate, verify)
"""
