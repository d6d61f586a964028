"""Packing files on the command line: the options and the one loader every command uses.

``load_cli_packing`` is what ``test``, ``pack --from`` (and ``calibrate``, once wired) call: any
format :func:`simulators.io.load_packing` reads, with ``--box``, ``--stress``, ``--density`` and
``--dim`` applied the same way everywhere. ``check_outputs`` refuses a missing output folder
before any work is done, so a failed command leaves nothing behind; ``write_packing_files``
writes ``-o`` and the ``--export-*`` files.
"""

from __future__ import annotations

import argparse
import os

from ..errors import UsageError

BOX_HELP = ("wall positions xmin,xmax,ymin,ymax[,zmin,zmax] of an imported packing, m; overrides the "
            "file's own box (write --box=-4,4,-4,4 when the first value is negative)")


def add_import_options(p: argparse.ArgumentParser, *, stress_help: str) -> None:
    """``--box``, ``--stress`` and ``--density`` of an imported packing."""
    p.add_argument("--box", help=BOX_HELP)
    p.add_argument("--stress", type=float, help=stress_help)
    p.add_argument("--density", type=float,
                   help="particle density of an imported packing, kg/m^3 (default: the file's, else 2650)")


def load_cli_packing(path: str, *, box: str | None = None, stress: float | None = None,
                     density: float | None = None, dim: int | None = None):
    """Load ``path`` in any format; an imported (non-``.npz``) packing needs ``stress``.

    Parameters
    ----------
    path : str
        Packing file (format detected from the content).
    box : str, optional
        ``--box`` text, 4 or 6 comma-separated numbers, m.
    stress : float, optional
        Confining stress of an imported packing, Pa (a ``.npz`` keeps its own).
    density : float, optional
        Particle density of an imported packing, kg/m^3.
    dim : int, optional
        Required dimension (2 or 3).

    Returns
    -------
    packing : Packing
    fmt : str
        The format read (``npz``, ``text``, ``yade``, ``pfc-csv``, ``lammps-data``, ``lammps-dump``).
    """
    from simulators.io import detect_format, load_packing
    from simulators.io.assemble import FORMAT_NAMES

    from .common import parse_floats

    fmt = detect_format(path)
    b = parse_floats(box, "--box", (4, 6)) if box else None
    if fmt != "npz" and stress is None:
        raise UsageError(f"the {FORMAT_NAMES[fmt]} packing {path!r} needs --stress (the confining stress it is held at), Pa")
    if fmt == "npz" and density is not None:
        raise UsageError(f"--density is only for imported packings; {path!r} is a .npz packing with its own material")
    packing = load_packing(path, box=b, stress=stress, dim=dim)
    if density is not None:
        packing = packing.replace(material=packing.material.replace(density=density))
    return packing, fmt


def check_outputs(inputs: dict[str, str | None] | None = None, **paths: str | None) -> None:
    """Refuse, before any work, every output that would fail or destroy something.

    ``paths`` maps an option name to the file it writes (``None`` is skipped), ``inputs`` an
    option name to a file the command reads. An output is refused when its folder does not exist,
    when it is an existing folder, when it is one of the command's inputs (the same file by any
    path, links included) or another output of the command, and when it is a file of a run
    directory (:data:`calib.rundir.RUN_FILES`, ``contact_model.*``), which only the run writes.
    """
    check_output_files(list(paths.items()), inputs)


def check_output_files(paths: list[tuple[str, str | None]], inputs: dict | None = None) -> None:
    """:func:`check_outputs` for ``(option name, path)`` pairs, where one option may write several files."""
    from ..rundir import RUN_FILES

    seen: dict[str, str] = {}
    reads = {name: path for name, path in (inputs or {}).items() if path}
    for name, path in paths:
        if not path:
            continue
        opt = f"--{name.replace('_', '-')}"
        full = os.path.abspath(path)
        folder = os.path.dirname(full)
        if not os.path.isdir(folder):
            raise UsageError(f"{opt} = {path!r}: folder {folder!r} does not exist")
        _check_writable(opt, path, folder)
        if os.path.isdir(full):
            raise UsageError(f"{opt} = {path!r} is an existing folder; give a file name")
        from simulators.atomic import check_replaceable
        from simulators.errors import OutputError

        try:
            check_replaceable(full)
        except OutputError as exc:
            raise UsageError(f"{opt}: {exc}") from None
        for iname, ipath in reads.items():
            if _same_file(full, ipath):
                raise UsageError(f"{opt} = {path!r} is the input --{iname.replace('_', '-')} = {ipath!r}; "
                                 "an output never replaces an input: choose another name")
        real = os.path.realpath(full)
        if real in seen:
            raise UsageError(f"{opt} = {path!r} and {seen[real]} name the same file; give each output its own name")
        seen[real] = f"{opt} = {path!r}"
        base = os.path.basename(real)
        if (base in RUN_FILES or base.startswith("contact_model.")) and _is_run_directory(os.path.dirname(real)):
            raise UsageError(f"{opt} = {path!r} is a file of the run directory {os.path.dirname(real)!r}, which only "
                             "its run writes: choose a file outside it")


def check_output_dir(name: str, path: str | None, files: tuple[str, ...], inputs: dict | None = None) -> None:
    """Refuse an output folder that is a file, or a run directory whose own ``files`` it would replace."""
    if not path:
        return
    opt = f"--{name.replace('_', '-')}"
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{opt} = {path!r} is an existing file; give a folder")
    if _is_run_directory(path):
        raise UsageError(f"{opt} = {path!r} is a calibration run directory, whose {', '.join(files)} only its "
                         "run writes: choose another folder")
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise UsageError(f"{opt} = {path!r}: {parent!r} is a file, not a folder")
    _check_writable(opt, path, parent)
    if os.path.isdir(path):  # the files it will hold, against the inputs
        check_output_files([(name, os.path.join(path, f)) for f in files], inputs)


def _check_writable(opt: str, path: str, folder: str) -> None:
    """Refuse a folder this process cannot write (read-only file system, no permission) before any work."""
    if not os.access(folder, os.W_OK | os.X_OK):
        import errno

        from simulators.atomic import os_reason

        try:  # why, in words: access() says only no
            ro = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
        except OSError:
            ro = False
        why = os_reason(OSError(errno.EROFS if ro else errno.EACCES, ""))
        raise UsageError(f"{opt} = {path!r}: folder {folder!r} cannot be written ({why})")


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _is_run_directory(folder: str) -> bool:
    return any(os.path.exists(os.path.join(folder, f)) for f in ("config.json", "history.csv", "ensemble_config.json"))


def write_packing_files(packing, output: str, *, text: str | None = None, vtk: str | None = None,
                        lammps: str | None = None) -> dict:
    """Write ``output`` (.npz, exactly that name) and the optional exports; return their paths."""
    from simulators.io import write_lammps_data, write_npz, write_text_packing, write_vtk

    files = {"packing": write_npz(packing, output)}
    if text:
        files["text"] = write_text_packing(packing, text)
    if lammps:
        files["lammps"] = write_lammps_data(packing, lammps)
    if vtk:
        files["vtk"] = list(write_vtk(packing, vtk))
    return files
