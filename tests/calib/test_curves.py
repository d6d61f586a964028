"""One curves CSV and one stress-strain figure for `stiffcal test` and `stiffcal calibrate`."""

import json

import numpy as np
import pytest

from calib import curves, plots
from calib.cli.main import main
from calib.result import Evaluation
from simulators.io import write_npz
from simulators.measure import measure_elastic
from simulators.registry import get_simulator
from simulators.spec import TestParams


@pytest.fixture(scope="module")
def result(packing2d):
    return measure_elastic(get_simulator("linear"), packing2d, TestParams(kn=1e8, ks=5e7, unload=True),
                           "paper")


def test_csv_round_trips_both_tests_and_branches(result, tmp_path):
    path = curves.write_curves_csv(result, tmp_path / "sub" / "curves.csv")
    assert path.read_text().splitlines()[0] == ",".join(curves.COLUMNS)
    rows = curves.read_curves_csv(path)
    for t in (result.constant, result.fixed):
        mine = [r for r in rows if r["test"] == t.test]
        assert len(mine) == len(t.axial_strain)
        assert [r["sample"] for r in mine] == list(range(len(mine)))
        assert [r["branch"] for r in mine] == ["load"] * t.n_loading + ["unload"] * (len(mine) - t.n_loading)
        # repr digits: every number reads back to the same double
        assert np.array_equal([r["axial_strain"] for r in mine], t.axial_strain)
        assert np.array_equal([r["axial_stress_Pa"] for r in mine], t.axial_stress)
        assert np.array_equal([r["lateral_strain"] for r in mine], t.lateral_strain)
        inc = np.array([r["axial_stress_increment_Pa"] for r in mine])
        assert inc[0] == 0.0 and inc[t.n_loading - 1] == pytest.approx(t.slope * 5e-4, rel=1e-9)
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["curves.csv"]  # no temporary left


def test_figure_is_written_atomically(result, tmp_path):
    png = curves.plot_stress_strain(result, tmp_path / "curves.png")
    data = png.read_bytes()
    assert data[:4] == b"\x89PNG" and 20_000 < len(data) < 200_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curves.png"]


def test_test_and_calibrate_share_one_writer(packing2d, tmp_path, capsys):
    assert plots.write_curves_csv is curves.write_curves_csv
    assert plots.plot_stress_strain is curves.plot_stress_strain
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    rc = main(["test", "--packing", str(f), "--kn", "1e8", "--ks", "5e7", "--simulator", "linear",
               "--out-dir", str(tmp_path / "run"), "--json"])
    assert rc == 0
    files = json.loads(capsys.readouterr().out)["files"]
    rows = curves.read_curves_csv(files["csv"])
    assert (tmp_path / "run" / "curves.csv").read_text().splitlines()[0] == ",".join(curves.COLUMNS)
    assert {r["test"] for r in rows} == {"constant_stress", "fixed_lateral"}
    assert (tmp_path / "run" / "curves.png").read_bytes()[:4] == b"\x89PNG"


def test_convergence_band_and_figure(tmp_path):
    from calib.problem import Target

    assert plots.tolerance_band(1e-4, 0.5) == pytest.approx(0.014142135623730951)
    assert plots.tolerance_band(1e-4, 0.0) == float("inf")
    hist = [Evaluation(index=k, kn=1e7 * (1 + 0.1 * k), ks=3e6, E=1e7 * (0.7 + 0.1 * k), nu=0.2, nu_direct=0.2,
                       E_error=-0.3 + 0.1 * k, nu_error=0.05 / (k + 1), error=0.5 * (0.3 - 0.1 * k) ** 2)
            for k in range(4)]
    png = plots.plot_convergence(hist, tmp_path / "convergence.png", "default: scaled/retest",
                                 target=Target(E=1e7, nu=0.2), tol=1e-4)
    assert png.read_bytes()[:4] == b"\x89PNG" and [p.name for p in tmp_path.iterdir()] == ["convergence.png"]


def _ev(k, engine, E_ratio, L):
    return Evaluation(index=k, kn=1e7 * E_ratio, ks=3e6, E=1e7 * E_ratio, nu=0.2, nu_direct=0.2,
                      E_error=E_ratio - 1, nu_error=0.0, error=L, engine=engine)


def _two_stage_history():
    """A two-stage run's history.csv, in the order run: 4 surrogate steps, a judge evaluation, 3 more
    surrogate steps (the corrected stage), the judge again."""
    sur = [_ev(k, "linear", r, (r - 1) ** 2 / 2) for k, r in enumerate((0.8, 0.95, 0.99, 1.0))]
    sur2 = [_ev(4 + k, "linear", r, (r - 1) ** 2 / 2) for k, r in enumerate((1.02, 1.025, 1.026))]
    return sur + [_ev(0, "numba", 0.97, 4.5e-4)] + sur2 + [_ev(1, "numba", 1.001, 5e-7)]


def _integer_ticks(ax):
    lo, hi = ax.get_xlim()
    ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
    return ticks, all(float(t).is_integer() for t in ticks)


def test_convergence_series_holds_both_stages_in_the_order_run():
    stages = plots.convergence_series(_two_stage_history(), judge="numba")
    assert [(s.engine, s.judge) for s in stages] == [("numba", True), ("linear", False)]
    assert stages[0].step == (4, 8) and stages[0].index == (0, 1)
    assert stages[1].step == (0, 1, 2, 3, 5, 6, 7) and stages[1].index == (0, 1, 2, 3, 4, 5, 6)
    assert stages[0].E_ratio == pytest.approx((0.97, 1.001))
    # without a judge named, the last row's engine judges; a direct run is one stage
    assert plots.convergence_series(_two_stage_history())[0].engine == "numba"
    direct = plots.convergence_series([_ev(k, "numba", 0.9 + 0.05 * k, 1e-3) for k in range(3)])
    assert len(direct) == 1 and direct[0].step == (0, 1, 2)


def test_convergence_figure_draws_both_stages_on_integer_ticks():
    from calib.problem import Target

    fig = plots.convergence_figure(_two_stage_history(), target=Target(E=1e7, nu=0.2), tol=1e-4, judge="numba")
    fig.canvas.draw()
    for ax in fig.axes:
        xs = sorted({float(x) for line in ax.get_lines() for x in line.get_xdata()
                     if len(line.get_xdata()) > 0 and line.get_linestyle() in ("-", ":")})
        assert {0.0, 4.0, 8.0} <= set(xs) and set(range(9)) <= set(xs)  # every step of both engines
        labels = " ".join(t.get_text() for t in ax.get_legend().get_texts())
        assert "numba (judge)" in labels and "linear (surrogate)" in labels
        ticks, ok = _integer_ticks(ax)
        assert ok and len(ticks) >= 2, ticks
    plots.pyplot().close(fig)
    # one evaluation (a two-stage run that converged at once, drawn without its surrogate): the axis
    # used to be ticked -0.045 ... 0.045
    one = plots.convergence_figure([_ev(0, "numba", 1.0, 1e-6)], tol=1e-4)
    one.canvas.draw()
    for ax in one.axes:
        ticks, ok = _integer_ticks(ax)
        assert ok and ticks == [0.0], ticks
    plots.pyplot().close(one)
