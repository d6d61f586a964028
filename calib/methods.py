"""The calibration methods as a table: name -> how to run it and which settings it reads.

A method is a function ``run(evaluate, k0, settings, prepared) -> CalibrationResult`` where
``evaluate(kn, ks) -> Evaluation`` is the only way it reaches a simulator. Adding a method is one
entry in :data:`METHODS`: the settings check, the CLI choices and its options are all read from
here.

* ``scaled`` (:func:`calib.scaled.scaled_solve`): Broyden in (ln Kn, ln Ks/Kn) from the analytical
  model's Jacobian; beyond the paper.
* ``paper`` (:func:`calib.descent.paper_descent`): the modified gradient descent, Eqs. 36-41.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping

from .descent import paper_descent
from .result import CalibrationResult
from .scaled import scaled_solve

if TYPE_CHECKING:  # pragma: no cover
    from .calibrate import Prepared
    from .settings import Settings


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
        import math

        from .errors import CalibError

        v = float(value)
        if not (math.isfinite(v) and self.low < v < self.high) or (self.nonzero and v == 0):
            rng = f"({self.low:g}, {self.high:g})" + (" and not 0" if self.nonzero else "")
            raise CalibError(f"{self.field} = {value!r} is outside the valid range {rng}: {self.help}")


@dataclass(frozen=True)
class Method:
    """One calibration method.

    Attributes
    ----------
    name : str
        ``--method NAME``, ``Settings.method``.
    run : callable
        ``run(evaluate, k0, settings, prepared) -> CalibrationResult``.
    options : tuple of MethodOption
        Settings this method alone reads (each becomes ``--field-name`` on the CLI).
    description : str
    """

    name: str
    run: Callable[..., CalibrationResult]
    options: tuple[MethodOption, ...] = ()
    description: str = ""


def _kinematic_model(settings: "Settings", prep: "Prepared") -> Callable[[float, float], tuple[float, float]]:
    """``(kn, ks) -> (E, nu)`` of the kinematic solution at the first guess's radius and density."""
    from homog import kinematic

    r, cd = prep.guess["radius"], prep.guess["contact_density"]
    conv = prep.target.convention

    def model(kn: float, ks: float) -> tuple[float, float]:
        E, nu = kinematic.elastic(kn, ks, r, cd, settings.dim, conv)
        return float(E), float(nu)

    return model


def _run_scaled(evaluate, k0, settings: "Settings", prep: "Prepared") -> CalibrationResult:
    return scaled_solve(evaluate, k0, prep.target, _kinematic_model(settings, prep), tol=settings.tol,
                        max_evals=settings.max_evals)


def _run_paper(evaluate, k0, settings: "Settings", prep: "Prepared") -> CalibrationResult:
    return paper_descent(evaluate, k0, alpha=(settings.alpha_n, settings.alpha_s),
                         eta=(settings.eta_n, settings.eta_s), tol=settings.tol, max_evals=settings.max_evals)


#: Every calibration method by name.
METHODS: Mapping[str, Method] = {m.name: m for m in (
    Method("scaled", _run_scaled, description="Broyden iteration in (ln Kn, ln Ks/Kn) from the analytical "
                                              "Jacobian (uses the scaling E ~ Kn of the linear contact law)"),
    Method("paper", _run_paper, options=(
        MethodOption("alpha_n", "first-step fraction of Kn (Eq. 36)", -1.0, 1.0, nonzero=True),
        MethodOption("alpha_s", "first-step fraction of Ks (Eq. 36)", -1.0, 1.0, nonzero=True),
        MethodOption("eta_n", "learning rate of Kn (Eqs. 39-40)", 0.0),
        MethodOption("eta_s", "learning rate of Ks (Eqs. 39-40)", 0.0)),
        description="the paper's modified gradient descent (Eqs. 36-41)"),
)}


def method_option_fields() -> tuple[str, ...]:
    """Every method-specific setting, in table order."""
    return tuple(o.field for m in METHODS.values() for o in m.options)
