"""Both small-strain tests -> E and nu (Eqs. 24-27), through any simulator."""

from __future__ import annotations

import math

from homog.conventions import CONVENTIONS_2D, check_convention
from homog.testrel import elastic_from_lateral, elastic_from_slopes

from .errors import RunError
from .interface import Simulator
from .packing import Packing
from .results import ElasticResult, TestResult
from .spec import ProgressFn, TestParams


def combine(constant: TestResult, fixed: TestResult, convention: str = "paper") -> ElasticResult:
    """Combine the two tests of one packing into E and nu in ``convention`` (2D) or 3D."""
    dim = constant.dim
    conv = check_convention(convention, dim)
    sc, sf = constant.slope, fixed.slope
    if not (sc > 0 and sf > 0 and math.isfinite(sc) and math.isfinite(sf)):
        raise RunError(f"non-positive test slopes (constant {sc!r} Pa, fixed {sf!r} Pa): the packing "
                       "is not jammed or the tests failed")
    convs = CONVENTIONS_2D if dim == 2 else ("3d",)
    table = {}
    for c in convs:
        E, nu = elastic_from_slopes(sc, sf, dim, c)
        _, nud = elastic_from_lateral(sc, constant.lateral_ratio, dim, c)
        table[c] = {"E": float(E), "nu": float(nu), "nu_direct": float(nud)}
    row = table[conv]
    return ElasticResult(dim=dim, convention=conv, E=row["E"], nu=row["nu"], nu_direct=row["nu_direct"],
                         slope_constant=sc, slope_fixed=sf, n=sf / sc,
                         all_conventions=table if dim == 2 else {}, constant=constant, fixed=fixed)


def measure_elastic(sim: Simulator, packing: Packing, params: TestParams, convention: str = "paper",
                    progress: ProgressFn | None = None) -> ElasticResult:
    """Run both tests of ``sim`` on ``packing`` and return E and nu.

    Checks dimension and test support before any work is done.
    """
    sim.check_dim(packing.dim)
    check_convention(convention, packing.dim)
    sim.check_test("constant_stress")
    sim.check_test("fixed_lateral")
    c = sim.run_test(packing, "constant_stress", params, progress)
    f = sim.run_test(packing, "fixed_lateral", params, progress)
    return combine(c, f, convention)
