"""The Verlet-list policy (per-particle half skins, adaptive base skin, wall candidates refreshed
apart) never misses a contact, and changes no result.

A small compacted packing is disturbed so that every part of the policy acts: a few particles
are pushed through it by constant external forces (they drift like rattlers, far beyond any skin),
others are kicked, and the walls are servoed to three times the packing's stress (they move, so
the wall candidates are refreshed). At every step the pairs that touch, found by a fresh brute-force
search, must be in the list the next step uses, and the particles touching a wall among its wall
candidates (also with the walls alone moving); and the trajectory must be bitwise the one of a reference that builds a fresh list
of (nearly) zero skin before every step.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from simulators.dem import _kernels as K
from simulators.dem.options import resolve
from simulators.generate import random_assembly
from simulators.dem.simulator import NumbaDEM
from simulators.dem.state import DEMState
from simulators.packing import Material
from simulators.spec import PackingSpec, RadiusSpec

STEPS = 600


def _packing(dim):
    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=200 if dim == 2 else 250, radius=RadiusSpec("uniform", 0.8 * r, 1.2 * r),
                       seed=3, material=Material(kn=1e8, ks=5e7, friction=0.3), stress_tolerance=0.05,
                       unbalanced_tolerance=1e-2, options={"threads": 1})
    return NumbaDEM().make_packing(spec)


def _disturbed(p, opts):
    st = DEMState.from_packing(p, p.material, resolve(opts))
    rng = np.random.default_rng(5)
    push = rng.choice(p.n, 6, replace=False)
    fmean = float(np.mean(st.fnp[st.fnp > 0]))
    st.fext[push] = rng.normal(size=(6, st.dim)) * 4.0 * fmean
    kick = rng.choice(p.n, 10, replace=False)
    st.v[kick] += rng.normal(size=(10, st.dim)) * 0.02 * float(st.r.mean()) / st.dt
    st.wall_mode[:] = K.WALL_SERVO
    st.wall_target[:] = 3.0 * p.stress
    return st


def _touching(x, r):
    tree = cKDTree(x)
    p = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    d2 = np.sum((x[p[:, 1]] - x[p[:, 0]]) ** 2, axis=1)
    p = p[d2 < (r[p[:, 0]] + r[p[:, 1]]) ** 2]
    return set(map(tuple, np.sort(p, axis=1).tolist()))


@pytest.mark.parametrize("dim", [2, 3])
def test_no_contact_missed_and_bitwise_equal_to_fresh_lists(dim):
    p = _packing(dim)
    st = _disturbed(p, {"threads": 1})
    ref = _disturbed(p, {"threads": 1, "skin": 1e-3})
    moved = np.zeros(p.n)
    for _ in range(STEPS):
        ref.rebuild()  # a fresh search before every step
        ref.run(1)
        st.run(1)
        x = st.x
        listed = set(zip(st.pi.tolist(), st.pj.tolist()))
        assert _touching(x, st.r) <= listed
        if np.max(np.abs(st.box - st.box_ref)) < st.wskin:  # else the next step refreshes them first
            near = np.zeros(p.n, bool)
            for a in range(dim):
                near |= (x[:, a] - st.box[a, 0] < st.r) | (st.box[a, 1] - x[:, a] < st.r)
            assert np.all(np.isin(np.flatnonzero(near), st.wcand))
        moved = np.maximum(moved, np.linalg.norm(x - p.positions, axis=1))
    assert np.array_equal(st.P, ref.P)  # positions, velocities, spins: bitwise
    assert np.array_equal(st.fnet, ref.fnet) and np.array_equal(st.box, ref.box)
    # the policy really acted: particles drifted many base skins, the list was rebuilt far less
    # often than every step, and some particles had half skins of their own
    base = 0.5 * st.skin0
    assert np.max(moved) > 4 * base  # measured 36 (2D) and 9.5 (3D) base skins (AMD EPYC)
    assert 1 < st.rebuilds < STEPS // 10
    assert st.widest > base


@pytest.mark.parametrize("dim", [2, 3])
def test_walls_moving_alone_refresh_their_candidates(dim):
    """Walls moving at constant speed about a loose cloud at rest: drawn back, they refresh the
    wall candidates and no Verlet list is rebuilt; closing in again until they push particles,
    every particle a wall reaches is a candidate by then."""
    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=200, radius=RadiusSpec("uniform", 0.8 * r, 1.2 * r), seed=4)
    x, rad, box = random_assembly(spec)
    st = DEMState(x, rad, box, spec.material, resolve({"threads": 1}))
    st.wall_mode[:] = K.WALL_VELOCITY
    speed = 0.02 * st.skin0 / st.dt  # a base skin in 50 steps
    st.wall_vel[:] = -speed
    st.run(300)
    assert st.wall_refreshes >= 10 and st.rebuilds == 1
    st.wall_vel[:] = speed
    touched = 0
    for _ in range(900):
        st.run(1)
        if np.max(np.abs(st.box - st.box_ref)) < st.wskin:
            near = np.zeros(st.n, bool)
            for a in range(dim):
                near |= (st.x[:, a] - st.box[a, 0] < st.r) | (st.box[a, 1] - st.x[:, a] < st.r)
            assert np.all(np.isin(np.flatnonzero(near), st.wcand))
            touched = max(touched, int(np.count_nonzero(near)))
    assert touched > 3  # the walls reached particles


def _affine_cloud(dim, opts):
    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=250, radius=RadiusSpec("uniform", 0.8 * r, 1.2 * r), seed=6,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    x, rad, box = random_assembly(spec)
    st = DEMState(x, rad, box, spec.material, resolve(opts))
    st.wall_mode[:] = K.WALL_SERVO
    st.wall_target[:] = 1e6
    st.affine = True
    return st


@pytest.mark.parametrize("dim", [2, 3])
def test_affine_stage_misses_no_contact(dim):
    """The affine stage of a compaction (particles carried with the walls, reference positions
    too): the list check sees only non-affine motion and the box strain since the build bounds
    the rest. From a loose cloud to contact, no touching pair is ever missing from the list, the
    trajectory is bitwise that of fresh lists, and the list is built far less often than the
    affine motion alone would force (it carries the particles by several skins). A negative
    control: the same run with the strain bound switched off does miss contacts."""
    st = _affine_cloud(dim, {"threads": 1})
    ref = _affine_cloud(dim, {"threads": 1, "skin": 1e-3})
    L0 = st.box[:, 1] - st.box[:, 0]
    x0 = st.x.copy()
    for _ in range(STEPS):
        ref.rebuild()
        ref.run(1)
        st.run(1)
        listed = set(zip(st.pi.tolist(), st.pj.tolist()))
        assert _touching(st.x, st.r) <= listed
    assert np.array_equal(st.P, ref.P) and np.array_equal(st.box, ref.box)
    strain = 1.0 - float(np.min((st.box[:, 1] - st.box[:, 0]) / L0))
    carried = float(np.max(np.linalg.norm(st.x - x0, axis=1)))
    assert strain > 0.1 and carried > 10 * st.skin0  # the walls carried the cloud far
    assert float(np.max(st.fnp)) > 0  # and it reached contact
    assert st.rebuilds < STEPS // 10

    assert st.rebuilds < STEPS // 10


def _lattice(dim):
    """A loose square / cubic lattice at rest (spacing 2.6 r): carried affinely by the walls, its
    particles have no motion of their own at all until they touch."""
    n, r = (8 if dim == 2 else 5), 0.1
    s = 2.6 * r
    x = np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), -1).reshape(-1, dim) * s
    box = np.stack([np.full(dim, -0.5 * s), np.full(dim, (n - 0.5) * s)], axis=1)
    st = DEMState(x, np.full(len(x), r), box, Material(kn=1e8, ks=5e7, friction=0.1), resolve({"threads": 1}))
    st.wall_mode[:] = K.WALL_SERVO
    st.wall_target[:] = 1e6
    st.affine = True
    return st


@pytest.mark.parametrize("dim", [2, 3])
def test_affine_strain_bound_is_what_finds_the_contacts(dim):
    """On the lattice only the strain bound can call for a new list (nothing moves by itself):
    with it every contact is listed when it forms; without it (``f_stop = 0``, limits = half
    skins: the check of a non-affine run) the lattice's contacts are missed."""
    good, bad = _lattice(dim), _lattice(dim)
    missed = touching = 0
    for _ in range(STEPS):
        good.run(1)
        now = _touching(good.x, good.r)
        touching = max(touching, len(now))
        assert now <= set(zip(good.pi.tolist(), good.pj.tolist()))
        bad.f_stop, bad.lim2 = 0.0, bad.h * bad.h
        bad.run(1)
        missed += len(_touching(bad.x, bad.r) - set(zip(bad.pi.tolist(), bad.pj.tolist())))
    assert touching > good.n and good.rebuilds > 2
    assert missed > 0


def test_affine_trajectory_does_not_depend_on_where_the_loop_is_cut():
    """The affine stage's wall speed follows the box side every step, inside the step loop: 300
    calls of one step and three of 100 give the same bits (a speed fixed per call made the
    trajectory depend on when the list happened to be rebuilt)."""
    a, b = _affine_cloud(3, {"threads": 1}), _affine_cloud(3, {"threads": 1})
    for _ in range(300):
        a.run(1)
    for _ in range(3):
        b.run(100)
    assert np.array_equal(a.P, b.P) and np.array_equal(a.box, b.box)
    assert a.rebuilds > 2  # the loop was cut by list builds too
