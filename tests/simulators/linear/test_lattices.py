"""Exact lattice checks of the linear engine.

* Periodic hexagonal (2D) and FCC (3D) lattices, unstressed and just touching: every particle
  is a centre of symmetry and the second-order fabric is isotropic, so neither the fluctuations
  nor the rotations relax and the exact tensor is the generalised kinematic one (Eq. 13), here
  computed independently by einsum; the hexagonal one is isotropic with the 2D closed form
  ``lam = c (Kn - Ks) / 2``, ``mu = c (Kn + Ks) / 2``, ``c = Nc r^2 / S``.
* A square / simple-cubic lattice between walls, prestressed: columns are chains of
  ``n - 1`` contact springs ``Kn`` and two wall springs ``Kw`` in series, so the fixed-lateral
  slope is ``n_columns * k_col * L_ax / A``; there is no lateral coupling in force, so the only
  lateral motion in the constant-stress test comes from the follower load (derived below).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from simulators.linear.network import network_from_packing, periodic_network
from simulators.linear.tensor import effective_stiffness, voigt_to_tensor
from simulators.linear.walltest import PrestressTerms, wall_response
from simulators.packing import Material, Packing

KN, KS = 1.0e8, 3.0e7


def eq13(branch: np.ndarray, kn: float, ks: float, volume: float) -> np.ndarray:
    """Eq. 13 by einsum, symmetrised over the minor indices (an independent reference)."""
    L = np.linalg.norm(branch, axis=1)
    xi = branch / L[:, None]
    d = np.eye(branch.shape[1])
    t4 = np.einsum("k,ki,kj,km,kn->ijmn", L**2, xi, xi, xi, xi)
    t2 = np.einsum("k,in,kj,km->ijmn", L**2, d, xi, xi)
    C = (kn * t4 + ks * (t2 - t4)) / volume
    C = 0.5 * (C + C.transpose(1, 0, 2, 3))
    return 0.5 * (C + C.transpose(0, 1, 3, 2))


def hexagonal(nx: int, ny: int, r: float):
    a = 2 * r
    pts = []
    for ix, iy in itertools.product(range(nx), range(ny)):
        pts.append([ix * a, iy * a * np.sqrt(3)])
        pts.append([ix * a + a / 2, (iy + 0.5) * a * np.sqrt(3)])
    return np.array(pts) + 0.123 * r, np.array([nx * a, ny * a * np.sqrt(3)])


def fcc(n: int, r: float):
    a = 2 * np.sqrt(2) * r
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pts = [(np.array(c) + b) * a for c in itertools.product(range(n), repeat=3) for b in basis]
    return np.array(pts) + 0.071 * r, np.full(3, n * a)


def test_hexagonal_lattice_is_eq13_and_isotropic_closed_form():
    r = 0.01
    x, cell = hexagonal(4, 3, r)
    net = periodic_network(x, np.full(len(x), r), cell, kn=KN)
    assert net.m == 3 * len(x)  # six neighbours each
    T = effective_stiffness(net, KN, KS)
    ref = eq13(net.branch, KN, KS, net.volume)
    scale = np.abs(ref).max()
    assert np.abs(T.C - ref).max() / scale < 1e-8
    assert np.abs(T.C - T.C_affine).max() / scale < 1e-8  # no non-affine relaxation
    c = net.m * r**2 / net.volume
    lam, mu = c * (KN - KS) / 2, c * (KN + KS) / 2
    d = np.eye(2)
    iso = (lam * np.einsum("ij,mn->ijmn", d, d)
           + mu * (np.einsum("im,jn->ijmn", d, d) + np.einsum("in,jm->ijmn", d, d)))
    assert np.abs(T.C - iso).max() / scale < 1e-8
    assert T.n_removed == 0 and T.n_floating == 0


def test_fcc_lattice_is_eq13():
    r = 0.02
    x, cell = fcc(2, r)
    net = periodic_network(x, np.full(len(x), r), cell, kn=KN)
    assert net.m == 6 * len(x)  # twelve neighbours each
    T = effective_stiffness(net, KN, KS)
    ref = eq13(net.branch, KN, KS, net.volume)
    assert np.abs(T.C - ref).max() / np.abs(ref).max() < 1e-8
    # cubic, not isotropic: C11 - C12 != 2 C44 unless Ks = Kn
    v = T.voigt
    assert abs((v[0, 0] - v[0, 1]) - 2 * v[3, 3]) > 0.01 * v[0, 0]


def test_periodic_relaxation_lowers_a_distorted_lattice():
    """A jittered periodic lattice relaxes: C <= C_affine in the sense of quadratic forms."""
    r = 0.01
    x, cell = hexagonal(4, 4, r)
    rng = np.random.default_rng(5)
    rad = r * (1.0 + 0.02 * rng.random(len(x)))
    net = periodic_network(x + rng.normal(0, 0.002 * r, x.shape), rad, cell, kn=KN)
    T = effective_stiffness(net, KN, KS)
    gap = np.linalg.eigvalsh(T.voigt_affine - T.voigt)
    assert gap.min() > -1e-9 * T.voigt[0, 0] and gap.max() > 1e-4 * T.voigt[0, 0]
    assert np.allclose(voigt_to_tensor(T.voigt), T.C)


def square_lattice(dim: int, n: int, r: float = 0.01, delta: float = 2e-5, kw: float = 2 * KN):
    """n^dim discs/spheres in a square lattice, every contact overlap ``delta``, walls at rest."""
    d = 2 * r - delta
    dw = KN * delta / kw
    L = 2 * (r - dw) + (n - 1) * d
    grid = np.array(list(itertools.product(range(n), repeat=dim)), float)
    pos = (r - dw) + grid * d
    sigma = n ** (dim - 1) * KN * delta / L ** (dim - 1)  # n^(dim-1) chains on a face L^(dim-1)
    return Packing(pos, np.full(len(pos), r), np.array([[0.0, L]] * dim),
                   Material(kn=KN, ks=0.5 * KN, wall_kn=kw), stress=sigma)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kw", [2 * KN, 0.7 * KN])
def test_square_lattice_between_walls(dim, kw):
    n = 4
    p = square_lattice(dim, n, kw=kw)
    net = network_from_packing(p)
    L = p.lengths[0]
    sigma = p.stress
    k_chain = 1.0 / ((n - 1) / KN + 2.0 / kw)  # chain of n - 1 contacts and two walls
    A = L ** (dim - 1)
    fixed_slope = n ** (dim - 1) * k_chain * L / A
    if kw == 2 * KN:  # the wall acts as a half link: modulus Kn / d^(dim-2) exactly
        d = L / n
        assert fixed_slope == pytest.approx(KN / d ** (dim - 2), rel=1e-12)

    f = wall_response(net, "fixed_lateral", KN, KS, kw, sigma)
    assert f.slope == pytest.approx(fixed_slope, rel=1e-10)
    assert f.lateral_ratio == 0.0
    assert f.axial_stress0 == pytest.approx(sigma, rel=1e-12)
    # no lateral force change: the lateral stress only sees its face shrinking (current area)
    assert f.lateral_slope == pytest.approx(sigma, rel=1e-8)
    assert f.n_removed == 0

    # constant stress without follower load: no lateral coupling at all
    c0 = wall_response(net, "constant_stress", KN, KS, kw, sigma, PrestressTerms(follower=False))
    assert abs(c0.lateral_ratio) < 1e-12 and c0.slope == pytest.approx(fixed_slope, rel=1e-10)

    # with the follower load P_b = sigma * V / L_b: rows of stiffness k_chain per lateral chain,
    # n^(dim-1) chains per lateral axis. 2D: dL_x = sigma L eps / (n k) (the load drops by
    # sigma dL_y); 3D cube: dL_x = dL_y = a with a (n^2 k + sigma L) = sigma L^2 eps.
    c = wall_response(net, "constant_stress", KN, KS, kw, sigma)
    ratio = sigma * L ** (dim - 2) / (n ** (dim - 1) * k_chain + (dim - 2) * sigma * L)
    assert c.lateral_ratio == pytest.approx(ratio, rel=1e-8)
    # current-area axial stress: dsigma = dF/A - sigma * (dA/A), dA/A = (dim-1) * ratio
    assert c.slope == pytest.approx(fixed_slope - sigma * (dim - 1) * ratio, rel=1e-10)
    assert abs(c.lateral_slope) < 1e-6 * sigma  # the follower walls hold their stress
