"""Shared machinery of the two closed-form solutions (:mod:`homog.kinematic`, :mod:`homog.static`).

A solution is fixed by two pure functions of arrays: ``lame(kn, ks, c, dim) -> (lam, mu)`` and
its inverse ``stiffness(lam, mu, c, dim) -> (kn, ks)``, with ``c = N_c r^2 / S`` (2D) or
``N_c r^2 / V`` (3D). Everything else (validation, E and nu in a convention, the inverse from a
target E, nu, the admissible nu range) is the same for both and lives here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .conventions import check_convention, lame_to_young, young_to_lame
from .errors import OutOfRangeError, require_positive


class NuRange(tuple):
    """``(lo, hi)`` admissible target Poisson's ratio, with ``lo_closed`` / ``hi_closed`` flags.

    Unpacks as a 2-tuple; ``contains(nu)`` honours the closed ends.
    """

    def __new__(cls, lo: float, hi: float, lo_closed: bool, hi_closed: bool, why: str = ""):
        self = super().__new__(cls, (float(lo), float(hi)))
        self.lo_closed = lo_closed
        self.hi_closed = hi_closed
        self.why = why
        return self

    @property
    def lo(self) -> float:
        return self[0]

    @property
    def hi(self) -> float:
        return self[1]

    def contains(self, nu) -> np.ndarray:
        nu = np.asarray(nu, dtype=float)
        lo_ok = (nu >= self.lo) if self.lo_closed else (nu > self.lo)
        hi_ok = (nu <= self.hi) if self.hi_closed else (nu < self.hi)
        return np.isfinite(nu) & lo_ok & hi_ok

    def __str__(self) -> str:
        return f"{'[' if self.lo_closed else '('}{self.lo:.6g}, {self.hi:.6g}{']' if self.hi_closed else ')'}"


@dataclass(frozen=True)
class Solution:
    """A closed-form homogenised solution: its Lame map, its inverse and its nu ranges."""

    name: str
    lame_c: Callable        # (kn, ks, c, dim) -> (lam, mu)
    stiffness_c: Callable   # (lam, mu, c, dim) -> (kn, ks)
    ranges: dict            # (dim, convention) -> NuRange
    ks_may_be_zero: bool
    plane_strain_max_ratio: float = math.inf   # Ks/Kn above which no 3D solid has the 2D Lame constants


def check_dim(dim) -> int:
    """Return ``dim`` if it is 2 or 3, else raise :class:`OutOfRangeError`."""
    if dim not in (2, 3) or isinstance(dim, bool):
        raise OutOfRangeError(f"dim = {dim!r} is not supported; valid values are 2 and 3")
    return int(dim)


def packing_factor(radius, contact_density, dim: int) -> np.ndarray:
    """``c = N_c r^2 / S`` (2D) or ``N_c r^2 / V`` (3D) from the radius and the contact density."""
    check_dim(dim)
    r = require_positive("radius", radius)
    rho = require_positive("contact_density", contact_density)
    return rho * r**2


def lame(sol: Solution, kn, ks, radius, contact_density, dim: int):
    c = packing_factor(radius, contact_density, dim)
    kn = require_positive("kn", kn)
    ks = require_positive("ks", ks, allow_zero=sol.ks_may_be_zero)
    lam, mu = sol.lame_c(kn, ks, c, dim)
    return _s(lam), _s(mu)


def elastic(sol: Solution, kn, ks, radius, contact_density, dim: int, convention: str = "paper"):
    conv = check_convention(convention, check_dim(dim))
    lam, mu = lame(sol, kn, ks, radius, contact_density, dim)
    if conv == "plane-strain":
        ratio = np.asarray(ks, dtype=float) / np.asarray(kn, dtype=float)
        bad = ratio >= sol.plane_strain_max_ratio
        if np.any(bad):
            v = float(np.asarray(ratio)[bad].flat[0]) if np.ndim(ratio) else float(ratio)
            raise OutOfRangeError(
                f"ks/kn = {v!r} is outside the valid range [0, {sol.plane_strain_max_ratio:g}) of the {sol.name} "
                f"solution in the 'plane-strain' convention (no 3D solid with nu > -1 has these 2D Lame constants)")
    return lame_to_young(lam, mu, dim, None if conv == "3d" else conv)


def nu_range(sol: Solution, dim: int, convention: str = "paper") -> NuRange:
    conv = check_convention(convention, check_dim(dim))
    return sol.ranges[(dim, conv)]


def invert(sol: Solution, E, nu, radius, contact_density, dim: int, convention: str = "paper"):
    conv = check_convention(convention, check_dim(dim))
    c = packing_factor(radius, contact_density, dim)
    E = require_positive("E", E)
    rng = sol.ranges[(dim, conv)]
    nu_arr = np.asarray(nu, dtype=float)
    ok = rng.contains(nu_arr)
    if not np.all(ok):
        v = float(nu_arr[~ok].flat[0]) if nu_arr.ndim else float(nu_arr)
        where = "3D" if conv == "3d" else f"the 2D '{conv}' convention"
        raise OutOfRangeError(f"nu = {v!r} is outside the valid range {rng} of the {sol.name} solution "
                              f"in {where}" + (f" ({rng.why})" if rng.why else ""))
    lam, mu = young_to_lame(E, nu_arr, dim, None if conv == "3d" else conv)
    kn, ks = sol.stiffness_c(np.asarray(lam), np.asarray(mu), c, dim)
    # at the closed upper end Ks is zero up to rounding
    ks = np.where(np.abs(ks) <= 1e-12 * np.abs(kn), 0.0, ks)
    return _s(kn), _s(ks)


def _s(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x
