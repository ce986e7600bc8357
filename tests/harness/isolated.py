"""Run a function in a fresh Python process (for everything that loads an FMU).

A process that loaded an FMU with pythonfmu 0.7's own binary (the benchmark's do-nothing
pair) can abort at exit (docs/design.md §2), and a crash inside an FMU must fail one
test, not kill the test run. The child imports
``module``, calls ``function(*args)``, writes the pickled result to a file and
ends with ``os._exit(0)``; any other ending (a segfault, an abort before the
result was written) is reported as a failure with the child's output.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

#: the repository root: the child imports ``tests.cases....`` (and the tests) from it
ROOT = Path(__file__).resolve().parents[2]

_CHILD = r"""
import os, pickle, sys, traceback
sys.path.insert(0, sys.argv[2])
out = sys.argv[1]
try:
    target, args, kwargs, block = pickle.loads(sys.stdin.buffer.read())
    if block:  # make `import pdo_fmu` fail: the FMUs must not need it
        class _Block:
            def find_spec(self, name, path=None, target=None):
                if name == "pdo_fmu" or name.startswith("pdo_fmu."):
                    raise ImportError(f"{name} is blocked in this process")
                return None
        sys.meta_path.insert(0, _Block())
    module, _, func = target.partition(":")
    mod = __import__(module, fromlist=[func])
    result = ("ok", getattr(mod, func)(*args, **kwargs))
except BaseException:
    result = ("error", traceback.format_exc())
with open(out, "wb") as fh:
    pickle.dump(result, fh)
sys.stdout.flush(); sys.stderr.flush()
os._exit(0)
"""


class ChildFailed(AssertionError):
    pass


def run_isolated(target: str, *args, kwargs: dict | None = None, timeout: float = 900,
                 block_pdo_fmu: bool = False):
    """Return ``module:function(*args, **kwargs)`` computed in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "result.pickle")
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, out, str(ROOT)],
            input=pickle.dumps((target, args, kwargs or {}, block_pdo_fmu)),
            capture_output=True, timeout=timeout,
        )
        if not os.path.exists(out):
            raise ChildFailed(
                f"child process for {target} ended with status {proc.returncode} before "
                f"returning a result\nstdout:\n{proc.stdout.decode(errors='replace')}\n"
                f"stderr:\n{proc.stderr.decode(errors='replace')}")
        with open(out, "rb") as fh:
            kind, value = pickle.load(fh)
    if kind == "error":
        raise ChildFailed(f"{target} raised in the child process:\n{value}")
    if proc.returncode != 0:
        raise ChildFailed(f"child for {target} exited with {proc.returncode}")
    return value
