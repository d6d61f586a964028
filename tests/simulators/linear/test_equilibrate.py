"""The static re-equilibration: its vectorised shear history against the per-contact loops of
``naive.py``, and the state it returns against an independent force balance."""

from __future__ import annotations

import numpy as np
import pytest

from simulators.linear import equilibrate as eq

from . import naive

KN, KS = 1e8, 5e7


def _history(packing, seed=3):
    """The packing's pairs with random shear forces (and a repeated pair, the last one wins)."""
    rng = np.random.default_rng(seed)
    cp = packing.contact_pairs[packing.contact_pairs[:, 1] >= 0]  # (wall contacts: j < 0)
    i, j = cp[:, 0].astype(np.int64), cp[:, 1].astype(np.int64)
    vals = rng.normal(0.0, 50.0, (len(i), packing.dim))
    i = np.concatenate([i, i[:3]])
    j = np.concatenate([j, j[:3]])
    vals = np.concatenate([vals, rng.normal(0.0, 50.0, (3, packing.dim))])
    return i, j, vals


@pytest.mark.parametrize("dim", [2, 3])
def test_shear_history_is_the_dict_it_replaces(dim, packing2d, packing3d):
    """Build, look up and update the sorted-key history, and the dict of the old code, alike."""
    p = packing2d if dim == 2 else packing3d
    i, j, vals = _history(p)
    hist = eq.ShearHistory.from_pairs(p.n, i, j, vals)
    ref = naive.updated_dict({}, i, j, vals)
    got = naive.history_dict(hist)
    assert got.keys() == ref.keys()
    assert all(np.array_equal(got[k], ref[k]) for k in ref)
    # update: some existing pairs, some new ones (with their keys out of order)
    rng = np.random.default_rng(5)
    ni = np.concatenate([i[::7], [p.n - 1, 0]])
    nj = np.concatenate([j[::7], [p.n - 2, p.n - 1]])
    nv = rng.normal(0.0, 10.0, (len(ni), dim))
    h2, r2 = naive.history_dict(hist.updated(ni, nj, nv)), naive.updated_dict(ref, ni, nj, nv)
    assert h2.keys() == r2.keys()
    assert all(np.array_equal(h2[k], r2[k]) for k in r2)
    found, pos = hist.lookup(np.array([p.n - 1, i[0]]), np.array([p.n - 2, j[0]]))
    assert found.tolist() == [(p.n - 1, p.n - 2) in ref, True]
    assert np.array_equal(hist.values[pos[1]], ref[(int(i[0]), int(j[0]))])


@pytest.mark.parametrize("dim", [2, 3])
def test_state_network_turns_the_shear_as_the_loop_does(dim, packing2d, packing3d):
    """Positions moved (normals turn, contacts close and open): the same contacts and shear."""
    p = packing2d if dim == 2 else packing3d
    i, j, vals = _history(p)
    hist = eq.ShearHistory.from_pairs(p.n, i, j, vals)
    rng = np.random.default_rng(7)
    x = p.positions + rng.normal(0.0, 0.02 * float(p.radii.mean()), p.positions.shape)
    got = eq._state_network(x, p.radii, p.box, KN, KN, hist)
    ref = naive.state_network(x, p.radii, p.box, KN, KN, hist)
    assert np.array_equal(got.i, ref.i) and np.array_equal(got.j, ref.j)
    assert np.count_nonzero(np.any(ref.shear != 0, axis=1)) > 0.5 * ref.m
    np.testing.assert_allclose(got.shear, ref.shear, rtol=1e-12, atol=1e-12 * np.abs(vals).max())
    np.testing.assert_array_equal(got.fn, ref.fn)
    np.testing.assert_array_equal(got.wall_f, ref.wall_f)


def test_capped_shear_is_the_loop():
    """Coulomb cap: sticking, sliding, and opening contacts (a zero cap keeps the force)."""
    rng = np.random.default_rng(11)
    fs = rng.normal(0.0, 1.0, (500, 3))
    fn = rng.normal(2.0, 3.0, 500)
    np.testing.assert_allclose(eq.capped_shear(fs, fn, 0.4), naive.capped_shear(fs, fn, 0.4),
                               rtol=1e-14, atol=0.0)


def test_reequilibration_with_the_loops_follows_the_same_path(packing3d, monkeypatch):
    """The whole Newton iteration with the per-contact loops patched in ends at the same state."""
    kw = KN / 2
    fast, info = eq.reequilibrate(packing3d, KN / 2, KS, kw, packing3d.stress, friction=0.5,
                                  strict=False, max_iter=8)
    monkeypatch.setattr(eq, "_state_network", naive.state_network)
    monkeypatch.setattr(eq, "capped_shear", naive.capped_shear)
    slow, info_ref = eq.reequilibrate(packing3d, KN / 2, KS, kw, packing3d.stress, friction=0.5,
                                      strict=False, max_iter=8)
    assert info["iterations"] == info_ref["iterations"]
    scale = float(packing3d.radii.mean())
    np.testing.assert_allclose(fast.positions, slow.positions, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(fast.contact_shear, slow.contact_shear, rtol=1e-8,
                               atol=1e-8 * float(np.abs(slow.contact_shear).max()))


def _balance(packing, kn, ks):
    """The DEM's unbalanced-force ratio of ``packing`` (its own forces), by a per-contact loop
    over the particles held by their contacts (mean net force over the mean normal force), and
    the stress on each wall from the held particles touching it (rattlers neither move nor push,
    as in the engine)."""
    from simulators.linear.network import network_from_packing
    from simulators.linear.stability import held_subset

    net = network_from_packing(packing)
    held = held_subset(net, kn, ks, kn)
    F = np.zeros((packing.n, packing.dim))
    for m in range(net.m):
        if held.contacts[m]:
            f = net.fn[m] * net.normals[m] + net.shear[m]
            F[net.j[m]] += f
            F[net.i[m]] -= f
    Fw = np.zeros(2 * packing.dim)
    for p, w, f in zip(net.wall_p, net.wall_w, net.wall_f):
        if held.particles[p]:
            F[p, w // 2] += f if w % 2 == 0 else -f
            Fw[w] += f
    area = packing.lengths.prod() / np.repeat(packing.lengths, 2)
    return float(np.mean(np.linalg.norm(F[held.particles], axis=1)) / np.mean(net.fn)), Fw / area


@pytest.mark.parametrize("kn, ks", [(KN / 2, KS), (3e7, 1e7)])
def test_reequilibrated_state_is_in_equilibrium(packing3d, kn, ks):
    """The returned packing balances its forces (recomputed from its geometry and stored shear)
    and holds the stress on every wall, to the engine's stopping tolerances."""
    state, info = eq.reequilibrate(packing3d, kn, ks, kn, packing3d.stress, friction=1.0, strict=False)
    assert info["converged"], info
    unbalanced, wall_stress = _balance(state, kn, ks)
    assert unbalanced < 1e-4
    np.testing.assert_allclose(wall_stress, state.stress, rtol=1e-3)
