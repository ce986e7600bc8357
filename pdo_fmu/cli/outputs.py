"""The output paths of a command, checked before any work starts (docs/design.md §5).

Files (``--csv``, ``--plot``, ``--gif``) must go into an existing folder, the figures
with the suffix of their format (:data:`SUFFIXES`); ``--out`` folders are created (with
their parents) when missing. A path that cannot be written is bad input (exit 2).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

__all__ = ["check_outputs", "refuse_previous", "SUFFIXES"]

#: The file formats of the file options that have one: ``--plot`` is a PNG (the figures'
#: fixed metadata is PNG's, studies/figures.py ``_save``), ``--gif`` an animated GIF.
SUFFIXES = {"plot": (".png", "a PNG figure"), "gif": (".gif", "an animated GIF")}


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


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse unwritable output paths before any work starts (exit 2)."""
    for dest in ("csv", "plot", "gif"):
        path = getattr(args, dest, None)
        if path is None:
            continue
        option, folder = f"--{dest}", path.parent
        if dest in SUFFIXES and path.suffix.lower() != SUFFIXES[dest][0]:
            suffix, what = SUFFIXES[dest]
            ends = f"ends in {path.suffix!r}" if path.suffix else "has no suffix"
            raise ValueError(f"{option} = {str(path)!r} is invalid: allowed a file name ending "
                             f"in {suffix} ({what}); this one {ends}")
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


def refuse_previous(args: argparse.Namespace, names: tuple[str, ...], what: str) -> None:
    """Without ``--out`` (the default folder) and ``--overwrite``: refuse to replace ``names``.

    A run given no ``--out`` must not overwrite the results of an earlier one without a
    word (docs/design.md §5); an explicit ``--out`` or ``--overwrite`` replaces them.
    """
    if getattr(args, "out_given", True) or getattr(args, "overwrite", False):
        return
    found = [str(args.out / name) for name in names if (args.out / name).exists()]
    if found:
        raise ValueError(f"--out = {str(args.out)!r} (the default) is invalid: it holds a "
                         f"previous {what} ({', '.join(found)}); allowed --out DIR for this "
                         "one, or --overwrite to replace it")
