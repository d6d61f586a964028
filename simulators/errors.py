"""Errors of the simulator layer, grouped by when they happen (ASE style).

Set-up errors are raised before any work is done; run failures during a run.
Every message names the parameter, the value and what would be valid.
"""

from __future__ import annotations


class SimulatorError(Exception):
    """Base class of every error raised by :mod:`simulators`."""


class SetupError(SimulatorError, ValueError):
    """Bad input detected before a run starts (a parameter out of range, a bad file)."""


class PackingFileError(SetupError):
    """A packing file that cannot be read or does not hold a valid packing."""


class UnknownSimulatorError(SetupError, KeyError):
    """No simulator of that name is registered; the message lists the valid names."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class DuplicateSimulatorError(SetupError):
    """Two plugins registered a simulator under the same name."""


class UnsupportedError(SetupError):
    """The simulator does not support the requested dimension or test."""


class OutputError(SimulatorError, OSError):
    """A file that cannot be written: no space, a read-only file system, no permission (its
    message names the file and why; :func:`simulators.atomic.atomic_open` raises it)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class RunError(SimulatorError, RuntimeError):
    """A run that started but failed."""


class BlowUpError(RunError):
    """The integration diverged (NaN, runaway kinetic energy, particles out of the box)."""


class ConvergenceError(RunError):
    """A servo or equilibrium stage did not reach its tolerance within its step budget."""


def check_number(name: str, value) -> float:
    """``float(value)`` of one real number (int, float, numpy scalar or 0-d array), else
    :class:`SetupError` naming the parameter: text, ``None``, booleans, complex numbers,
    sequences and arrays of several values are not numbers, whatever ``float()`` would make of them."""
    import numbers

    kind = getattr(getattr(value, "dtype", None), "kind", None)
    if kind is not None:
        ok = kind in "iuf" and getattr(value, "ndim", 0) == 0
    else:
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not ok:
        shown = f"{type(value).__name__} {value!r}"
        raise SetupError(f"{name} must be a number, got {shown[:60]}")
    return float(value)


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``float(value)`` or raise :class:`SetupError` naming the parameter.

    Parameters
    ----------
    name : str
        Parameter name as the user typed it.
    value : float
        The value to check (NaN is rejected).
    allow_zero : bool
        Accept 0 as well.
    """
    v = check_number(name, value)
    ok = v >= 0 if allow_zero else v > 0
    if not ok or v != v or v == float("inf"):
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise SetupError(f"{name} = {value!r} is outside the valid range {rng}")
    return v


def check_range(name: str, value: float, lo: float, hi: float) -> float:
    """Return ``float(value)`` if ``lo <= value <= hi``, else raise :class:`SetupError`."""
    v = check_number(name, value)
    if not (lo <= v <= hi):
        raise SetupError(f"{name} = {value!r} is outside the valid range [{lo}, {hi}]")
    return v


def check_dim(dim: int) -> int:
    """Return ``dim`` if it is 2 or 3, else raise :class:`SetupError`."""
    if isinstance(dim, bool) or not _is_integer(dim) or dim not in (2, 3):
        raise SetupError(f"dim = {dim!r} is not supported; valid values are 2 and 3")
    return int(dim)


def _is_integer(value) -> bool:
    """An int or a numpy integer (``np.int64(2)``), not a bool or a float."""
    import numbers

    return isinstance(value, numbers.Integral) and not isinstance(value, bool)
