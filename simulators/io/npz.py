"""stiffcal's own packing file: the whole state in one compressed ``.npz``.

Arrays: ``positions``, ``radii``, ``box``, ``velocities``, ``spins``, ``contact_pairs``,
``contact_shear`` (see :class:`~simulators.packing.Packing` for shapes and units), ``stress``,
``material`` = ``[kn, ks, friction, density, damping, wall_kn or NaN]`` and ``meta`` (JSON text),
plus ``format_version``. Written atomically, to exactly the name given (``numpy.savez`` would
append ``.npz`` to a bare path; writing to an open file avoids that).
"""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np

from ..errors import PackingFileError, SetupError
from ..packing import Material, Packing, numeric_array
from ..reading import input_path, open_regular
from ..resources import check_memory
from ._files import atomic_open

#: Version of the layout :func:`write_npz` writes (the ``format_version`` member).
FORMAT_VERSION = 1

#: First bytes of every zip archive, hence of every ``.npz``.
MAGIC = b"PK\x03\x04"


def write_npz(packing: Packing, path: str | os.PathLike) -> str:
    """Write ``packing`` to ``path`` (exactly that name); return the path written."""
    p = os.fspath(path)
    m = packing.material
    with atomic_open(p, "wb") as fh:
        np.savez_compressed(
            fh,
            format_version=np.int64(FORMAT_VERSION),
            positions=packing.positions, radii=packing.radii, box=packing.box,
            velocities=packing.velocities, spins=packing.spins,
            contact_pairs=packing.contact_pairs, contact_shear=packing.contact_shear,
            stress=np.float64(packing.stress),
            material=np.array([m.kn, m.ks, m.friction, m.density, m.damping,
                               np.nan if m.wall_kn is None else m.wall_kn]),
            meta=np.array(json.dumps(packing.meta, default=str)),
        )
    return p


#: Memory per byte of a ``.npz``'s uncompressed members while it is read and checked (the arrays,
#: their float64 copies in :class:`Packing`), bytes: a bound; measured 2.07 (tracemalloc peak of
#: ``load_packing``, 40 000 discs, 1.9 MB uncompressed).
NPZ_EXPANSION = 3.0


def read_npz(path: str | os.PathLike) -> Packing:
    """Read a packing written by :func:`write_npz`.

    The file must be a regular file; the uncompressed size its zip directory declares is checked
    against the available memory before any array is read (a zip bomb is refused, not inflated).
    Every array then goes through :class:`Packing`'s checks, ``material`` must be 6 numbers,
    ``stress`` one number and ``meta`` a JSON object.

    Raises
    ------
    PackingFileError
        If the file is missing, not an ``.npz`` packing, or its arrays are inconsistent; the
        message names the file and the array.
    """
    p = input_path(path, "packing file", PackingFileError)
    fh, size = open_regular(p, "packing file", error=PackingFileError)
    with fh:
        try:
            with zipfile.ZipFile(fh) as zf:
                inflated = sum(max(int(i.file_size), 0) for i in zf.infolist())
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
            raise PackingFileError(f"packing file {p!r} is not a readable .npz packing ({exc})") from None
        try:
            check_memory(f"reading packing file {p!r} ({inflated} bytes uncompressed)", NPZ_EXPANSION * inflated)
        except SetupError as exc:
            raise PackingFileError(str(exc)) from None
        fh.seek(0)
        try:
            with np.load(fh, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:  # zipfile/format errors, pickled object arrays
            raise PackingFileError(f"packing file {p!r} is not a readable .npz packing ({exc})") from None
    required = ("positions", "radii", "box", "material")
    missing = [k for k in required if k not in data]
    if missing:
        raise PackingFileError(f"packing file {p!r} lacks {', '.join(missing)}; write it with simulators.io.write_npz")
    try:
        mat = numeric_array("material", data["material"]).reshape(-1)
        if mat.size != 6:
            raise SetupError(f"'material' has {mat.size} values; expected 6 (kn, ks, friction, density, damping, "
                             "wall_kn or NaN)")
        material = Material(kn=float(mat[0]), ks=float(mat[1]), friction=float(mat[2]),
                            density=float(mat[3]), damping=float(mat[4]),
                            wall_kn=None if np.isnan(mat[5]) else float(mat[5]))
        stress = numeric_array("stress", data.get("stress", 0.0))
        if stress.size != 1:
            raise SetupError(f"'stress' holds {stress.size} values; expected one number, Pa")
        meta = _meta(data.get("meta"))
        return Packing(positions=data["positions"], radii=data["radii"], box=data["box"],
                       material=material, stress=float(stress.reshape(-1)[0]),
                       velocities=data.get("velocities"), spins=data.get("spins"),
                       contact_pairs=data.get("contact_pairs"), contact_shear=data.get("contact_shear"),
                       meta=meta)
    except SetupError as exc:
        raise PackingFileError(f"packing file {p!r} holds an invalid packing: {exc}") from None


def _meta(value) -> dict:
    """``meta`` of a ``.npz``: JSON text of an object, or absent."""
    if value is None:
        return {}
    arr = np.asarray(value)
    if arr.shape != () or arr.dtype.kind not in "US":
        raise SetupError(f"'meta' must be JSON text, got an array of shape {arr.shape} and dtype {arr.dtype}")
    try:
        meta = json.loads(str(arr))
    except (ValueError, RecursionError) as exc:  # RecursionError: nesting deeper than the parser goes
        raise SetupError(f"'meta' is not valid JSON ({type(exc).__name__}: {str(exc)[:80]})") from None
    if not isinstance(meta, dict):
        raise SetupError(f"'meta' must be a JSON object, got {type(meta).__name__} {json.dumps(meta)[:40]}")
    return meta
