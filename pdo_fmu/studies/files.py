"""Result files written atomically: a temporary file in the same folder, then os.replace.

A reader (or a later run) sees a result file whole or not at all: a write cut short by
Ctrl-C, a full disk or a file size limit removes its temporary file and leaves an earlier
version of the file as it was (docs/robustness.md, "What a study promises").
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "atomic_path", "temporary_name"]


def temporary_name(path: Path) -> Path:
    """``.NAME.PID.tmp`` beside ``path``: hidden, and this process's own."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def atomic_write(path: str | Path, write: Callable[[Any], None], mode: str = "wb",
                 **open_kwargs: Any) -> Path:
    """Call ``write(file)`` on a temporary file beside ``path``, then replace ``path`` by it.

    Raises
    ------
    OSError
        The write failed (a full disk: ENOSPC, a file size limit: EFBIG); its
        ``filename`` is ``path``, not the temporary name, which is removed.
    """
    path = Path(path)
    tmp = temporary_name(path)
    try:
        with open(tmp, mode, **open_kwargs) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OSError(err.errno, err.strerror or str(err), str(path)) from None
    except BaseException:  # an error or Ctrl-C half-way: no temporary file stays behind
        tmp.unlink(missing_ok=True)
        raise
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """The temporary path to write ``path`` through (for writers that take a path, e.g.
    ``MapTrajectory.to_csv``): replaces ``path`` when the block ends, removed if it fails."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OSError(err.errno, err.strerror or str(err), str(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
