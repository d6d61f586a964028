"""sympy derivations of the homogenised elastic constants (Qu et al. 2019, Eqs. 5-23, 24-30, 31-34).

Nothing here is transcribed from the paper; every closed form is produced from first principles:

Kinematic (Voigt) solution, Eqs. 5-13 and 18-23
    A contact ``k`` with unit direction ``xi`` and branch length ``L`` sees the relative
    displacement ``du = eps . L xi`` (Eq. 5) of the uniform strain ``eps``; its energy is
    ``U = (Kn du_n^2 + Ks |du_s|^2) / 2`` (Eq. 4). The stiffness tensor is
    ``C_ijmn = (1/V) sum_k d^2 U / d eps_ij d eps_mn`` (Eqs. 10-13), symmetrised over the minor
    index pairs ``(ij)`` and ``(mn)``. For equal spheres (``L = 2r``) with isotropically
    distributed directions the sum becomes ``N_c`` times the direction average (Eqs. 16-19),
    which is evaluated by sympy over the circle (2D) or sphere (3D), checked to be of the
    isotropic form Eq. 14 and read off as ``(lambda, mu)``.

Static (Reuss-type) solution of Chang et al. (1995)
    A uniform stress ``sigma`` gives each contact the force ``f = V sigma A^-1 l`` with the fabric
    tensor ``A = sum_k l l^T`` (so that ``sigma = (1/V) sum f l^T`` holds exactly); the contact
    displacement is ``delta = f_n / Kn n + f_s / Ks``, and the best-fit strain (least squares of
    ``delta - eps l``) is ``eps = (sum delta l^T) A^-1``, symmetrised. Averaged over isotropic
    directions this gives an isotropic compliance, inverted to ``(lambda, mu)``.

Elastic constants (Eqs. 14, 22-27)
    3D: uniaxial stress on the isotropic solid. 2D in three conventions (see
    :mod:`homog.conventions`): ``intrinsic`` (uniaxial stress on the 2D solid), ``plane-strain``
    (uniaxial stress on the 3D solid with the same Lame constants) and ``paper`` (E is the
    constant-confinement slope Eq. 24, nu solves the 3D relation Eqs. 25-27 for the slope ratio).

Inverse (Eqs. 29-30) by ``sympy.solve`` of the forward relations; packing relations (Eq. 34)
from Eqs. 31-33.

Results are cached (``lru_cache``): the 3D direction averages take a few seconds once.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from ._symbols import E, Kn, Ks, Ncbar, Np, n, nu, phi, r, rho

SOLUTIONS = ("kinematic", "static")
CONVENTIONS = {2: ("paper", "intrinsic", "plane-strain"), 3: ("3d",)}


# --------------------------------------------------------------------------- single contact
@lru_cache(maxsize=None)
def direction_symbols(dim: int) -> tuple[sp.Symbol, ...]:
    """Components ``xi_1..xi_d`` of a contact's unit direction (real symbols)."""
    return sp.symbols(" ".join(f"xi_{i + 1}" for i in range(dim)), real=True)


def on_unit_sphere(expr: sp.Expr, dim: int) -> sp.Expr:
    """Normal form of a polynomial in ``xi`` modulo ``|xi|^2 = 1``: ``xi_d^2 -> 1 - sum_{i<d} xi_i^2``."""
    xi = direction_symbols(dim)
    last = xi[-1]
    rest = 1 - sum(x**2 for x in xi[:-1])
    poly = sp.Poly(sp.expand(expr), last)
    return sp.expand(sum(coef * rest**(p // 2) * last**(p % 2) for (p,), coef in poly.terms()))


def symmetrise_minor(C: sp.Array) -> sp.Array:
    """``(C_ijmn + C_jimn + C_ijnm + C_jinm) / 4``: the part that acts on symmetric strains."""
    d = C.shape[0]
    return sp.Array([[[[sp.expand((C[i, j, m, k] + C[j, i, m, k] + C[i, j, k, m] + C[j, i, k, m]) / 4)
                        for k in range(d)] for m in range(d)] for j in range(d)] for i in range(d)])


@lru_cache(maxsize=None)
def contact_stiffness(dim: int, symmetrised: bool = True) -> sp.Array:
    """Eq. 13 for one contact of unit branch length: ``d^2 U / d eps_ij d eps_mn``.

    ``U = (Kn du_n^2 + Ks |du_s|^2) / 2`` with ``du = eps xi`` (Eqs. 4-7, ``L = 1``) and ``eps`` a
    general (not yet symmetric) matrix of symbols; multiply by ``L^2 / V`` for a real contact.
    """
    xi = sp.Matrix(direction_symbols(dim))
    eps = sp.Matrix(dim, dim, lambda i, j: sp.Symbol(f"e_{i + 1}{j + 1}", real=True))
    du = eps * xi
    du_n = (xi.T * du)[0]
    du_s = du - du_n * xi
    U = (Kn * du_n**2 + Ks * (du_s.T * du_s)[0]) / 2
    # U is a quadratic form in the strain components: its Hessian is read off the coefficients
    flat = list(eps)
    quad = sp.Poly(sp.expand(U), *flat).as_dict()
    H = {}
    for mono, coef in quad.items():
        idx = [a for a, p in enumerate(mono) for _ in range(p)]
        a, b = idx
        H[(a, b)] = H.get((a, b), 0) + (2 * coef if a == b else coef)
        if a != b:
            H[(b, a)] = H.get((b, a), 0) + coef

    def comp(i, j, m, k):
        return on_unit_sphere(H.get((i * dim + j, m * dim + k), 0), dim)

    C = sp.Array([[[[comp(i, j, m, k) for k in range(dim)] for m in range(dim)] for j in range(dim)]
                  for i in range(dim)])
    return symmetrise_minor(C) if symmetrised else C


# --------------------------------------------------------------------------- direction averages
@lru_cache(maxsize=None)
def _average_monomial(dim: int, exps: tuple[int, ...]) -> sp.Expr:
    """Average of ``prod xi_i**exps[i]`` over uniformly distributed unit directions (Eqs. 16-17, 20)."""
    if dim == 2:
        th = sp.Symbol("theta", real=True)
        a, b = exps
        return sp.integrate(sp.cos(th)**a * sp.sin(th)**b, (th, 0, 2 * sp.pi)) / (2 * sp.pi)
    g, be = sp.symbols("gamma beta", real=True)
    a, b, cc = exps
    # xi = (sin g cos b, sin g sin b, cos g), dOmega = sin g dg db, density 1/(4 pi); separable
    ib = sp.integrate(sp.cos(be)**a * sp.sin(be)**b, (be, 0, 2 * sp.pi))
    ig = sp.integrate(sp.sin(g)**(a + b + 1) * sp.cos(g)**cc, (g, 0, sp.pi))
    return sp.simplify(ib * ig / (4 * sp.pi))


def direction_average(expr: sp.Expr, dim: int) -> sp.Expr:
    """Average a polynomial in ``xi`` over the unit circle (2D) or sphere (3D)."""
    xi = direction_symbols(dim)
    poly = sp.Poly(sp.expand(expr), *xi)
    return sp.expand(sum(coef * _average_monomial(dim, tuple(m)) for m, coef in poly.terms()))


def _is_isotropic(C: sp.Array, lam: sp.Expr, mu: sp.Expr) -> bool:
    d = C.shape[0]
    dl = sp.KroneckerDelta
    return all(sp.cancel(C[i, j, m, k] - (lam * dl(i, j) * dl(m, k) + mu * (dl(i, m) * dl(j, k) + dl(i, k) * dl(j, m)))) == 0
               for i in range(d) for j in range(d) for m in range(d) for k in range(d))


# --------------------------------------------------------------------------- Lame constants
@lru_cache(maxsize=None)
def kinematic_tensor(dim: int) -> sp.Array:
    """Eqs. 18-19: ``C = rho L^2 <C_contact>`` with ``L = 2r``, ``rho = N_c / V`` (or ``N_c / S``)."""
    C1 = contact_stiffness(dim, True)
    d = dim
    return sp.Array([[[[sp.factor(rho * (2 * r)**2 * direction_average(C1[i, j, m, k], d))
                        for k in range(d)] for m in range(d)] for j in range(d)] for i in range(d)])


@lru_cache(maxsize=None)
def kinematic_lame(dim: int) -> tuple[sp.Expr, sp.Expr]:
    """``(lambda, mu)`` of the simplified kinematic solution (Eq. 21 derived)."""
    C = kinematic_tensor(dim)
    lam, mu = sp.factor(C[0, 0, 1, 1]), sp.factor(C[0, 1, 0, 1])
    if not _is_isotropic(C, lam, mu):  # pragma: no cover - a derivation self-check
        raise AssertionError("isotropic average of Eq. 13 is not of the form Eq. 14")
    return lam, mu


@lru_cache(maxsize=None)
def static_compliance(dim: int) -> sp.Array:
    """Compliance ``S_ijab`` (``eps_ij = S_ijab sigma_ab``) of the static solution, isotropic directions."""
    d = dim
    xi = sp.Matrix(direction_symbols(d))
    sig = sp.Matrix(d, d, lambda i, j: sp.Symbol(f"s_{min(i, j) + 1}{max(i, j) + 1}", real=True))
    L = 2 * r
    # fabric per unit volume: A / V = rho L^2 <xi xi^T>
    A = sp.Matrix(d, d, lambda i, j: rho * L**2 * direction_average(xi[i] * xi[j], d))
    Ainv = A.inv()
    f = sig * Ainv * (L * xi)                       # V sigma A^-1 l, with A per unit volume
    fn = (xi.T * f)[0]
    a, b = sp.symbols("a_n a_s", positive=True)     # contact compliances 1/Kn, 1/Ks
    delta = a * fn * xi + b * (f - fn * xi)
    M = sp.Matrix(d, d, lambda i, j: rho * direction_average(sp.expand(delta[i] * L * xi[j]), d))
    eps = (M * Ainv).subs({a: 1 / Kn, b: 1 / Ks})   # (sum delta l^T) A^-1, both per unit volume
    eps = (eps + eps.T) / 2
    keys = {(i, j): sig[i, j] for i in range(d) for j in range(d)}
    # S_ijab with the symmetric convention: d eps_ij / d sigma_ab, split evenly over (ab) and (ba)
    return sp.Array([[[[sp.factor(sp.diff(eps[i, j], keys[(a, b)]) / (1 if a == b else 2))
                        for b in range(d)] for a in range(d)] for j in range(d)] for i in range(d)])


@lru_cache(maxsize=None)
def static_lame(dim: int) -> tuple[sp.Expr, sp.Expr]:
    """``(lambda, mu)`` of the static solution from its isotropic compliance."""
    S = static_compliance(dim)
    # isotropic compliance: S = a d_ij d_ab + b (d_ia d_jb + d_ib d_ja); stiffness is its inverse
    b = sp.factor(S[0, 1, 0, 1])
    a = sp.factor(S[0, 0, 1, 1])
    if not _is_isotropic(S, a, b):  # pragma: no cover
        raise AssertionError("static compliance is not isotropic")
    mu = sp.factor(1 / (4 * b))
    # hydrostatic: tr eps = (d a + 2 b) tr sigma ... bulk kappa_d = 1/(d (d a + 2 b)) = lambda + 2 mu / d
    kappa = 1 / (dim * (dim * a + 2 * b))
    lam = sp.factor(sp.simplify(kappa - 2 * mu / dim))
    return lam, mu


def lame(solution: str, dim: int) -> tuple[sp.Expr, sp.Expr]:
    """``(lambda, mu)`` of ``solution`` ("kinematic" or "static") in ``dim``."""
    return kinematic_lame(dim) if solution == "kinematic" else static_lame(dim)


# --------------------------------------------------------------------------- E, nu from Lame
@lru_cache(maxsize=None)
def _uniaxial(dim: int) -> tuple[sp.Expr, sp.Expr]:
    """E, nu of an isotropic solid in ``dim`` with Lame symbols: uniaxial stress along axis 1."""
    la, m = sp.symbols("lambda mu", real=True)
    e = sp.symbols(" ".join(f"e{i}" for i in range(dim)), real=True)
    e1 = sp.Symbol("e_ax", positive=True)
    strains = [e1] + list(e[1:])
    tr = sum(strains)
    stress = [la * tr + 2 * m * s for s in strains]
    sol = sp.solve(stress[1:], list(e[1:]), dict=True)[0]
    Ey = sp.factor(stress[0].subs(sol) / e1)
    nuy = sp.factor(-sol[e[1]] / e1)
    return Ey, nuy


def _sub_lame(expr: sp.Expr, lam: sp.Expr, mu: sp.Expr) -> sp.Expr:
    la, m = sp.symbols("lambda mu", real=True)
    return sp.factor(sp.cancel(expr.subs({la: lam, m: mu})))


@lru_cache(maxsize=None)
def eq27_derived() -> sp.Expr:
    """Eq. 27 derived: the root of ``n = (1 - nu) / ((1 + nu)(1 - 2 nu))`` (Eqs. 24-26) in [0, 1/2).

    Both roots vanish at ``n = 1``; the admissible one lies in ``[0, 1/2)`` for ``n > 1``.
    """
    x = sp.Symbol("x", real=True)
    roots = sp.solve(sp.Eq(n * (1 + x) * (1 - 2 * x), 1 - x), x)
    (root,) = [z for z in roots if 0 <= float(z.subs(n, 2)) < 0.5]
    return sp.simplify(root)


@lru_cache(maxsize=None)
def slopes(solution: str, dim: int) -> tuple[sp.Expr, sp.Expr]:
    """The two test slopes (constant confinement, fixed lateral) of the homogenised solid, Pa."""
    lam, mu = lame(solution, dim)
    Ey, _ = _uniaxial(dim)
    return _sub_lame(Ey, lam, mu), sp.factor(lam + 2 * mu)


@lru_cache(maxsize=None)
def elastic(solution: str, dim: int, convention: str = "3d") -> tuple[sp.Expr, sp.Expr]:
    """Derived ``(E, nu)`` of ``solution`` in ``dim`` (and 2D ``convention``), in Kn, Ks, r, rho."""
    lam, mu = lame(solution, dim)
    if dim == 3 or convention == "plane-strain":
        Ey, nuy = _uniaxial(3)
        return _sub_lame(Ey, lam, mu), _sub_lame(nuy, lam, mu)
    Ey, nuy = _uniaxial(2)
    E2, nu2 = _sub_lame(Ey, lam, mu), _sub_lame(nuy, lam, mu)
    if convention == "intrinsic":
        return E2, nu2
    if convention == "paper":
        sc, sf = slopes(solution, 2)
        return E2, sp.together(eq27_derived().subs(n, sp.factor(sf / sc)))
    raise ValueError(f"unknown convention {convention!r}")


@lru_cache(maxsize=None)
def paper_nu2() -> sp.Expr:
    """``nu2 >= 0`` that the paper convention reads as ``nu``: solves ``1/(1 - nu2^2) = n(nu)``."""
    x = sp.Symbol("x", positive=True)
    nratio = (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    roots = sp.solve(sp.Eq(1 / (1 - x**2), nratio), x)
    (root,) = [z for z in roots if float(z.subs(nu, sp.Rational(1, 5))) > 0]
    return sp.simplify(root)


@lru_cache(maxsize=None)
def paper_nu_of_nu2() -> sp.Expr:
    """The paper-convention nu of a 2D solid with intrinsic ``nu2 = nu`` (symbol reused), ``nu2 >= 0``.

    Solves ``(1 - x)/((1 + x)(1 - 2x)) = 1/(1 - nu2^2)`` for the root ``x`` in ``[0, 1/2)``.
    """
    x = sp.Symbol("x", real=True)
    nr = 1 / (1 - nu**2)
    roots = sp.solve(sp.Eq(nr * (1 + x) * (1 - 2 * x), 1 - x), x)
    (root,) = [z for z in roots if 0 <= float(z.subs(nu, sp.Rational(3, 10))) < 0.5]
    return sp.factor(sp.simplify(root))


@lru_cache(maxsize=None)
def inverse(solution: str, dim: int, convention: str = "3d") -> tuple[sp.Expr, sp.Expr]:
    """Derived ``(Kn, Ks)`` from ``(E, nu)`` (Eqs. 29-30 derived) by solving the forward relations."""
    kn, ks = sp.symbols("k_n k_s", real=True)
    if dim == 2 and convention == "paper":
        Ef, nuf = elastic(solution, 2, "intrinsic")
        target_nu = paper_nu2()
    else:
        Ef, nuf = elastic(solution, dim, convention)
        target_nu = nu
    Ef = Ef.subs({Kn: kn, Ks: ks})
    nuf = nuf.subs({Kn: kn, Ks: ks})
    # nu fixes the ratio k = ks/kn (a Moebius map), E then fixes kn
    k = sp.Symbol("k", real=True)
    ksol = sp.solve(sp.Eq(sp.cancel(nuf.subs(ks, k * kn)), nu), k)
    (kval,) = ksol
    knsol = sp.solve(sp.Eq(sp.cancel(Ef.subs(ks, k * kn).subs(k, kval)), E), kn)
    (knval,) = knsol
    knval = sp.factor(knval)
    ksval = sp.factor(kval * knval)
    return (sp.factor(knval.subs(nu, target_nu)), sp.factor(ksval.subs(nu, target_nu)))


# --------------------------------------------------------------------------- packing (Eqs. 31-34)
@lru_cache(maxsize=None)
def area_per_contact(dim: int) -> sp.Expr:
    """Eq. 34 derived from Eqs. 31-33: ``S / N_c`` (2D) or ``V / N_c`` (3D) for equal particles."""
    Nc = Ncbar * Np / 2                                        # Eq. 31
    Vp = Np * sp.pi * r**2 if dim == 2 else Np * sp.Rational(4, 3) * sp.pi * r**3   # Eq. 33
    V = sp.Symbol("V", positive=True)
    Vtot = sp.solve(sp.Eq(phi, (V - Vp) / V), V)[0]             # Eq. 32 with V = V_v + V_p
    return sp.simplify(Vtot / Nc)


def closed_forms(dim: int) -> list[dict]:
    """Every derived closed form for ``dim``: rows ``{solution, convention, quantity, expr}``."""
    rows = []
    convs = CONVENTIONS[dim]
    for sol in SOLUTIONS:
        lam, mu = lame(sol, dim)
        rows += [dict(solution=sol, convention="-", quantity="lambda", expr=lam),
                 dict(solution=sol, convention="-", quantity="mu", expr=mu)]
        for conv in convs:
            Ey, nuy = elastic(sol, dim, conv)
            kn_, ks_ = inverse(sol, dim, conv)
            rows += [dict(solution=sol, convention=conv, quantity=q, expr=x)
                     for q, x in (("E", Ey), ("nu", nuy), ("Kn", kn_), ("Ks", ks_))]
    return rows
