"""What each calibration method is, without running it: its name, description and own settings.

The behaviour-free half of the method table: :class:`~calib.settings.Settings` checks its
``method`` and each method's options against :data:`METHOD_SPECS`, and the CLI makes
``--method`` and ``--alpha-n`` ... from it, without importing any solver. How each method runs is
bound to its name in :mod:`calib.methods` (:data:`calib.methods.METHODS`, one entry per entry
here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from .errors import CalibError


@dataclass(frozen=True)
class MethodOption:
    """A setting only one method reads: its :class:`~calib.settings.Settings` field, help and valid range.

    The value must be finite and lie in the open interval ``(low, high)``; ``nonzero`` also
    refuses 0 (a first step of zero length measures no gradient).
    """

    field: str
    help: str
    low: float = float("-inf")
    high: float = float("inf")
    nonzero: bool = False

    def check(self, value) -> None:
        """Raise :class:`CalibError` naming the setting, its value and the valid range."""
        v = float(value)
        if not (math.isfinite(v) and self.low < v < self.high) or (self.nonzero and v == 0):
            rng = f"({self.low:g}, {self.high:g})" + (" and not 0" if self.nonzero else "")
            raise CalibError(f"{self.field} = {value!r} is outside the valid range {rng}: {self.help}")


@dataclass(frozen=True)
class MethodSpec:
    """One calibration method as the settings and the CLI see it.

    Attributes
    ----------
    name : str
        ``--method NAME``, ``Settings.method``.
    options : tuple of MethodOption
        Settings this method alone reads (each becomes ``--field-name`` on the CLI).
    description : str
    """

    name: str
    options: tuple[MethodOption, ...] = ()
    description: str = ""


#: Every calibration method by name (how each runs: :data:`calib.methods.METHODS`).
METHOD_SPECS: Mapping[str, MethodSpec] = {m.name: m for m in (
    MethodSpec("scaled", description="Broyden iteration in (ln Kn, ln Ks/Kn) from the analytical "
                                     "Jacobian (uses the scaling E ~ Kn of the linear contact law)"),
    MethodSpec("paper", options=(
        MethodOption("alpha_n", "first-step fraction of Kn (Eq. 36)", -1.0, 1.0, nonzero=True),
        MethodOption("alpha_s", "first-step fraction of Ks (Eq. 36)", -1.0, 1.0, nonzero=True),
        MethodOption("eta_n", "learning rate of Kn (Eqs. 39-40)", 0.0),
        MethodOption("eta_s", "learning rate of Ks (Eqs. 39-40)", 0.0)),
        description="the paper's modified gradient descent (Eqs. 36-41)"),
)}


def method_option_fields() -> tuple[str, ...]:
    """Every method-specific setting, in table order."""
    return tuple(o.field for m in METHOD_SPECS.values() for o in m.options)
