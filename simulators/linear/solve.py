"""The sparse symmetric solve ``K_ff x = b`` (SuperLU through scipy.sparse.linalg).

After the stability filter :mod:`.stability` the reduced matrix is symmetric and, for a
mechanically stable packing, positive definite. SuperLU in symmetric mode (minimum degree on
``K + K^T``, diagonal pivoting) is the fastest scipy option measured by
``benchmarks/bench_linear.py``; ``"spsolve"`` (COLAMD ordering) is kept for comparison. The
relative residual is checked, so an (unexpectedly) singular system is reported, not returned.
"""

from __future__ import annotations

import logging
import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import RunError, SetupError

log = logging.getLogger(__name__)

#: Solver methods accepted by :func:`solve_symmetric`.
METHODS = ("auto", "splu", "spsolve", "splu-colamd", "cg")

#: Relative residual the conjugate-gradient method iterates to (slopes then agree with the
#: direct solve to about 1e-9, measured on a 4369-sphere packing).
CG_RTOL = 1e-9

#: ``"auto"`` uses SuperLU below this many unknowns in 3D (always in 2D), CG above.
AUTO_DIRECT_3D = 4000

#: Largest accepted relative residual ``|K x - b| / |b|``.
RESIDUAL_TOL = 1e-6


def solve_symmetric(K: sp.spmatrix, b: np.ndarray, method: str = "auto",
                    fallback: np.ndarray | None = None, dim: int = 2,
                    guess: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """Solve ``K x = b`` for a symmetric sparse ``K``.

    If the factorisation finds ``K`` singular and ``fallback`` is given, ``diag(fallback)`` is
    added and the solve repeated (used for the rotational zero modes of :mod:`.walltest`, which
    carry no load, so the regularised solution differs only by ``O(fallback / stiffness)``).

    Parameters
    ----------
    K : sparse matrix, shape (n, n)
    b : ndarray, shape (n,) or (n, k)
    method : {"auto", "splu", "spsolve", "splu-colamd", "cg"}
        ``"cg"``: conjugate gradients with a Jacobi preconditioner to relative residual
        :data:`CG_RTOL` (3D systems fill in badly under LU); ``"auto"``: ``"splu"`` in 2D and for
        3D systems of fewer than :data:`AUTO_DIRECT_3D` unknowns, else ``"cg"``.
    fallback : ndarray, shape (n,), optional
        Diagonal regularisation used only if ``K`` is singular.
    dim : int
        Spatial dimension (for ``"auto"``).
    guess : ndarray, shape of ``b``, optional
        Starting point of CG (the affine displacement field removes the smooth part of the
        error, which Jacobi-CG is slowest to reduce).

    Returns
    -------
    x : ndarray, shape of ``b``
    info : dict
        ``{"method", "seconds", "residual", "regularised"}``.

    Raises
    ------
    RunError
        If the matrix is singular or the residual exceeds :data:`RESIDUAL_TOL`.
    """
    if method not in METHODS:
        raise SetupError(f"solver = {method!r} is unknown; valid: {', '.join(METHODS)}")
    n = K.shape[0]
    if method == "auto":
        method = "splu" if dim == 2 or n < AUTO_DIRECT_3D else "cg"
    if n == 0:
        return np.zeros_like(b), {"method": method, "seconds": 0.0, "residual": 0.0, "regularised": False}
    t0 = time.perf_counter()
    try:
        x = _factor_solve(K, b, method, guess)
        regularised = False
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        if fallback is None:
            raise RunError(f"the stiffness matrix ({n} unknowns) is singular ({exc}); the packing "
                           "has a mechanism the rattler filter did not catch (is it jammed?)") from None
        log.info("singular stiffness matrix (%s); retrying with the rotational regularisation", exc)
        try:
            x = _factor_solve(K + sp.diags(fallback), b, method, guess)
        except RuntimeError as exc2:
            raise RunError(f"the stiffness matrix ({n} unknowns) is singular even with the "
                           f"rotational regularisation ({exc2}); is the packing jammed?") from None
        regularised = True
    dt = time.perf_counter() - t0
    bn = float(np.linalg.norm(b))
    res = float(np.linalg.norm(K @ x - b)) / bn if bn > 0 else 0.0
    if not np.all(np.isfinite(x)) or res > RESIDUAL_TOL:
        raise RunError(f"the linear solve ({n} unknowns, {method}) has relative residual {res:.3g} "
                       f"> {RESIDUAL_TOL}; the stiffness matrix is (nearly) singular")
    log.debug("solved %d unknowns with %s in %.3f s (residual %.2e)", n, method, dt, res)
    return x, {"method": method, "seconds": dt, "residual": res, "regularised": regularised}


def _factor_solve(A: sp.spmatrix, b: np.ndarray, method: str, guess: np.ndarray | None = None) -> np.ndarray:
    """One factorisation and solve; raises RuntimeError if ``A`` is found singular."""
    if method == "cg":
        return _cg(A, b, guess)
    A = sp.csc_matrix(A)
    if method == "splu":
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        return lu.solve(b)
    if method == "splu-colamd":
        return spla.splu(A, permc_spec="COLAMD").solve(b)
    with warnings.catch_warnings():
        warnings.simplefilter("error", spla.MatrixRankWarning)
        try:
            x = spla.spsolve(A, b)
        except spla.MatrixRankWarning as exc:
            raise RuntimeError(str(exc)) from None
    if sp.issparse(x):
        x = x.toarray()
    return x.reshape(b.shape)


def _cg(A: sp.spmatrix, b: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
    """Jacobi-preconditioned conjugate gradients, column by column."""
    A = sp.csr_matrix(A)
    d = A.diagonal()
    if np.any(d <= 0):
        raise RuntimeError("non-positive diagonal entry: the matrix is not positive definite")
    dinv = 1.0 / d
    M = spla.LinearOperator(A.shape, matvec=lambda v: dinv * v.reshape(-1), dtype=float)
    B = b.reshape(len(b), -1)
    X = np.zeros_like(B)
    G = None if guess is None else guess.reshape(B.shape)
    for k in range(B.shape[1]):
        if not np.any(B[:, k]):
            continue
        x0 = None if G is None else G[:, k]
        x, info = spla.cg(A, B[:, k], x0=x0, rtol=CG_RTOL, atol=0.0, maxiter=max(2000, 4 * A.shape[0]), M=M)
        if info != 0:
            raise RuntimeError(f"conjugate gradients did not converge ({info} iterations)")
        X[:, k] = x
    return X.reshape(b.shape)
