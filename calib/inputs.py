"""What a packing file named in the settings decides: its dimension, and its confining stress.

One rule for the command line (``stiffcal calibrate --packing``) and the Python API
(:func:`calib.api.settings`): a stiffcal ``.npz`` carries the stress it was compacted to, so
``stress`` defaults to it; a packing made by another code (LAMMPS, YADE, PFC, text) carries
none, so ``stress`` must be given, as ``stiffcal test`` and ``pack --from`` require. The
dimension defaults to the file's.
"""

from __future__ import annotations

import os

from .errors import CalibError


def packing_file_settings(over: dict, stress_name: str = "stress") -> dict:
    """``over`` with ``packing`` absolute and ``dim`` / ``stress`` taken from the file where not given.

    Parameters
    ----------
    over : dict
        Settings given so far (``packing``, ``box``, ``stress``, ``dim`` are read).
    stress_name : str
        How a refusal names the stress (``--stress`` on the command line).

    Raises
    ------
    CalibError
        An imported packing without a stress; SetupError for a file that cannot be read.
    """
    path = over.get("packing")
    if not path:
        return over
    from simulators.io import detect_format, load_packing
    from simulators.io.assemble import FORMAT_NAMES

    if not isinstance(path, (str, os.PathLike)):
        raise CalibError(f"packing = {path!r} must be the path of a packing file")
    fmt = detect_format(os.fspath(path))
    if fmt != "npz" and over.get("stress") is None:
        raise CalibError(f"the {FORMAT_NAMES[fmt]} packing {os.fspath(path)!r} needs {stress_name} (the confining "
                         "stress it is held at, Pa): a file made by another code does not record it")
    pk = load_packing(path, box=over.get("box"), stress=over.get("stress"), dim=over.get("dim"))
    out = dict(over, packing=os.path.abspath(path))
    if out.get("dim") is None:
        out["dim"] = pk.dim
    if out.get("stress") is None and pk.stress > 0:
        out["stress"] = pk.stress  # a .npz's own confining stress
    return out
