"""The sparse symmetric solves ``K_ff x = b``: SuperLU, Jacobi-CG, and AMG-preconditioned CG.

After the stability filter :mod:`.stability` the reduced matrix is symmetric and, for a
mechanically stable packing, positive definite. Methods:

* ``"splu"``: SuperLU in symmetric mode (minimum degree on ``K + K^T``, diagonal pivoting), the
  fastest direct option (``"spsolve"``, COLAMD, and ``"splu-colamd"`` are kept for comparison);
  its fill-in grows fast with N, above all in 3D;
* ``"cg"``: conjugate gradients preconditioned by the diagonal (Jacobi), to relative residual
  :data:`CG_RTOL`; its iterations grow like the specimen's width in particles (N^(1/dim));
* ``"amg"``: conjugate gradients preconditioned by one V-cycle of smoothed-aggregation algebraic
  multigrid (pyamg, :data:`AMG_OPTIONS`) whose near-null space is the rigid-body modes of the
  particles (translations and rotations, with the particle rotations' own DOFs); its iterations
  barely grow with N. Only for the wall tests' block system (:func:`solve_bordered`), whose DOF
  layout gives those modes.

``"auto"`` picks the fastest measured by ``benchmarks/bench_linear.py`` (docs/linear.md): SuperLU
for small systems (:data:`AUTO_DIRECT_2D`, :data:`AUTO_DIRECT_3D` unknowns), AMG-CG above (Jacobi
CG if pyamg is missing). The relative residual is checked, so an (unexpectedly) singular system
is reported, not returned.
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
METHODS = ("auto", "splu", "spsolve", "splu-colamd", "cg", "amg")

#: Relative residual the conjugate-gradient method iterates to (slopes then agree with the
#: direct solve to about 1e-9, measured on a 4369-sphere packing).
CG_RTOL = 1e-9

#: ``"auto"`` uses SuperLU below this many unknowns in 3D, AMG-CG (wall tests) or Jacobi-CG above.
AUTO_DIRECT_3D = 4000

#: ``"auto"`` uses SuperLU below this many unknowns in 2D, AMG-CG (wall tests) above.
AUTO_DIRECT_2D = 50000

#: Smoothed-aggregation settings of ``"amg"`` (pyamg.smoothed_aggregation_solver keywords):
#: a symmetric V-cycle (one symmetric block Gauss-Seidel sweep before and after), no candidate
#: improvement (the rigid-body modes are exact near-null vectors), weak-connection threshold 0.02,
#: the prolongation smoothed by one Jacobi step with local (Gershgorin) weights instead of a
#: spectral-radius estimate (40% less setup, same iterations), a sparse LU on the coarsest level.
#: Chosen by measurement on 32k- and 1e5-sphere lattices (docs/linear.md).
AMG_OPTIONS = {
    "symmetry": "symmetric",
    "strength": ("symmetric", {"theta": 0.02}),
    "smooth": ("jacobi", {"omega": 4.0 / 3.0, "weighting": "local"}),
    "improve_candidates": None,
    "presmoother": ("block_gauss_seidel", {"sweep": "symmetric"}),
    "postsmoother": ("block_gauss_seidel", {"sweep": "symmetric"}),
    "max_coarse": 300,
    "coarse_solver": "splu",
}

#: Largest accepted relative residual ``|K x - b| / |b|``.
RESIDUAL_TOL = 1e-6

#: Unknowns from which one solve's particle-matrix products run on the compiled parallel kernel
#: (:func:`._kernels.bsr_product_kernel`) instead of scipy's serial one (below this a product
#: takes about a millisecond, and a small run should not wait for numba to compile it).
THREADED_MIN_UNKNOWNS = 50_000


class ParticleProduct:
    """``A @ v`` for the scaled particle matrix by the compiled kernel, on numba's threads.

    Parameters
    ----------
    A : scipy.sparse.bsr_matrix, shape (n, n)
    single : bool
        Read a float32 copy of the blocks (summed in float64): half the memory traffic, for
        solves whose tolerance is far above float32's rounding (the inexact Newton steps of
        :mod:`.equilibrate`, relative residual 1e-3; the relative error of the product is about
        1e-7). Otherwise the product equals scipy's to rounding (summation order).
    threads : int, optional
        numba threads (default: numba's setting).
    """

    def __init__(self, A: sp.bsr_matrix, single: bool = False, threads: int | None = None):
        if not sp.issparse(A) or A.format != "bsr":
            raise SetupError(f"ParticleProduct needs a BSR matrix, not {type(A).__name__}")
        self.shape = A.shape
        self.threads = threads
        self.indptr, self.indices = A.indptr, A.indices
        self.data = A.data.astype(np.float32) if single else A.data

    def __matmul__(self, v: np.ndarray) -> np.ndarray:
        import numba

        from ._kernels import bsr_product_kernel

        v = np.ascontiguousarray(v, dtype=float).reshape(-1)
        out = np.empty(self.shape[0])
        if self.threads is None:
            bsr_product_kernel(self.indptr, self.indices, self.data, v, out)
            return out
        before = numba.get_num_threads()
        numba.set_num_threads(min(int(self.threads), numba.config.NUMBA_NUM_THREADS))
        try:
            bsr_product_kernel(self.indptr, self.indices, self.data, v, out)
        finally:
            numba.set_num_threads(before)
        return out


def particle_product(system, threads: int | None = None, single: bool = False):
    """What computes ``system.Kpp @ v`` in a solve: the matrix itself (scipy's serial product)
    for small systems or ``threads == 1`` (forked workers must not start numba's threads), else a
    :class:`ParticleProduct` kept in ``system.cache``.

    Parameters
    ----------
    system : BlockSystem
    threads : int, optional
        At least 1; default: numba's thread count.
    single : bool
        See :class:`ParticleProduct`.
    """
    if threads is not None and int(threads) < 1:
        raise SetupError(f"threads = {threads!r} is outside the valid range (at least 1)")
    A = system.Kpp
    if A.shape[0] < THREADED_MIN_UNKNOWNS or threads == 1:
        return A
    key = ("product", bool(single), threads)
    P = system.cache.get(key)
    if P is None or P.shape != A.shape:
        P = system.cache[key] = ParticleProduct(A, single, threads)
    return P


def hierarchy(system, near_null) -> tuple[object, float]:
    """The AMG hierarchy of ``system.Kpp`` (built once, kept in ``system.cache``) and the seconds
    this call spent building it (0 if it was there already).

    Parameters
    ----------
    system : BlockSystem
    near_null : callable
        ``near_null() -> ndarray (n, nb)``, the unscaled rigid-body modes.
    """
    A = system.Kpp
    ml = system.cache.get("amg")
    if ml is not None and ml.levels[0].A.shape != A.shape:
        ml = None  # a hierarchy of another layout cannot precondition this matrix
    if ml is not None:
        return ml, 0.0
    if near_null is None:
        raise SetupError("solver = 'amg' needs the near-null space (near_null)")
    ts = time.perf_counter()
    ml = amg_hierarchy(A, near_null() / system.scale[:, None])
    system.cache["amg"] = ml
    return ml, time.perf_counter() - ts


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
        (``"amg"`` needs the block layout: :func:`solve_bordered`.)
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
    if method == "amg":
        method = "cg"  # a general matrix has no known near-null space: Jacobi-CG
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


def auto_method(n: int, dim: int) -> str:
    """What ``"auto"`` picks for ``n`` unknowns of the wall tests in ``dim`` dimensions."""
    if n < (AUTO_DIRECT_2D if dim == 2 else AUTO_DIRECT_3D):
        return "splu"
    return "amg" if have_pyamg() else "cg"


def have_pyamg() -> bool:
    """Whether pyamg imports."""
    try:
        import pyamg  # noqa: F401
    except ImportError:
        return False
    return True


def amg_hierarchy(A: sp.bsr_matrix, B: np.ndarray):
    """Smoothed-aggregation hierarchy of the scaled particle matrix ``A`` (:data:`AMG_OPTIONS`).

    Parameters
    ----------
    A : scipy.sparse.bsr_matrix, shape (n, n)
        Symmetric positive (semi-)definite, ``ndp x ndp`` blocks.
    B : ndarray, shape (n, nb)
        Near-null space (rigid-body modes in ``A``'s scaling).
    """
    try:
        import pyamg
    except ImportError:
        raise SetupError("solver = 'amg' needs pyamg (pip install pyamg); or use solver = 'cg'") from None
    return pyamg.smoothed_aggregation_solver(A, B=B, **AMG_OPTIONS)


def solve_bordered(system, rhs_p: np.ndarray, free_walls: np.ndarray, Kfw: np.ndarray,
                   rhs_w: np.ndarray, method: str = "auto", guess_p: np.ndarray | None = None,
                   guess_w: np.ndarray | None = None, near_null=None,
                   fallback: np.ndarray | None = None,
                   wall_modes: np.ndarray | None = None,
                   rtol: float = CG_RTOL, threads: int | None = None,
                   single_matrix: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
    """Solve a wall test's system: the particle block and the free walls' positions.

    ``[[K_pp, K_pw[:, F]], [K_pw[:, F]^T, Kfw]] [x; y] = [rhs_p; rhs_w]`` for a
    :class:`~simulators.linear.blocks.BlockSystem` (which stores ``K_pp`` scaled) and the free
    walls ``F``; solved in the symmetric diagonal scaling.

    Parameters
    ----------
    system : BlockSystem
        The shared particle matrix (its ``cache`` keeps the AMG hierarchy for the next test).
    rhs_p : ndarray, shape (n,)
        Particle loads, N (and N m), zero on fixed DOFs.
    free_walls : ndarray of int, shape (k,)
        Walls that are unknowns (``k = 0``: every wall prescribed).
    Kfw : ndarray, shape (k, k)
        Stiffness of the free walls among themselves (their springs and the follower coupling), N/m.
    rhs_w : ndarray, shape (k,)
        Loads on the free walls, N.
    method : str
        One of :data:`METHODS`.
    guess_p, guess_w : ndarray, optional
        Starting point of the iterative methods, shapes (n,), (k,).
    near_null : callable, optional
        ``near_null() -> ndarray (n, nb)``, the unscaled rigid-body modes (``"amg"`` only).
    fallback : ndarray, shape (n,), optional
        Diagonal regularisation of the particle DOFs used only if a direct solve finds the matrix
        singular (unscaled, N m).
    wall_modes : ndarray, shape (n + k, k), optional
        Unscaled displacement fields that move each free wall with the particles (the affine
        stretch toward it); the iterative methods add the exact (Galerkin) correction on their
        span to the block-diagonal preconditioner, which otherwise misses how a wall and the
        specimen move together (measured: a third fewer iterations in the constant-stress test).
    rtol : float
        Relative residual the iterative methods stop at (default :data:`CG_RTOL`; the Newton
        steps of :mod:`.equilibrate` ask for less); the accepted residual is the larger of
        :data:`RESIDUAL_TOL` and ``10 rtol``.
    threads : int, optional
        Threads of the particle-matrix products of the iterative methods
        (:func:`particle_product`; default: numba's thread count from
        :data:`THREADED_MIN_UNKNOWNS` unknowns; 1: scipy's serial product). The result does not
        depend on the count.
    single_matrix : bool
        The iterative methods' products read a float32 copy of the particle matrix
        (:class:`ParticleProduct`; only for a loose ``rtol``: the Newton steps).

    Returns
    -------
    x : ndarray, shape (n,)
    y : ndarray, shape (k,)
    info : dict
        ``{"method", "seconds", "setup_seconds", "iterations", "residual", "regularised"}``.

    Raises
    ------
    SetupError
        An unknown method, or ``"amg"`` without pyamg or ``near_null``.
    RunError
        A singular system, or a residual above :data:`RESIDUAL_TOL`.
    """
    if method not in METHODS:
        raise SetupError(f"solver = {method!r} is unknown; valid: {', '.join(METHODS)}")
    if not 0.0 < rtol < 1.0:
        raise SetupError(f"rtol = {rtol!r} is outside the valid range (0, 1)")
    A = system.Kpp
    n = A.shape[0]
    free_walls = np.asarray(free_walls, int)
    k = len(free_walls)
    if method == "auto":
        method = auto_method(n + k, system.dim)
    sp_ = system.scale
    d = np.diag(Kfw).astype(float)
    sw = 1.0 / np.sqrt(np.where(d > 0, d, 1.0))
    C = sp.csr_matrix(sp.diags(sp_) @ system.Kpw[:, free_walls] @ sp.diags(sw)) if k else None
    W = sw[:, None] * Kfw * sw[None, :]
    b = np.concatenate([sp_ * rhs_p, sw * rhs_w])
    g = None
    if guess_p is not None:
        g = np.concatenate([guess_p / sp_, (guess_w if guess_w is not None else np.zeros(k)) / sw])
    t0 = time.perf_counter()
    setup = 0.0
    iterations = 0
    regularised = False

    Ab = particle_product(system, threads, single_matrix) if method in ("cg", "amg") else A

    def matvec(v):
        v = v.reshape(-1)
        if not k:
            return Ab @ v
        out = np.empty_like(v)
        out[:n] = Ab @ v[:n] + C @ v[n:]
        out[n:] = C.T @ v[:n] + W @ v[n:]
        return out

    if method in ("cg", "amg"):
        Winv = np.linalg.inv(W) if k else np.zeros((0, 0))
        if method == "amg":
            ml, setup = hierarchy(system, near_null)
            Mp = ml.aspreconditioner(cycle="V")
            precond_p = lambda v: Mp @ v  # noqa: E731
        else:
            precond_p = lambda v: v  # noqa: E731  (the scaled system's Jacobi preconditioner is 1)

        Z = Einv = None
        if k and wall_modes is not None:
            Z = wall_modes / np.concatenate([sp_, sw])[:, None]
            AZ = np.stack([matvec(Z[:, m]) for m in range(k)], axis=1)
            Einv = np.linalg.inv(Z.T @ AZ)
            Z = sp.csc_matrix(Z)  # one translation a particle: 1/ndp of the dense columns' traffic
            Zt = Z.T.tocsr()

        def psolve(v):
            v = v.reshape(-1)
            out = np.empty_like(v)
            out[:n] = precond_p(v[:n])
            out[n:] = Winv @ v[n:]
            if Z is not None:  # additive two-level correction on the wall modes (SPD)
                out += Z @ (Einv @ (Zt @ v))
            return out

        op = spla.LinearOperator((n + k, n + k), matvec=matvec, dtype=float)
        M = spla.LinearOperator((n + k, n + k), matvec=psolve, dtype=float)
        count = [0]

        def cb(_):
            count[0] += 1

        maxiter = 500 if method == "amg" else max(2000, 4 * (n + k))
        y, conv = spla.cg(op, b, x0=g, rtol=rtol, atol=0.0, maxiter=maxiter, M=M, callback=cb)
        iterations = count[0]
        if conv != 0:
            raise RunError(f"conjugate gradients ({method}) did not converge in {iterations} iterations "
                           f"({n + k} unknowns); the stiffness matrix is (nearly) singular")
    else:
        K = sp.bmat([[A.tocsr(), C], [C.T, sp.csr_matrix(W)]], format="csr") if k else A.tocsr()
        reg = None
        if fallback is not None:
            reg = np.concatenate([fallback * sp_ ** 2, np.zeros(k)])
        y, info = solve_symmetric(K, b, method, fallback=reg, dim=system.dim)
        regularised = info["regularised"]
    dt = time.perf_counter() - t0 - setup
    s_all = np.concatenate([sp_, sw])
    bn = float(np.linalg.norm(b / s_all))
    res = float(np.linalg.norm((matvec(y) - b) / s_all)) / bn if bn > 0 else 0.0
    accept = max(RESIDUAL_TOL, 10.0 * rtol)
    if not np.all(np.isfinite(y)) or res > accept:
        raise RunError(f"the linear solve ({n + k} unknowns, {method}) has relative residual {res:.3g} "
                       f"> {accept:g}; the stiffness matrix is (nearly) singular")
    x = y * s_all
    log.debug("solved %d unknowns with %s in %.3f s (+%.3f s setup, %d iterations, residual %.2e)",
              n + k, method, dt, setup, iterations, res)
    return x[:n], x[n:], {"method": method, "seconds": dt, "setup_seconds": setup,
                          "iterations": iterations, "residual": res, "regularised": regularised}
