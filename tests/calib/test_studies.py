"""The study machinery of calib.studies: table, workers, Table 2 distributions, stiffness columns, resume."""

import math
import os

import numpy as np
import pytest

from calib.errors import UsageError
from calib.packing_fit import FitPoint, fit_quadratic
from calib.studies import psd
from calib.studies.runner import run_jobs
from calib.studies.stiffness import analytical_vertical, branch_ratio, vertical
from calib.studies.study import Point, Settings, run_study
from calib.studies.table import ResultTable
from simulators.spec import RadiusSpec

COLS = {"dim": "int", "friction": "float", "label": "str", "value": "float"}


# ------------------------------------------------------------------------------------- table
def test_table_rows_survive_reopening_bit_for_bit(tmp_path):
    t = ResultTable(tmp_path / "t.csv", COLS, ("dim", "friction"))
    v = 0.1 + 0.2  # not representable in short decimal form
    t.append({"dim": 2, "friction": 0.3, "label": "a", "value": v})
    t.append({"dim": 3, "friction": 0.3, "label": "b", "value": math.nan})
    again = ResultTable(tmp_path / "t.csv", COLS, ("dim", "friction"))
    rows = again.rows()
    assert rows[0]["value"] == v and math.isnan(rows[1]["value"])
    assert again.has({"dim": 2, "friction": 0.30000000000000004}) and not again.has({"dim": 2, "friction": 0.4})
    assert [r["label"] for r in again.rows([{"dim": 3, "friction": 0.3}, {"dim": 2, "friction": 0.3}])] == ["b", "a"]


def test_table_of_another_layout_is_refused(tmp_path):
    (tmp_path / "t.csv").write_text("dim,other\n2,1\n")
    with pytest.raises(UsageError, match="columns"):
        ResultTable(tmp_path / "t.csv", COLS, ("dim",))


# ------------------------------------------------------------------------------------- workers
@pytest.mark.parametrize("workers", [1, 2])
def test_run_jobs_returns_every_result_and_keeps_failures_as_data(workers):
    got = {}
    fails = run_jobs(math.sqrt, [4.0, -1.0, 9.0], workers, lambda j, r, k: got.__setitem__(j, r))
    assert got == {4.0: 2.0, 9.0: 3.0}
    assert len(fails) == 1 and fails[0][0] == -1.0 and fails[0][1].startswith("ValueError")


def test_run_jobs_rejects_zero_workers():
    with pytest.raises(UsageError, match="--workers"):
        run_jobs(math.sqrt, [1.0], 0, lambda *a: None)


# ------------------------------------------------------------------------------------- quadratic fit
def test_quadratic_fit_recovers_a_known_quadratic():
    c = (0.2731, 0.4125, -0.1875)
    pts = [FitPoint(dim=2, friction=f, seed=1, n=10, porosity=0.2, coordination=4.0,
                    parameter=c[0] + c[1] * f + c[2] * f * f, seconds=0.0) for f in np.linspace(0, 1, 6)]
    fit = fit_quadratic(pts)
    assert np.allclose(fit["coef"], c, rtol=0, atol=1e-12)
    assert fit["rms"] < 1e-14 and fit["friction_range"] == [0.0, 1.0] and fit["points"] == 6


# ------------------------------------------------------------------------------------- Table 2
# Table 2 of Qu et al. (2019): specimen, size range (m, diameters), d50 (m), printed C_u.
TABLE2 = [(1, 0.18, 0.18, 0.18, 1.00), (2, 0.16, 0.20, 0.18, 1.12), (3, 0.14, 0.22, 0.18, 1.27),
          (4, 0.12, 0.24, 0.18, 1.45), (5, 0.10, 0.26, 0.18, 1.69), (6, 0.08, 0.28, 0.18, 2.00),
          (7, 0.06, 0.30, 0.18, 2.43), (8, 0.04, 0.32, 0.18, 3.06)]


@pytest.mark.parametrize("row", TABLE2, ids=lambda r: f"specimen{r[0]}")
def test_table2_distribution_gives_the_printed_d50_and_cu(row):
    number, lo, hi, d50, cu = row
    s = psd.specimen(number)
    assert (s.size_min, s.size_max, s.d50, s.cu_printed) == (lo, hi, d50, cu)
    u = psd.distribution_uniformity(s)
    assert u["d50"] == pytest.approx(d50, abs=1e-12)
    # uniform-by-number diameters: d_p = lo + p (hi - lo); printed C_u is d60/d10 to two decimals
    d60, d10 = lo + 0.6 * (hi - lo), lo + 0.1 * (hi - lo)
    assert u["cu_d60_d10"] == pytest.approx(d60 / d10, rel=1e-12)
    assert round(u["cu_d60_d10"] + 1e-9, 2) == cu
    if number > 1:  # d60/d40 of the same distribution is not what Table 2 prints
        assert abs(u["cu_d60_d40"] - cu) > 0.07


def test_sampled_radii_reproduce_the_distribution():
    s = psd.specimen(8)
    radii = s.radius_spec().sample(40000, np.random.default_rng(5))
    assert radii.min() >= 0.02 and radii.max() <= 0.16
    u = psd.uniformity(2 * radii)
    assert u["cu_d60_d10"] == pytest.approx(3.06, rel=0.02)
    assert u["d50"] == pytest.approx(0.18, rel=0.01)


def test_unknown_specimen_names_the_valid_range():
    with pytest.raises(UsageError, match="1 to 8"):
        psd.specimen(9)


# ------------------------------------------------------------------------------------- analytical columns
def _isotropic_star(dim, length):
    if dim == 2:  # 6 directions equally spaced over pi: isotropic 4th moments in 2D
        t = np.arange(6) * np.pi / 6
        return length * np.stack([np.cos(t), np.sin(t)], axis=1)
    g = (1 + 5**0.5) / 2  # the 6 axes of the icosahedron: a spherical 5-design
    v = np.array([[0, 1, g], [0, 1, -g], [1, g, 0], [1, -g, 0], [g, 0, 1], [-g, 0, 1]], float)
    return length * v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_analytical_columns_equal_the_closed_forms_on_an_isotropic_fabric(dim):
    kn, ks, r, vol = 1e8, 3e7, 0.1, 0.37
    b = _isotropic_star(dim, 2 * r)
    m = len(b)
    c = m * r * r / vol
    out = analytical_vertical(b, vol, kn, ks, r, m / vol)
    # lam + 2 mu of the derived closed forms (homog.kinematic / homog.static docstrings), by hand
    if dim == 2:
        kin, sta = c * (3 * kn + ks) / 2, c * kn * (kn + 3 * ks) / (kn + ks)
    else:
        kin, sta = 4 * c * (3 * kn + 2 * ks) / 15, 4 * c * kn * (kn + 4 * ks) / (3 * (3 * kn + 2 * ks))
    assert out["C_kin"] == pytest.approx(kin, rel=1e-12)
    assert out["C_static"] == pytest.approx(sta, rel=1e-12)
    # on an isotropic fabric of equal branches the generalised solutions reduce to the closed forms
    assert out["C_kin_gen"] == pytest.approx(kin, rel=1e-10)
    assert out["C_static_gen"] == pytest.approx(sta, rel=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
def test_longer_branches_than_d50_raise_only_the_generalised_solution(dim):
    # Section 3.3: the closed forms take L = d50; branches 1.2 d50 long give 1.44 times Eq. 13
    r, vol = 0.09, 0.5
    b = _isotropic_star(dim, 1.2 * 2 * r)
    out = analytical_vertical(b, vol, 1e8, 5e7, r, len(b) / vol)
    assert branch_ratio(b, r) == pytest.approx(1.44, rel=1e-12)
    assert out["C_kin_gen"] / out["C_kin"] == pytest.approx(1.44, rel=1e-10)
    assert out["C_static_gen"] / out["C_static"] == pytest.approx(1.44, rel=1e-10)


def test_vertical_component_is_the_loading_axis():
    # all contacts vertical: only C_vvvv = Nc Kn L^2 / V survives (Eq. 13)
    b = np.array([[0.0, 0.0, 0.2]] * 5)
    out = analytical_vertical(b, 2.0, 1e8, 0.0, 0.1, 2.5)  # Ks = 0: no static solution
    assert out["C_kin_gen"] == pytest.approx(5 * 1e8 * 0.04 / 2.0, rel=1e-12)
    C = np.zeros((3, 3, 3, 3))
    C[0, 0, 0, 0] = 7.0
    assert vertical(C) == 0.0 and math.isnan(out["C_static_gen"]) and math.isnan(out["C_static"])
    one_axis = analytical_vertical(b, 2.0, 1e8, 5e7, 0.1, 2.5)  # singular fabric: no static tensor
    assert math.isnan(one_axis["C_static_gen"]) and one_axis["C_static"] > 0


# ------------------------------------------------------------------------------------- a study, resumed
def _points(frictions):
    rs = RadiusSpec("mono", 0.1)
    return [Point(dim=2, n=60, psd="r0.1", radius=rs, closed_radius=0.1, friction=f, seed=3, ratio=0.5)
            for f in frictions]


def test_study_resumes_and_its_columns_are_physical(tmp_path):
    stages = []
    s = Settings()
    first = run_study("t", _points([0.0, 0.5]), s, tmp_path, None, 1, lambda *a: stages.append(a))
    assert first.computed == 2 and first.reused == 0 and not first.failures
    packs = sorted(os.listdir(tmp_path / "packings"))
    stamps = {p: os.stat(tmp_path / "packings" / p).st_mtime_ns for p in packs}
    table = (tmp_path / "t.csv").read_text()
    again = run_study("t", _points([0.0, 0.5]), s, tmp_path, None, 1, lambda *a: stages.append(a))
    assert again.computed == 0 and again.reused == 2 and again.rows == first.rows
    assert (tmp_path / "t.csv").read_text() == table
    more = run_study("t", _points([0.0, 0.5, 1.0]), s, tmp_path, None, 1, lambda *a: None)
    assert more.computed == 1 and more.reused == 2 and len(more.rows) == 3
    assert all(os.stat(tmp_path / "packings" / p).st_mtime_ns == stamps[p] for p in packs)
    for r in more.rows:
        # two engines agree; the analytical solutions lie above DEM (the paper's finding); Reuss <= Voigt
        assert r["C_linear"] == pytest.approx(r["C_dem"], rel=0.06)
        assert r["C_kin_gen"] > r["C_dem"] and r["C_static_gen"] > r["C_dem"]
        assert r["C_static_gen"] <= r["C_kin_gen"]
        assert r["radius"] == 0.1 and r["cu_d60_d10"] == 1.0
        # overlapping equal discs: branches a little shorter than 2r (measured 0.977-0.982 at
        # friction 1-0, AMD EPYC; the old 0.97 sat on it)
        assert 0.93 < r["l2_ratio"] < 1.0
