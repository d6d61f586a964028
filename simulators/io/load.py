"""One reader for every command: detect a packing file's format from its content and load it.

Detection looks at the bytes, not the name: a zip archive (``PK\\x03\\x04``) is our ``.npz``; a
text file starting with ``ITEM: TIMESTEP`` is a LAMMPS dump, with ``#format x_y_z_r`` a YADE
export, with ``N atoms`` or ``xlo xhi`` among its first header lines a LAMMPS data file, with a
comma-separated header naming x, y and radius a PFC ball CSV; any other text is read as
stiffcal's ``x y [z] r`` columns.
"""

from __future__ import annotations

import hashlib
import os
import re
from typing import Any, Callable

from ..errors import PackingFileError, SetupError
from ..packing import Material, Packing
from ..reading import input_path, open_regular
from ._files import read_lines
from .assemble import RawParticles, assemble, check_particles
from .lammps import read_lammps_data, read_lammps_dump, write_lammps_data
from .npz import MAGIC, read_npz, write_npz
from .text import pfc_columns, read_pfc_csv, read_text, read_yade, write_text_packing
from .vtk import write_vtk

#: Readers of the foreign formats, by the name :func:`detect_format` returns.
READERS: dict[str, Callable[[str], RawParticles]] = {
    "text": read_text,
    "yade": read_yade,
    "pfc-csv": read_pfc_csv,
    "lammps-data": read_lammps_data,
    "lammps-dump": read_lammps_dump,
}

#: Writers by format name; each returns the path(s) it wrote.
WRITERS: dict[str, Callable[[Packing, str], Any]] = {
    "npz": write_npz,
    "text": write_text_packing,
    "lammps-data": write_lammps_data,
    "vtk": write_vtk,
}

_ATOMS = re.compile(r"^\d+\s+atoms$")


def detect_format(path: str | os.PathLike) -> str:
    """Name of the format of ``path``: ``npz`` or a key of :data:`READERS` (module docstring).

    Raises
    ------
    PackingFileError
        If the file does not exist, is a directory or is not text.
    """
    p = input_path(path, "packing file", PackingFileError)
    fh, _ = open_regular(p, "packing file", error=PackingFileError)
    with fh:
        if fh.read(4) == MAGIC:
            return "npz"
    lines = [s.strip() for s in read_lines(p)[:200]]
    content = [s for s in lines if s]
    if not content:
        raise PackingFileError(f"packing file {p!r} is empty")
    if content[0] == "ITEM: TIMESTEP":
        return "lammps-dump"
    if content[0].lower().startswith("#format"):
        return "yade"
    for s in lines[1:60]:
        body = s.split("#", 1)[0].strip()
        if _ATOMS.match(body) or body.endswith("xlo xhi"):
            return "lammps-data"
    first = next((s for s in content if not s.startswith("#")), "")
    cols = pfc_columns(first) if "," in first else {}
    if {"x", "y"} <= cols.keys() and ({"radius", "diameter"} & cols.keys()):
        return "pfc-csv"
    return "text"


def load_packing(path: str | os.PathLike, *, box: Any = None, stress: float | None = None,
                 material: Material | None = None, dim: int | None = None) -> Packing:
    """Read a packing in any supported format (detected from the content).

    Parameters
    ----------
    path : str or PathLike
    box : sequence of 4 or 6 floats or array (dim, 2), optional
        Wall positions ``xlo, xhi, ylo, yhi[, zlo, zhi]``, m. Needed for formats without a box
        (YADE, PFC CSV, text without ``# box``); overrides the box a file states. Not allowed
        for ``.npz``, which holds its own walls.
    stress : float, optional
        Confining stress of an imported packing, Pa (default 0: unknown). A ``.npz`` keeps its own.
    material : Material, optional
        Contact model of an imported packing (default: estimated, see
        :mod:`simulators.io.assemble`). A ``.npz`` keeps its own.
    dim : int, optional
        2 or 3: required dimension, or how to read a LAMMPS/PFC file with equal z (default: 2).

    Returns
    -------
    Packing
        ``meta["format"]`` names the format read, ``meta["source"]`` the absolute path
        (imported packings).

    Raises
    ------
    PackingFileError
        A malformed file or a failed check; the message names the file and the line.
    SetupError
        A bad argument (box count, dim, ``box`` with a ``.npz``).
    """
    p = input_path(path, "packing file", PackingFileError)
    fmt = detect_format(p)
    if fmt != "npz" and p.lower().endswith(".npz"):
        raise PackingFileError(f"packing file {p!r} is not a readable .npz packing (it is not a zip archive)")
    if fmt != "npz":
        return assemble(READERS[fmt](p), box=box, stress=stress, material=material, dim=dim)
    if box is not None:
        raise SetupError(f"--box is only for packing files without walls; {p!r} is a .npz packing that "
                         "holds its own box")
    packing = read_npz(p)
    if dim is not None and dim != packing.dim:
        raise SetupError(f"packing {p!r} is {packing.dim}D but dim = {dim}")
    check_particles(p, packing.positions, packing.radii, packing.box, "from the file")
    return packing


def write_packing(packing: Packing, path: str | os.PathLike, fmt: str = "npz") -> tuple[str, ...]:
    """Write ``packing`` to ``path`` in ``fmt`` (a key of :data:`WRITERS`), atomically.

    Returns
    -------
    tuple of str
        The paths written (two for ``vtk``: particles and contacts; ``path`` is then the stem).
    """
    if fmt not in WRITERS:
        raise SetupError(f"packing format {fmt!r} cannot be written; valid: {', '.join(WRITERS)}")
    out = WRITERS[fmt](packing, os.fspath(path))
    return tuple(out) if isinstance(out, tuple) else (out,)


def packing_digest(path: str | os.PathLike) -> str:
    """SHA-256 of the file's bytes (hex): a run directory stores it to refuse a changed packing."""
    h = hashlib.sha256()
    p = input_path(path, "packing file", PackingFileError)
    fh, _ = open_regular(p, "packing file", error=PackingFileError)
    try:
        with fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise PackingFileError(f"cannot read packing file {p!r}: {exc.strerror or exc}") from None
    return h.hexdigest()
