"""calib.export: every writer's text parses back to the model; LAMMPS runs it and gives Kn * overlap."""

import ctypes
import json
import math
import os
import re
import sys

import numpy as np
import pytest

from calib.errors import CalibError, RunDirectoryError
from calib.export import (
    WRITERS,
    ContactModel,
    export_text,
    to_json,
    to_lammps,
    to_liggghts,
    to_pfc,
    to_yade,
)
from calib.export_run import model_from_run
from simulators.io import write_npz

KN, KS, MU, KW = 1.2345678901e7, 4.5e6, 0.45, 2.0e7


def _model(dim=3, **kw):
    box = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)[: 2 * dim]
    base = dict(kn=KN, ks=KS, friction=MU, damping=0.7, wall_kn=KW, dim=dim, E=1e7, nu=0.2,
                convention="3d" if dim == 3 else "paper", packing="/data/specimen.npz", date="2025-01-02 03:04 UTC",
                radius=0.1, radius_range=(0.1, 0.1), density=2500.0, box=box)
    base.update(kw)
    return ContactModel(**base)


def _num(pattern, text):
    return [float(v) for v in re.search(pattern, text, re.M).groups()]


@pytest.mark.parametrize("to", sorted(WRITERS))
@pytest.mark.parametrize("dim", [2, 3])
def test_every_text_states_target_convention_packing_and_date(to, dim):
    text = export_text(_model(dim), to)
    for needle in ("10000000", "0.2", "paper" if dim == 2 else "3d", "/data/specimen.npz", "2025-01-02 03:04 UTC"):
        assert needle in text, needle
    if dim == 2 and to != "json":
        assert "per unit thickness" in text and "Kn*t/(1 m)" in text


def test_lammps_lines_parse_back():
    text = to_lammps(_model(3))
    kn, ks, mu = _num(r"^pair_coeff \* \* hooke (\S+) 0\.0 tangential linear_history (\S+) 0\.0 (\S+) damping "
                      r"mass_velocity$", text)
    assert kn == pytest.approx(KN, rel=1e-12) and ks == pytest.approx(KS, rel=1e-12) and mu == MU
    walls = re.findall(r"^fix \S+ all wall/gran granular hooke (\S+) 0\.0 tangential linear_nohistory 0\.0 0\.0 "
                       r"damping mass_velocity ([xyz])plane (\S+) (\S+)$", text, re.M)
    assert [(float(k), a, float(lo), float(hi)) for k, a, lo, hi in walls] == [(KW, a, -1.0, 1.0) for a in "xyz"]
    assert "${xlo}" in to_lammps(_model(2, box=None)) and "zplane" not in to_lammps(_model(2))


def test_liggghts_lines_parse_back():
    text = to_liggghts(_model(3))
    assert _num(r"^fix m1 all property/global kn peratomtypepair 2 (\S+) (\S+) (\S+) (\S+)$", text) == \
        pytest.approx([KN, KW, KW, KW], rel=1e-12)
    assert _num(r"^fix m2 all property/global kt peratomtypepair 2 (\S+) (\S+) (\S+) (\S+)$", text) == \
        pytest.approx([KS] * 4, rel=1e-12)
    assert _num(r"^fix m5 all property/global coefficientFriction peratomtypepair 2 (\S+) (\S+) (\S+) (\S+)$",
                text) == [MU, 0, 0, 0]
    assert "pair_style gran model hooke/stiffness tangential history\npair_coeff * *" in text
    assert len(re.findall(r"wall/gran model hooke/stiffness tangential history primitive type 2 [xyz]plane", text)) == 6


class _Recorder:
    """Stands in for a YADE class: records its keyword arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _run_yade(text):
    """Execute the YADE lines with recording stand-ins; return the namespace."""
    mats = []

    class O:  # noqa: N801 - YADE's Omega instance is called O
        class materials:  # noqa: N801
            @staticmethod
            def append(m):
                mats.append(m)
                return len(mats) - 1

    ns = {"O": O, "FrictMat": _Recorder, "MatchMaker": _Recorder, "Ip2_FrictMat_FrictMat_FrictPhys": _Recorder}
    exec(text, ns)
    ns["mats"] = mats
    return ns


def test_yade_lines_give_constant_kn_and_young_for_the_time_step():
    ns = _run_yade(to_yade(_model(3, radius_range=(0.05, 0.15))))
    kn_mm, ks_mm = ns["stiffcal_ip2"].kwargs["kn"].kwargs, ns["stiffcal_ip2"].kwargs["ks"].kwargs
    assert kn_mm["algo"] == "val" and kn_mm["val"] == pytest.approx(KN, rel=1e-12)
    assert kn_mm["matches"] == ((0, 1, pytest.approx(KW, rel=1e-12)),) and ks_mm["val"] == pytest.approx(KS, rel=1e-12)
    part, wall = (m.kwargs for m in ns["mats"])
    # YADE's own formula kn = 2 E1 r1 E2 r2 / (E1 r1 + E2 r2) with this young, equal radii r: Kn
    r = 0.1
    e = part["young"]
    assert 2 * e * r * e * r / (e * r + e * r) == pytest.approx(KN, rel=1e-12)
    assert part["poisson"] == pytest.approx(KS / KN) and part["frictionAngle"] == pytest.approx(math.atan(MU))
    assert wall["frictionAngle"] == 0.0 and part["density"] == 2500.0
    assert "polydisperse" in to_yade(_model(3, radius_range=(0.05, 0.15)))


def test_yade_2d_scales_with_the_thickness():
    text = to_yade(_model(2))
    assert _run_yade(text)["KN"] == pytest.approx(KN, rel=1e-12)
    ns = _run_yade(text.replace("THICKNESS = 1.0", "THICKNESS = 0.2"))
    assert ns["KN"] == pytest.approx(0.2 * KN, rel=1e-12) and ns["KS"] == pytest.approx(0.2 * KS, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_pfc_lines_parse_back_and_the_deformability_mapping(dim):
    text = to_pfc(_model(dim))
    assert _num(r"^contact cmat default type ball-ball model linear property kn (\S+) ks (\S+) fric (\S+)$", text) \
        == pytest.approx([KN, KS, MU], rel=1e-12)
    assert _num(r"^contact cmat default type ball-facet model linear property kn (\S+) ks 0\.0 fric 0\.0$",
                text) == pytest.approx([KW], rel=1e-12)
    assert _num(r"^ball attribute damp (\S+)", text) == [0.7]
    emod, kratio = _num(r"method deformability emod (\S+) kratio (\S+)", text)
    r = 0.1  # PFC: kn = A E* / L, ball-ball of equal radii: L = 2 r, A = 2 r (2D, t = 1) or pi r^2 (3D)
    area = 2 * r if dim == 2 else math.pi * r**2
    assert area * emod / (2 * r) == pytest.approx(KN, rel=1e-11) and kratio == pytest.approx(KN / KS)
    assert "NOT exact" not in text and "NOT exact" in to_pfc(_model(dim, radius_range=(0.05, 0.15)))


def test_json_round_trips_the_model():
    m = _model(2)
    d = json.loads(to_json(m))
    assert d["kn"] == KN and d["ks"] == KS and d["kw"] == KW and d["per_unit_thickness"] is True
    assert ContactModel.from_mapping({k: d[k] for k in m.as_dict()}) == m


def test_bad_models_name_the_field():
    with pytest.raises(CalibError, match="kn = -1"):
        ContactModel(kn=-1, ks=1)
    with pytest.raises(CalibError, match="damping = 1.5"):
        ContactModel(kn=1, ks=1, damping=1.5)
    with pytest.raises(CalibError, match="unknown contact-model field 'kt'"):
        ContactModel.from_mapping({"kn": 1, "kt": 1})
    with pytest.raises(CalibError, match="--to = 'abaqus' is unknown"):
        export_text(_model(), "abaqus")


def _run_dir(tmp_path, success=True, packing2d=None):
    d = tmp_path / "run"
    d.mkdir()
    from calib.settings import Settings

    settings = Settings(dim=2, E=1e7, nu=0.2, convention="paper", friction=0.8, damping=0.6, radius=0.1, stress=1e6)
    (d / "config.json").write_text(json.dumps({"version": 3, "settings": settings.as_dict()}))
    (d / "result.json").write_text(json.dumps({"x": {"kn": KN, "ks": KS}, "success": success, "status": 0 if success
                                               else 1, "message": "budget exhausted", "convention": "paper"}))
    if packing2d is not None:
        write_npz(packing2d, d / "packing.npz")
    return d


def test_model_from_run(tmp_path, packing2d):
    m = model_from_run(_run_dir(tmp_path, packing2d=packing2d))
    assert (m.kn, m.ks, m.friction, m.damping, m.dim, m.E, m.nu, m.convention) == (KN, KS, 0.8, 0.6, 2, 1e7, 0.2, "paper")
    assert m.packing == os.path.abspath(tmp_path / "run" / "packing.npz") and m.radius == pytest.approx(0.1)
    assert m.box == tuple(packing2d.box.reshape(-1)) and re.match(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", m.date)


def test_unfinished_and_unconverged_runs_are_refused(tmp_path):
    with pytest.raises(RunDirectoryError, match="does not exist"):
        model_from_run(tmp_path / "nowhere")
    d = _run_dir(tmp_path, success=False)
    with pytest.raises(RunDirectoryError, match=r"did not converge \(status 1: budget exhausted\)"):
        model_from_run(d)
    (d / "result.json").unlink()
    with pytest.raises(RunDirectoryError, match="has not finished; continue it with stiffcal calibrate --resume"):
        model_from_run(d)


def _lammps():
    """A LAMMPS instance, or skip (the venv's libmpi must be loaded before the module)."""
    lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    lammps = pytest.importorskip("lammps")
    try:
        return lammps.lammps(cmdargs=["-log", "none", "-screen", "none"])
    except OSError as exc:  # pragma: no cover - a broken install
        pytest.skip(f"lammps does not start: {exc}")


@pytest.mark.parametrize("dim", [2, 3])
def test_lammps_runs_the_exported_lines_and_gives_kn_times_overlap(dim):
    """Two spheres overlapping by 0.01 m and one overlapping the x wall by 0.05 m; forces after run 0."""
    model = _model(dim)
    commands = [line for line in to_lammps(model).splitlines() if line and not line.startswith("#")]
    z = "-0.5 0.5" if dim == 2 else "-1 1"
    lmp = _lammps()
    try:
        lmp.commands_string(f"units si\ndimension {dim}\nboundary f f {'p' if dim == 2 else 'f'}\n"
                            "atom_style sphere\natom_modify map array\ncomm_modify vel yes\n"
                            f"region box block -1 1 -1 1 {z}\ncreate_box 1 box\n"
                            "create_atoms 1 single 0 0 0\ncreate_atoms 1 single 0.19 0 0\n"
                            "create_atoms 1 single -0.95 0.5 0\nset type 1 diameter 0.2\nset type 1 density 2500\n"
                            + "\n".join(commands) + "\nrun 0\n")
        n = lmp.get_natoms()
        ids = lmp.numpy.extract_atom("id")[:n]
        f = lmp.numpy.extract_atom("f")[:n][np.argsort(ids)].copy()
    finally:
        lmp.close()
    assert f[0, 0] == pytest.approx(-KN * 0.01, rel=1e-9) and f[1, 0] == pytest.approx(KN * 0.01, rel=1e-9)
    assert f[2, 0] == pytest.approx(KW * 0.05, rel=1e-9)
    assert np.all(f[:, 1:] == 0)
