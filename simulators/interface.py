"""The one interface every simulator implements (ASE-calculator style).

A simulator *declares* its name, version, the dimensions and tests it supports, and whether it
can make packings; it implements :meth:`Simulator.make_packing` and :meth:`Simulator.run_test`.
Everything else (both tests -> E and nu, the calibrator) is derived from these two methods in
:mod:`simulators.measure`, so the calibrator sees nothing engine-specific. A simulation is a
function of (packing, parameters, test): engines hold configuration, never history.
"""

from __future__ import annotations

import abc
from typing import ClassVar

from .errors import UnsupportedError
from .packing import Packing
from .results import TestResult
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
        Supported tests, a subset of :data:`simulators.spec.TESTS`.
    can_pack : bool
        Whether :meth:`make_packing` is implemented.
    """

    name: ClassVar[str] = ""
    version: ClassVar[str] = "0"
    dims: ClassVar[tuple[int, ...]] = (2, 3)
    tests: ClassVar[tuple[str, ...]] = TESTS
    can_pack: ClassVar[bool] = True

    # -------------------------------------------------------------- checks before work
    def check_dim(self, dim: int) -> None:
        """Raise :class:`UnsupportedError` if ``dim`` is not supported."""
        if dim not in self.dims:
            raise UnsupportedError(
                f"simulator {self.name!r} does not support dim = {dim}; it supports {list(self.dims)}")

    def check_test(self, test: str) -> None:
        """Raise :class:`UnsupportedError` if ``test`` is not supported."""
        if test not in self.tests:
            raise UnsupportedError(
                f"simulator {self.name!r} does not run test {test!r}; it runs {list(self.tests)}")

    # -------------------------------------------------------------- the interface
    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        """Generate a random assembly and compact it isotropically (Section 3.2).

        Returns the compacted packing; its material is the compaction material
        (``material.friction`` is the initial friction, also kept in
        ``meta["initial_friction"]``). Tests set their own friction and stiffnesses.
        """
        raise UnsupportedError(f"simulator {self.name!r} cannot make packings; make one with another simulator")

    @abc.abstractmethod
    def run_test(self, packing: Packing, test: str, params: TestParams,
                 progress: ProgressFn | None = None) -> TestResult:
        """Run one small-strain test from ``packing``.

        The packing is first brought to equilibrium under ``params.stress`` (default: its own
        confining stress) with the test's stiffnesses and friction, then loaded axially to
        ``params.strain`` (and unloaded if ``params.unload``).
        """

    def describe(self) -> dict:
        """JSON-ready declaration of what this simulator offers."""
        return {"name": self.name, "version": self.version, "dims": list(self.dims),
                "tests": list(self.tests), "can_pack": self.can_pack}
