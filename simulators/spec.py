"""What a simulator is asked to do: packing specifications and small-strain test parameters.

The paper's procedure (Section 3.1-3.2, Table 1): generate a random assembly, compact it
isotropically with servo walls to a confining stress using an *initial friction coefficient*
that sets the porosity (Fig. 4), switch friction to the test value, then run two small-strain
tests from the same state: ``constant_stress`` (lateral walls servo-held at the confining
stress, Eq. 24) and ``fixed_lateral`` (lateral walls fixed, Eq. 25).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .errors import SetupError, check_dim, check_positive, check_range
from .labtests import LAB_TESTS
from .packing import ContactLaw, Material

#: Names of the small-strain tests every engine may offer (declared in :mod:`.labtests`).
TESTS = tuple(LAB_TESTS)

#: Fewest particles :class:`PackingSpec` generates: below this a specimen between walls is a few
#: chains, whose "E" is the wall stiffness in series with a handful of contacts.
MIN_GENERATED = 10

#: ``progress(stage, done, total[, info])``: engines report long stages through this (via
#: :func:`simulators.progress.report`); ``done / total`` is the fraction of the work done and the
#: optional ``info`` (str -> float) names what is converging. The CLI draws bars. See
#: :mod:`simulators.progress`.
ProgressFn = Callable[..., None]


@dataclass(frozen=True)
class RadiusSpec:
    """Particle-size distribution.

    ``kind="mono"``: all radii ``rmin``. ``kind="uniform"``: radii uniform in ``[rmin, rmax]``.
    ``kind="table"``: radii drawn by number from the piecewise-linear cumulative distribution
    ``passing`` (fractions in [0, 1], increasing) over ``sizes`` (radii, m), as in Table 2.
    """

    kind: str = "mono"
    rmin: float = 0.1
    rmax: float | None = None
    sizes: tuple[float, ...] = ()
    passing: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("mono", "uniform", "table"):
            raise SetupError(f"radius kind = {self.kind!r} is unknown; valid: mono, uniform, table")
        if self.kind in ("mono", "uniform"):
            check_positive("rmin", self.rmin)
        if self.kind == "uniform":
            if self.rmax is None or check_positive("rmax", self.rmax) < self.rmin:
                raise SetupError(f"rmax = {self.rmax!r} must be >= rmin = {self.rmin!r}")
        if self.kind == "table":
            s, p = np.asarray(self.sizes, float), np.asarray(self.passing, float)
            if not (np.all(np.isfinite(s)) and np.all(np.isfinite(p))):
                raise SetupError(f"a radius table needs finite numbers; got sizes {s.tolist()}, passing {p.tolist()}")
            if s.size < 2 or s.shape != p.shape or np.any(np.diff(s) <= 0) or np.any(np.diff(p) < 0) \
                    or s[0] <= 0 or not (p[0] == 0.0 and p[-1] == 1.0):
                raise SetupError("a radius table needs increasing positive sizes and passing fractions from 0 to 1")

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` radii, m."""
        if self.kind == "mono":
            return np.full(n, float(self.rmin))
        if self.kind == "uniform":
            return rng.uniform(self.rmin, self.rmax, n)
        return np.interp(rng.uniform(0.0, 1.0, n), self.passing, self.sizes)

    @property
    def mean(self) -> float:
        """Mean radius by number, m."""
        if self.kind == "mono":
            return float(self.rmin)
        if self.kind == "uniform":
            return 0.5 * (self.rmin + self.rmax)
        s, p = np.asarray(self.sizes), np.asarray(self.passing)
        return float(np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(p)))

    @property
    def median(self) -> float:
        """Median radius by number (d50 / 2), m."""
        if self.kind == "mono":
            return float(self.rmin)
        if self.kind == "uniform":
            return 0.5 * (self.rmin + self.rmax)
        return float(np.interp(0.5, self.passing, self.sizes))


@dataclass(frozen=True)
class PackingSpec:
    """How to generate and compact a packing.

    Attributes
    ----------
    dim : int
        2 (discs, unit thickness) or 3 (spheres).
    n : int
        Number of particles.
    radius : RadiusSpec
    material : Material
        Stiffnesses used during compaction; ``material.friction`` is the *initial friction*.
    stress : float
        Target isotropic confining stress, Pa (default 1 MPa).
    initial_porosity : float
        Porosity of the loose random cloud the compaction starts from.
    aspect : tuple of float or None
        Box side ratios (default a square/cube).
    seed : int
        Seed of every random choice.
    stress_tolerance : float
        Relative tolerance on every wall stress at the end of compaction.
    unbalanced_tolerance : float
        Unbalanced-force ratio (mean |net force| / mean |contact force|) to reach.
    max_steps : int
        Step budget of the compaction; exceeding it raises ``ConvergenceError``.
    options : mapping
        Engine-specific options (timestep safety factor, mass scaling, neighbour method...).
    """

    dim: int = 2
    n: int = 1833
    radius: RadiusSpec = field(default_factory=RadiusSpec)
    material: Material = field(default_factory=lambda: Material(kn=1e8, ks=5e7, friction=0.1))
    stress: float = 1.0e6
    initial_porosity: float | None = None
    aspect: tuple[float, ...] | None = None
    seed: int = 1
    stress_tolerance: float = 0.01
    unbalanced_tolerance: float = 1e-3
    max_steps: int = 2_000_000
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_dim(self.dim)
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < MIN_GENERATED:
            raise SetupError(f"n = {self.n!r} must be an integer >= {MIN_GENERATED} (fewer particles between "
                             "walls measure the walls, not a granular specimen)")
        check_positive("stress", self.stress)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise SetupError(f"seed = {self.seed!r} must be an integer >= 0")
        if self.initial_porosity is not None:
            check_range("initial_porosity", self.initial_porosity, 0.05, 0.95)
        check_range("friction", self.material.friction, 0.0, 10.0)
        check_positive("stress_tolerance", self.stress_tolerance)
        check_positive("unbalanced_tolerance", self.unbalanced_tolerance)
        if (isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer))
                or self.max_steps < 1):
            raise SetupError(f"max_steps = {self.max_steps!r} must be an integer >= 1 (the compaction's step budget)")

    def replace(self, **changes: Any) -> "PackingSpec":
        """Return a copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class TestParams(ContactLaw):
    """Parameters of one small-strain test: its contact law and its loading.

    Attributes
    ----------
    kn, ks : float
        Contact stiffnesses of the test, N/m (2D: per unit thickness).
    friction : float
        Test friction coefficient (paper: 1.0), set on particles and existing contacts.
    damping : float
        Local damping coefficient.
    wall_kn : float or None
        Wall stiffness, N/m; ``None`` means ``kn``.
    strain : float
        Target axial strain (compression positive), default 5e-4.
    strain_rate : float or None
        Axial strain rate, 1/s; ``None`` lets the engine choose a quasi-static rate.
    stress : float or None
        Confining stress the lateral (and, before loading, axial) walls hold, Pa;
        ``None`` means the packing's own.
    unload : bool
        Unload back to the start to check that the response is elastic (Fig. 5).
    options : mapping
        Engine-specific options.
    """

    __test__ = False  # not a pytest class

    kn: float = 1e8
    ks: float = 5e7
    strain: float = 5e-4
    strain_rate: float | None = None
    stress: float | None = None
    unload: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("strain", self.strain, 1e-8, 0.05)
        if self.strain_rate is not None:
            check_positive("strain_rate", self.strain_rate)
        if self.stress is not None:
            check_positive("stress", self.stress, allow_zero=True)

    def material(self, base: Material) -> Material:
        """``base`` with this test's contact law (stiffnesses, friction, damping, wall stiffness)."""
        return base.replace(**self.law())
