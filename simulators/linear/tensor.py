"""The full effective stiffness tensor of a packing: affine forcing, non-affine relaxation.

A homogeneous strain ``eps`` (symmetric) moves every particle affinely, ``u_p = eps x_p``, so
every contact feels ``D = eps l`` plus the fluctuation ``u~_j - u~_i`` and the rotations. The
energy is the quadratic form of :mod:`.assembly`,

    U(eps, q) = 1/2 q^T K q + q^T Xi eps + 1/2 eps^T A eps,

with ``q`` the fluctuations and rotations, ``A`` the affine (Born) term and ``Xi`` the affine
forcing. Relaxing ``q`` (``K q = -Xi eps``) gives the exact effective tensor

    C = (A - Xi^T K^-1 Xi) / V.

Without prestress, with equal radii and no relaxation, ``A / V`` is the generalised kinematic
solution Eq. 13 (symmetrised over minor indices), since the affine contact displacement is
``eps l`` with normal part ``n . eps l`` and tangential part ``(I - n n) eps l``. With prestress
``C`` is the second derivative of the energy density at fixed forces: the geometric term
``-(fn / L) |(I - n n) eps l|^2`` is included, so ``C`` differs from the Cauchy-stress tangent by
terms of order of the stress.

Boundaries: ``"periodic"`` (a :func:`~simulators.linear.network.periodic_network`; ``q``
periodic, one particle's translation pinned) or ``"kinematic"`` (a packing between walls; the
particles touching a wall are moved affinely, the others relax; wall contacts are dropped). The
walls of the small-strain tests cannot impose shear, hence this boundary for a full tensor.

Voigt order: 2D ``xx, yy, xy``; 3D ``xx, yy, zz, yz, xz, xy``; shear amplitudes are engineering
strains ``gamma = 2 eps_ab``, so ``voigt[I, J] = C_ijmn``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import SetupError
from .assembly import assemble, contact_rows, n_dofs, nrot_of
from .network import ContactNetwork
from .solve import solve_symmetric
from .stability import held_subset

#: Voigt index pairs.
VOIGT = {2: ((0, 0), (1, 1), (0, 1)), 3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))}


def voigt_modes(dim: int) -> np.ndarray:
    """Strain modes of unit Voigt amplitude, shape (nv, dim, dim) (shear: engineering strain)."""
    pairs = VOIGT[dim]
    m = np.zeros((len(pairs), dim, dim))
    for k, (a, b) in enumerate(pairs):
        if a == b:
            m[k, a, a] = 1.0
        else:
            m[k, a, b] = m[k, b, a] = 0.5
    return m


def voigt_to_tensor(v: np.ndarray) -> np.ndarray:
    """The minor- and major-symmetric 4-index tensor of a Voigt matrix, shape (dim,)*4."""
    nv = v.shape[0]
    dim = {3: 2, 6: 3}[nv]
    idx = np.zeros((dim, dim), int)
    for k, (a, b) in enumerate(VOIGT[dim]):
        idx[a, b] = idx[b, a] = k
    return v[idx[:, :, None, None], idx[None, None, :, :]]


@dataclass(frozen=True)
class StiffnessTensor:
    """Effective stiffness of a network.

    Attributes
    ----------
    C, C_affine : ndarray, shape (dim, dim, dim, dim)
        Relaxed (exact) and affine (no relaxation) tensors, Pa (2D: per unit thickness).
    voigt, voigt_affine : ndarray, shape (nv, nv)
        The same in Voigt form.
    boundary : str
    n_removed, n_floating, n_unknowns : int
    """

    C: np.ndarray
    C_affine: np.ndarray
    voigt: np.ndarray
    voigt_affine: np.ndarray
    boundary: str
    n_removed: int
    n_floating: int
    n_unknowns: int


def effective_stiffness(net: ContactNetwork, kn: float, ks: float, *, boundary: str | None = None,
                        geometric: bool = True, method: str = "auto") -> StiffnessTensor:
    """Exact effective stiffness tensor of ``net`` (see the module docstring).

    Parameters
    ----------
    net : ContactNetwork
        Periodic cell or box network (e.g. :func:`~simulators.linear.network.network_from_packing`).
    kn, ks : float
        Contact stiffnesses, N/m.
    boundary : {"periodic", "kinematic"}, optional
        Default: ``"periodic"`` for a periodic network, ``"kinematic"`` for a box.
    geometric : bool
        Include the geometric stiffness of the normal prestress.
    """
    if boundary is None:
        boundary = "periodic" if net.periodic else "kinematic"
    if boundary not in ("periodic", "kinematic"):
        raise SetupError(f"boundary = {boundary!r} is unknown; valid: periodic, kinematic")
    if (boundary == "periodic") != net.periodic:
        raise SetupError(f"boundary = {boundary!r} needs a {'periodic' if boundary == 'periodic' else 'box'} network")
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    ndp = dim + nr
    size = n_dofs(net)
    held = held_subset(net, kn, ks, kn, geometric)
    sub = net.subset(held.contacts, np.zeros(len(net.wall_p), bool))
    rows = contact_rows(sub, kn, ks, held.rot_basis, geometric)
    K = assemble([rows], size)
    modes = voigt_modes(dim)
    nv = len(modes)
    g = np.einsum("erd,kdf,ef->erk", rows.trans, modes, sub.branch)  # row strain per unit mode
    A = np.einsum("erk,er,erl->kl", g, rows.weight, g)
    vals = np.einsum("era,er,erk->eak", rows.coef, rows.weight, g)
    nl = rows.dofs.shape[1]
    Xi = sp.coo_matrix((vals.reshape(-1), (np.repeat(rows.dofs.reshape(-1), nv),
                                           np.tile(np.arange(nv), len(rows.dofs) * nl))),
                       shape=(size, nv)).toarray()
    free = np.zeros(size, bool)
    trans_free = held.particles.copy()
    if boundary == "periodic":
        if trans_free.any():
            trans_free[np.flatnonzero(trans_free)[0]] = False
    else:
        trans_free[net.wall_p[held.walls]] = False
    free[: N * dim] = np.repeat(trans_free, dim)
    free[N * dim: N * ndp] = ~held.floating.reshape(-1)
    fi = np.flatnonzero(free)
    reg = np.zeros(size)
    reg[N * dim: N * ndp] = 1e-12 * max(kn, ks) * np.repeat(net.radii, nr) ** 2
    X, _ = solve_symmetric(K[fi][:, fi], Xi[fi], method, fallback=reg[fi], dim=dim)
    V = net.volume
    relaxed = (A - Xi[fi].T @ X) / V
    relaxed = 0.5 * (relaxed + relaxed.T)
    affine = A / V
    return StiffnessTensor(C=voigt_to_tensor(relaxed), C_affine=voigt_to_tensor(affine),
                           voigt=relaxed, voigt_affine=affine, boundary=boundary,
                           n_removed=held.n_removed, n_floating=held.n_floating, n_unknowns=len(fi))
