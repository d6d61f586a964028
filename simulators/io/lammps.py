"""LAMMPS packings: data files (``atom_style sphere``) in and out, dump files in.

Data file (LAMMPS ``read_data``; the first line is a title, header keywords such as
``N atoms`` and ``xlo xhi`` follow, then sections)::

    <title>
    N atoms
    1 atom types
    xlo xhi / ylo yhi / zlo zhi        (box, m; LAMMPS default -0.5 0.5 when absent)
    Atoms # sphere
    <blank>
    atom-ID atom-type diameter density x y z [ix iy iz]
    Velocities
    <blank>
    atom-ID vx vy vz wx wy wz

Only orthogonal boxes and ``atom_style sphere`` lines are read (an ``Atoms # <style>`` comment
naming another style is an error); other sections (Masses, Pair Coeffs...) are skipped; atoms
are sorted by ID. The box is the LAMMPS simulation box: when the walls sit elsewhere, pass the
box explicitly.

2D (``dimension 2``): LAMMPS keeps z = 0 and a z box straddling 0. :func:`write_lammps_data`
writes z = 0 with ``zlo zhi = -0.5 0.5`` (the LAMMPS default) and our 2D density; read it with
``dimension 2``, ``boundary f f p``, then ``set type 1 density/disc RHO`` (``read_data`` gives
particles sphere masses), ``fix nve/sphere disc`` and ``fix enforce2d``. Forces in LAMMPS 2D
are per unit depth, as ours are per unit thickness. On reading, a file whose z are all equal is
2D (see :mod:`simulators.io.assemble`).

Dump (``dump custom``): ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS``
(three ``lo hi`` lines), ``ITEM: ATOMS <columns>``; the columns may come in any order and must
include ``x y [z]`` (or the unwrapped ``xu``, or the scaled ``xs``) and ``radius`` or
``diameter``; ``id``, ``vx vy vz`` and ``omegax omegay omegaz`` are used when present. The last
snapshot of the file is read.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import PackingFileError
from ..packing import Packing
from ._files import atomic_open, line_error, parse_floats, read_lines
from .assemble import RawParticles

_HEADER_COUNT = re.compile(r"^(\S+)\s+([a-z][a-z /]*)$")
_HEADER_PAIR = re.compile(r"^(\S+)\s+(\S+)\s+([xyz])lo\s+[xyz]hi$")
_SPHERE_FIELDS = "'atom-ID atom-type diameter density x y z' (atom_style sphere) [+ 3 image flags]"


def _strip(line: str) -> tuple[str, str]:
    """``(content, comment)`` of a data-file line."""
    body, _, comment = line.partition("#")
    return body.strip(), comment.strip()


def _is_number(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def read_lammps_data(path: str) -> RawParticles:
    """Read a LAMMPS data file with an ``atom_style sphere`` Atoms section (module docstring)."""
    lines = read_lines(path)
    natoms, box = None, np.array([[-0.5, 0.5]] * 3)
    k = 1  # line 1 is the title
    while k < len(lines):
        body, _ = _strip(lines[k])
        if not body:
            k += 1
            continue
        m = _HEADER_PAIR.match(body)
        if m:
            lo, hi = parse_floats(path, k + 1, [m.group(1), m.group(2)], f"'lo hi {m.group(3)}lo {m.group(3)}hi'")
            box["xyz".index(m.group(3))] = (lo, hi)
        elif body.endswith("xy xz yz"):
            tilt = parse_floats(path, k + 1, body.split()[:3], "'xy xz yz' tilt factors")
            if any(tilt):
                raise line_error(path, k + 1, "an orthogonal box (tilt factors 0 0 0)", body)
        elif body.split()[-1] in ("avec", "bvec", "cvec", "origin"):
            raise line_error(path, k + 1, "an orthogonal box (xlo xhi, ylo yhi, zlo zhi)", body)
        elif (m := _HEADER_COUNT.match(body)) and _is_number(m.group(1)):
            if m.group(2) == "atoms":
                natoms = _count(path, k + 1, m.group(1), "an integer count 'N atoms' (N >= 0)", body)
        else:
            break  # the first section keyword
        k += 1
    if natoms is None:
        raise PackingFileError(f"{path}: no 'N atoms' line in the header of this LAMMPS data file")
    atoms, vel, atoms_line = {}, {}, None
    section = None
    while k < len(lines):
        body, comment = _strip(lines[k])
        if not body:
            k += 1
            continue
        first = body.split()[0]
        if not _is_number(first):
            section = body
            if section == "Atoms":
                atoms_line = k + 1
                if comment and comment.split()[0] != "sphere":
                    raise line_error(path, k + 1, "'Atoms # sphere' (atom_style sphere)", lines[k])
            k += 2  # LAMMPS skips the line after a section keyword
            continue
        tokens = body.split()
        if section == "Atoms":
            if len(tokens) not in (7, 10):
                raise line_error(path, k + 1, _SPHERE_FIELDS, body)
            vals = parse_floats(path, k + 1, tokens[2:7], "numbers 'diameter density x y z'")
            atoms[_atom_id(path, k + 1, tokens[0])] = (vals, k + 1)
        elif section == "Velocities":
            if len(tokens) != 7:
                raise line_error(path, k + 1, "7 values 'atom-ID vx vy vz wx wy wz' (atom_style sphere)", body)
            vel[_atom_id(path, k + 1, tokens[0])] = parse_floats(path, k + 1, tokens[1:], "velocities")
        k += 1
    if atoms_line is None:
        raise PackingFileError(f"{path}: no Atoms section in this LAMMPS data file")
    if len(atoms) != natoms:
        raise PackingFileError(f"{path}: the header declares {natoms} atoms but the Atoms section (line "
                               f"{atoms_line}) has {len(atoms)}")
    ids = sorted(atoms)
    arr = np.array([atoms[i][0] for i in ids]).reshape(-1, 5)
    velocities = spins = None
    if vel:
        missing = [i for i in ids if i not in vel]
        if missing:
            raise PackingFileError(f"{path}: the Velocities section lacks atom {missing[0]}")
        v = np.array([vel[i] for i in ids])
        velocities, spins = v[:, :3], v[:, 3:]
    return RawParticles(fmt="lammps-data", path=path, positions=arr[:, 2:5], radii=0.5 * arr[:, 0],
                        lines=np.array([atoms[i][1] for i in ids]), box=box, density=arr[:, 1],
                        velocities=velocities, spins=spins)


def _count(path: str, lineno: int, token: str, expected: str, shown: str | None = None) -> int:
    """A non-negative integer count on a header line, or :func:`line_error` naming the line."""
    try:
        n = int(token)
    except ValueError:
        n = -1
    if n < 0:
        raise line_error(path, lineno, expected, token if shown is None else shown)
    return n


def _atom_id(path: str, lineno: int, token: str) -> int:
    try:
        return int(token)
    except ValueError:
        raise line_error(path, lineno, "an integer atom-ID first", token) from None


def read_lammps_dump(path: str) -> RawParticles:
    """Read the last snapshot of a LAMMPS ``dump custom`` file (module docstring)."""
    lines = read_lines(path)
    starts = [k for k, s in enumerate(lines) if s.strip() == "ITEM: TIMESTEP"]
    if not starts:
        raise line_error(path, 1, "'ITEM: TIMESTEP' (a LAMMPS dump)", lines[0] if lines else "")
    k = starts[-1] + 2
    n, box, cols = None, None, None
    while k < len(lines):
        s = lines[k].strip()
        if s.startswith("ITEM: NUMBER OF ATOMS"):
            text = lines[k + 1] if k + 1 < len(lines) else ""
            n = _count(path, k + 2, text.strip(), "the number of atoms (an integer >= 0)")
            k += 2
        elif s.startswith("ITEM: BOX BOUNDS"):
            if "xy" in s.split():
                raise line_error(path, k + 1, "an orthogonal box ('ITEM: BOX BOUNDS' without xy xz yz)", s)
            rows = []
            for a in range(3):
                text = lines[k + 1 + a] if k + 1 + a < len(lines) else ""
                vals = parse_floats(path, k + 2 + a, text.split(), "'lo hi' box bounds")
                if len(vals) != 2:
                    raise line_error(path, k + 2 + a, "two numbers 'lo hi'", text)
                rows.append(vals)
            box = np.array(rows)
            k += 4
        elif s.startswith("ITEM: ATOMS"):
            cols = s.split()[2:]
            k += 1
            break
        elif s.startswith("ITEM:"):
            k += 2  # ITEM: UNITS / TIME and their value
        else:
            raise line_error(path, k + 1, "an 'ITEM:' line", s)
    if n is None or box is None or cols is None:
        missing = [name for name, v in (("NUMBER OF ATOMS", n), ("BOX BOUNDS", box), ("ATOMS", cols)) if v is None]
        raise PackingFileError(f"{path}: the last snapshot (line {starts[-1] + 1}) lacks 'ITEM: {missing[0]}'")
    index = {c: i for i, c in enumerate(cols)}
    axes, scaled = [], []
    for a in "xyz":
        name = next((c for c in (a, f"{a}u", f"{a}s", f"{a}su") if c in index), None)
        if name is None and a != "z":
            raise line_error(path, k, f"an '{a}' column in 'ITEM: ATOMS'", lines[k - 1])
        if name is not None:
            axes.append(index[name])
            scaled.append(name.endswith(("s", "su")) and name != a)
    rname = "radius" if "radius" in index else "diameter" if "diameter" in index else None
    if rname is None:
        raise line_error(path, k, "a 'radius' or 'diameter' column in 'ITEM: ATOMS'", lines[k - 1])
    if len(lines) < k + n:
        raise PackingFileError(f"{path}: the last snapshot declares {n} atoms but the file ends "
                               f"{len(lines) - k} lines after 'ITEM: ATOMS' (line {k})")
    data = np.empty((n, len(cols)))
    for m in range(n):
        text = lines[k + m]
        tokens = text.split()
        if len(tokens) != len(cols):
            raise line_error(path, k + m + 1, f"{len(cols)} values ({' '.join(cols)})", text)
        data[m] = parse_floats(path, k + m + 1, tokens, "numbers")
    order = np.argsort(data[:, index["id"]], kind="stable") if "id" in index else np.arange(n)
    data = data[order]
    x = data[:, axes]
    for j, s in enumerate(scaled):
        if s:
            x[:, j] = box[j, 0] + x[:, j] * (box[j, 1] - box[j, 0])
    r = data[:, index[rname]] * (0.5 if rname == "diameter" else 1.0)
    vel = data[:, [index[c] for c in ("vx", "vy", "vz")]] if {"vx", "vy", "vz"} <= index.keys() else None
    om = ("omegax", "omegay", "omegaz")
    spins = data[:, [index[c] for c in om]] if set(om) <= index.keys() else None
    if vel is not None and x.shape[1] == 2:
        vel = vel[:, :2]
    return RawParticles(fmt="lammps-dump", path=path, positions=x, radii=r, lines=k + 1 + order,
                        box=box[: x.shape[1]], velocities=vel, spins=spins)


def write_lammps_data(packing: Packing, path: str | os.PathLike) -> str:
    """Write ``packing`` as a LAMMPS data file (``atom_style sphere``, box = the walls).

    Atom IDs are 1..N in the packing's order, type 1; the Velocities section holds velocities
    and spins. 2D: z = 0, ``zlo zhi = -0.5 0.5`` (module docstring). Floats keep 17
    significant digits, so :func:`read_lammps_data` returns the same positions, radii and box.
    Returns the path written.
    """
    p = os.fspath(path)
    n, dim = packing.n, packing.dim
    x = np.zeros((n, 3))
    x[:, :dim] = packing.positions
    v = np.zeros((n, 3))
    v[:, :dim] = packing.velocities
    w = np.zeros((n, 3))
    if dim == 2:
        w[:, 2] = packing.spins[:, 0]
    else:
        w[:] = packing.spins
    box = np.array([[-0.5, 0.5]] * 3)
    box[:dim] = packing.box
    what = ("2D discs per unit thickness: dimension 2, z = 0" if dim == 2 else "3D spheres")
    with atomic_open(p) as fh:
        fh.write(f"LAMMPS data file (atom_style sphere, units si) written by stiffcal: {n} {what}\n")
        if dim == 2:
            fh.write("# read with: dimension 2 / boundary f f p / atom_style sphere / read_data FILE /\n"
                     "#   set type 1 density/disc RHO (read_data sets sphere masses) / fix ... nve/sphere disc /"
                     " fix ... enforce2d\n")
        fh.write(f"# walls (stiffcal box) at the box faces; density {packing.material.density:.17g} kg/m^3\n\n")
        fh.write(f"{n} atoms\n1 atom types\n\n")
        for a, name in enumerate("xyz"):
            fh.write(f"{box[a, 0]:.17g} {box[a, 1]:.17g} {name}lo {name}hi\n")
        ids = np.arange(1, n + 1)
        fh.write("\nAtoms # sphere\n\n")
        np.savetxt(fh, np.column_stack([ids, np.ones(n), 2.0 * packing.radii,
                                        np.full(n, packing.material.density), x]),
                   fmt=["%d", "%d"] + ["%.17g"] * 5)
        fh.write("\nVelocities\n\n")
        np.savetxt(fh, np.column_stack([ids, v, w]), fmt=["%d"] + ["%.17g"] * 6)
    return p
