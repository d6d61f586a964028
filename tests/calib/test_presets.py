"""The presets' first guesses against the paper's row 0 (Tables 3-6), and settings validation."""

import pytest

from calib.problem import make_target
from calib.errors import CalibError
from calib.guess import contact_density_from_parameter, first_guess
from calib.settings import PRESETS, Settings, from_preset, load_config

# Row 0 of the paper's tables: Table 3/4/5 (2D) Kn0 = 13352500, Ks0 = 4450833; Table 6 (3D)
# Kn0 = 8342918, Ks0 = 1390486.
ROW0 = {"paper-1": (13352500, 4450833), "paper-2": (13352500, 4450833), "paper-3": (13352500, 4450833),
        "paper-4": (8342918, 1390486)}


@pytest.mark.parametrize("case", sorted(ROW0))
def test_preset_first_guess_is_the_papers_row0(case):
    s = from_preset(case)
    t = make_target(s)
    r = s.radius if s.rmax is None else 0.5 * (s.radius + s.rmax)
    g = first_guess(t, r, contact_density_from_parameter(s.packing_parameter, r, s.dim),
                    convention=s.guess_convention, nu_for_guess=s.nu_for_guess)
    kn0, ks0 = ROW0[case]
    assert g["kn"] == pytest.approx(kn0, rel=1e-4)
    assert g["ks"] == pytest.approx(ks0, rel=1e-4)


def test_presets_carry_the_papers_method_parameters():
    assert (PRESETS["paper-1"]["alpha_n"], PRESETS["paper-1"]["eta_n"]) == (0.22, 1e-3)
    assert (PRESETS["paper-4"]["alpha_n"], PRESETS["paper-4"]["alpha_s"], PRESETS["paper-4"]["eta_s"]) == (0.1, -0.5, 1e-2)
    assert from_preset("paper-3").beta2 == 0.0 and from_preset("paper-3").nu is None


def test_config_file_and_errors(tmp_path):
    f = tmp_path / "run.toml"
    f.write_text('case = "paper-1"\nn = 500\nmethod = "scaled"\n')
    d = load_config(str(f))
    assert d == {"case": "paper-1", "n": 500, "method": "scaled"}
    (tmp_path / "bad.toml").write_text("nn = 3\n")
    with pytest.raises(CalibError, match="unknown settings: nn"):
        load_config(str(tmp_path / "bad.toml"))
    with pytest.raises(CalibError, match="method = 'newton'"):
        Settings(method="newton")
    with pytest.raises(CalibError, match="case = 'paper-9'"):
        from_preset("paper-9")


def test_default_case_is_sound_before_it_runs():
    """The built-in default warns of nothing: its target E is well above the confining stress, its
    compacted packing has a positive porosity and its first guess is not clipped."""
    from calib.calibrate import prepare
    from calib.diagnostics import STIFFNESS_RATIO_RANGE, guess_warnings, target_warnings
    from simulators.contacts import packing_stats
    from simulators.registry import get_simulator

    s = from_preset("default")
    t = make_target(s)
    assert target_warnings(t, s.stress) == []
    assert s.E / s.stress >= 1.5 * STIFFNESS_RATIO_RANGE[0]  # not at the edge of the range
    prep = prepare(s, get_simulator("numba"), None, None)
    st = packing_stats(prep.packing)
    assert 0.0 < st.porosity < 0.2  # a granular specimen, not over-densified by overlaps
    assert "negative when the overlaps are large" not in prep.guess["estimate"]
    assert guess_warnings(prep.guess, t) == []
    assert 2 * st.n_contacts / prep.packing.n > 4.0  # jammed well above isostatic (3 to 4 in 2D)
