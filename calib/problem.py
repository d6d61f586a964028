"""The calibration problem: the target and the error function, Eq. 35 of Qu et al. (2019), and
what a run prepares before its first evaluation.

``L(E*, nu*) = beta1 (E*/E - 1)^2 + beta2 (nu*/nu - 1)^2`` with ``beta1 + beta2 = 1``
(``beta2 = 0`` calibrates E alone). :func:`make_target`, :func:`make_spec` and
:func:`make_test_params` are the one place where :class:`~calib.settings.Settings` become the
target, the specimen and the tests; :class:`Prepared` is what the orchestrator
(:func:`calib.calibrate.prepare`) hands each method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


from homog.conventions import NU_RANGE, check_convention
from simulators.packing import Material, Packing
from simulators.spec import PackingSpec, RadiusSpec, TestParams

from .errors import CalibError, UnreachableTargetError
from .settings import Settings


#: Largest target E accepted, Pa.
E_MAX = 1e13


@dataclass(frozen=True)
class Target:
    """What the calibration aims at.

    Attributes
    ----------
    E : float
        Target Young's modulus, Pa (2D: in ``convention``).
    nu : float or None
        Target Poisson's ratio (in ``convention``); ``None`` for E only.
    dim : int
    convention : str
        ``"3d"`` or a 2D convention (``paper``, ``intrinsic``, ``plane-strain``).
    beta1, beta2 : float
        Weights of Eq. 35; ``beta1 + beta2 = 1``.
    """

    E: float
    nu: float | None
    dim: int = 2
    convention: str = "paper"
    beta1: float = 0.5
    beta2: float = 0.5

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise CalibError(f"dim = {self.dim!r} is not supported; valid values are 2 and 3")
        object.__setattr__(self, "convention", check_convention(self.convention, self.dim))
        if not (isinstance(self.E, (int, float)) and math.isfinite(self.E) and 0 < self.E <= E_MAX):
            raise UnreachableTargetError(f"E = {self.E!r} is outside the valid range (0, {E_MAX:g}] Pa "
                                         "(ten times diamond's: no granular material is stiffer)")
        for name in ("beta1", "beta2"):
            v = getattr(self, name)
            if not (0.0 <= v <= 1.0):
                raise CalibError(f"{name} = {v!r} is outside the valid range [0, 1]")
        if abs(self.beta1 + self.beta2 - 1.0) > 1e-9:
            raise CalibError(f"beta1 + beta2 = {self.beta1 + self.beta2!r} must equal 1 (Eq. 35)")
        if self.nu is None:
            if self.beta2 != 0.0:
                raise CalibError("no target nu given but beta2 = "
                                 f"{self.beta2!r}; give --nu or set beta1 = 1, beta2 = 0")
        else:
            lo, hi, closed = NU_RANGE[self.convention]
            lo = max(lo, 0.0)  # Eq. 35 divides by nu; the linear contact model gives nu >= 0 here
            ok = math.isfinite(self.nu) and (self.nu > lo) and (self.nu < hi)
            if not ok:
                raise UnreachableTargetError(
                    f"nu = {self.nu!r} is outside the range a linear contact model can be calibrated to "
                    f"in the {self.convention!r} convention: ({lo:g}, {hi:g})")

    @property
    def uses_nu(self) -> bool:
        """Whether nu enters the error function."""
        return self.nu is not None and self.beta2 > 0

    def errors(self, E: float, nu: float) -> tuple[float, float, float]:
        """``(E*/E - 1, nu*/nu - 1, L)`` of Eq. 35 (the nu term is 0 when nu is not a target)."""
        eE = E / self.E - 1.0
        enu = (nu / self.nu - 1.0) if self.nu is not None and math.isfinite(nu) else 0.0
        L = self.beta1 * eE**2 + (self.beta2 * enu**2 if self.uses_nu else 0.0)
        if self.uses_nu and not math.isfinite(nu):
            L = float("inf")
        return eE, enu, L


@dataclass(frozen=True)
class Prepared:
    """What a run needs before its first evaluation."""

    target: Target
    spec: PackingSpec
    test: TestParams
    packing: Packing | None
    guess: dict


def make_target(s: Settings) -> Target:
    return Target(E=s.E, nu=s.nu, dim=s.dim, convention=s.convention, beta1=s.beta1, beta2=s.beta2)


def make_spec(s: Settings, kn: float, ks: float) -> PackingSpec:
    radius = (RadiusSpec("mono", s.radius) if s.rmax is None else RadiusSpec("uniform", s.radius, s.rmax))
    return PackingSpec(dim=s.dim, n=s.n, radius=radius, stress=s.stress, seed=s.seed,
                       material=Material(kn=kn, ks=ks, friction=s.initial_friction, damping=s.damping),
                       options=dict(s.options))


def make_test_params(s: Settings, kn: float = 1.0, ks: float = 1.0) -> TestParams:
    """The test parameters of every evaluation of a run with settings ``s`` (at ``kn, ks``).

    The one place where settings become :class:`~simulators.spec.TestParams`: the calibration,
    :func:`calib.api.evaluate` and the uniqueness scan all test through it.
    """
    return TestParams(kn=kn, ks=ks, friction=s.friction, strain=s.strain, damping=s.damping,
                      stress=s.stress, options=dict(s.options))
