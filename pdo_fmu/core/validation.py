"""Parameter checks shared by the Python API, the CLI and the FMU slaves.

Every check raises :class:`ValueError` whose message names the parameter, the
rejected value and the allowed range (docs/design.md §1). Booleans are refused where
numbers are expected (``True`` is an ``int`` in Python, but ``sigma=True`` is a
mistake, not a loop sign).

Examples
--------
>>> check_real("gamma", float("nan"), 0.0, 7.0319, hi_open=True)
Traceback (most recent call last):
    ...
ValueError: gamma = nan is invalid: allowed 0 <= gamma < 7.0319 (a finite real number)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence

__all__ = [
    "range_text",
    "check_real",
    "check_int",
    "check_choice",
    "check_real_vector",
]


def _fail(name: str, value: object, allowed: str) -> ValueError:
    return ValueError(f"{name} = {value!r} is invalid: allowed {allowed}")


def range_text(name: str, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    """``lo <= name < hi`` as the error messages write it (``%g`` numbers; integers from
    2³¹ − 1 up exactly, the seeds' bounds)."""
    def show(v: float) -> str:
        return str(v) if isinstance(v, int) and abs(v) >= 2**31 - 1 else f"{v:g}"

    parts = []
    if lo is not None:
        parts.append(f"{show(lo)} {'<' if lo_open else '<='} ")
    parts.append(name)
    if hi is not None:
        parts.append(f" {'<' if hi_open else '<='} {show(hi)}")
    return "".join(parts)


def check_real(
    name: str,
    value: object,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as a finite float inside the given bounds.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : object
        Value to check; any real number type except ``bool``.
    lo, hi : float or None
        Bounds; ``None`` means unbounded on that side.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.

    Raises
    ------
    ValueError
        If ``value`` is not a real number, is NaN/inf or lies outside the bounds.
    """
    allowed = range_text(name, lo, hi, lo_open, hi_open) + " (a finite real number)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(name, value, allowed)
    x = float(value)
    if not math.isfinite(x):
        raise _fail(name, value, allowed)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise _fail(name, value, allowed)
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise _fail(name, value, allowed)
    return x


def check_int(name: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an ``int`` with ``lo <= value <= hi``.

    Integral floats (``2.0``) are refused: an integer parameter given as a float
    is usually a unit or index mistake.

    Raises
    ------
    ValueError
        If ``value`` is not an integer or lies outside the bounds.
    """
    allowed = range_text(name, lo, hi, False, False) + " (an integer)"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _fail(name, value, allowed)
    n = int(value)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise _fail(name, value, allowed)
    return n


def check_choice(name: str, value: object, choices: Sequence[int]) -> int:
    """Return ``value`` as an ``int`` if it is one of ``choices``.

    Raises
    ------
    ValueError
        If ``value`` is not an integer or not among ``choices``.
    """
    allowed = "one of " + ", ".join(f"{c:+d}" if c else "0" for c in choices) + " (an integer)"
    is_int = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not is_int or int(value) not in choices:  # type: ignore[call-overload]
        raise _fail(name, value, allowed)
    return int(value)


def check_real_vector(
    name: str, values: Iterable[object], length: int, limit: float
) -> tuple[float, ...]:
    """Return ``values`` as a tuple of ``length`` finite floats with ``|v| <= limit``.

    The element named in an error message is 1-based (``x0[2]``), as everywhere
    in this project's public interface.

    Raises
    ------
    ValueError
        If the length differs or an element is not a finite real number.
    """
    try:
        items = list(values)  # type: ignore[arg-type]
    except TypeError:
        raise _fail(name, values, f"a sequence of {length} finite real numbers") from None
    if len(items) != length:
        raise ValueError(
            f"{name} = {items!r} has {len(items)} elements: allowed exactly {length} "
            "(one per mode)"
        )
    return tuple(
        check_real(f"{name}[{k + 1}]", v, -limit, limit) for k, v in enumerate(items)
    )
