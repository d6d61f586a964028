"""Printed versus derived equations of Qu et al. (2019): Eqs. 13, 21-25, 27, 29-30 and 34.

:func:`comparison_table` sets each printed equation (:mod:`homog.printed`) against the sympy
derivation (:mod:`homog.derivation`) and says whether they agree. Agreement is decided by
evaluating ``printed - derived`` at several random points with 30 significant digits (the
expressions are algebraic, so equality at random points is decisive) and confirmed symbolically
where ``sympy.simplify`` manages it.

2D rows that involve E or nu depend on how a 2D "E, nu" is read (:mod:`homog.conventions`).
Each such row carries ``by_convention`` (derived form and agreement in every 2D convention);
its headline ``derived`` column is the ``paper`` convention, which is what the paper measures
(Eqs. 24-27), and ``agree`` is true only if the printed form agrees in that convention.

Expressions are shown with ``c = N_c r^2 / S`` (2D) or ``c = N_c r^2 / V`` (3D).
"""

from __future__ import annotations

import random
from functools import lru_cache

import sympy as sp

from . import derivation as D
from . import printed as P
from ._symbols import E, Kn, Ks, Ncbar, n, nu, phi, r, rho

c_sym = sp.Symbol("c", positive=True)
HEADLINE_2D = "paper"


def _neg_const(base):
    return base.is_Add and any(a.is_Number and a < 0 for a in base.args)

def _tidy(e):
    """Flip factors like ``(nu - 1)`` to ``(1 - nu)`` for display (value unchanged)."""
    if e.is_Atom:
        return e
    if e.is_Mul:
        sign = 1; args = []
        for a in e.args:
            base, ex = a.as_base_exp()
            if _neg_const(base) and ex.is_integer:
                base = -base
                if ex % 2:
                    sign = -sign
            base = _tidy(base)
            args.append(base if ex == 1 else sp.Pow(base, ex, evaluate=False))
        nums = [a for a in args if a.is_Number]
        if sign < 0:
            if nums:
                args[args.index(nums[0])] = -nums[0]
            else:
                args.insert(0, sp.Integer(-1))
        args = [a for a in args if a != 1] or [sp.Integer(1)]
        return sp.Mul(*args, evaluate=False) if len(args) > 1 else args[0]
    if e.is_Pow:
        base, ex = e.as_base_exp()
        return sp.Pow(_tidy(base), ex, evaluate=False)
    return e.func(*[_tidy(a) for a in e.args])


@lru_cache(maxsize=None)
def _show(expr: sp.Expr, latex: bool = False) -> str:
    e = _tidy(sp.factor(expr.subs(rho, c_sym / r**2)))
    return sp.latex(e) if latex else sp.sstr(e)


@lru_cache(maxsize=None)
def _agree(a: sp.Expr, b: sp.Expr, points: int = 5, seed: int = 2019) -> tuple[bool, str]:
    """(agree, how) for two expressions in the shared symbols."""
    rng = random.Random(seed)
    diff = a - b
    for _ in range(points):
        kn = rng.uniform(0.5, 2.0)
        vals = {Kn: kn, Ks: kn * rng.uniform(0.05, 0.95), r: rng.uniform(0.05, 1.0), rho: rng.uniform(1.0, 50.0),
                E: rng.uniform(0.5, 2.0), nu: rng.uniform(0.01, 0.2), n: rng.uniform(1.05, 3.0),
                phi: rng.uniform(0.1, 0.5), Ncbar: rng.uniform(3.0, 8.0)}
        vals = {k: sp.Rational(v).limit_denominator(10**6) for k, v in vals.items()}
        va, vb = (sp.N(x.evalf(30, subs=vals), 30) for x in (a, b))
        if abs(va - vb) > 1e-20 * (abs(va) + abs(vb) + sp.Float(1e-300)):
            return False, "differs at a random point"
    try:
        proved = sp.cancel(sp.together(diff)) == 0
    except Exception:  # pragma: no cover - cancel giving up is not a disagreement
        proved = False
    return True, "symbolic" if proved else f"numeric ({points} random points)"


def _tensor_agree(A: sp.Array, B: sp.Array) -> bool:
    """Component-wise equality of two tensors in ``xi`` on the unit sphere."""
    dim = A.shape[0]
    return all(D.on_unit_sphere(x - y, dim) == 0 for x, y in zip(sp.flatten(A.tolist()), sp.flatten(B.tolist())))


def _row(eq, dim, quantity, printed, derived, latex, note="", by_convention=None):
    ok, how = _agree(printed, derived)
    row = dict(eq=eq, dim=dim, quantity=quantity, printed=_show(printed, latex), derived=_show(derived, latex),
               agree=ok, check=how)
    if by_convention is not None:
        row["convention"] = HEADLINE_2D
        row["by_convention"] = by_convention
    if note:
        row["note"] = note
    return row


def _conv_rows(eq, quantity, printed, derived_of, latex, note=""):
    """2D row over conventions: ``derived_of(conv) -> expr``."""
    by = {}
    for conv in D.CONVENTIONS[2]:
        d = derived_of(conv)
        ok, how = _agree(printed, d)
        by[conv] = dict(derived=_show(d, latex), agree=ok, check=how)
    row = _row(eq, 2, quantity, printed, derived_of(HEADLINE_2D), latex, note, by)
    row["agree"] = by[HEADLINE_2D]["agree"]
    return row


def _relation_row(eq, quantity, printed_text, derived, printed_of, latex, note):
    """2D test relation: the printed relation evaluated with each convention's E, nu vs the slope."""
    by = {}
    for cv in D.CONVENTIONS[2]:
        ok, how = _agree(printed_of(cv), derived)
        # "printed": the printed relation evaluated with this convention's derived E, nu
        by[cv] = dict(printed=_show(printed_of(cv), latex), derived=_show(derived, latex), agree=ok, check=how)
    return dict(eq=eq, dim=2, quantity=quantity, printed=printed_text, derived=_show(derived, latex),
                agree=by[HEADLINE_2D]["agree"], check=by[HEADLINE_2D]["check"], convention=HEADLINE_2D,
                by_convention=by, note=note)


@lru_cache(maxsize=None)
def _table(dim: int, latex: bool) -> tuple:
    rows = []
    # Eq. 13: one contact, symmetrised over minor indices
    pr = D.symmetrise_minor(P.eq13_contact(dim))
    de = D.contact_stiffness(dim, True)
    raw_ok = _tensor_agree(P.eq13_contact(dim), D.contact_stiffness(dim, False))
    ok = _tensor_agree(pr, de)
    rows.append(dict(eq="13", dim=dim, quantity="C_ijmn (one contact, per L^2/V)",
                     printed="(Kn-Ks) xi_i xi_j xi_m xi_n + Ks delta_in xi_j xi_m",
                     derived="(Kn-Ks) xi_i xi_j xi_m xi_n + Ks delta_im xi_j xi_n  (d^2U/deps_ij deps_mn)",
                     agree=ok, check="symbolic, all components after minor symmetrisation",
                     note=("equal after symmetrising over (ij),(mn); " if ok else "") +
                          ("the unsymmetrised forms also agree" if raw_ok else
                           "before symmetrisation they differ (delta_in xi_j xi_m vs delta_im xi_j xi_n)")))
    # Eq. 21: Lame constants of the isotropic average
    lam_p, mu_p = P.eq21_lame(dim)
    lam_d, mu_d = D.kinematic_lame(dim)
    rows.append(_row("21", dim, "lambda", lam_p, lam_d, latex))
    rows.append(_row("21", dim, "mu", mu_p, mu_d, latex))
    if dim == 3:
        Ed, nud = D.elastic("kinematic", 3)
        rows.append(_row("22", 3, "E", P.eq22_E(3), Ed, latex))
        rows.append(_row("23", 3, "nu", P.eq23_nu(3), nud, latex))
        sc, sf = D.slopes("kinematic", 3)
        rows.append(_row("24", 3, "slope_c", E.subs(E, Ed), sc, latex, "printed: E = slope_c"))
        rows.append(_row("25", 3, "slope_f", P.eq25_slope_fixed().subs({E: Ed, nu: nud}), sf, latex,
                         "printed Eq. 25 evaluated at the derived E, nu"))
        kn_d, ks_d = D.inverse("kinematic", 3)
        kn_p, ks_p = P.eq29_30(3)
        rows.append(_row("30", 3, "Kn", kn_p, kn_d, latex))
        rows.append(_row("30", 3, "Ks", ks_p, ks_d, latex))
    else:
        rows.append(_conv_rows("22", "E", P.eq22_E(2), lambda cv: D.elastic("kinematic", 2, cv)[0], latex))
        rows.append(_conv_rows("23", "nu", P.eq23_nu(2), lambda cv: D.elastic("kinematic", 2, cv)[1], latex))

        sc2, sf = D.slopes("kinematic", 2)
        rows.append(_relation_row("24", "slope_c", "E (the convention's E)", sc2,
                                  lambda cv: D.elastic("kinematic", 2, cv)[0], latex,
                                  "printed: E = constant-confinement slope; false where the convention's E is not it"))
        rows.append(_relation_row("25", "slope_f", "E(1-nu)/((1+nu)(1-2nu)) at the convention's E, nu", sf,
                                  lambda cv: P.eq25_slope_fixed().subs(dict(zip((E, nu), D.elastic("kinematic", 2, cv)))),
                                  latex, "holds in 'paper' (by construction) and 'plane-strain', not for the intrinsic E2, nu2"))
        kn_p, ks_p = P.eq29_30(2)
        rows.append(_conv_rows("29", "Kn", kn_p, lambda cv: D.inverse("kinematic", 2, cv)[0], latex))
        rows.append(_conv_rows("29", "Ks", ks_p, lambda cv: D.inverse("kinematic", 2, cv)[1], latex))
    rows.append(_row("27", dim, "nu(n)", P.eq27_nu(), D.eq27_derived(), latex,
                     "root of n = (1-nu)/((1+nu)(1-2nu)) with nu in [0, 1/2)"))
    rows.append(_row("34", dim, "S/Nc" if dim == 2 else "V/Nc", P.eq34_per_contact(dim), D.area_per_contact(dim),
                     latex, "from Eqs. 31-33"))
    return tuple(rows)


def comparison_table(dim: int, latex: bool = False) -> list[dict]:
    """Rows ``{eq, dim, quantity, printed, derived, agree, check, ...}`` for ``dim`` (2 or 3).

    Parameters
    ----------
    dim : {2, 3}
    latex : bool
        Render the expressions as LaTeX instead of sympy text.
    """
    if dim not in (2, 3):
        from .errors import OutOfRangeError

        raise OutOfRangeError(f"dim = {dim!r} is not supported; valid values are 2 and 3")
    import copy

    return copy.deepcopy(list(_table(dim, latex)))


def closed_form_rows(dim: int, latex: bool = False) -> list[dict]:
    """The derived closed forms (:func:`homog.derivation.closed_forms`) rendered as strings.

    2D ``paper`` rows are shown through the intrinsic ``nu_2`` (their expanded forms are long):
    ``nu = |nu_2| (sqrt(nu_2^2 + 8) - |nu_2|) / 4`` forward and ``nu_2 = nu sqrt(2 / (1 - nu))``
    in the intrinsic inverse.
    """
    nu2 = sp.Symbol("nu_2", real=True)
    out = []
    for row in D.closed_forms(dim):
        sol, conv, q = row["solution"], row["convention"], row["quantity"]
        text = _show(row["expr"], latex)
        if conv == "paper" and q in ("nu", "Kn", "Ks"):
            _, nu_i = D.elastic(sol, 2, "intrinsic")
            if q == "nu":
                form = (r"\left|\nu_2\right| \left(\sqrt{\nu_2^2 + 8} - \left|\nu_2\right|\right)/4" if latex
                        else "|nu_2|*(sqrt(nu_2**2 + 8) - |nu_2|)/4")
                text = f"{form} with nu_2 = {_show(nu_i, latex)} (the intrinsic nu_2 read through Eq. 27)"
            else:
                kn_i, ks_i = D.inverse(sol, 2, "intrinsic")
                e = (kn_i if q == "Kn" else ks_i).subs(nu, nu2)
                text = f"{_show(e, latex)} with nu_2 = {_show(D.paper_nu2(), latex)}"
        out.append(dict(solution=sol, convention=conv, quantity=q, expr=text))
    return out
