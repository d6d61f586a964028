"""The calibration methods as a table: name -> how to run it and which settings it reads.

A method is a function ``run(evaluate, k0, settings, prepared) -> CalibrationResult`` where
``evaluate(kn, ks) -> Evaluation`` is the only way it reaches a simulator. Adding a method is one
entry in :data:`calib.method_specs.METHOD_SPECS` (its name, description and own settings: what the
settings check and the CLI read, with no solver imported) and its ``run`` bound to that name here.

* ``scaled`` (:func:`calib.scaled.scaled_solve`): Broyden in (ln Kn, ln Ks/Kn) from the analytical
  model's Jacobian; beyond the paper.
* ``paper`` (:func:`calib.descent.paper_descent`): the modified gradient descent, Eqs. 36-41.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping

from .descent import paper_descent
from .method_specs import METHOD_SPECS, MethodOption, MethodSpec
from .result import CalibrationResult
from .scaled import scaled_solve

if TYPE_CHECKING:  # pragma: no cover
    from .problem import Prepared
    from .settings import Settings


@dataclass(frozen=True)
class Method:
    """One calibration method: what it is (:class:`~calib.method_specs.MethodSpec`) and how it runs.

    Attributes
    ----------
    spec : MethodSpec
        Its name, description and own settings (:data:`calib.method_specs.METHOD_SPECS`).
    run : callable
        ``run(evaluate, k0, settings, prepared) -> CalibrationResult``.
    """

    spec: MethodSpec
    run: Callable[..., CalibrationResult]

    @property
    def name(self) -> str:
        """``--method NAME``, ``Settings.method``."""
        return self.spec.name

    @property
    def options(self) -> tuple[MethodOption, ...]:
        """Settings this method alone reads."""
        return self.spec.options

    @property
    def description(self) -> str:
        return self.spec.description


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


_RUNS: Mapping[str, Callable[..., CalibrationResult]] = {"scaled": _run_scaled, "paper": _run_paper}

if set(_RUNS) != set(METHOD_SPECS):  # pragma: no cover - a method named in one table only
    raise ImportError(f"calib.methods runs {sorted(_RUNS)} but calib.method_specs names {sorted(METHOD_SPECS)}")

#: Every calibration method by name, in the order of :data:`calib.method_specs.METHOD_SPECS`.
METHODS: Mapping[str, Method] = {name: Method(spec, _RUNS[name]) for name, spec in METHOD_SPECS.items()}
