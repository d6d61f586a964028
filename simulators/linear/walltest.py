"""The two small-strain wall tests as one linear solve each (Eqs. 24-25 setting, Fig. 2).

Unknowns: particle translations and rotations and, in the ``constant_stress`` test, the positions
of the ``hi`` lateral walls (the ``lo`` ones are held: the specimen's rigid translation along a
frictionless wall is no deformation). The two axial walls move inward by ``L_ax / 2`` each per
unit axial strain; lateral walls are fixed (``fixed_lateral``) or loaded (``constant_stress``).
Equilibrium of the increments is ``K u = f``, ``K`` the energy Hessian of :mod:`.assembly`.

Three prestress terms, each of order (stress / modulus), make the linear response the tangent
of the dynamic test rather than of an unstressed network:

``geometric``
    the geometric stiffness ``-(fn / L) (I - n n^T)`` of the normal forces (in ``K``);
``follower``
    the lateral walls of ``constant_stress`` carry ``P_b = sigma_c * A_b`` with the *current*
    face area ``A_b = V / L_b``, so ``dP_b = sigma_c sum_{c != b} (V / (L_b L_c)) dL_c``: the
    axial shortening lowers the lateral load (a load vector), and in 3D the two lateral walls
    couple through ``sigma_c * L_ax`` (a symmetric load stiffness added to ``K``);
``current_area``
    the axial stress is the mean axial wall force over the current face area ``V / L_ax``, so
    ``dsigma_ax = dF / A - sigma_ax0 * sum_lateral dL_b / L_b``.

Strains are compression positive, ``eps_b = -dL_b / L_b`` (see :mod:`simulators.results`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SetupError
from ..labtests import LabTest, lab_test
from .assembly import nrot_of
from .blocks import BlockSystem, assemble_blocks, contact_strain_rates, rigid_modes
from .network import ContactNetwork
from .solve import auto_method, hierarchy, solve_bordered
from .stability import Held, held_subset

#: Lateral strain ratio of the affine starting point of iterative solves.
GUESS_NU = 0.2

#: Relative rotational regularisation used only if the matrix is singular (gear modes).
REGULARISATION = 1e-12


@dataclass(frozen=True)
class PrestressTerms:
    """Which prestress terms the solve includes (all by default; switch off to see their size)."""

    geometric: bool = True
    follower: bool = True
    current_area: bool = True


@dataclass(frozen=True)
class WallResponse:
    """Exact tangent response of one wall test per unit axial strain.

    Attributes
    ----------
    test : str
    slope : float
        ``dsigma_ax / deps_ax``, Pa.
    lateral_ratio : float
        ``-deps_lat / deps_ax``, mean over lateral axes.
    lateral_rates : ndarray, shape (dim-1,)
        ``deps_b / deps_ax`` per lateral axis.
    lateral_slope : float
        ``dsigma_lat / deps_ax``, mean over lateral axes, Pa.
    axial_stress0, lateral_stress0 : float
        Reference stresses from the wall forces, Pa (mean over walls).
    n_removed, n_floating, n_unknowns : int
        Particles removed, floating rotations fixed, unknowns solved for.
    dfn, dft : ndarray, shapes (M,), (M, dim)
        Normal and tangential force rates of every contact of the network per unit axial strain,
        N (zero for removed contacts).
    solve : dict
        Solver method, seconds, residual.
    """

    test: str
    slope: float
    lateral_ratio: float
    lateral_rates: np.ndarray
    lateral_slope: float
    axial_stress0: float
    lateral_stress0: float
    n_removed: int
    n_floating: int
    n_unknowns: int
    dfn: np.ndarray
    dft: np.ndarray
    solve: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Assembled:
    """What both tests of one network share: the stability filter and the block system.

    Attributes
    ----------
    net : ContactNetwork
    key : tuple
        ``(kn, ks, kw, geometric)`` it was made for.
    held : Held
        The stability filter's result.
    system : BlockSystem
        The scaled particle matrix, its wall coupling, and the solver cache (the AMG hierarchy
        the first test builds and the second reuses).
    """

    net: ContactNetwork
    key: tuple
    held: Held
    system: BlockSystem


def assemble_network(net: ContactNetwork, kn: float, ks: float, kw: float,
                     geometric: bool = True) -> Assembled:
    """Filter ``net`` (:func:`~simulators.linear.stability.held_subset`) and assemble its blocks."""
    if net.periodic:
        raise SetupError("wall tests need a packing between walls, not a periodic cell")
    held = held_subset(net, kn, ks, kw, geometric)
    system = assemble_blocks(net, held.contacts, held.walls, held.particles, held.floating,
                             held.rot_basis, kn, ks, kw, geometric)
    return Assembled(net, (float(kn), float(ks), float(kw), bool(geometric)), held, system)


def build_preconditioner(assembled: Assembled, method: str = "auto") -> float:
    """Build what the iterative solve of ``assembled``'s tests shares (the AMG hierarchy of
    ``"amg"``, and of ``"auto"`` where it picks AMG-CG), so that tests run side by side in
    forked processes share one copy of it; the seconds spent (0 if nothing was built)."""
    system, held = assembled.system, assembled.held
    n = system.Kpp.shape[0]
    if method == "auto":
        method = auto_method(n + system.dim - 1, system.dim)
    if method != "amg":
        return 0.0
    return hierarchy(system, lambda: rigid_modes(assembled.net, held.rot_basis))[1]


def wall_response(net: ContactNetwork, test: "str | LabTest", kn: float, ks: float, kw: float, confining: float,
                  terms: PrestressTerms = PrestressTerms(), method: str = "auto",
                  assembled: Assembled | None = None, threads: int | None = None) -> WallResponse:
    """Solve one wall test of ``net`` for a unit axial strain.

    Parameters
    ----------
    net : ContactNetwork
        A box network (not periodic), with its prestress forces.
    test : LabTest or str
        A declared test (:mod:`simulators.labtests`); its ``lateral`` kind sets the lateral walls.
    kn, ks, kw : float
        Test stiffnesses, N/m.
    confining : float
        Lateral stress held by the ``constant_stress`` walls, Pa (follower load).
    terms : PrestressTerms
    method : str
        Solver (:data:`simulators.linear.solve.METHODS`).
    assembled : Assembled, optional
        The result of :func:`assemble_network` for the same network and stiffnesses (so the
        second test of a packing does not assemble again, and reuses the AMG hierarchy).
    threads : int, optional
        Threads of the solver's matrix products (:func:`~simulators.linear.solve.particle_product`);
        1 when the tests run side by side in two processes.
    """
    test = lab_test(test)
    if net.periodic:
        raise SetupError("wall tests need a packing between walls, not a periodic cell")
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    ndp = dim + nr
    ax, lat = dim - 1, list(range(dim - 1))
    L = net.lengths
    V = float(np.prod(L))
    key = (float(kn), float(ks), float(kw), bool(terms.geometric))
    if assembled is None:
        assembled = assemble_network(net, kn, ks, kw, terms.geometric)
    elif assembled.net is not net or assembled.key != key:
        raise SetupError("assembled was made for another network or other stiffnesses")
    held, system = assembled.held, assembled.system

    constant = test.lateral == "stress"
    xw = np.zeros(2 * dim)  # wall displacements per unit axial strain (prescribed ones)
    xw[2 * ax] = 0.5 * L[ax]
    xw[2 * ax + 1] = -0.5 * L[ax]
    free_w = np.array([2 * b + 1 for b in lat] if constant else [], int)
    k = len(free_w)
    Kfw = np.diag(system.Kww[free_w]) if k else np.zeros((0, 0))
    fw = np.zeros(k)
    if constant and terms.follower:
        for m, b in enumerate(lat):  # axial shortening dL_ax = -L_ax lowers the lateral load
            fw[m] += confining * V / L[b]
            for q, c in enumerate(lat):
                if b != c:
                    Kfw[m, q] += confining * V / (L[b] * L[c])
    pres = np.setdiff1d(np.arange(2 * dim), free_w)
    rhs_p = -(system.Kpw[:, pres] @ xw[pres])
    rhs_p[system.fixed] = 0.0
    # rotational zero modes (gear modes of bipartite clusters) carry no load: regularise if met
    reg = np.zeros((N, ndp))
    reg[:, dim:] = REGULARISATION * max(ks, kn) * net.radii[:, None] ** 2
    reg = reg.reshape(-1)
    reg[system.fixed] = 0.0
    # affine starting point (iterative solvers): uniform axial shortening, lateral expansion nu ~ 0.2
    xc = net.positions - net.positions.mean(axis=0)
    gu = np.zeros((N, ndp))
    gu[:, ax] = -xc[:, ax]
    gw = np.zeros(k)
    if constant:
        for m, b in enumerate(lat):
            gu[:, b] = GUESS_NU * (net.positions[:, b] - net.positions[:, b].min())
            gw[m] = GUESS_NU * L[b]
    gu = gu.reshape(-1)
    gu[system.fixed] = 0.0
    # wall modes: each free wall moving out with the affine stretch of the particles toward it
    Zw = np.zeros((N * ndp + k, k))
    for m, b in enumerate(lat if constant else []):
        zp = np.zeros((N, ndp))
        zp[:, b] = (net.positions[:, b] - net.positions[:, b].min()) / L[b]
        zp = zp.reshape(-1)
        zp[system.fixed] = 0.0
        Zw[:N * ndp, m] = zp
        Zw[N * ndp + m, m] = 1.0
    xp, yw, info = solve_bordered(system, rhs_p, free_w, Kfw, fw, method, guess_p=gu, guess_w=gw,
                                  near_null=lambda: rigid_modes(net, held.rot_basis), fallback=reg,
                                  wall_modes=Zw if k else None, threads=threads)
    xw[free_w] = yw
    X = xp.reshape(N, ndp)

    # wall forces (compressive, on the wall) and strains
    wp, ww = net.wall_p[held.walls], net.wall_w[held.walls]
    sw = X[wp, ww // 2] - xw[ww]
    sgn = np.where(ww % 2 == 1, 1.0, -1.0)
    dF = np.bincount(ww, kw * sgn * sw, minlength=2 * dim)
    F0 = np.bincount(net.wall_w, net.wall_f, minlength=2 * dim)
    dL = xw[1::2] - xw[0::2]
    rel = dL / L  # dL_b / L_b per unit axial strain (axial: -1)
    area = V / L
    sig0 = 0.5 * (F0[0::2] + F0[1::2]) / area
    dsig = 0.5 * (dF[0::2] + dF[1::2]) / area
    if terms.current_area:
        for b in range(dim):
            dsig[b] -= sig0[b] * (rel.sum() - rel[b])
    eps_rates = -rel[lat]

    # contact force rates (sliding check)
    dfn, dft = contact_strain_rates(net, held.contacts, held.rot_basis, X, kn, ks)
    return WallResponse(
        test=test.name, slope=float(dsig[ax]), lateral_ratio=float(-np.mean(eps_rates)),
        lateral_rates=eps_rates, lateral_slope=float(np.mean(dsig[lat])),
        axial_stress0=float(sig0[ax]), lateral_stress0=float(np.mean(sig0[lat])),
        n_removed=held.n_removed, n_floating=held.n_floating,
        n_unknowns=int(np.count_nonzero(~system.fixed)) + k,
        dfn=dfn, dft=dft, solve=info)
