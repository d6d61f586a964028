"""The calibrated contact model written the way another DEM code reads it.

One record, :class:`ContactModel` (what a calibration found and what it was for), and one pure
function per target code, ``model -> str``: :func:`to_lammps`, :func:`to_liggghts`,
:func:`to_yade`, :func:`to_pfc`, :func:`to_json` (:data:`WRITERS`). Every text opens with
comments giving E, nu, the convention, the packing and the date.
:func:`calib.export_run.model_from_run` reads one from a finished ``stiffcal calibrate`` run.

stiffcal's contact law is the linear one of every code below: normal force ``Kn * overlap``,
incremental tangential spring ``Ks`` capped by Coulomb friction ``mu * Fn``, frictionless walls
of normal stiffness ``Kw`` (default ``Kn``), no rolling resistance, local non-viscous damping
(PFC and YADE have the same; LAMMPS and LIGGGHTS do not, and their contact dashpots, written
here as 0, do not change the static stiffness).

2D (discs of unit thickness, 1 m): Kn and Ks are per unit thickness. A code that divides its
2D stresses by a thickness ``t`` (m) must use ``Kn * t / (1 m)`` and ``Ks * t / (1 m)``: for the
same overlaps its forces are then ``t`` times ours and its stresses, hence E and nu, the same.
LAMMPS 2D (per unit depth) and PFC2D (unit thickness by default) take them as they are.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .errors import CalibError


@dataclass(frozen=True)
class ContactModel:
    """A calibrated linear contact model and what it was calibrated for.

    Attributes
    ----------
    kn, ks : float
        Normal and tangential contact stiffness, N/m (2D: per unit thickness).
    friction : float
        Particle-particle Coulomb friction coefficient of the tests.
    damping : float
        Local non-viscous damping coefficient of the tests, in [0, 1).
    wall_kn : float or None
        Wall normal stiffness, N/m; None means ``kn``.
    dim : int
        2 (discs) or 3 (spheres).
    E, nu : float or None
        Target Young's modulus (Pa) and Poisson's ratio.
    convention : str or None
        How the 2D E and nu are read (``paper``, ``intrinsic``, ``plane-strain``); ``3d`` in 3D.
    packing : str or None
        The packing calibrated on (absolute path), if any.
    packing_source : str or None
        The foreign file that packing was converted from (``stiffcal pack --from``), if any.
    date : str or None
        When the calibration finished.
    radius : float or None
        Median particle radius of that packing, m (YADE's Young modulus, PFC's emod).
    radius_range : tuple of float or None
        ``(rmin, rmax)``, m.
    density : float or None
        Particle density, kg/m^3.
    box : tuple of float or None
        Wall positions ``xlo, xhi, ylo, yhi[, zlo, zhi]``, m.
    source : str or None
        The run directory the model was read from.
    """

    kn: float
    ks: float
    friction: float = 1.0
    damping: float = 0.7
    wall_kn: float | None = None
    dim: int = 3
    E: float | None = None
    nu: float | None = None
    convention: str | None = None
    packing: str | None = None
    packing_source: str | None = None
    date: str | None = None
    radius: float | None = None
    radius_range: tuple | None = None
    density: float | None = None
    box: tuple | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        for name, lo, allow_zero in (("kn", 0, False), ("ks", 0, True), ("friction", 0, True)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and (v >= lo if allow_zero else v > lo)):
                raise CalibError(f"{name} = {v!r} is outside the valid range {'[0' if allow_zero else '(0'}, inf)")
        if not (0 <= self.damping < 1):
            raise CalibError(f"damping = {self.damping!r} is outside the valid range [0, 1)")
        if self.wall_kn is not None and not self.wall_kn > 0:
            raise CalibError(f"wall_kn = {self.wall_kn!r} is outside the valid range (0, inf)")
        if self.dim not in (2, 3):
            raise CalibError(f"dim = {self.dim!r} is not supported; valid values are 2 and 3")
        if self.radius is not None and not self.radius > 0:
            raise CalibError(f"radius = {self.radius!r} is outside the valid range (0, inf)")
        if self.box is not None and len(self.box) != 2 * self.dim:
            raise CalibError(f"box = {self.box!r} needs {2 * self.dim} numbers for a {self.dim}D model")
        if self.E is not None and not (isinstance(self.E, (int, float)) and math.isfinite(self.E) and self.E > 0):
            raise CalibError(f"E = {self.E!r} is outside the valid range (0, inf) Pa")
        if self.nu is not None:
            # an isotropic elastic solid: -1 < nu < 1/2 in 3D (and for the paper and plane-strain
            # readings of a 2D test), -1 < nu < 1 for the intrinsic 2D solid
            hi = 1.0 if (self.dim == 2 and self.convention == "intrinsic") else 0.5
            if not (isinstance(self.nu, (int, float)) and -1.0 < self.nu < hi):
                where = f"{self.dim}D" + (f", {self.convention} convention" if self.dim == 2 else "")
                raise CalibError(f"nu = {self.nu!r} is outside the valid range (-1, {hi:g}) ({where})")

    @property
    def kw(self) -> float:
        """Wall normal stiffness used, N/m."""
        return float(self.kn if self.wall_kn is None else self.wall_kn)

    @property
    def polydisperse(self) -> bool | None:
        """Whether the packing's radii differ (None if unknown)."""
        if self.radius_range is None:
            return None
        return self.radius_range[1] > self.radius_range[0] * (1 + 1e-9)

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> "ContactModel":
        """Build from a dict-like (unknown keys are refused, naming them)."""
        if isinstance(m, ContactModel):
            return m
        names = {f.name for f in dataclasses.fields(cls)}
        extra = sorted(set(m) - names)
        if extra:
            raise CalibError(f"unknown contact-model field {extra[0]!r}; valid: {', '.join(sorted(names))}")
        kw = dict(m)
        for k in ("radius_range", "box"):
            if kw.get(k) is not None:
                kw[k] = tuple(float(v) for v in kw[k])
        return cls(**kw)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        d = dataclasses.asdict(self)
        for k in ("radius_range", "box"):
            if d[k] is not None:
                d[k] = list(d[k])
        return d


def _g(v: float) -> str:
    """A float with 12 significant digits (a relative rounding below 1e-12)."""
    return f"{v:.12g}"


def _header(m: ContactModel, code: str, c: str) -> list[str]:
    """Comment lines (prefix ``c``) common to every code: target, convention, packing, date."""
    conv = m.convention or ("3d" if m.dim == 3 else "unknown")
    target = (f"E = {_g(m.E)} Pa, nu = {m.nu if m.nu is not None else '-'}" if m.E is not None
              else "no target recorded (stiffnesses given directly)")
    what = "2D, discs of unit thickness (1 m)" if m.dim == 2 else "3D, spheres"
    lines = [f"stiffcal calibrated linear contact model for {code}",
             f"target: {target} ({conv} convention; {what})",
             f"Kn = {_g(m.kn)} N/m, Ks = {_g(m.ks)} N/m (Ks/Kn = {m.ks / m.kn:.4g}), friction {_g(m.friction)}, "
             f"walls frictionless with Kn_wall = {_g(m.kw)} N/m, local damping {_g(m.damping)}",
             f"packing: {m.packing or 'none recorded'}"
             + (f" (converted from {m.packing_source})" if m.packing_source and m.packing_source != m.packing else "")
             + (f"; run: {m.source}" if m.source else ""),
             f"date: {m.date or 'unknown'}; units: SI (N, m, kg, s)"]
    if m.dim == 2:
        lines += ["2D: Kn, Ks are per unit thickness. A code dividing its 2D stresses by a disc thickness t (m)",
                  "    must use Kn*t/(1 m) and Ks*t/(1 m); E and nu are then unchanged."]
    return [f"{c} {s}" for s in lines]


def _walls(m: ContactModel, fmt: Callable[[str, str, str], str]) -> list[str]:
    """One wall command per axis from ``fmt(axis, lo, hi)``; positions from the box or variables."""
    out = []
    for a, name in enumerate("xyz"[: m.dim]):
        lo, hi = ((_g(m.box[2 * a]), _g(m.box[2 * a + 1])) if m.box is not None
                  else (f"${{{name}lo}}", f"${{{name}hi}}"))
        out.append(fmt(name, lo, hi))
    return out


def to_lammps(model: Mapping[str, Any] | ContactModel) -> str:
    """LAMMPS input lines: ``pair_style granular`` (hooke + linear_history) and frictionless walls.

    ``pair_coeff * * hooke Kn eta_n0 tangential linear_history Ks x_gamma_t mu damping
    mass_velocity`` gives ``Fn = Kn * overlap`` and a history spring Ks capped at ``mu * Fn``
    (LAMMPS doc, pair_granular); the dashpots (eta_n0, x_gamma_t) are 0. Walls: ``fix
    wall/gran granular hooke Kw 0 tangential linear_nohistory 0 0`` per axis (the ``granular``
    wall style is used because the ``hooke`` wall style mis-scaled its tangential force in
    LAMMPS versions 28Mar23-Jun26).
    """
    m = ContactModel.from_mapping(model)
    lines = _header(m, "LAMMPS (units si, pair_style granular)", "#")
    lines += ["# contact dashpots are off (eta_n0 = 0): stiffcal's local damping has no LAMMPS counterpart;",
              "#   dissipate with fix viscous or a non-zero eta_n0, neither changes the static stiffness",
              "# needs: atom_style sphere, comm_modify vel yes" + (", and in 2D: dimension 2, fix enforce2d"
                                                                     if m.dim == 2 else "")]
    if m.box is None:
        lines.append("# define the wall positions: variable xlo equal ... (xhi, ylo, yhi" +
                     (", zlo, zhi" if m.dim == 3 else "") + ")")
    lines += ["pair_style granular",
              f"pair_coeff * * hooke {_g(m.kn)} 0.0 tangential linear_history {_g(m.ks)} 0.0 {_g(m.friction)} "
              "damping mass_velocity"]
    lines += _walls(m, lambda a, lo, hi: f"fix stiffcal_wall_{a} all wall/gran granular hooke {_g(m.kw)} 0.0 "
                    f"tangential linear_nohistory 0.0 0.0 damping mass_velocity {a}plane {lo} {hi}")
    return "\n".join(lines) + "\n"


def to_liggghts(model: Mapping[str, Any] | ContactModel) -> str:
    """LIGGGHTS input lines: ``pair_style gran model hooke/stiffness tangential history``.

    Material properties by atom type pair (``fix property/global ... peratomtypepair 2``): type 1
    is the particles, type 2 the walls (``primitive type 2``): ``kn`` = [Kn, Kw; Kw, Kw],
    ``kt`` = Ks, ``coefficientFriction`` = [mu, 0; 0, 0], damping ``gamman``, ``gammat`` = 0.
    """
    m = ContactModel.from_mapping(model)
    kn, kw, ks = _g(m.kn), _g(m.kw), _g(m.ks)
    lines = _header(m, "LIGGGHTS (pair_style gran hooke/stiffness)", "#")
    lines += ["# atom type 1: particles; type 2: the walls' material. Damping off (gamman = gammat = 0):",
              "#   stiffcal's local damping has no LIGGGHTS counterpart and does not change the stiffness",
              f"fix m1 all property/global kn peratomtypepair 2 {kn} {kw} {kw} {kw}",
              f"fix m2 all property/global kt peratomtypepair 2 {ks} {ks} {ks} {ks}",
              "fix m3 all property/global gamman peratomtypepair 2 0 0 0 0",
              "fix m4 all property/global gammat peratomtypepair 2 0 0 0 0",
              f"fix m5 all property/global coefficientFriction peratomtypepair 2 {_g(m.friction)} 0 0 0",
              "pair_style gran model hooke/stiffness tangential history",
              "pair_coeff * *"]
    if m.box is None:
        lines.append("# define the wall positions: variable xlo equal ... (xhi, ylo, yhi" +
                     (", zlo, zhi" if m.dim == 3 else "") + ")")
    for wall in _walls(m, lambda a, lo, hi: f"{a} {lo} {hi}"):
        a, lo, hi = wall.split()
        for side, pos in (("lo", lo), ("hi", hi)):
            lines.append(f"fix stiffcal_wall_{a}{side} all wall/gran model hooke/stiffness tangential history "
                         f"primitive type 2 {a}plane {pos}")
    return "\n".join(lines) + "\n"


def to_yade(model: Mapping[str, Any] | ContactModel) -> str:
    """YADE Python lines: ``FrictMat`` materials, ``Ip2_FrictMat_FrictMat_FrictPhys``, ``Law2``.

    YADE's ``Ip2_FrictMat_FrictMat_FrictPhys`` derives ``kn = 2 E1 r1 E2 r2 / (E1 r1 + E2 r2)``
    and ``ks = kn * poisson`` from each material's ``young``, ``poisson`` (a ks/kn ratio, not
    Poisson's ratio) and the radii (a wall counts with the sphere's radius): for equal radii r,
    ``kn = young * r``. A constant Kn for any size distribution is set instead through the
    functor's ``kn``/``ks`` MatchMakers (``algo='val'``), with the walls matched to Kw; ``young =
    Kn / r_median`` is still given because YADE's ``PWaveTimeStep`` reads it.
    """
    m = ContactModel.from_mapping(model)
    lines = _header(m, "YADE (FrictMat, Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom_FrictPhys_CundallStrack)", "#")
    r = m.radius
    lines += ["# YADE's default kn = 2*E1*r1*E2*r2/(E1*r1 + E2*r2) (= young*r for equal radii r) would make Kn",
              "#   depend on the radii" + (" of this polydisperse packing" if m.polydisperse else "") +
              "; the MatchMakers below set Kn, Ks constant for every pair (walls: Kn_wall).",
              "# 'poisson' of FrictMat is YADE's ks/kn ratio, not Poisson's ratio.",
              "from math import atan"]
    if m.dim == 2:
        lines += ["THICKNESS = 1.0  # m: the out-of-plane thickness your 2D stresses divide by (see above)"]
        scale = " * THICKNESS"
    else:
        scale = ""
    lines += [f"KN, KS, KN_WALL = {_g(m.kn)}{scale}, {_g(m.ks)}{scale}, {_g(m.kw)}{scale}  # N/m",
              f"MU, DAMPING = {_g(m.friction)}, {_g(m.damping)}",
              f"R_MEDIAN = {_g(r) if r else 'None  # set: median radius of your spheres, m'}"
              + ("  # m, median radius of the calibration packing" if r else ""),
              f"DENSITY = {_g(m.density) if m.density else 2650.0}  # kg/m^3",
              "particles = O.materials.append(FrictMat(young=KN / R_MEDIAN, poisson=KS / KN, "
              "frictionAngle=atan(MU), density=DENSITY, label='stiffcal_particles'))",
              "walls = O.materials.append(FrictMat(young=KN_WALL / R_MEDIAN, poisson=KS / KN, frictionAngle=0.0, "
              "density=DENSITY, label='stiffcal_walls'))  # frictionless walls (friction = min of the two)",
              "stiffcal_ip2 = Ip2_FrictMat_FrictMat_FrictPhys(",
              "    kn=MatchMaker(matches=((particles, walls, KN_WALL),), algo='val', val=KN),",
              "    ks=MatchMaker(matches=((particles, walls, KS),), algo='val', val=KS))",
              "# in O.engines: InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],",
              "#     [stiffcal_ip2], [Law2_ScGeom_FrictPhys_CundallStrack()]), ..., NewtonIntegrator(damping=DAMPING)",
              "# (NewtonIntegrator's damping is the same local non-viscous damping as stiffcal's)"]
    return "\n".join(lines) + "\n"


def to_pfc(model: Mapping[str, Any] | ContactModel) -> str:
    """PFC (Itasca) commands: the linear model's ``kn``, ``ks``, ``fric`` and ``ball attribute damp``.

    The properties are exact for any size distribution. PFC's deformability method (``kn = A
    E*/L``, ``ks = kn / kratio``; A = 2 r t in 2D with t = 1, pi r^2 in 3D, r = min(R1, R2);
    L = R1 + R2 ball-ball, L = R ball-facet) maps exactly only for ball-ball contacts of a
    monodisperse packing: ``emod = Kn`` (2D) or ``2 Kn / (pi r)`` (3D), ``kratio = Kn / Ks``;
    it then gives ball-facet contacts ``2 Kn`` instead of Kw. It is written as a comment.
    """
    m = ContactModel.from_mapping(model)
    lines = _header(m, "PFC (linear contact model; PFC 6/7 command syntax)", ";")
    kn, ks, kw = _g(m.kn), _g(m.ks), _g(m.kw)
    lines += [f"contact cmat default type ball-ball model linear property kn {kn} ks {ks} fric {_g(m.friction)}",
              f"contact cmat default type ball-facet model linear property kn {kw} ks 0.0 fric 0.0",
              "; contacts that already exist keep their properties; update them too:",
              f"contact property kn {kn} ks {ks} fric {_g(m.friction)} range contact type 'ball-ball'",
              f"contact property kn {kw} ks 0.0 fric 0.0 range contact type 'ball-facet'",
              f"ball attribute damp {_g(m.damping)}  ; PFC's local damping is stiffcal's"]
    if m.density:
        lines.append(f"ball attribute density {_g(m.density)}")
    lines += ["; PFC's deformability method: kn = A E*/L, ks = kn/kratio, A = 2 r t (2D, t = 1) or pi r^2 (3D),",
              ";   r = min(R1, R2), L = R1 + R2 (ball-ball) or R (ball-facet): exact only for the ball-ball contacts",
              ";   of a monodisperse packing:"]
    if m.dim == 2:
        emod = _g(m.kn)
    elif m.radius:
        emod = _g(2.0 * m.kn / (math.pi * m.radius))
    else:
        emod = None
    if m.ks > 0 and emod is not None:
        exact = "" if m.polydisperse is False else " -- NOT exact: " + (
            "this packing is polydisperse" if m.polydisperse else "its radii are unknown")
        lines += [f";   contact cmat default type ball-ball model linear method deformability emod {emod} "
                  f"kratio {m.kn / m.ks:.10g} property fric {_g(m.friction)}{exact}",
                  f";   (it would give ball-facet contacts kn = 2 Kn = {_g(2 * m.kn)} N/m; keep the ball-facet line above)"]
    else:
        lines.append(";   (needs the median radius and Ks > 0; not written)")
    return "\n".join(lines) + "\n"


def to_json(model: Mapping[str, Any] | ContactModel) -> str:
    """The model as one JSON object (every :class:`ContactModel` field, plus units)."""
    m = ContactModel.from_mapping(model)
    d = m.as_dict()
    d["kw"] = m.kw
    d["units"] = {"kn": "N/m", "ks": "N/m", "wall_kn": "N/m", "E": "Pa", "radius": "m", "density": "kg/m^3",
                  "box": "m"}
    d["per_unit_thickness"] = m.dim == 2
    return json.dumps(d, indent=2) + "\n"


#: Writers by ``--to`` name.
WRITERS: dict[str, Callable[[Any], str]] = {
    "lammps": to_lammps, "liggghts": to_liggghts, "yade": to_yade, "pfc": to_pfc, "json": to_json}

#: File extension of each target's text (``calibrate --to`` writes ``contact_model.<ext>``).
EXTENSIONS: dict[str, str] = {"lammps": "lammps", "liggghts": "liggghts", "yade": "py", "pfc": "p3dat",
                              "json": "json"}


def export_text(model: Mapping[str, Any] | ContactModel, to: str) -> str:
    """The model written for code ``to`` (a key of :data:`WRITERS`)."""
    if to not in WRITERS:
        raise CalibError(f"--to = {to!r} is unknown; valid: {', '.join(WRITERS)}")
    return WRITERS[to](model)
