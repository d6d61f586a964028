"""The pymunk engine's contact law, damping and servo against hand-derived values."""

import math

import numpy as np
import pytest

from simulators.pymunk2d.law import local_damping, pair_forces, wall_forces
from simulators.pymunk2d.servo import servo_step, wall_stresses

KN, KS, DT = 1e8, 4e7, 1e-5
I0, J0 = np.array([0]), np.array([1])


def _pair(x, v=None, w=None, fs=0.0, mu=0.5, r=(0.1, 0.1)):
    x = np.asarray(x, float)
    v = np.zeros((2, 2)) if v is None else np.asarray(v, float)
    w = np.zeros(2) if w is None else np.asarray(w, float)
    return pair_forces(x, v, w, I0, J0, np.array([r[0]]), np.array([r[1]]), np.array([fs]), KN, KS, mu, DT)


def test_normal_force_is_kn_times_overlap_and_opposite():
    p = _pair([[0.0, 0.0], [0.19, 0.0]])
    assert p.fn[0] == pytest.approx(KN * 0.01)
    np.testing.assert_allclose(p.force, [[-KN * 0.01, 0.0], [KN * 0.01, 0.0]])
    np.testing.assert_allclose(p.torque, 0.0)


def test_separated_pair_has_no_force_and_loses_history():
    p = _pair([[0.0, 0.0], [0.2001, 0.0]], fs=123.0)
    assert p.fn[0] == 0.0 and p.fs[0] == 0.0 and not p.touching[0]
    np.testing.assert_array_equal(p.force, 0.0)


def test_tangential_increment_opposes_sliding_and_gives_torque():
    # j above i (n = +y, t = (-1, 0)); j slides in +x at 1 m/s: v_c . t = -1
    p = _pair([[0.0, 0.0], [0.0, 0.19]], v=[[0.0, 0.0], [1.0, 0.0]])
    assert p.fs[0] == pytest.approx(KS * DT)            # force on j along t = (-1, 0): -x
    np.testing.assert_allclose(p.force[1], [-KS * DT, KN * 0.01])
    a = 0.1 - 0.005                                       # contact arm r - delta/2
    np.testing.assert_allclose(p.torque, [-a * KS * DT, -a * KS * DT])


def test_spin_of_j_enters_with_its_arm():
    # pure spin w_j makes the contact point of j move along -a_j w_j t
    p = _pair([[0.0, 0.0], [0.19, 0.0]], w=[0.0, 2.0])
    assert p.fs[0] == pytest.approx(KS * DT * 2.0 * 0.095)


def test_coulomb_cap():
    p = _pair([[0.0, 0.0], [0.19, 0.0]], fs=1e9, mu=0.3)
    assert p.fs[0] == pytest.approx(0.3 * KN * 0.01)
    p = _pair([[0.0, 0.0], [0.19, 0.0]], fs=-1e9, mu=0.3)
    assert p.fs[0] == pytest.approx(-0.3 * KN * 0.01)


@pytest.mark.parametrize("theta", [0.3, -1.2, 2.5])
def test_rigid_rotation_turns_the_shear_force_with_the_pair(theta):
    # a rigidly rotating pair (v = Omega x r, w_i = w_j = Omega) has no tangential increment,
    # and the stored shear force vector turns with the contact plane
    d, om = 0.19, 3.0
    c, s = math.cos(theta), math.sin(theta)
    x = np.array([[-0.5 * d * c, -0.5 * d * s], [0.5 * d * c, 0.5 * d * s]])
    v = om * np.array([[-x[0, 1], x[0, 0]], [-x[1, 1], x[1, 0]]])
    p = _pair(x, v=v, w=[om, om], fs=50.0)
    assert p.fs[0] == pytest.approx(50.0, rel=1e-12)
    shear_vec = p.force[1] - p.fn[0] * p.normal[0]
    np.testing.assert_allclose(shear_vec, 50.0 * np.array([-s, c]), rtol=1e-9, atol=1e-9)


def test_walls_push_inwards_and_report_forces():
    box = np.array([[0.0, 1.0], [0.0, 2.0]])
    x = np.array([[0.09, 1.0], [0.5, 1.95]])
    f, wf, nc = wall_forces(x, np.array([0.1, 0.1]), box, 2e8)
    np.testing.assert_allclose(f, [[2e8 * 0.01, 0.0], [0.0, -2e8 * 0.05]])
    np.testing.assert_allclose(wf, [2e6, 0.0, 0.0, 1e7])
    np.testing.assert_array_equal(nc, [1, 0, 0, 1])
    np.testing.assert_allclose(wall_stresses(box, wf), [1e6, 0.0, 0.0, 1e7])


def test_local_damping_reduces_against_velocity():
    f = np.array([10.0, -10.0, 10.0, 4.0])
    v = np.array([1.0, 1.0, -1.0, 0.0])
    np.testing.assert_allclose(local_damping(f, v, 0.7), [3.0, -17.0, 17.0, 4.0])
    np.testing.assert_array_equal(local_damping(f, v, 0.0), f)


def test_servo_step_removes_gain_fraction_and_is_capped():
    du = servo_step(np.array([1e6, 3e6, 0.0, 2e6]), np.full(4, 2e6), np.array([10, 10, 0, 5]),
                    1e8, 0.5, 1e-3)
    np.testing.assert_allclose(du, [0.5 * 1e6 / 1e9, -0.5 * 1e6 / 1e9, 1e-3, 0.0])
    assert servo_step(np.array([0.0]), np.array([1e12]), np.array([1]), 1e8, 0.5, 1e-4)[0] == 1e-4
