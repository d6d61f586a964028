"""The block-sparse assembly and the solvers of the wall tests (SuperLU, Jacobi-CG, AMG-CG).

* The scaled BSR particle matrix of :mod:`simulators.linear.blocks` is the energy Hessian of
  :func:`simulators.linear.assembly.assemble` (the reference global assembly), entry by entry.
* The compiled contact kernel and the numpy rows give the same blocks, and the compiled
  per-particle diagonal blocks (the stability filter's) the same sums.
* AMG-preconditioned CG and the direct solve give the same slopes and lateral ratios (to 1e-8)
  on the session's compacted packings, with their rattlers and floating rotations.
* AMG-CG iterations barely grow from a 500- to a 4000-sphere lattice, where Jacobi-CG's grow
  with the lattice's width (a measured property, asserted loosely).
"""

from __future__ import annotations

import numpy as np
import pytest

from simulators.errors import SetupError
from simulators.linear.assembly import assemble, contact_rows, n_dofs, nrot_of, wall_rows
from simulators.linear import blocks as B
from simulators.linear.blocks import chunk_network, contact_blocks
from simulators.linear.network import network_from_packing
from simulators.linear.solve import auto_method, solve_bordered
from simulators.linear.walltest import assemble_network, wall_response
from simulators.packing import Material, Packing

KN, KS = 1.0e8, 5.0e7


def fcc_between_walls(m: int, seed: int = 1, r: float = 1e-3) -> Packing:
    """``4 m^3`` spheres on a squeezed, polydisperse FCC lattice between walls."""
    rng = np.random.default_rng(seed)
    squeeze = 2e-3
    c = 2 * r * (1 - squeeze) * np.sqrt(2)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), axis=-1).reshape(-1, 1, 3)
    x = ((g + basis[None]) * c).reshape(-1, 3) + rng.normal(0, 0.05 * squeeze * r, (4 * m**3, 3))
    rad = r * (1 + 6e-3 * rng.uniform(-1, 1, len(x)))
    gap = r * (1 - 2 * squeeze)
    box = np.stack([x.min(0) - gap, x.max(0) + gap], axis=1)
    return Packing(x, rad, box, Material(kn=KN, ks=KS), stress=1e6)


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
def test_block_matrix_is_the_energy_hessian(which, request):
    p = request.getfixturevalue(which)
    net = network_from_packing(p)
    asm = assemble_network(net, p.material.kn, p.material.ks, p.material.kw)
    h, sysm = asm.held, asm.system
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    sub = net.subset(h.contacts, h.walls)
    K = assemble([contact_rows(sub, p.material.kn, p.material.ks, h.rot_basis), wall_rows(sub, p.material.kw)],
                 n_dofs(net)).toarray()
    # global layout (translations, rotations, walls) -> per-particle blocks
    perm = np.concatenate([np.arange(N)[:, None] * dim + np.arange(dim),
                           N * dim + np.arange(N)[:, None] * nr + np.arange(nr)], axis=1).reshape(-1)
    s = sysm.scale
    Kpp = sysm.Kpp.toarray() / s[:, None] / s[None, :]
    free = ~sysm.fixed
    ref = K[np.ix_(perm, perm)]
    assert np.allclose(Kpp[np.ix_(free, free)], ref[np.ix_(free, free)], rtol=0, atol=1e-10 * np.abs(ref).max())
    assert not np.any(ref[sysm.fixed])  # fixed DOFs carry no stiffness at all
    assert np.allclose(np.diag(sysm.Kpp.toarray()), 1.0)  # scaled to a unit diagonal
    w = N * (dim + nr) + np.arange(2 * dim)
    assert np.allclose(sysm.Kpw.toarray(), K[np.ix_(perm, w)], rtol=0, atol=1e-6)
    assert np.allclose(sysm.Kww, np.diag(K[np.ix_(w, w)]))


def test_compiled_blocks_match_numpy(packing3d):
    net = network_from_packing(packing3d)
    h = assemble_network(net, KN, KS, KN).held
    sub = chunk_network(net, np.flatnonzero(h.contacts))
    a = contact_blocks(sub, KN, KS, h.rot_basis, True, compiled=False)
    b = contact_blocks(sub, KN, KS, h.rot_basis, True, compiled=True)
    assert a.shape == (sub.m, 3, 6, 6)
    assert np.allclose(a, b, rtol=0, atol=1e-12 * np.abs(a).max())


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
def test_compiled_diagonal_blocks_match_numpy(which, request, monkeypatch):
    """The per-particle sums of the compiled kernel (and of the compiled scatter) equal the
    numpy blocks summed by an explicit loop over contacts."""
    p = request.getfixturevalue(which)
    net = network_from_packing(p)
    h = assemble_network(net, KN, KS, KN).held
    sub = chunk_network(net, np.flatnonzero(h.contacts))
    kb = contact_blocks(sub, KN, KS, h.rot_basis, True, compiled=False)
    ref = np.zeros((net.n,) + kb.shape[2:])
    for c in range(sub.m):
        ref[sub.i[c]] += kb[c, 0]
        ref[sub.j[c]] += kb[c, 2]
    tol = 1e-12 * np.abs(ref).max()
    numpy_path = B.diagonal_blocks(net, h.contacts, KN, KS, h.rot_basis)
    monkeypatch.setattr(B, "NUMBA_MIN_CONTACTS", 1)
    compiled_path = B.diagonal_blocks(net, h.contacts, KN, KS, h.rot_basis)
    scattered = np.zeros_like(ref)
    B._add_diagonal(scattered, sub, kb, compiled=True)
    for got in (numpy_path, compiled_path, scattered):
        assert np.allclose(got, ref, rtol=0, atol=tol)


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
def test_amg_and_direct_solve_give_the_same_slopes(which, request):
    p = request.getfixturevalue(which)
    net = network_from_packing(p)
    asm = assemble_network(net, KN, KS, KN)
    for test in ("constant_stress", "fixed_lateral"):
        out = {m: wall_response(net, test, KN, KS, KN, p.stress, method=m, assembled=asm)
               for m in ("splu", "amg", "cg")}
        ref = out["splu"]
        assert ref.n_removed > 0  # the packing has rattlers: the fixed DOFs are exercised
        for m in ("amg", "cg"):
            assert out[m].solve["method"] == m and out[m].solve["iterations"] > 0
            assert out[m].slope == pytest.approx(ref.slope, rel=1e-8)
            assert out[m].lateral_ratio == pytest.approx(ref.lateral_ratio, rel=1e-7, abs=1e-9)
            assert np.allclose(out[m].dfn, ref.dfn, rtol=0, atol=1e-6 * np.abs(ref.dfn).max())
        assert out["amg"].solve["iterations"] < out["cg"].solve["iterations"]
    assert "amg" in asm.system.cache  # one hierarchy for both tests


def test_amg_iterations_grow_slowly_with_n():
    """8x the spheres (twice the width): AMG-CG's iterations barely move, Jacobi-CG's grow."""
    its = {}
    for m in (5, 10):
        p = fcc_between_walls(m)
        net = network_from_packing(p)
        asm = assemble_network(net, KN, KS, KN)
        for method in ("amg", "cg"):
            r = wall_response(net, "fixed_lateral", KN, KS, KN, p.stress, method=method, assembled=asm)
            its[method, m] = r.solve["iterations"]
    assert its["amg", 10] <= 1.3 * its["amg", 5] + 2, its
    # measured 18 -> 17 (AMG) and 124 -> 200 (Jacobi, 1.61x; 2x asymptotically), AMD EPYC, the same
    # counts with OpenBLAS's SkylakeX and Sandybridge kernels; the old 1.5x sat on the 1.61x
    assert its["cg", 10] >= 1.2 * its["cg", 5], its
    assert its["amg", 10] * 4 < its["cg", 10], its


def test_auto_and_bad_solver():
    assert auto_method(2000, 3) == "splu" and auto_method(20000, 2) == "splu"
    assert auto_method(10**6, 3) == "amg" and auto_method(10**6, 2) == "amg"
    with pytest.raises(SetupError, match="solver"):
        solve_bordered(None, np.zeros(1), np.zeros(0, int), np.zeros((0, 0)), np.zeros(0), "umfpack")
