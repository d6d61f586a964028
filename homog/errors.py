"""Errors of :mod:`homog`: every one names the parameter, the value and the valid range."""

from __future__ import annotations

import math


class HomogError(ValueError):
    """Base class: an input outside what a formula admits."""


class OutOfRangeError(HomogError):
    """A parameter outside the range a formula admits (e.g. nu above the kinematic limit)."""


class ConventionError(HomogError):
    """An unknown 2D elastic-constant convention."""


def _as_array(name, value):
    import numpy as np

    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise HomogError(f"{name} must be a number or an array of numbers, got {value!r}") from None
    return arr


def require_positive(name: str, value, *, allow_zero: bool = False):
    """Return ``value`` as a float array if every element is positive (finite); else raise."""
    import numpy as np

    arr = _as_array(name, value)
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if np.any(bad):
        v = arr[bad].flat[0] if arr.ndim else float(arr)
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise OutOfRangeError(f"{name} = {v!r} is outside the valid range {rng}")
    return arr


def require_open_interval(name: str, value, lo: float, hi: float, *, closed_lo: bool = False, why: str = ""):
    """Return ``value`` as a float array if ``lo < value < hi`` (``<=`` at lo if closed_lo)."""
    import numpy as np

    arr = _as_array(name, value)
    ok = np.isfinite(arr) & (arr < hi) & ((arr >= lo) if closed_lo else (arr > lo))
    if not np.all(ok):
        v = arr[~ok].flat[0] if arr.ndim else float(arr)
        left = "[" if closed_lo else "("
        lo_s = "-inf" if math.isinf(lo) else f"{lo:.6g}"
        tail = f" ({why})" if why else ""
        raise OutOfRangeError(f"{name} = {v!r} is outside the valid range {left}{lo_s}, {hi:.6g}){tail}")
    return arr
