"""``study``: a Monte Carlo / grid design study from a TOML spec on Dask (studies.study)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..options import add_json, count

__all__ = ["study_options", "study"]


def study_options(s: argparse.ArgumentParser) -> None:
    """``pdo-fmu study SPEC.toml --out DIR [--workers N] [--scheduler ADDR] [--resume]``."""
    from ...studies.spec import example_specs

    which = s.add_mutually_exclusive_group()
    which.add_argument("spec", type=Path, metavar="SPEC.toml", nargs="?",
                       help="the study spec (its format: pdo_fmu/studies/spec.py; "
                       "examples/tolerance.toml), or --example NAME")
    which.add_argument("--example", choices=sorted(example_specs()),
                       help="run an example spec shipped with pdo-fmu instead of SPEC.toml "
                       "(installed as package data pdo_fmu/examples/NAME.toml, in a checkout "
                       "examples/NAME.toml; the command prints where it is, to copy it)")
    s.add_argument("--out", type=Path, required=True,
                   help="output folder: study.json, chunks/, samples.csv/npz, summary.json, "
                   "yield.png, histograms.png, failures.png")
    s.add_argument("--workers", type=count, default=None,
                   help="worker processes of a local Dask cluster (default: the machine's "
                   "CPUs, also the most: more are capped, with a note); 0 = serially in this "
                   "process")
    s.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster instead (its workers must import "
                   "pdo_fmu and, for the FMU engine, see --out)")
    s.add_argument("--resume", action="store_true",
                   help="continue the study in --out (same spec; finished chunks are kept)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json(s)


def study(args: argparse.Namespace) -> dict[str, object]:
    """Run the study of SPEC.toml or of a shipped example (run_study) and report it."""
    import importlib.resources

    from ...studies.spec import example_specs
    from ...studies.study import run_study

    if args.spec is None and args.example is None:
        raise ValueError("SPEC.toml = None is invalid: allowed a study spec file, or --example "
                         f"NAME (one of {', '.join(sorted(example_specs()))})")
    spec = example_specs()[args.example] if args.example else args.spec
    with importlib.resources.as_file(spec) as path:  # type: ignore[arg-type]
        if args.example:
            print(f"example spec: {path}")
        s = run_study(path, args.out, workers=args.workers, scheduler=args.scheduler,
                      resume=args.resume, progress=not args.no_progress)
    lo, hi = s["yield_ci95"]
    print(f"{s['n_samples']} samples ({s['run']['mode']}, {s['run']['chunks_resumed']} of "
          f"{s['run']['chunks']} chunks resumed, {s['run']['elapsed_s']:.1f} s): "
          f"yield {s['yield']:.4f} [{lo:.4f}, {hi:.4f}] (Wilson 95 %), pass = {s['criterion']}")
    def value(v: float | None, fmt: str) -> str:  # None: not defined (one sample, one value)
        return "-" if v is None else format(v, fmt)

    for q in s["parameters"]:
        print(f"  {q['name']}: Spearman with failure "
              f"{value(q['spearman_with_failure'], '+.3f')}, yield below/above median "
              f"{value(q['yield_below_median'], '.3f')}/"
              f"{value(q['yield_at_or_above_median'], '.3f')}")
    print(f"most influential: {', '.join(s['ranking'][:2]) or '-'}")
    for path in s["files"].values():
        print(f"wrote {path}")
    return {"command": "study", **s}
