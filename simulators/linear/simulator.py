"""``linear``: the exact small-strain response of a packing as a simulator plugin.

Each test is one sparse solve (:func:`simulators.linear.walltest.wall_response`). The response
is linear, so the "curve" of a :class:`~simulators.results.TestResult` is the exact tangent
response sampled at ``SAMPLES`` strains from 0 to ``params.strain`` (and back if
``params.unload``): :func:`~simulators.results.fit_slope` returns the exact slope, the unloading
slope equals it and ``steps == 0``.

The prestress is the packing's contact forces. If the test's ``Kn``, wall stiffness or stress
differ from the packing's, the packing is first brought to static equilibrium at the test
stiffnesses under the test stress (:func:`simulators.linear.equilibrate.reequilibrate`, Newton on
the tangent stiffness), as the dynamic engines re-equilibrate before a test. If that does not
converge (a packing that rearranges, e.g. after a large stiffening), the engine warns and falls
back to the packing's own forces, scaled to the stress (first order; see
:mod:`simulators.linear.network`).

Options (``params.options``)
----------------------------
``solver``: ``"auto"`` (default), ``"splu"``, ``"spsolve"``, ``"splu-colamd"``, ``"cg"``
(Jacobi) or ``"amg"`` (AMG-preconditioned CG; see :mod:`simulators.linear.solve`);
``geometric``, ``follower``, ``current_area``: bools (default True) switching the prestress terms
of :class:`~simulators.linear.walltest.PrestressTerms`, to measure their size;
``reequilibrate``: ``"auto"`` (default: when ``Kn``, ``Kw`` or the stress change), true or false;
``parallel``: ``"auto"`` (default: from :data:`SIDE_BY_SIDE_MIN_UNKNOWNS` unknowns on two CPUs
or more), true or false: solve the two tests side by side, the second in a forked process that
shares the matrix and the AMG hierarchy (:mod:`simulators.forked`). The numbers are the same
either way; only the time changes.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..contacts import ContactList, packing_stats
from ..errors import SetupError
from ..forked import can_fork, run_side_by_side, usable_cpus
from ..interface import Simulator
from ..packing import Packing
from ..labtests import LabTest
from ..results import Curves, TestOutcome
from ..spec import TESTS, ProgressFn, TestParams
from .equilibrate import reequilibrate
from .network import network_from_packing
from .solve import METHODS
from .walltest import PrestressTerms, assemble_network, build_preconditioner, wall_response

log = logging.getLogger(__name__)

#: Strain samples of the reported loading curve.
SAMPLES = 5

_OPTIONS = ("solver", "geometric", "follower", "current_area", "reequilibrate", "parallel")

#: Unknowns from which option ``parallel = "auto"`` solves the tests side by side in two
#: processes (a fork and the result's trip back cost about 0.1 s; a test of this size takes 1-4 s).
SIDE_BY_SIDE_MIN_UNKNOWNS = 100_000

#: Unbalanced-force ratio up to which an unconverged re-equilibration is still used (it stops
#: creeping through sliding contacts well below this; a rearranging packing stays far above).
NEAR_EQUILIBRIUM = 1e-2

#: Mean overlap change (in radii) between compaction and test stiffness above which a retest warns.
RETEST_SHIFT_WARN = 0.02

#: Keys of the re-equilibration's info renamed in a test's ``extra``.
_REEQ_KEYS = {"iterations": "newton_steps", "cg_iterations": "newton_cg_iterations"}


def _prepare(packing: Packing, params: TestParams, kw: float, geometric: bool, mode):
    """(packing used, network, assembled matrix, force scale, re-equilibration info): the work
    both tests of one packing share (:meth:`LinearResponse._run_tests` does it once)."""
    confining = packing.stress if params.stress is None else params.stress
    changed = (abs(params.kn / packing.material.kn - 1.0) > 1e-12
               or abs(kw / packing.material.kw - 1.0) > 1e-12 or confining != packing.stress)
    work, info = packing, {"reequilibrated": False}
    if mode is True or (mode == "auto" and changed):
        state, it = reequilibrate(packing, params.kn, params.ks, kw, confining,
                                  friction=params.friction, strict=False)
        # in the tests' extra: "iterations" are the tests' own CG iterations
        it = {_REEQ_KEYS.get(k, k): v for k, v in it.items()}
        if it["converged"]:
            work, info = state, {"reequilibrated": True, **it}
        elif it["unbalanced"] < NEAR_EQUILIBRIUM:
            log.warning("linear: re-equilibration at Kn = %g stopped at unbalanced-force ratio "
                        "%.2g after %d Newton steps (%s); using that state", params.kn,
                        it["unbalanced"], it["newton_steps"],
                        "no progress in the last steps: nearly free particles or sliding contacts"
                        if it.get("stalled") else "sliding contacts creep")
            work, info = state, {"reequilibrated": True, "reequilibration_unconverged": True, **it}
        else:
            log.warning("linear: re-equilibration at Kn = %g found no nearby equilibrium "
                        "(unbalanced-force ratio %.2g after %d Newton steps: the packing "
                        "rearranges); falling back to the packing's own forces (first order). "
                        "Recompact at this stiffness instead", params.kn, it["unbalanced"],
                        it["newton_steps"])
            info = {"reequilibrated": False, "reequilibration_failed": True, **it}
    scale = 1.0
    if confining != work.stress:
        if work.stress <= 0:
            raise SetupError(f"stress = {params.stress!r} was requested but the packing has "
                             "stress 0, so its forces cannot be scaled; compact it first")
        scale = confining / work.stress
    net = network_from_packing(work)
    if scale != 1.0:
        net = net.scaled(scale)
    asm = assemble_network(net, params.kn, params.ks, kw, geometric)
    return work, net, asm, scale, info


def _options(params: TestParams) -> tuple[str, PrestressTerms, object]:
    opts = dict(params.options)
    unknown = sorted(set(opts) - set(_OPTIONS))
    if unknown:
        raise SetupError(f"unknown option(s) {', '.join(unknown)} for simulator 'linear'; "
                         f"valid: {', '.join(_OPTIONS)}")
    solver = opts.get("solver", "auto")
    if solver not in METHODS:
        raise SetupError(f"solver = {solver!r} is unknown; valid: {', '.join(METHODS)}")
    flags = {}
    for k in ("geometric", "follower", "current_area"):
        v = opts.get(k, True)
        if not isinstance(v, (bool, np.bool_)):
            raise SetupError(f"option {k} = {v!r} must be true or false")
        flags[k] = bool(v)
    mode = opts.get("reequilibrate", "auto")
    if mode not in ("auto", True, False):
        raise SetupError(f"option reequilibrate = {mode!r} must be 'auto', true or false")
    parallel = opts.get("parallel", "auto")
    if parallel not in ("auto", True, False):
        raise SetupError(f"option parallel = {parallel!r} must be 'auto', true or false")
    return solver, PrestressTerms(**flags), mode, parallel


def side_by_side_workers(tests: int, unknowns: int, parallel="auto") -> int:
    """Processes the tests' solves run in (:func:`simulators.forked.run_side_by_side`).

    ``parallel``: ``"auto"`` forks from :data:`SIDE_BY_SIDE_MIN_UNKNOWNS` unknowns when there
    are two tests or more, two usable CPUs or more and fork (Linux); ``True`` whenever there are
    the tests, the CPUs and fork; ``False`` never."""
    if parallel is False or tests < 2 or not can_fork():
        return 1
    if parallel == "auto" and unknowns < SIDE_BY_SIDE_MIN_UNKNOWNS:
        return 1
    return max(1, min(tests, usable_cpus()))


class LinearResponse(Simulator):
    """Exact quasi-static small-strain tests by one sparse solve (no time stepping)."""

    name = "linear"
    version = "1"
    dims = (2, 3)
    tests = TESTS
    can_pack = False
    #: measured (docs/linear.md, benchmarks/bench_linear.py, solver auto): peak of both tests
    #: 1.2 GB for 1e5 spheres, 0.4 GB for 1e5 discs (AMG-CG), with a margin
    bytes_per_particle = {2: 8000.0, 3: 12000.0}
    base_bytes = 0.3 * 2**30

    def check_options(self, options) -> None:
        _options(TestParams(options=dict(options)))

    def _run_tests(self, packing: Packing, tests: tuple[LabTest, ...], params: TestParams,
                   progress: ProgressFn | None) -> dict[str, TestOutcome]:
        """Re-equilibrate and assemble once, then solve each test of ``tests`` on that network.

        Raises
        ------
        SetupError
            Bad options, or a stress requested of an unstressed packing.
        RunError
            A singular system (an unjammed packing).
        """
        solver, terms, mode, parallel = _options(params)
        t0 = time.perf_counter()
        kw = params.kn if params.wall_kn is None else params.wall_kn
        confining = packing.stress if params.stress is None else params.stress
        if not confining > 0:  # the response is linearised about the prestressed state
            raise SetupError(f"stress = {confining!r}: the linear engine needs a confining stress in (0, inf) Pa "
                             "(it linearises about the prestressed state); "
                             + ("the packing's own stress is 0 (unknown): pass one" if params.stress is None
                                else "a DEM engine (numba, pymunk, lammps) can test at 0 Pa"))
        work, net, asm, scale, reeq = _prepare(packing, params, kw, terms.geometric, mode)
        unknowns = asm.system.Kpp.shape[0]
        workers = side_by_side_workers(len(tests), unknowns, parallel)
        setup = build_preconditioner(asm, solver) if workers > 1 else 0.0  # before the fork: shared
        shared = time.perf_counter() - t0

        def call(test):
            def run():
                ts = time.perf_counter()
                r = wall_response(net, test, params.kn, params.ks, kw, confining, terms, solver,
                                  assembled=asm, threads=1 if workers > 1 else None)
                return r, time.perf_counter() - ts
            return run

        if progress:
            for test in tests:
                progress(f"linear {test.name}", 0, 1)
        solved = run_side_by_side([call(test) for test in tests], workers)
        if setup:
            solved[0][0].solve["setup_seconds"] = setup  # the first test's, as in the serial run
        out = {}
        for n, (test, (r, seconds)) in enumerate(zip(tests, solved)):
            out[test.name] = self._outcome(work, net, scale, reeq, test, r, params, confining, terms,
                                           progress, seconds + (shared if n == 0 else 0.0), workers)
        return out

    def _outcome(self, packing: Packing, net, scale: float, reeq: dict, test: LabTest, r,
                 params: TestParams, confining: float, terms: PrestressTerms,
                 progress: ProgressFn | None, seconds: float, workers: int) -> TestOutcome:
        """The outcome of one solved test ``r`` (a :class:`~.walltest.WallResponse`) on the
        prepared network ``net`` (``packing`` is the re-equilibrated one); ``seconds``: its wall
        time so far (the first test carries the shared preparation)."""
        t0 = time.perf_counter()

        eps = np.linspace(0.0, params.strain, SAMPLES)
        if params.unload:
            eps = np.concatenate([eps, eps[-2::-1]])
        axial = r.axial_stress0 + r.slope * eps
        lat_strain = -r.lateral_ratio * eps
        lat_stress = r.lateral_stress0 + r.lateral_slope * eps

        # forces at the peak strain: how many contacts would slide (the linear model ignores it)
        fn_end = net.fn + params.strain * r.dfn
        ft_end = np.linalg.norm(net.shear + params.strain * r.dft, axis=1)
        sliding = int(np.count_nonzero(ft_end > params.friction * np.maximum(fn_end, 0.0)))
        opened = int(np.count_nonzero(fn_end <= 0))

        # retest at other stiffnesses keeps the geometry: first order in the overlap change
        rbar = 0.5 * (packing.radii[net.i] + packing.radii[net.j]) if net.m else np.ones(1)
        shift = float(np.mean(np.abs(net.fn / params.kn - net.fn / (scale * packing.material.kn)) / rbar)) if net.m else 0.0
        if shift > RETEST_SHIFT_WARN:
            log.warning("linear %s: at Kn = %g the packing's overlaps would change by %.3g radii on "
                        "average from those it was compacted with (Kn = %g); the retest keeps the "
                        "compacted geometry, which is only right to first order in that change. "
                        "Compact the packing at a stiffness closer to %g", test.name, params.kn, shift,
                        packing.material.kn, params.kn)
        if sliding + opened > 0.01 * max(net.m, 1):
            log.warning("linear %s: at strain %g, %d of %d contacts would slide and %d open; the "
                        "linear response ignores both, so it is not what a dynamic test at this "
                        "strain measures (compare at a smaller params.strain)",
                        test.name, params.strain, sliding, net.m, opened)
        contacts = ContactList(i=net.i, j=net.j, branch=net.branch, normal_force=net.fn,
                               shear_force=net.shear)
        stats = packing_stats(packing, contacts)
        wall = time.perf_counter() - t0 + seconds
        if progress:
            progress(f"linear {test.name}", 1, 1)
        extra = {
            "removed_particles": r.n_removed,
            "floating_rotations": r.n_floating,
            "unknowns": r.n_unknowns,
            "contacts_used": int(net.m),
            "solver": r.solve.get("method"),
            "solve_seconds": float(r.solve.get("seconds", 0.0)),
            "setup_seconds": float(r.solve.get("setup_seconds", 0.0)),
            "iterations": int(r.solve.get("iterations", 0)),
            "residual": float(r.solve.get("residual", 0.0)),
            "regularised": bool(r.solve.get("regularised", False)),
            "side_by_side": workers > 1,
            "force_scale": float(scale),
            "compaction_kn": float(packing.material.kn),
            "prestress_terms": {"geometric": terms.geometric, "follower": terms.follower,
                                "current_area": terms.current_area},
            "sliding_at_strain": sliding,
            "opening_at_strain": opened,
            "lateral_rates": [float(v) for v in r.lateral_rates],
            "retest_overlap_shift": shift,
            **reeq,
        }
        log.info("linear %s: slope %.6g Pa, lateral ratio %.5f, %d removed, %d unknowns, %.3f s",
                 test.name, r.slope, r.lateral_ratio, r.n_removed, r.n_unknowns, wall)
        curves = Curves(axial_strain=eps, axial_stress=axial, lateral_strain=lat_strain,
                        lateral_stress=lat_stress, n_loading=SAMPLES, steps=0)
        return TestOutcome(curves=curves, stats=stats, contacts=contacts, extra=extra, wall_time=wall,
                           exact=(float(r.slope), float(r.lateral_ratio)))
