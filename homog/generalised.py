"""Generalised solutions from a real contact list: Eq. 13 of Qu et al. (2019) and its static counterpart.

Kinematic (Eq. 13, uniform strain)::

    C_ijmn = (1/V) sum_k L_k^2 [ (Kn_k - Ks_k) n_i n_j n_m n_n + Ks_k delta_im n_j n_n ]

with ``l_k = L_k n_k`` the branch vector of contact ``k``, then symmetrised over the minor index
pairs ``(ij)`` and ``(mn)`` (the printed ``delta_in n_j n_m`` and the derived
``delta_im n_j n_n`` agree only after this, see :mod:`homog.compare`).

Static (uniform stress, Chang et al. 1995): with the fabric tensor ``A = sum_k l_k l_k^T``, the
contact forces ``f_k = V sigma A^-1 l_k`` reproduce ``sigma = (1/V) sum f_k l_k^T``; the contact
displacements ``K_k^-1 f_k`` (``K_k^-1 = n n^T / Kn + (I - n n^T) / Ks``) give the best-fit strain
``eps = (sum_k delta_k l_k^T) A^-1``, so the compliance is

    S_ijpb = V sum_k (K_k^-1)_ip g_j g_b,   g = A^-1 l_k,

symmetrised over ``(ij)`` and ``(pb)`` and inverted on symmetric tensors (Mandel notation).
By Cauchy-Schwarz the static tensor never exceeds the kinematic one (Reuss <= Voigt).

Also the fabric tensor ``F = <n n^T>`` and two anisotropy measures in ``[0, 1]``:
``|dev F| / |dev F|_max`` (0 isotropic, 1 all normals parallel) and
``|C - C_iso| / |C|`` (Frobenius distance of C from its isotropic projection).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .conventions import check_convention, lame_to_young
from .errors import OutOfRangeError, require_positive


# --------------------------------------------------------------------------- validation
def _branch(branch, name: str = "branch") -> np.ndarray:
    try:
        b = np.asarray(branch, dtype=float)
    except (TypeError, ValueError):
        raise OutOfRangeError(f"{name} must be an (M, dim) array of numbers, got {type(branch).__name__}") from None
    if b.ndim != 2 or b.shape[1] not in (2, 3) or b.shape[0] == 0:
        raise OutOfRangeError(f"{name} has shape {b.shape}; expected (M, 2) or (M, 3) with M >= 1")
    if not np.all(np.isfinite(b)):
        raise OutOfRangeError(f"{name} contains NaN or inf; every vector must be finite")
    length = np.linalg.norm(b, axis=1)
    if np.any(length <= 0):
        k = int(np.flatnonzero(length <= 0)[0])
        raise OutOfRangeError(f"{name}[{k}] has zero length; valid vectors have |l| > 0")
    return b


def _per_contact(name: str, value, m: int, allow_zero: bool) -> np.ndarray:
    v = require_positive(name, value, allow_zero=allow_zero)
    if v.ndim == 0:
        return np.full(m, float(v))
    if v.shape != (m,):
        raise OutOfRangeError(f"{name} has shape {v.shape}; expected a scalar or one value per contact ({m},)")
    return v


def _dim_of(C) -> int:
    C = np.asarray(C, dtype=float)
    if C.ndim != 4 or C.shape[0] not in (2, 3) or len(set(C.shape)) != 1:
        raise OutOfRangeError(f"stiffness tensor has shape {C.shape}; expected (d, d, d, d) with d = 2 or 3")
    return C.shape[0]


# --------------------------------------------------------------------------- tensor helpers
def symmetrise_minor(C: np.ndarray) -> np.ndarray:
    """``(C_ijmn + C_jimn + C_ijnm + C_jinm) / 4``, shape (d, d, d, d)."""
    C = np.asarray(C, dtype=float)
    return 0.25 * (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2))


def _mandel_index(d: int):
    pairs = [(i, i) for i in range(d)] + [(i, j) for i in range(d) for j in range(i + 1, d)]
    w = np.array([1.0 if i == j else np.sqrt(2.0) for i, j in pairs])
    return pairs, w


def to_mandel(C: np.ndarray) -> np.ndarray:
    """Minor-symmetric (d,d,d,d) tensor as a (m, m) Mandel matrix, ``m = d(d+1)/2``."""
    d = _dim_of(C)
    pairs, w = _mandel_index(d)
    return np.array([[C[a + b] * wa * wb for b, wb in zip(pairs, w)] for a, wa in zip(pairs, w)])


def from_mandel(M: np.ndarray, d: int) -> np.ndarray:
    """Inverse of :func:`to_mandel`."""
    pairs, w = _mandel_index(d)
    C = np.zeros((d, d, d, d))
    for a, (i, j) in enumerate(pairs):
        for b, (m, n) in enumerate(pairs):
            v = M[a, b] / (w[a] * w[b])
            for p, q in ((i, j), (j, i)):
                for s, t in ((m, n), (n, m)):
                    C[p, q, s, t] = v
    return C


def isotropic_tensor(lam, mu, d: int) -> np.ndarray:
    """Eq. 14 in Lame form: ``lam d_ij d_mn + mu (d_im d_jn + d_in d_jm)``."""
    I = np.eye(d)
    return (lam * np.einsum("ij,mn->ijmn", I, I)
            + mu * (np.einsum("im,jn->ijmn", I, I) + np.einsum("in,jm->ijmn", I, I)))


# --------------------------------------------------------------------------- kinematic, Eq. 13
def stiffness_tensor(branch, kn, ks, volume) -> np.ndarray:
    """Generalised kinematic stiffness tensor, Eq. 13, symmetrised over minor indices.

    Parameters
    ----------
    branch : array_like, shape (M, d)
        Branch vectors ``x_j - x_i`` of the force-carrying contacts, m (d = 2 or 3).
    kn, ks : float or array_like of shape (M,)
        Normal (> 0) and tangential (>= 0) contact stiffnesses, N/m.
    volume : float
        S (2D, m^2 per unit thickness) or V (3D, m^3) of the specimen, > 0.

    Returns
    -------
    C : ndarray, shape (d, d, d, d)
        Pa (2D: per unit thickness).
    """
    b = _branch(branch)
    m, d = b.shape
    kn = _per_contact("kn", kn, m, False)
    ks = _per_contact("ks", ks, m, True)
    V = float(require_positive("volume", volume))
    L2 = np.einsum("ki,ki->k", b, b)
    nrm = b / np.sqrt(L2)[:, None]
    nn = np.einsum("ki,kj->kij", nrm, nrm).reshape(m, d * d)
    T4 = (((kn - ks) * L2)[:, None] * nn).T @ nn          # sum_k w_k (n n)(n n), as a matrix product
    T4 = T4.reshape(d, d, d, d)
    B = (nrm * (ks * L2)[:, None]).T @ nrm
    T2 = np.einsum("im,jn->ijmn", np.eye(d), B)
    return symmetrise_minor(T4 + T2) / V


# --------------------------------------------------------------------------- static
def static_compliance_tensor(branch, kn, ks, volume) -> np.ndarray:
    """Compliance of the static (uniform-stress, best-fit strain) solution, 1/Pa, shape (d,d,d,d).

    Parameters as :func:`stiffness_tensor`, except ``ks > 0``. Raises
    :class:`~homog.errors.OutOfRangeError` if the branch vectors do not span d dimensions (the
    fabric tensor is singular).
    """
    b = _branch(branch)
    m, d = b.shape
    kn = _per_contact("kn", kn, m, False)
    ks = _per_contact("ks", ks, m, False)
    V = float(require_positive("volume", volume))
    A = b.T @ b
    if np.linalg.cond(A) > 1e12:
        raise OutOfRangeError(f"the fabric tensor of these {m} branch vectors is singular (they do not span "
                              f"{d} dimensions); the static solution needs contacts in every direction")
    g = np.linalg.solve(A, b.T).T                     # (M, d): A^-1 l_k
    nrm = b / np.linalg.norm(b, axis=1, keepdims=True)
    nn = np.einsum("ki,kp->kip", nrm, nrm)
    Kinv = nn / kn[:, None, None] + (np.eye(d)[None] - nn) / ks[:, None, None]
    gg = np.einsum("kj,kb->kjb", g, g).reshape(m, d * d)
    S = V * (Kinv.reshape(m, d * d).T @ gg).reshape(d, d, d, d).transpose(0, 2, 1, 3)   # (ip)(jb) -> ijpb
    return symmetrise_minor(S)


def static_stiffness_tensor(branch, kn, ks, volume) -> np.ndarray:
    """Stiffness of the static solution: the inverse of :func:`static_compliance_tensor` on symmetric tensors, Pa."""
    S = static_compliance_tensor(branch, kn, ks, volume)
    d = S.shape[0]
    return from_mandel(np.linalg.inv(to_mandel(S)), d)


# --------------------------------------------------------------------------- projections, measures
def isotropic_part(C) -> tuple[float, float]:
    """``(lam, mu)`` of the Frobenius-orthogonal projection of ``C`` on isotropic tensors (Eq. 14).

    Solves the 2x2 normal equations with ``I1 = d_ij d_mn``, ``I2 = d_im d_jn + d_in d_jm``:
    ``<I1,I1> = d^2``, ``<I1,I2> = 2d``, ``<I2,I2> = 2d(d + 1)``.
    """
    d = _dim_of(C)
    C = symmetrise_minor(C)
    I = np.eye(d)
    I1 = np.einsum("ij,mn->ijmn", I, I)
    I2 = np.einsum("im,jn->ijmn", I, I) + np.einsum("in,jm->ijmn", I, I)
    G = np.array([[d * d, 2 * d], [2 * d, 2 * d * (d + 1)]], dtype=float)
    rhs = np.array([np.sum(C * I1), np.sum(C * I2)])
    lam, mu = np.linalg.solve(G, rhs)
    return float(lam), float(mu)


def elastic_from_tensor(C, convention: str = "paper") -> tuple[float, float]:
    """``(E, nu)`` of the isotropic part of ``C`` (2D in ``convention``; 3D ignores it)."""
    d = _dim_of(C)
    conv = check_convention(convention, d)
    lam, mu = isotropic_part(C)
    return lame_to_young(lam, mu, d, None if conv == "3d" else conv)


def fabric_tensor(normals) -> np.ndarray:
    """Fabric tensor ``F = <n n^T>`` of the contact directions (rows normalised), shape (d, d), trace 1."""
    nrm = _branch(normals, "normals")
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    return nrm.T @ nrm / nrm.shape[0]


def fabric_anisotropy(F) -> float:
    """``|dev F| / sqrt((d-1)/d)``: 0 for isotropic directions, 1 when all normals are parallel."""
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] != F.shape[1] or F.shape[0] not in (2, 3):
        raise OutOfRangeError(f"fabric tensor has shape {F.shape}; expected (d, d) with d = 2 or 3")
    d = F.shape[0]
    F = F / np.trace(F)
    dev = F - np.eye(d) / d
    return float(np.linalg.norm(dev) / np.sqrt((d - 1) / d))


def stiffness_anisotropy(C) -> float:
    """``|C - C_iso| / |C|`` (Frobenius), 0 for an isotropic tensor."""
    d = _dim_of(C)
    C = symmetrise_minor(C)
    lam, mu = isotropic_part(C)
    return float(np.linalg.norm(C - isotropic_tensor(lam, mu, d)) / np.linalg.norm(C))


def anisotropy(tensor) -> float:
    """Anisotropy of a fabric tensor (shape (d, d)) or of a stiffness tensor (shape (d, d, d, d))."""
    t = np.asarray(tensor, dtype=float)
    if t.ndim == 2:
        return fabric_anisotropy(t)
    if t.ndim == 4:
        return stiffness_anisotropy(t)
    raise OutOfRangeError(f"anisotropy takes a (d, d) fabric or (d, d, d, d) stiffness tensor, got shape {t.shape}")


# --------------------------------------------------------------------------- one-call summary
@dataclass(frozen=True)
class GeneralisedResult:
    """Everything the generalised solutions say about one contact list.

    Attributes
    ----------
    C_kinematic, C_static : ndarray, shape (d, d, d, d)
        Eq. 13 and the static tensor, Pa (``C_static`` is None when some ``ks == 0``).
    lame_kinematic, lame_static : tuple of float
        ``(lam, mu)`` of their isotropic projections, Pa.
    elastic_kinematic, elastic_static : tuple of float
        ``(E, nu)`` of those, in ``convention``.
    fabric : ndarray, shape (d, d)
    fabric_anisotropy, stiffness_anisotropy : float
        See :func:`fabric_anisotropy` and :func:`stiffness_anisotropy` (of ``C_kinematic``).
    convention : str
    """

    C_kinematic: np.ndarray
    C_static: np.ndarray | None
    lame_kinematic: tuple
    lame_static: tuple | None
    elastic_kinematic: tuple
    elastic_static: tuple | None
    fabric: np.ndarray
    fabric_anisotropy: float
    stiffness_anisotropy: float
    convention: str


def analyse(branch, kn, ks, volume, convention: str = "paper") -> GeneralisedResult:
    """Kinematic and static tensors, their isotropic E and nu, the fabric and anisotropy of a contact list."""
    b = _branch(branch)
    conv = check_convention(convention, b.shape[1])
    Ck = stiffness_tensor(b, kn, ks, volume)
    has_static = bool(np.all(np.asarray(ks, dtype=float) > 0))
    Cs = static_stiffness_tensor(b, kn, ks, volume) if has_static else None
    F = fabric_tensor(b)
    return GeneralisedResult(
        C_kinematic=Ck, C_static=Cs,
        lame_kinematic=isotropic_part(Ck), lame_static=isotropic_part(Cs) if has_static else None,
        elastic_kinematic=elastic_from_tensor(Ck, conv), elastic_static=elastic_from_tensor(Cs, conv) if has_static else None,
        fabric=F, fabric_anisotropy=fabric_anisotropy(F), stiffness_anisotropy=stiffness_anisotropy(Ck),
        convention=conv)
