"""The linear engine against finite differences of the full nonlinear energy.

An independent route to the same tangent: a random frictionless 2D packing is brought to exact
equilibrium under an isotropic stress (enthalpy ``U + sigma * L_x * L_y`` minimised over the
particles and the ``hi`` walls), then the axial walls are moved by a strain ``+-h`` and the
energy is minimised again, by Newton iterations on a finite-difference Hessian of the exact
nonlinear gradient (normal springs ``1/2 Kn (R - |d|)^2`` with the true distance, so the
geometric stiffness is *not* put in by hand; for ``constant_stress`` the lateral wall carries
``sigma * L_y``, the follower load, through the potential ``sigma * L_x * L_y``). The central
difference of ``mean axial wall force / current L_x`` is the slope. Tangential springs
(``Ks``, zero initial shear force) only matter at first order and enter in their linearised form.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from simulators.linear.network import network_from_packing
from simulators.linear.walltest import PrestressTerms, wall_response
from simulators.packing import Material, Packing

KN, KS, KW, SIGMA = 1.0e8, 4.0e7, 1.0e8, 2.0e6
R0 = 0.01


def _pairs(x, r):
    d = x[None, :, :] - x[:, None, :]
    dist = np.linalg.norm(d, axis=2)
    i, j = np.nonzero(np.triu(dist < r[:, None] + r[None, :], 1))
    return i, j


def _enthalpy(z, r, n):
    """Frictionless energy + sigma * area; z = (x (2n), xh, yh) in units of R0, walls lo at 0."""
    x = z[:2 * n].reshape(n, 2) * R0
    hi = z[2 * n:] * R0
    i, j = _pairs(x, r)
    d = x[j] - x[i]
    dist = np.linalg.norm(d, axis=1)
    ov = r[i] + r[j] - dist
    e = 0.5 * KN * np.sum(ov**2)
    g = np.zeros((n, 2))
    f = (KN * ov / dist)[:, None] * d  # force on j along +d
    np.add.at(g, j, -f)
    np.add.at(g, i, f)
    gh = np.zeros(2)
    for a in range(2):
        lo_ov = np.maximum(r - x[:, a], 0.0)
        hi_ov = np.maximum(r - (hi[a] - x[:, a]), 0.0)
        e += 0.5 * KW * np.sum(lo_ov**2 + hi_ov**2)
        g[:, a] += -KW * lo_ov + KW * hi_ov
        gh[a] = -KW * np.sum(hi_ov)
    e += SIGMA * hi[0] * hi[1]
    gh += SIGMA * hi[::-1]
    return e / (KN * R0**2), np.concatenate([g.reshape(-1), gh]) * R0 / (KN * R0**2)


@pytest.fixture(scope="module")
def packing():
    rng = np.random.default_rng(11)
    n = 36
    r = R0 * rng.uniform(0.8, 1.2, n)
    side = np.sqrt(np.pi * np.sum(r**2) / 0.86)
    x = rng.uniform(0.1 * side, 0.9 * side, (n, 2))
    z = np.concatenate([x.reshape(-1) / R0, [side / R0, side / R0]])
    res = minimize(_enthalpy, z, args=(r, n), jac=True, method="L-BFGS-B",
                   options={"maxiter": 20000, "gtol": 1e-13, "ftol": 1e-16})
    z = _newton(lambda q: _enthalpy(q, r, n)[1], res.x, 8)
    x = z[:2 * n].reshape(n, 2) * R0
    box = np.array([[0.0, z[2 * n] * R0], [0.0, z[2 * n + 1] * R0]])
    # drop force-free rattlers (no contact at all): they change nothing
    i, j = _pairs(x, r)
    touched = np.zeros(n, bool)
    touched[i] = touched[j] = True
    for a in range(2):
        touched |= (x[:, a] < r) | (box[a, 1] - x[:, a] < r)
    return Packing(x[touched], r[touched], box, Material(kn=KN, ks=KS, wall_kn=KW), stress=SIGMA)


def _newton(grad, z, iters, step=1e-7):
    for _ in range(iters):
        g0 = grad(z)
        H = np.empty((len(z), len(z)))
        for k in range(len(z)):
            e = np.zeros(len(z))
            e[k] = step
            H[:, k] = (grad(z + e) - grad(z - e)) / (2 * step)
        H = 0.5 * (H + H.T)
        z = z - np.linalg.lstsq(H, g0, rcond=1e-12)[0]
    return z


class _Loaded:
    """Nonlinear energy of the test with fixed contact set, axial walls prescribed."""

    def __init__(self, p: Packing, constant: bool):
        self.p, self.constant = p, constant
        self.x0 = p.positions
        self.i, self.j = _pairs(p.positions, p.radii)
        d = self.x0[self.j] - self.x0[self.i]
        dist = np.linalg.norm(d, axis=1)
        n = d / dist[:, None]
        self.t = np.stack([-n[:, 1], n[:, 0]], axis=1)
        ov = p.radii[self.i] + p.radii[self.j] - dist
        self.ai, self.aj = p.radii[self.i] - ov / 2, p.radii[self.j] - ov / 2

    def unpack(self, z):
        N = self.p.n
        x = z[:2 * N].reshape(N, 2) * R0
        th = z[2 * N:3 * N]
        xh = z[3 * N] * R0 if self.constant else self.p.box[0, 1]
        return x, th, xh

    def grad(self, z, yl, yh):
        p, N = self.p, self.p.n
        x, th, xh = self.unpack(z)
        r = p.radii
        i, j = self.i, self.j
        d = x[j] - x[i]
        dist = np.linalg.norm(d, axis=1)
        ov = r[i] + r[j] - dist
        gx = np.zeros((N, 2))
        f = (KN * ov / dist)[:, None] * d
        np.add.at(gx, j, -f)
        np.add.at(gx, i, f)
        u = x - self.x0
        st = np.sum(self.t * (u[j] - u[i]), axis=1) - (self.ai * th[i] + self.aj * th[j])
        ft = KS * st
        np.add.at(gx, j, ft[:, None] * self.t)
        np.add.at(gx, i, -ft[:, None] * self.t)
        gth = np.zeros(N)
        np.add.at(gth, i, -ft * self.ai)
        np.add.at(gth, j, -ft * self.aj)
        lo = np.array([p.box[0, 0], yl])
        hi = np.array([xh, yh])
        gxh = 0.0
        for a in range(2):
            lo_ov = np.maximum(r - (x[:, a] - lo[a]), 0.0)
            hi_ov = np.maximum(r - (hi[a] - x[:, a]), 0.0)
            gx[:, a] += -KW * lo_ov + KW * hi_ov
            if a == 0:
                gxh = -KW * np.sum(hi_ov)
        parts = [gx.reshape(-1) * R0, gth]
        if self.constant:
            parts.append([(gxh + SIGMA * (yh - yl)) * R0])
        return np.concatenate(parts) / (KN * R0**2)

    def measure(self, z, yl, yh):
        p = self.p
        x, th, xh = self.unpack(z)
        flo = KW * np.sum(np.maximum(p.radii - (x[:, 1] - yl), 0.0))
        fhi = KW * np.sum(np.maximum(p.radii - (yh - x[:, 1]), 0.0))
        return 0.5 * (flo + fhi) / (xh - p.box[0, 0]), xh - p.box[0, 0]


@pytest.mark.parametrize("test", ["fixed_lateral", "constant_stress"])
def test_linear_matches_nonlinear_finite_difference(packing, test):
    constant = test == "constant_stress"
    sys = _Loaded(packing, constant)
    N = packing.n
    z0 = np.concatenate([packing.positions.reshape(-1) / R0, np.zeros(N)]
                        + ([[packing.box[0, 1] / R0]] if constant else []))
    Ly = packing.lengths[1]
    Lx = packing.lengths[0]
    h = 2e-6
    out = []
    for s in (+1, -1):
        yl, yh = packing.box[1, 0] + s * h * Ly / 2, packing.box[1, 1] - s * h * Ly / 2
        z = _newton(lambda q: sys.grad(q, yl, yh), z0, 3)
        out.append(sys.measure(z, yl, yh))
    slope_fd = (out[0][0] - out[1][0]) / (2 * h)
    ratio_fd = (out[0][1] - out[1][1]) / (2 * h) / Lx  # -deps_lat/deps_ax = dLx/Lx per strain

    net = network_from_packing(packing)
    lin = wall_response(net, test, KN, KS, KW, SIGMA)
    assert lin.n_removed == 0
    assert lin.slope == pytest.approx(slope_fd, rel=1e-8)  # measured: 3e-12 (fixed), 3e-11
    if constant:
        assert lin.lateral_ratio == pytest.approx(ratio_fd, rel=1e-8)  # measured: 7e-11
    # every prestress term matters at this stress (sigma / Kn = 0.02 per unit thickness):
    # measured, geometric 3% / 6% in the slope, follower 1.4% (slope) and 10% (lateral ratio),
    # current area 1.4% (slope); the last two only exist with moving lateral walls
    names = ("geometric", "follower", "current_area") if constant else ("geometric",)
    for name in names:
        off = wall_response(net, test, KN, KS, KW, SIGMA, PrestressTerms(**{name: False}))
        assert abs(off.slope / slope_fd - 1) > 0.005, name
    if constant:
        off = wall_response(net, test, KN, KS, KW, SIGMA, PrestressTerms(follower=False))
        assert abs(off.lateral_ratio / ratio_fd - 1) > 0.05
