"""`stiffcal study porosity | ratio | psd | packing-fit` on tiny 2D packings: JSON shape, files, resume, errors."""

import json
import shlex

import pytest

from calib.cli.main import main

TINY = ["--dim", "2", "--n2", "60", "--quiet", "--json"]


def _run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys, *args):
    code, out, err = _run(capsys, *args)
    assert code == 0, err
    assert out.count("\n") == 1  # exactly one JSON object
    return json.loads(out)


def test_ratio_study_json_files_and_resume(tmp_path, capsys):
    args = ["study", "ratio", *TINY, "--ratios", "0.2,0.6", "--seeds", "4", "-o", str(tmp_path)]
    d = _json(capsys, *args)
    assert d["study"] == "ratio" and d["computed"] == 2 and d["reused"] == 0 and d["failures"] == []
    assert [p["ratio"] for p in d["points"]] == [0.2, 0.6]
    assert {p["seed"] for p in d["points"]} == {4}
    for key in ("C_dem", "C_linear", "C_kin_gen", "C_kin", "C_static_gen", "C_static", "porosity"):
        assert all(p[key] > 0 for p in d["points"])
    s = d["summary"]["2"]
    assert s["points"] == 2 and s["C_kin"]["above_dem"] == 2
    assert (tmp_path / "ratio.csv").exists() and (tmp_path / "ratio_fig7.png").stat().st_size > 1000
    again = _json(capsys, *args)
    assert again["computed"] == 0 and again["reused"] == 2 and again["points"] == d["points"]


def test_workers_give_the_same_numbers_as_one_process(tmp_path, capsys):
    base = ["study", "porosity", *TINY, "--frictions", "0,0.3"]
    one = _json(capsys, *base, "-o", str(tmp_path / "one"))
    two = _json(capsys, *base, "--workers", "2", "-o", str(tmp_path / "two"))
    strip = [{k: v for k, v in p.items() if k != "seconds"} for p in one["points"]]
    assert [{k: v for k, v in p.items() if k != "seconds"} for p in two["points"]] == strip
    assert (tmp_path / "two" / "porosity_fig4.png").exists() and (tmp_path / "two" / "porosity_fig6.png").exists()


def test_psd_study_reports_errors_against_the_printed_cu(tmp_path, capsys):
    d = _json(capsys, "study", "psd", *TINY, "--specimens", "1,3", "-o", str(tmp_path))
    assert [e["specimen"] for e in d["errors"]] == [1, 3]
    assert [e["cu_printed"] for e in d["errors"]] == [1.00, 1.27]
    p3 = d["points"][1]
    assert p3["psd"] == "table2-3" and p3["radius"] == pytest.approx(0.09)  # d50 / 2
    e = d["errors"][1]
    assert e["C_kin"] == pytest.approx((p3["C_kin"] - p3["C_dem"]) / p3["C_dem"], rel=1e-12)
    assert (tmp_path / "psd_fig8.png").exists()


def test_packing_fit_json_records_a_command_that_regenerates_it(tmp_path, capsys):
    d = _json(capsys, "study", "packing-fit", *TINY, "--frictions", "0,0.5,1", "-o", str(tmp_path),
              "--fit-file", str(tmp_path / "data" / "fit.json"))
    assert len(d["fits"]["2"]["coef"]) == 3 and len(d["points"]) == 3
    saved = json.loads((tmp_path / "packing_fit.json").read_text())
    assert json.loads((tmp_path / "data" / "fit.json").read_text()) == saved
    assert set(saved) == {"2", "command"}
    assert {"coef", "rms", "friction_range", "points", "n", "radius", "seed", "simulator"} <= set(saved["2"])
    argv = shlex.split(saved["command"])
    assert argv[:3] == ["stiffcal", "study", "packing-fit"]
    (tmp_path / "packing_fit.json").unlink()
    code, out, err = _run(capsys, *argv[1:], "--quiet")
    assert code == 0, err
    assert json.loads((tmp_path / "packing_fit.json").read_text()) == saved


@pytest.mark.parametrize("args, words", [
    (["study", "psd", "--specimens", "9"], ["specimen", "9", "1 to 8"]),
    (["study", "ratio", "--ratios", "0,0.5"], ["--ratios", "0.0"]),
    (["study", "porosity", "--workers", "0"], ["--workers", "0"]),
    (["study", "porosity", "--n2", "3"], ["--n2", "3"]),
    (["study", "packing-fit", "--frictions", "0,1"], ["--frictions", "3"]),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, args, words):
    code, out, err = _run(capsys, *args, "-o", str(tmp_path))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert all(w in err for w in words)
