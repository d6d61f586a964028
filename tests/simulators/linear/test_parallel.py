"""What makes a large linear test fast, against what it must equal.

* :func:`simulators.forked.run_side_by_side` returns the calls' results in order, re-raises a
  worker's exception as its own type, and leaves no worker running when this process fails.
* Both wall tests solved side by side (the second in a forked process sharing the matrix and
  the AMG hierarchy) give the serial run's numbers bit for bit.
* The compiled parallel product of the particle matrix equals scipy's (float64: to rounding,
  the same on 1 and 2 threads bit for bit; float32 copy: to float32 rounding), and a solve
  that uses it gives the serial solve's slopes.
* The stability filter, which re-checks only the particles next to the last round's removals,
  keeps exactly the particles of the filter that re-checks every particle every round.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from simulators import forked
from simulators.errors import RunError, SetupError
from simulators.linear import solve as S
from simulators.linear.network import network_from_packing
from simulators.linear.simulator import LinearResponse
from simulators.linear.stability import held_by_contacts
from simulators.linear.walltest import assemble_network, wall_response
from simulators.spec import TestParams

from .naive import held_full_rounds

needs_fork = pytest.mark.skipif(not forked.can_fork(), reason="fork (Linux) only")


@needs_fork
def test_side_by_side_results_in_order():
    calls = [lambda k=k: (k, os.getpid(), np.full(200_000, float(k))) for k in range(3)]
    out = forked.run_side_by_side(calls, workers=2)
    assert [o[0] for o in out] == [0, 1, 2]
    assert out[0][1] == os.getpid() and out[1][1] != os.getpid()  # the others ran elsewhere
    for k, (_, _, a) in enumerate(out):
        assert a.shape == (200_000,) and np.all(a == k)  # larger than a pipe's buffer
    assert forked.run_side_by_side(calls, workers=1)[2][1] == os.getpid()


@needs_fork
def test_side_by_side_reraises_the_workers_error():
    def bad():
        raise SetupError("kn = -1 is outside the valid range (0, inf)")

    with pytest.raises(SetupError, match="kn = -1"):
        forked.run_side_by_side([lambda: 1, bad], workers=2)


class _Odd(Exception):
    def __init__(self, a, b):  # cannot be rebuilt from its args
        super().__init__(f"{a}{b}")


@needs_fork
def test_an_exception_that_does_not_unpickle_comes_back_as_its_traceback():
    def bad():
        raise _Odd("x", "y")

    with pytest.raises(RunError, match="_Odd"):
        forked.run_side_by_side([lambda: 1, bad], workers=2)


@needs_fork
def test_side_by_side_leaves_no_worker_behind(tmp_path):
    flag = tmp_path / "pid"

    def slow():
        flag.write_text(str(os.getpid()))
        time.sleep(3600)

    def failing():
        while not flag.exists():
            time.sleep(0.01)
        raise RuntimeError("this process failed")

    t = time.perf_counter()
    with pytest.raises(RuntimeError, match="this process failed"):
        forked.run_side_by_side([failing, slow], workers=2)
    assert time.perf_counter() - t < 1800  # not waited for: the slow worker would take an hour
    with pytest.raises(ProcessLookupError):  # killed and reaped
        os.kill(int(flag.read_text()), 0)


@needs_fork
@pytest.mark.skipif(forked.usable_cpus() < 2, reason="needs 2 usable CPUs")
@pytest.mark.parametrize("solver", ["auto", "amg"])
def test_tests_side_by_side_equal_serial(packing3d, solver):
    """Re-equilibrated at other stiffnesses, then both tests: the same numbers either way."""
    out = {}
    for parallel in (False, True):
        params = TestParams(kn=5e7, ks=2e7, options={"parallel": parallel, "solver": solver})
        out[parallel] = LinearResponse().run_tests(packing3d, ("fixed_lateral", "constant_stress"), params)
    for test in ("fixed_lateral", "constant_stress"):
        a, b = out[False][test], out[True][test]
        assert (a.slope, a.lateral_ratio) == (b.slope, b.lateral_ratio)
        np.testing.assert_array_equal(a.axial_stress, b.axial_stress)
        assert a.extra["iterations"] == b.extra["iterations"]
        assert a.extra["newton_steps"] == b.extra["newton_steps"] > 0
        assert not a.extra["side_by_side"] and b.extra["side_by_side"]
    # the hierarchy is built once, before the fork, and reported by the first test as in serial
    if solver == "amg":
        assert out[True]["fixed_lateral"].extra["setup_seconds"] > 0
        assert out[True]["constant_stress"].extra["setup_seconds"] == 0


def test_parallel_option_is_checked(packing2d):
    with pytest.raises(SetupError, match="parallel = 'yes'"):
        LinearResponse().run_tests(packing2d, ("fixed_lateral",),
                                   TestParams(kn=1e8, ks=5e7, options={"parallel": "yes"}))


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
def test_compiled_product_equals_scipy(which, request):
    import numba

    p = request.getfixturevalue(which)
    A = assemble_network(network_from_packing(p), 1e8, 5e7, 1e8).system.Kpp
    v = np.random.default_rng(3).normal(size=A.shape[0])
    ref = A @ v
    scale = np.abs(ref).max()
    one = S.ParticleProduct(A, threads=1) @ v
    np.testing.assert_allclose(one, ref, rtol=0, atol=1e-13 * scale)
    if numba.config.NUMBA_NUM_THREADS > 1:
        np.testing.assert_array_equal(S.ParticleProduct(A, threads=2) @ v, one)
    single = S.ParticleProduct(A, single=True) @ v
    np.testing.assert_allclose(single, ref, rtol=0, atol=1e-6 * scale)
    assert np.abs(single - ref).max() > 0  # it did read the float32 copy


def test_solve_with_the_compiled_product_equals_serial(packing3d, monkeypatch):
    net = network_from_packing(packing3d)
    asm = assemble_network(net, 1e8, 5e7, 1e8)
    ref = wall_response(net, "constant_stress", 1e8, 5e7, 1e8, packing3d.stress, method="cg",
                        assembled=asm, threads=1)
    monkeypatch.setattr(S, "THREADED_MIN_UNKNOWNS", 0)
    asm = assemble_network(net, 1e8, 5e7, 1e8)
    fast = wall_response(net, "constant_stress", 1e8, 5e7, 1e8, packing3d.stress, method="cg",
                         assembled=asm)
    assert isinstance(S.particle_product(asm.system), S.ParticleProduct)
    assert fast.slope == pytest.approx(ref.slope, rel=1e-9)
    assert fast.lateral_ratio == pytest.approx(ref.lateral_ratio, rel=1e-8)
    with pytest.raises(SetupError, match="threads = 0"):
        S.particle_product(asm.system, threads=0)


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
@pytest.mark.parametrize("kn, ks", [(1e8, 5e7), (3e7, 1e6), (1e8, 0.0)])
def test_incremental_filter_keeps_what_full_rounds_keep(which, kn, ks, request):
    net = network_from_packing(request.getfixturevalue(which))
    keep, rounds = held_by_contacts(net, kn, ks, kn)
    np.testing.assert_array_equal(keep, held_full_rounds(net, kn, ks, kn))
    assert rounds >= 1 and not keep.all()  # the packings have rattlers


def test_incremental_filter_follows_a_cascade(packing3d):
    """A chain of three spheres stood on the packing's top sphere: with friction two contacts
    hold a sphere, one does not, so the rounds remove the chain link by link from its free end,
    each round re-checking only the particles next to the last removal."""
    from simulators.packing import Packing

    p = packing3d
    top = int(np.argmax(p.positions[:, 2]))
    r = float(p.radii[top])
    x, rad = [p.positions], [p.radii]
    for k in range(1, 4):
        x.append(p.positions[top][None] + [0.0, 0.0, 2 * r * k * (1 - 1e-4)])
        rad.append([r])
    box = p.box.copy()
    box[2, 1] += 8 * r
    chained = Packing(np.concatenate(x), np.concatenate(rad), box, p.material, stress=p.stress)
    net = network_from_packing(chained)
    keep, rounds = held_by_contacts(net, 1e8, 5e7, 1e8)
    np.testing.assert_array_equal(keep, held_full_rounds(net, 1e8, 5e7, 1e8))
    assert not keep[-3:].any() and keep[top]
    assert rounds >= 3
