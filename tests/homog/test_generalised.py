"""Generalised solutions from contact lists: exact lattice tensors, isotropic convergence, bounds."""

import numpy as np
import pytest
import sympy as sp

from homog import generalised as G
from homog import kinematic, static
from homog.errors import OutOfRangeError

KN, KS, R = 1e8, 3e7, 0.1


def _lattice_tensor_sympy(bonds, cell_volume):
    """Exact stiffness of a Bravais lattice under affine strain, by sympy: Hessian of the energy
    per unit volume, U = sum_bonds (Kn du_n^2 + Ks |du_s|^2)/2 with du = eps l (no particle rotation)."""
    d = len(bonds[0])
    kn, ks = sp.symbols("kn ks", positive=True)
    e = sp.Matrix(d, d, lambda i, j: sp.Symbol(f"e{min(i, j)}{max(i, j)}"))   # symmetric strain
    U = 0
    for l in bonds:
        lv = sp.Matrix(l)
        nvec = lv / sp.sqrt((lv.T * lv)[0])
        du = e * lv
        dun = (nvec.T * du)[0]
        dus = du - dun * nvec
        U += (kn * dun**2 + ks * (dus.T * dus)[0]) / 2
    u = U / cell_volume
    C = np.zeros((d, d, d, d))
    subs = {kn: KN, ks: KS}
    for i in range(d):
        for j in range(d):
            for m in range(d):
                for n in range(d):
                    # d2u / d e_ij d e_mn with e_ij = e_ji one symbol: divide the shear derivatives
                    a, b = e[i, j], e[m, n]
                    f = (1 if i == j else 2) * (1 if m == n else 2)
                    C[i, j, m, n] = float(sp.diff(u, a, b).subs(subs)) / f
    return C


def _square():
    return np.array([[2 * R, 0.0], [0.0, 2 * R]]), 4 * R**2


def _hexagonal():
    ang = np.arange(3) * np.pi / 3
    return 2 * R * np.c_[np.cos(ang), np.sin(ang)], 2 * np.sqrt(3) * R**2


def _cubic():
    return 2 * R * np.eye(3), 8 * R**3


def _bonds_sympy(kind):
    if kind == "square":
        return [(2 * sp.Rational(1, 10), 0), (0, 2 * sp.Rational(1, 10))], 4 * sp.Rational(1, 100)
    if kind == "hexagonal":
        s = sp.Rational(2, 10)
        return [(s, 0), (s / 2, s * sp.sqrt(3) / 2), (-s / 2, s * sp.sqrt(3) / 2)], 2 * sp.sqrt(3) / 100
    s = sp.Rational(2, 10)
    return [(s, 0, 0), (0, s, 0), (0, 0, s)], sp.Rational(8, 1000)


@pytest.mark.parametrize("kind,make", [("square", _square), ("hexagonal", _hexagonal), ("cubic", _cubic)])
def test_lattice_tensor_exact(kind, make):
    b, vol = make()
    C = G.stiffness_tensor(b, KN, KS, vol)
    bonds, cell = _bonds_sympy(kind)
    assert np.allclose(C, _lattice_tensor_sympy(bonds, cell), rtol=1e-12, atol=1e-6)


def test_square_lattice_by_hand():
    # x-bond and y-bond of length 2r in a 4r^2 cell: C1111 = C2222 = Kn, C1122 = 0, C1212 = Ks/2
    b, vol = _square()
    C = G.stiffness_tensor(b, KN, KS, vol)
    assert C[0, 0, 0, 0] == pytest.approx(KN) and C[1, 1, 1, 1] == pytest.approx(KN)
    assert C[0, 0, 1, 1] == pytest.approx(0.0, abs=1e-6)
    assert C[0, 1, 0, 1] == pytest.approx(KS / 2)
    assert G.stiffness_anisotropy(C) > 0.1
    # a square lattice is affine under uniform stress too: the static tensor is the same
    assert np.allclose(G.static_stiffness_tensor(b, KN, KS, vol), C, rtol=1e-10, atol=1e-3)


def test_cubic_lattice_by_hand():
    b, vol = _cubic()
    C = G.stiffness_tensor(b, KN, KS, vol)
    assert C[2, 2, 2, 2] == pytest.approx(KN / (2 * R))
    assert C[0, 1, 0, 1] == pytest.approx(KS / (4 * R))
    assert np.allclose(G.static_stiffness_tensor(b, KN, KS, vol), C, rtol=1e-10, atol=1e-3)


def test_hexagonal_lattice_is_isotropic_and_matches_closed_forms():
    b, vol = _hexagonal()
    rho = 3 / vol                      # 3 contacts per cell
    C = G.stiffness_tensor(b, KN, KS, vol)
    assert G.stiffness_anisotropy(C) < 1e-12
    assert G.isotropic_part(C) == pytest.approx(kinematic.lame(KN, KS, R, rho, 2), rel=1e-12)
    Cs = G.static_stiffness_tensor(b, KN, KS, vol)
    assert G.stiffness_anisotropy(Cs) < 1e-12
    assert G.isotropic_part(Cs) == pytest.approx(static.lame(KN, KS, R, rho, 2), rel=1e-12)
    for conv in ("paper", "intrinsic", "plane-strain"):
        assert G.elastic_from_tensor(C, conv) == pytest.approx(kinematic.elastic(KN, KS, R, rho, 2, conv), rel=1e-12)
    assert G.fabric_anisotropy(G.fabric_tensor(b)) < 1e-12


def _random_directions(m, d, seed):
    v = np.random.default_rng(seed).normal(size=(m, d))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_random_isotropic_directions_converge_to_closed_form(dim):
    r, rho = 0.25, 24.0
    errs, errs_s = [], []
    for m in (1000, 100_000):
        b = 2 * r * _random_directions(m, dim, seed=7)
        vol = m / rho
        C = G.stiffness_tensor(b, KN, KS, vol)
        C_closed = G.isotropic_tensor(*kinematic.lame(KN, KS, r, rho, dim), dim)
        errs.append(np.linalg.norm(C - C_closed) / np.linalg.norm(C_closed))
        Cs = G.static_stiffness_tensor(b, KN, KS, vol)
        Cs_closed = G.isotropic_tensor(*static.lame(KN, KS, r, rho, dim), dim)
        errs_s.append(np.linalg.norm(Cs - Cs_closed) / np.linalg.norm(Cs_closed))
    # sampling error ~ 1/sqrt(M): a factor 10 from M = 1e3 to 1e5 on average, but one draw's error
    # scatters: measured (seed 7) 0.0062-0.0076 at M = 1e5, 4.3-5.8 times below M = 1e3, against the
    # old bounds 0.01 and 4
    assert errs[1] < 0.015 and errs[1] < errs[0] / 2.5
    assert errs_s[1] < 0.015 and errs_s[1] < errs_s[0] / 2.5


def test_isotropic_projection_of_eq13_is_exact_for_equal_branch_lengths():
    # <C, d_ij d_mn> and <C, d_im d_jn + ...> only involve |n|^2 = 1, so for branch length 2r the
    # isotropic projection equals the closed form whatever the directions (here strongly aligned)
    v = _random_directions(500, 3, seed=3) * np.array([1.0, 0.2, 0.2])
    b = 2 * 0.25 * v / np.linalg.norm(v, axis=1, keepdims=True)
    C = G.stiffness_tensor(b, KN, KS, 500 / 24.0)
    assert G.isotropic_part(C) == pytest.approx(kinematic.lame(KN, KS, 0.25, 24.0, 3), rel=1e-10)
    assert G.fabric_anisotropy(G.fabric_tensor(b)) > 0.3


@pytest.mark.parametrize("dim", [2, 3])
def test_static_never_exceeds_kinematic(dim):
    rng = np.random.default_rng(11)
    for _ in range(10):
        m = 40
        b = rng.normal(size=(m, dim)) * rng.uniform(0.5, 2.0, size=(m, 1)) * np.array([1.0] + [0.3] * (dim - 1))
        kn = rng.uniform(1e7, 1e8, m)
        ks = kn * rng.uniform(0.05, 1.0, m)
        diff = G.to_mandel(G.stiffness_tensor(b, kn, ks, 1.0) - G.static_stiffness_tensor(b, kn, ks, 1.0))
        assert np.linalg.eigvalsh(diff).min() > -1e-8 * np.abs(diff).max()


def test_per_contact_stiffness_is_the_sum_of_parts():
    b, vol = _hexagonal()
    kn = np.array([1e8, 2e8, 3e8])
    C = G.stiffness_tensor(b, kn, 0.5 * kn, vol)
    parts = sum(G.stiffness_tensor(b[k:k + 1], kn[k], 0.5 * kn[k], vol) for k in range(3))
    assert np.allclose(C, parts)


def test_mandel_round_trip_and_symmetry():
    b = _random_directions(30, 3, 1)
    C = G.stiffness_tensor(b, KN, KS, 1.0)
    assert np.allclose(G.from_mandel(G.to_mandel(C), 3), C)
    assert np.allclose(C, C.transpose(2, 3, 0, 1))      # major symmetry
    assert np.allclose(C, C.transpose(1, 0, 2, 3))      # minor symmetry


def test_fabric_measures():
    assert G.fabric_anisotropy(G.fabric_tensor(np.array([[1.0, 0.0], [-2.0, 0.0]]))) == pytest.approx(1.0)
    assert G.fabric_anisotropy(np.eye(3) / 3) == pytest.approx(0.0)
    assert G.anisotropy(np.eye(2)) == pytest.approx(0.0)
    assert np.trace(G.fabric_tensor(_random_directions(10, 3, 0) * 3.0)) == pytest.approx(1.0)


def test_analyse_summary():
    b, vol = _hexagonal()
    res = G.analyse(b, KN, KS, vol, "intrinsic")
    assert res.elastic_kinematic == pytest.approx(kinematic.elastic(KN, KS, R, 3 / vol, 2, "intrinsic"))
    assert res.elastic_static == pytest.approx(static.elastic(KN, KS, R, 3 / vol, 2, "intrinsic"))
    assert G.analyse(b, KN, 0.0, vol).C_static is None


def test_validation():
    b, vol = _square()
    with pytest.raises(OutOfRangeError, match="volume"):
        G.stiffness_tensor(b, KN, KS, 0.0)
    with pytest.raises(OutOfRangeError, match="branch"):
        G.stiffness_tensor(np.zeros((3, 4)), KN, KS, 1.0)
    with pytest.raises(OutOfRangeError, match="zero length"):
        G.stiffness_tensor(np.array([[0.0, 0.0], [1.0, 0.0]]), KN, KS, 1.0)
    with pytest.raises(OutOfRangeError, match="NaN"):
        G.stiffness_tensor(np.array([[np.nan, 0.0]]), KN, KS, 1.0)
    with pytest.raises(OutOfRangeError, match="kn"):
        G.stiffness_tensor(b, -1.0, KS, vol)
    with pytest.raises(OutOfRangeError, match="ks has shape"):
        G.stiffness_tensor(b, KN, np.ones(3), vol)
    with pytest.raises(OutOfRangeError, match="singular"):
        G.static_stiffness_tensor(np.array([[1.0, 0.0], [2.0, 0.0]]), KN, KS, 1.0)
    with pytest.raises(OutOfRangeError, match="ks"):
        G.static_stiffness_tensor(b, KN, 0.0, vol)
    with pytest.raises(OutOfRangeError, match="shape"):
        G.isotropic_part(np.zeros((2, 2, 2)))
