"""Errors of :mod:`calib` and of the ``stiffcal`` command line."""

from __future__ import annotations


class CalibError(ValueError):
    """A calibration that cannot be set up (an unreachable target, a bad config file)."""


class UnreachableTargetError(CalibError):
    """The target E or nu is outside what a linear contact model can give."""


class RunDirectoryError(CalibError):
    """A run directory that cannot be written or resumed."""


class UsageError(ValueError):
    """A command-line option combination that makes no sense."""
