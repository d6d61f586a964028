"""Effective stiffness tensor of a packing between walls (kinematic boundary) and bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from simulators.errors import SetupError
from simulators.linear.network import network_from_packing, periodic_network
from simulators.linear.tensor import effective_stiffness, voigt_modes, voigt_to_tensor
from simulators.packing import Material, Packing

KN, KS = 1.0e8, 4.0e7


def box_packing(seed=3, m=10, r=0.01, squeeze=3e-3):
    rng = np.random.default_rng(seed)
    a = 2 * r * (1 - squeeze)
    x = np.array([[(i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2] for i, j in itertools.product(range(m), repeat=2)])
    rad = r * (1 + squeeze * rng.uniform(-1, 1, len(x)))
    gap = r * (1 - 2 * squeeze)
    return Packing(x, rad, np.stack([x.min(0) - gap, x.max(0) + gap], axis=1), Material(kn=KN, ks=KS), stress=1e6)


def test_kinematic_boundary_tensor_is_symmetric_and_below_affine():
    net = network_from_packing(box_packing())
    T = effective_stiffness(net, KN, KS)
    assert T.boundary == "kinematic" and T.voigt.shape == (3, 3)
    assert np.allclose(T.C, T.C.transpose(2, 3, 0, 1))  # major symmetry
    assert np.allclose(T.C, T.C.transpose(1, 0, 2, 3))  # minor symmetry
    lam = np.linalg.eigvalsh(T.voigt)
    assert lam.min() > 0
    gap = np.linalg.eigvalsh(T.voigt_affine - T.voigt)
    assert gap.min() > -1e-9 * lam.max() and gap.max() > 1e-3 * lam.max()  # the interior relaxes
    # without prestress the affine part is Eq. 13's quadratic form: check one mode by hand
    T0 = effective_stiffness(net, KN, KS, geometric=False)
    e = voigt_modes(2)[1]  # eps_yy = 1
    n = net.normals
    L = net.distance
    held = np.ones(net.m, bool)
    dn = np.einsum("md,de,me->m", n, e, n) * L
    dt2 = np.einsum("md,md->m", np.einsum("de,me->md", e, n), np.einsum("de,me->md", e, n)) * L**2 - dn**2
    ref = np.sum(KN * dn[held] ** 2 + KS * dt2[held]) / net.volume
    assert T0.voigt_affine[1, 1] == pytest.approx(ref, rel=1e-10)


def test_voigt_roundtrip_and_bad_boundary():
    v = np.arange(9.0).reshape(3, 3)
    v = v + v.T
    C = voigt_to_tensor(v)
    assert C[0, 1, 0, 1] == v[2, 2] and C[1, 0, 0, 0] == v[2, 0]
    net = network_from_packing(box_packing())
    with pytest.raises(SetupError, match="boundary"):
        effective_stiffness(net, KN, KS, boundary="periodic")
    with pytest.raises(SetupError, match="boundary"):
        effective_stiffness(net, KN, KS, boundary="mixed")
    with pytest.raises(SetupError, match="cell"):
        periodic_network(np.zeros((2, 2)), np.ones(2), [1.0, 1.0])
