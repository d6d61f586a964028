"""The contact model of a finished ``stiffcal calibrate`` run directory (for ``stiffcal export``).

``result.json`` gives Kn, Ks and whether the run converged; ``config.json`` the target, the test
friction and damping and the packing; the packing itself (the one named in the settings, else
the run's ``packing.npz``) the median radius, radius range, density and walls.
"""

from __future__ import annotations

import os
from datetime import datetime, timezone

from .errors import RunDirectoryError
from .records import checked_result, read_json_object, stored_settings
from .export import ContactModel


def model_from_run(run_dir: str | os.PathLike) -> ContactModel:
    """The contact model of a finished, converged ``stiffcal calibrate`` run directory.

    Reads ``result.json`` (Kn, Ks, convergence), ``config.json`` (target, friction, damping, the
    packing) and the packing (median radius, radius range, density, walls).

    Raises
    ------
    RunDirectoryError
        No such directory, no ``result.json`` (unfinished run), an unreadable file, or a run
        that did not converge.
    """
    d = os.fspath(run_dir)
    if not os.path.isdir(d):
        raise RunDirectoryError(f"run directory {d!r} does not exist")
    res_file, cfg_file = os.path.join(d, "result.json"), os.path.join(d, "config.json")
    if not os.path.exists(res_file):
        what = ("has not finished; continue it with stiffcal calibrate --resume " + d
                if os.path.exists(cfg_file) else "is not a stiffcal run directory")
        raise RunDirectoryError(f"{d!r} has no result.json: the run {what}")
    if not os.path.exists(cfg_file):
        raise RunDirectoryError(f"{d!r} has result.json but no config.json: the run's dimension, friction, damping "
                                "and target are unknown, and an export would guess them; restore config.json")
    res = checked_result(read_json_object(res_file, "result file"), res_file)
    if not res.get("success"):
        raise RunDirectoryError(f"the run in {d!r} did not converge (status {res.get('status')}: "
                                f"{res.get('message', 'no message')}); its best point is no calibration: "
                                f"continue it with stiffcal calibrate --resume {d}")
    kn, ks = float(res["x"]["kn"]), float(res["x"]["ks"])
    # every setting the model states, none guessed (a missing or mistyped one is named)
    st = stored_settings(read_json_object(cfg_file, "config file"), cfg_file)
    dim = st.dim
    info = _packing_info(d, st.packing, st.stress, st.box)
    if info.get("radius") is None and st.radius:
        rmin, rmax = float(st.radius), float(st.rmax or st.radius)
        info.update(radius=0.5 * (rmin + rmax), radius_range=(rmin, rmax))
    mtime = datetime.fromtimestamp(os.path.getmtime(res_file), tz=timezone.utc)
    conv = res.get("convention") if isinstance(res.get("convention"), str) else None
    return ContactModel(kn=kn, ks=ks, friction=float(st.friction), damping=float(st.damping),
                        dim=dim, E=st.E, nu=st.nu,
                        convention=conv or (st.convention if dim == 2 else "3d"),
                        date=mtime.strftime("%Y-%m-%d %H:%M UTC"), source=os.path.abspath(d), **info)


def _packing_info(run_dir: str, given: str | None, stress: float | None, box=None) -> dict:
    """Path, median radius, radius range, density and box of the run's packing (what is found).

    The packing named in the settings (a relative path is taken from the working directory),
    read with the run's own ``box`` and ``stress`` (an imported text file holds no walls: the run
    had them from ``--box``), else the run's own ``packing.npz``; nothing if neither can be read.
    """
    import numpy as np

    from simulators.errors import SimulatorError
    from simulators.io import load_packing

    for path in (given, os.path.join(run_dir, "packing.npz")):
        if not (path and os.path.isfile(path)):
            continue
        try:
            p = load_packing(path, stress=stress, box=box) if not path.endswith(".npz") else load_packing(path)
        except SimulatorError:
            continue
        source = p.meta.get("source") if p.meta.get("format") not in (None, "npz") else None
        return {"packing": os.path.abspath(path), "packing_source": source, "radius": float(np.median(p.radii)),
                "radius_range": (float(p.radii.min()), float(p.radii.max())),
                "density": float(p.material.density), "box": tuple(float(v) for v in p.box.reshape(-1))}
    return {"packing": given}
