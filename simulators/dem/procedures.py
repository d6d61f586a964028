"""The numerical procedure of Qu et al. (2019), Section 3.1-3.2, on a :class:`DEMState`.

* :func:`equilibrate` - servo every wall to an isotropic stress until every wall stress is within
  a relative tolerance and the unbalanced-force ratio (mean |net force| / mean |contact force|)
  is small; used both for the compaction (with the initial friction) and for the
  re-equilibration before a test (with the test's stiffnesses and friction).
* :func:`load` - the small-strain test: the two axial walls (axis ``dim-1``) move inward at a
  constant strain rate to the target strain (and back, if unloading), while the lateral walls
  are either fixed (``fixed_lateral``, Eq. 25) or servo-held at the confining *stress*, i.e. at
  a force of stress x current face area (``constant_stress``, Eq. 24).

Measures follow :mod:`simulators.results`: axial stress = mean normal force on the two axial
walls / current face area; strains from wall distances, compression positive.
"""

from __future__ import annotations

import math

import numpy as np

from ..diagnostics import sliding_contacts
from ..errors import ConvergenceError
from ..labtests import LabTest
from ..progress import PER_MILLE, ConvergenceMeter, fraction_done, report
from ..results import Curves
from ..spec import ProgressFn
from . import _kernels as K
from .state import DEMState


def _noop(stage: str, done: int, total: int) -> None:
    return None


def reference_stress(state: DEMState, stress: float) -> float:
    """Stress scale for the relative wall-stress tolerance (``stress``, or Kn-based if 0), Pa."""
    if stress > 0:
        return stress
    return 1e-6 * state.kn / (2.0 * float(state.r.mean())) ** (state.dim - 2)


def equilibrate(state: DEMState, stress: float, stress_tol: float, unbalanced_tol: float,
                max_steps: int, check_every: int, stage: str, progress: ProgressFn | None = None,
                min_steps: int = 0) -> int:
    """Servo all walls to ``stress`` until in tolerance; return the steps taken.

    Raises
    ------
    ConvergenceError
        If the tolerances are not met within ``max_steps``.
    """
    progress = progress or _noop
    state.wall_mode[:] = K.WALL_SERVO
    state.wall_target[:] = stress
    state.wall_vel[:] = 0.0
    sref = reference_stress(state, stress)
    done = 0
    err, ub = math.inf, math.inf
    meter = ConvergenceMeter({"wall_stress_error": stress_tol, "unbalanced": unbalanced_tol})
    while done < max_steps:
        nstep = min(check_every, max_steps - done)
        state.run(nstep)
        done += nstep
        err = float(np.max(np.abs(state.wall_stress() - stress))) / sref
        ub, _ = state.balance()
        now = {"wall_stress_error": err, "unbalanced": ub}
        fr = min(meter.update(now), done / min_steps if min_steps > 0 else 1.0)
        if done >= min_steps and err <= stress_tol and ub <= unbalanced_tol:
            report(progress, stage, PER_MILLE, PER_MILLE, meter.info(now))
            return done
        report(progress, stage, min(fraction_done(fr), PER_MILLE - 1), PER_MILLE, meter.info(now))
    report(progress, stage, PER_MILLE, PER_MILLE, meter.info({"wall_stress_error": err, "unbalanced": ub}))
    raise ConvergenceError(
        f"{stage}: not in equilibrium after {max_steps} steps (largest relative wall-stress error "
        f"{err:.3g} > tolerance {stress_tol:g}, or unbalanced-force ratio {ub:.3g} > {unbalanced_tol:g}); "
        "raise the step budget (max_steps / eq_max_steps) or loosen the tolerances")


def compact(state: DEMState, stress: float, stress_tol: float, unbalanced_tol: float, max_steps: int,
            check_every: int, method: str, progress: ProgressFn | None = None) -> int:
    """Compact a loose cloud to ``stress`` (:func:`equilibrate` at its tolerances); return the steps.

    ``method="walls"``: the servo walls alone push the cloud in, so the compaction proceeds
    from the walls into the bulk (steps grow with the box side). ``method="affine"``: first the
    particles are carried homothetically with the walls (their speed cap raised to keep the
    speed at which neighbours approach at ``servo_vmax``), so the whole cloud densifies at once,
    until the wall stresses are within ``AFFINE_STRESS_TOL`` and the unbalanced-force ratio
    below ``AFFINE_UNBALANCED``; then the walls alone, to the tolerances.
    """
    done = 0
    if method == "affine":
        state.affine = True
        try:
            done = equilibrate(state, stress, max(stress_tol, AFFINE_STRESS_TOL),
                               max(unbalanced_tol, AFFINE_UNBALANCED), max_steps, check_every,
                               "compaction (affine)", progress)
        finally:
            state.affine = False
    return done + equilibrate(state, stress, stress_tol, unbalanced_tol, max_steps - done, check_every,
                              "compaction", progress)


#: The affine stage of :func:`compact` ends at these tolerances.
AFFINE_STRESS_TOL = 0.05
AFFINE_UNBALANCED = 0.05


def ramp_stiffness(state: DEMState, target, stress: float, ramp_time: float, stage: str,
                   progress: ProgressFn | None = None, stress_from: float | None = None) -> int:
    """Change Kn, Kw (and the wall stress) quasi-statically to ``target``'s, walls servo-held.

    A sudden switch multiplies every normal force by ``Kn_new / Kn_old`` at once and the packing
    dilates (or collapses) dynamically before the servo catches up. Ramping the stiffnesses
    geometrically instead, over ``ramp_time * (L / 2 r_mean)`` contact times per e-fold of the
    largest ratio, keeps the forces close to equilibrium with the walls. The servo target
    stress is ramped likewise from ``stress_from`` (default: ``stress``) to ``stress``. Ks only
    acts on increments (the shear springs keep their force), so it is set at once.
    Returns the steps taken (0 if nothing changes).
    """
    progress = progress or _noop
    s0 = stress if stress_from is None or stress_from <= 0 or stress <= 0 else float(stress_from)
    k0 = np.array([state.kn, state.kw, s0])
    k1 = np.array([target.kn, target.kw, stress])
    if np.all(k0 == k1):
        state.set_material(target)
        return 0
    if stress <= 0:  # nothing to ramp in the stress; keep the ratio finite
        k0[2] = k1[2] = 1.0
    efolds = float(np.max(np.abs(np.log(k1 / k0))))
    a = state.dim - 1
    L = float(state.box[a, 1] - state.box[a, 0])
    t_c = math.sqrt(float(np.median(state.mass)) / max(state.kn, target.kn))
    dt_old = state.dt
    state.set_material(target)
    dt = min(dt_old, state.dt)
    state.dt = dt
    state.vlim = (0.1 * state.r / dt) ** 2
    nsteps = max(int(math.ceil(ramp_time * efolds * (L / (2.0 * float(state.r.mean()))) * t_c / dt)), 1)
    chunk = 20
    nchunks = max(nsteps // chunk, 1)
    state.wall_mode[:] = K.WALL_SERVO
    for c in range(1, nchunks + 1):
        kn, kw, st = k0 * (k1 / k0) ** (c / nchunks)
        state.kn, state.kw = float(kn), float(kw)
        state.wall_target[:] = st if stress > 0 else 0.0
        state.run(chunk)
        report(progress, stage, c, nchunks, {"Kn": float(kn), "target_Kn": float(k1[0])})
    state.set_material(target)  # exact target values and its own time step
    state.wall_target[:] = stress
    return nchunks * chunk


def default_strain_rate(state: DEMState, strain: float, load_time: float) -> float:
    """Quasi-static default: load over ``load_time * (L / 2 r_mean)`` contact times, 1/s."""
    a = state.dim - 1
    L = float(state.box[a, 1] - state.box[a, 0])
    t_load = load_time * (L / (2.0 * float(state.r.mean()))) * state.t_contact
    return strain / t_load


def load(state: DEMState, test: LabTest, stress: float, strain: float, rate: float, unload: bool,
         samples: int, progress: ProgressFn | None = None) -> Curves:
    """Run the small-strain test ``test`` from the current (equilibrated) state.

    The axial walls move as ``test.axial`` says; the lateral walls as ``test.lateral``
    (``"stress"``: servo-held at ``stress``, ``"fixed"``: fixed). Sets ``state.sliding_at_peak``,
    the number of contacts at the Coulomb limit at the end of the loading branch
    (:func:`simulators.diagnostics.sliding_contacts`), for ``TestResult.extra["sliding_at_strain"]``.
    """
    progress = progress or _noop
    dim = state.dim
    a = dim - 1
    lat = [b for b in range(dim) if b != a]
    L0 = state.box_at_force[:, 1] - state.box_at_force[:, 0]
    u = 0.5 * rate * float(L0[a])
    for q in range(2 * dim):
        if q // 2 == a:
            state.wall_mode[q] = K.WALL_VELOCITY
            state.wall_vel[q] = u
        elif test.lateral == "stress":
            state.wall_mode[q] = K.WALL_SERVO
            state.wall_target[q] = stress
        else:
            state.wall_mode[q] = K.WALL_FIXED
            state.wall_vel[q] = 0.0
    nload = max(int(math.ceil(strain / rate / state.dt)), samples)
    every = max(nload // samples, 1)
    nload = every * samples
    rec: list[tuple[float, float, float, float]] = []

    def sample() -> None:
        b = state.box_at_force
        L = b[:, 1] - b[:, 0]
        st = state.wforce / state.face_areas(b)
        rec.append((float((L0[a] - L[a]) / L0[a]),
                    0.5 * float(st[2 * a] + st[2 * a + 1]),
                    float(np.mean([(L0[c] - L[c]) / L0[c] for c in lat])),
                    float(np.mean([0.5 * (st[2 * c] + st[2 * c + 1]) for c in lat]))))

    sample()
    total = nload * (2 if unload else 1)
    steps = 0
    stage = f"{test.name} test"
    for k in range(samples):
        state.run(every)
        steps += every
        sample()
        report(progress, stage, steps, total, {"strain": rec[-1][0], "target_strain": strain})
    n_loading = len(rec)
    state.sliding_at_peak = sliding_contacts(state.contact_list(), state.mu)
    if unload:
        for q in (2 * a, 2 * a + 1):
            state.wall_vel[q] = -u
        for k in range(samples):
            state.run(every)
            steps += every
            sample()
            report(progress, stage, steps, total, {"strain": rec[-1][0], "target_strain": 0.0})
    arr = np.array(rec)
    return Curves(axial_strain=arr[:, 0], axial_stress=arr[:, 1], lateral_strain=arr[:, 2],
                  lateral_stress=arr[:, 3], n_loading=n_loading, steps=steps)
