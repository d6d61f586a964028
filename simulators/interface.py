"""The one interface every simulator implements (ASE-calculator style).

A simulator *declares* its name, version, the dimensions and tests it supports, and whether it
can make packings. It implements :meth:`Simulator.make_packing` (if it can pack) and one of

* :meth:`Simulator._run_test` - one declared test (:class:`~simulators.labtests.LabTest`) from a
  packing, returning a :class:`~simulators.results.TestOutcome`; or
* :meth:`Simulator._run_tests` - several tests of one packing at once, for an engine that can
  share work between them (one assembly, one re-equilibration).

Everything else is concrete and shared: :meth:`Simulator.run_tests` checks the request before
any work, times the engine and reads the slopes off every curve by one definition
(:func:`~simulators.results.test_result`); :mod:`simulators.measure` combines the tests into E
and nu. The calibrator sees nothing engine-specific. A simulation is a function of (packing,
parameters, test): engines hold configuration, never history.
"""

from __future__ import annotations

import abc
import dataclasses
import time
from typing import ClassVar, Iterable

from .contacts import check_centres_apart
from .errors import SetupError, UnsupportedError
from .labtests import LabTest, lab_test
from .packing import Packing
from .resources import check_memory
from .results import TestOutcome, TestResult, test_result
from .spec import TESTS, PackingSpec, ProgressFn, TestParams


class Simulator(abc.ABC):
    """Base class of simulators.

    Class attributes
    ----------------
    name : str
        Registry name (``--simulator NAME``).
    version : str
    dims : tuple of int
        Supported dimensions.
    tests : tuple of str
        Supported tests, names of :data:`simulators.labtests.LAB_TESTS`.
    can_pack : bool
        Whether :meth:`make_packing` is implemented.
    bytes_per_particle : dict
        ``{dim: bytes}`` of peak memory per particle of a run, measured (for
        :meth:`check_memory`); 0 declares nothing.
    base_bytes : float
        Memory a run needs regardless of size (libraries, compiled code), bytes.
    """

    name: ClassVar[str] = ""
    version: ClassVar[str] = "0"
    dims: ClassVar[tuple[int, ...]] = (2, 3)
    tests: ClassVar[tuple[str, ...]] = TESTS
    can_pack: ClassVar[bool] = True
    bytes_per_particle: ClassVar[dict] = {}
    base_bytes: ClassVar[float] = 0.0

    # -------------------------------------------------------------- checks before work
    def check_memory(self, n: int, dim: int) -> None:
        """Refuse a run of ``n`` particles whose estimated memory exceeds what the machine has."""
        per = float(self.bytes_per_particle.get(dim, 0.0))
        if per > 0:
            check_memory(f"simulator {self.name!r} with {n} particles in {dim}D", self.base_bytes + per * n)

    def check_dim(self, dim: int) -> None:
        """Raise :class:`UnsupportedError` if ``dim`` is not supported."""
        if dim not in self.dims:
            raise UnsupportedError(
                f"simulator {self.name!r} does not support dim = {dim}; it supports {list(self.dims)}")

    def check_options(self, options) -> None:
        """Raise :class:`SetupError` for an engine option this engine does not know or a bad value.

        The default accepts anything (a plugin that reads no options); the built-in engines
        check their tables, so a run refuses ``--option a=1`` before it creates anything.
        """

    def check_test(self, test: "str | LabTest") -> LabTest:
        """The declared test ``test``; raise :class:`UnsupportedError` if this engine lacks it."""
        t = lab_test(test)
        if t.name not in self.tests:
            raise UnsupportedError(
                f"simulator {self.name!r} does not run test {t.name!r}; it runs {list(self.tests)}")
        return t

    @classmethod
    def implements_tests(cls) -> bool:
        """Whether the class overrides :meth:`_run_test` or :meth:`_run_tests`."""
        return (cls._run_test is not Simulator._run_test) or (cls._run_tests is not Simulator._run_tests)

    # -------------------------------------------------------------- the shared path
    def run_tests(self, packing: Packing, tests: Iterable["str | LabTest"], params: TestParams,
                  progress: ProgressFn | None = None) -> dict[str, TestResult]:
        """Run ``tests`` on ``packing``, each from the packing's own state.

        Every request is checked before any work (packing type, dimension, memory, no coincident
        centres, each test, the parameter record). The engine is called once for all the tests, so it may share work
        between them.

        Returns
        -------
        dict
            ``{test name: TestResult}`` in the order asked for.
        """
        if not isinstance(packing, Packing):
            raise SetupError(f"packing must be a Packing, got {type(packing).__name__}")
        if not isinstance(params, TestParams):
            raise SetupError(f"params must be a TestParams, got {type(params).__name__}")
        self.check_dim(packing.dim)
        self.check_memory(packing.n, packing.dim)
        check_centres_apart(packing.positions, packing.radii)
        wanted = tuple(self.check_test(t) for t in tests)
        if not wanted:
            raise SetupError("tests is empty; ask for at least one test")
        if len({t.name for t in wanted}) != len(wanted):
            raise SetupError(f"tests = {[t.name for t in wanted]} names a test twice")
        t0 = time.perf_counter()
        outcomes = self._run_tests(packing, wanted, params, progress)
        total = time.perf_counter() - t0
        missing = [t.name for t in wanted if t.name not in outcomes]
        if missing:
            raise TypeError(f"simulator {self.name!r} returned no outcome for {missing}")
        untimed = [t.name for t in wanted if outcomes[t.name].wall_time is None]
        share = total / len(untimed) if untimed else 0.0
        out = {}
        for t in wanted:
            oc = outcomes[t.name]
            out[t.name] = test_result(t.name, packing.dim, oc, params.unload, self.name,
                                      share if oc.wall_time is None else oc.wall_time)
        return out

    def run_test(self, packing: Packing, test: "str | LabTest", params: TestParams,
                 progress: ProgressFn | None = None) -> TestResult:
        """Run one test on ``packing`` (:meth:`run_tests` with one test)."""
        t = lab_test(test)
        return self.run_tests(packing, (t,), params, progress)[t.name]

    # -------------------------------------------------------------- what an engine implements
    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        """Generate a random assembly and compact it isotropically (Section 3.2).

        Returns the compacted packing; its material is the compaction material
        (``material.friction`` is the initial friction, also kept in
        ``meta["initial_friction"]``). Tests set their own friction and stiffnesses.
        """
        raise UnsupportedError(f"simulator {self.name!r} cannot make packings; make one with another simulator")

    def _run_tests(self, packing: Packing, tests: tuple[LabTest, ...], params: TestParams,
                   progress: ProgressFn | None) -> dict[str, TestOutcome]:
        """Run checked ``tests`` on ``packing``; override to share work between them.

        The default runs :meth:`_run_test` once per test and times each.
        """
        out = {}
        for t in tests:
            t0 = time.perf_counter()
            oc = self._run_test(packing, t, params, progress)
            if oc.wall_time is None:
                oc = dataclasses.replace(oc, wall_time=time.perf_counter() - t0)
            out[t.name] = oc
        return out

    def _run_test(self, packing: Packing, test: LabTest, params: TestParams,
                  progress: ProgressFn | None) -> TestOutcome:
        """Run one checked test from ``packing``.

        The packing is first brought to equilibrium under ``params.stress`` (default: its own
        confining stress) with the test's stiffnesses and friction, then loaded axially to
        ``params.strain`` (and unloaded if ``params.unload``), the lateral walls as
        ``test.lateral`` says.
        """
        raise NotImplementedError(f"simulator {self.name!r} implements neither _run_test nor _run_tests")

    @classmethod
    def describe(cls) -> dict:
        """JSON-ready declaration of what this simulator offers (a class-level fact)."""
        return {"name": cls.name, "version": cls.version, "dims": list(cls.dims),
                "tests": list(cls.tests), "can_pack": bool(cls.can_pack)}
