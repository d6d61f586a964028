"""From what a reader found in a file to a checked :class:`~simulators.packing.Packing`.

Readers return :class:`RawParticles` (the file's own columns, line numbers kept); :func:`assemble`
decides the dimension, takes the box from the caller or the file, checks every particle and
builds the packing. The checks, each one line naming the file and the line:

* coordinates and radii are finite numbers, radii are positive;
* no two centres coincide (closer than 1e-6 times the larger radius:
  :func:`~simulators.contacts.coincident_centres`); such a pair has no contact normal, and a million
  identical points would otherwise exhaust memory in the overlap search);
* every centre lies inside the box (``lo <= x <= hi`` on every axis), so the walls contain the
  specimen;
* at least :data:`MIN_PARTICLES` particles: 3 discs or 4 spheres, the fewest that span the plane
  or the space (a column of two particles between walls has no lateral stiffness, and both
  small-strain tests need one).

Dimension rule: a file with ``x y r`` columns is 2D. A file with ``x y z`` (LAMMPS, PFC CSV with
a z column) is 2D when every z is equal -- LAMMPS writes ``z = 0`` for a ``dimension 2`` run --
and 3D otherwise; ``dim=3`` keeps a single layer of spheres 3D, ``dim=2`` on a file whose z
vary is an error. YADE files are always 3D.

Material: foreign files do not store the contact model. Unless ``material`` is given, the
particles' normal stiffness is estimated from the overlaps and the confining stress (see
:func:`kn_from_stress`), because the ``linear`` engine starts its re-equilibration from the
forces ``kn * overlap`` and a wrong ``kn`` there would distort the start. Without a stress (or
without overlaps) the placeholder ``kn = 1e8 N/m`` is used and logged. ``ks = kn / 2``. Every
engine re-equilibrates the packing at the test stiffnesses, so these only seed that step.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..contacts import MIN_CENTRE_SEPARATION, coincident_centres, overlapping_pairs
from ..errors import PackingFileError, SetupError, check_positive
from ..packing import Material, Packing

log = logging.getLogger(__name__)

#: The fewest particles a packing file may hold, per dimension.
MIN_PARTICLES = {2: 3, 3: 4}

#: Normal stiffness assumed for an imported packing whose stiffness cannot be estimated, N/m.
PLACEHOLDER_KN = 1.0e8

#: How messages name each format.
FORMAT_NAMES = {"npz": ".npz", "text": "text", "yade": "YADE", "pfc-csv": "PFC CSV", "lammps-data": "LAMMPS data",
                "lammps-dump": "LAMMPS dump"}

#: Density of imported particles when the file stores none, kg/m^3.
DEFAULT_DENSITY = 2650.0


@dataclass(frozen=True)
class RawParticles:
    """Particles as a reader found them, before any check.

    Attributes
    ----------
    fmt : str
        Format name (``"text"``, ``"yade"``, ``"pfc-csv"``, ``"lammps-data"``, ``"lammps-dump"``).
    path : str
        The file, as the user named it (used in messages).
    positions : ndarray, shape (N, k)
        Centres, m, with the file's k = 2 or 3 coordinates.
    radii : ndarray, shape (N,)
        Radii, m.
    lines : ndarray of int, shape (N,)
        1-based line number of each particle in the file.
    box : ndarray, shape (k, 2), or None
        Box ``(lo, hi)`` per axis if the file states one, m.
    density : ndarray, shape (N,), or None
        Per-particle density if the file has one, kg/m^3.
    velocities : ndarray, shape (N, k), or None
        Translational velocities, m/s.
    spins : ndarray, shape (N, 3), or None
        Angular velocities (x, y, z), rad/s.
    always_3d : bool
        The format holds spheres only (YADE).
    """

    fmt: str
    path: str
    positions: np.ndarray
    radii: np.ndarray
    lines: np.ndarray
    box: np.ndarray | None = None
    density: np.ndarray | None = None
    velocities: np.ndarray | None = None
    spins: np.ndarray | None = None
    always_3d: bool = False


def parse_box(box: Any, dim: int) -> np.ndarray:
    """``box`` given as ``(xlo, xhi, ylo, yhi[, zlo, zhi])`` or shape (dim, 2) -> array (dim, 2), m.

    Raises
    ------
    SetupError
        Wrong count, not numbers, or ``lo >= hi`` on an axis.
    """
    try:
        b = np.asarray(box, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SetupError(f"box = {box!r} must be {2 * dim} numbers xlo,xhi,ylo,yhi"
                         f"{',zlo,zhi' if dim == 3 else ''}") from None
    if b.size != 2 * dim:
        raise SetupError(f"box = {b.tolist()} has {b.size} numbers; a {dim}D packing needs {2 * dim} "
                         f"(xlo,xhi,ylo,yhi{',zlo,zhi' if dim == 3 else ''}, m)")
    b = b.reshape(dim, 2)
    if not np.all(np.isfinite(b)) or np.any(b[:, 1] <= b[:, 0]):
        raise SetupError(f"box = {b.reshape(-1).tolist()} must have finite lo < hi on every axis")
    return b


def kn_from_stress(positions: np.ndarray, radii: np.ndarray, box: np.ndarray, stress: float) -> float | None:
    """Normal stiffness that makes the overlaps carry an isotropic confining ``stress``.

    In static equilibrium the mean stress of the specimen is (compression positive)
    ``sigma V = sum_pp f |b| n (x) n + sum_pw f_w (r - d) n (x) n`` over particle-particle
    contacts (branch length ``|b|``) and particle-wall contacts (overlap ``d``; ``r - d`` is the
    distance from the centre to the wall, where the wall force acts). With ``f = kn d`` and walls
    as stiff as particles, the trace gives ``kn = dim * stress * V / (sum_pp d |b| + sum_pw d (r -
    d))``: exact for a packing in equilibrium under ``stress`` (V = box area per unit thickness in
    2D, volume in 3D).

    Parameters
    ----------
    positions : ndarray, shape (N, dim)
    radii : ndarray, shape (N,)
    box : ndarray, shape (dim, 2)
    stress : float
        Confining stress, Pa.

    Returns
    -------
    float or None
        ``kn`` in N/m (2D: per unit thickness), or None without overlaps or stress.
    """
    if not stress > 0:
        return None
    dim = positions.shape[1]
    i, j = overlapping_pairs(positions, radii)
    dist = np.linalg.norm(positions[j] - positions[i], axis=1)
    moment = float(np.sum((radii[i] + radii[j] - dist) * dist)) + float(np.sum(_wall_moments(positions, radii, box)))
    if moment <= 0:
        return None
    return dim * stress * float(np.prod(box[:, 1] - box[:, 0])) / moment


def _wall_moments(positions: np.ndarray, radii: np.ndarray, box: np.ndarray) -> np.ndarray:
    """``d (r - d)`` of every particle-wall overlap ``d > 0``, m^2, flattened."""
    out = []
    for a in range(positions.shape[1]):
        for d in (radii - (positions[:, a] - box[a, 0]), radii - (box[a, 1] - positions[:, a])):
            hit = d > 0
            out.append(d[hit] * (radii[hit] - d[hit]))
    return np.concatenate(out) if out else np.zeros(0)


def _decide_dim(raw: RawParticles, dim: int | None) -> int:
    k = raw.positions.shape[1]
    if dim is not None and dim not in (2, 3):
        raise SetupError(f"dim = {dim!r} is not supported; valid values are 2 and 3")
    if k == 2:
        if dim == 3:
            raise SetupError(f"{raw.path}: the file has x y columns only (a 2D packing) but dim = 3")
        return 2
    z = raw.positions[:, 2]
    flat = len(z) > 0 and bool(np.all(z == z[0]))
    if raw.always_3d:
        if dim == 2:
            raise SetupError(f"{raw.path}: a {FORMAT_NAMES[raw.fmt]} file holds spheres (3D); dim = 2 is not valid")
        return 3
    if dim is None:
        return 2 if flat else 3
    if dim == 2 and not flat:
        raise PackingFileError(f"{raw.path}: dim = 2 needs every z equal (a 2D LAMMPS file has z = 0); "
                               f"z ranges over [{z.min():.6g}, {z.max():.6g}]")
    return dim


def check_particles(path: str, x: np.ndarray, r: np.ndarray, box: np.ndarray, box_from: str,
                    lines: np.ndarray | None = None) -> None:
    """Raise :class:`PackingFileError` on the first failed check of the module docstring.

    Parameters
    ----------
    path : str
        File named in the message.
    x : ndarray, shape (N, dim)
    r : ndarray, shape (N,)
    box : ndarray, shape (dim, 2)
    box_from : str
        Where the box came from (``"from --box"``, ``"from the file"``), for the message.
    lines : ndarray of int, shape (N,), optional
        Line of each particle in the file, cited in the message when given.
    """
    dim = x.shape[1]
    n = len(r)

    def at(k: int) -> str:
        return f"{path}: line {lines[k]}: " if lines is not None else f"{path}: "

    if n < MIN_PARTICLES[dim]:
        raise PackingFileError(f"{path}: holds {n} particle{'s' * (n != 1)}; a {dim}D packing needs at "
                               f"least {MIN_PARTICLES[dim]}")
    bad = ~np.all(np.isfinite(x), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise PackingFileError(f"{at(k)}particle {k} has a NaN or infinite coordinate")
    bad = ~np.isfinite(r) | (r <= 0)
    if bad.any():
        k = int(np.argmax(bad))
        raise PackingFileError(f"{at(k)}radius {float(r[k])!r} of particle {k} is not in (0, inf)")
    hit = coincident_centres(x, r)
    if hit is not None:
        i, j, d = hit
        other = f" (line {lines[j]})" if lines is not None else ""
        gap = "the same centre" if d == 0 else f"centres {d:.3g} m apart"
        raise PackingFileError(f"{at(i)}particles {i} and {j}{other} have {gap}, closer than "
                               f"{MIN_CENTRE_SEPARATION:g} times the larger radius: coincident or nearly coincident particles "
                               "are not a packing")
    out = np.any((x < box[:, 0]) | (x > box[:, 1]), axis=1)
    if out.any():
        k = int(np.argmax(out))
        axes = "xyz"[:dim]
        where = ", ".join(f"{axes[a]} = {x[k, a]:.10g}" for a in range(dim))
        span = ", ".join(f"{axes[a]} [{box[a, 0]:.10g}, {box[a, 1]:.10g}]" for a in range(dim))
        raise PackingFileError(f"{at(k)}particle {k} at {where} lies outside the box {span} ({box_from}); "
                               f"{int(out.sum())} of {n} particles are outside")


def assemble(raw: RawParticles, *, box: Any = None, stress: float | None = None,
             material: Material | None = None, dim: int | None = None) -> Packing:
    """Check ``raw`` and build the packing (see the module docstring for the rules).

    Parameters
    ----------
    raw : RawParticles
    box : sequence of float or array (dim, 2), optional
        Wall positions, m; overrides a box stated in the file (a LAMMPS simulation box is often
        larger than the walls).
    stress : float, optional
        Confining stress the packing is held at, Pa; None leaves it 0 (unknown).
    material : Material, optional
        Contact model; default estimated (module docstring).
    dim : int, optional
        2 or 3; default from the file.

    Raises
    ------
    PackingFileError
        A check failed (the message names the line).
    SetupError
        A bad argument (box count, dim).
    """
    d = _decide_dim(raw, dim)
    x = np.asarray(raw.positions, float)[:, :d]
    r = np.asarray(raw.radii, float).reshape(-1)
    if box is not None:
        b, box_from = parse_box(box, d), "from --box"
    elif raw.box is not None:
        b, box_from = np.asarray(raw.box, float)[:d], "from the file"
        if np.any(b[:, 1] <= b[:, 0]):
            raise PackingFileError(f"{raw.path}: the box in the file {b.reshape(-1).tolist()} must have lo < hi "
                                   "on every axis; pass --box")
    else:
        raise PackingFileError(f"{raw.path}: a {FORMAT_NAMES[raw.fmt]} file holds no box; pass --box xmin,xmax,ymin,ymax"
                               f"{',zmin,zmax' if d == 3 else ''} (the wall positions, m)")
    check_particles(raw.path, x, r, b, box_from, raw.lines)
    s = 0.0 if stress is None else check_positive("stress", stress, allow_zero=True)
    meta: dict[str, Any] = {"source": os.path.abspath(raw.path), "format": raw.fmt}
    if material is None:
        density = DEFAULT_DENSITY
        if raw.density is not None:
            rho = np.asarray(raw.density, float)
            density = float(rho[0]) if np.all(rho == rho[0]) else float(np.sum(rho * r**d) / np.sum(r**d))
            if not (math.isfinite(density) and density > 0):
                raise PackingFileError(f"{raw.path}: the particle densities must be positive numbers")
        kn = kn_from_stress(x, r, b, s)
        if kn is None:
            kn = PLACEHOLDER_KN
            meta["kn_source"] = "placeholder"
            log.warning("%s: no %s to estimate the packing's contact stiffness from; using kn = %g N/m as "
                        "the starting point", raw.path, "overlaps" if s > 0 else "stress", kn)
        else:
            meta["kn_source"] = "estimated from the overlaps and the stress"
        material = Material(kn=kn, ks=0.5 * kn, density=density)
    vel = None if raw.velocities is None else np.asarray(raw.velocities, float)[:, :d]
    spins = None
    if raw.spins is not None:
        spins = np.asarray(raw.spins, float)[:, 2:3] if d == 2 else np.asarray(raw.spins, float)
    try:
        return Packing(positions=x, radii=r, box=b, material=material, stress=s, velocities=vel, spins=spins,
                       meta=meta)
    except SetupError as exc:
        raise PackingFileError(f"{raw.path}: {exc}") from None
