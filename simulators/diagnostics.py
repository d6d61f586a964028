"""Warnings where the physics of a packing or a test is odd: pure functions over results.

Each check returns a list of :class:`Diagnostic` records (a code, a message that says what the
condition means for the result, the value and the limit it was judged by); an empty list means
nothing to flag. The checks and their criteria:

``negative_porosity``
    The nominal porosity (Eq. 32, ``1 - particle volume / box volume``) is below 0. It counts
    the overlapping lens volumes twice, so it goes negative when the overlaps are large; the
    mean overlap relative to the contact diameter scales like ``sigma / E`` (confining stress
    over the modulus), so this happens when E is only some ten times the confining stress.
``not_jammed``
    The mean coordination of the load-bearing particles (rattlers excluded) is below the
    isostatic value of frictional particles, ``z_iso = dim + 1`` (3 for discs, 4 for spheres):
    such a network cannot carry load without sliding, and its slopes are not elastic moduli.
``rattlers``
    More than :data:`RATTLER_LIMIT` of the particles carry no force.
``sliding``
    More than :data:`SLIDING_LIMIT` of the contacts are at the Coulomb limit
    ``|Fs| >= mu Fn``: at the peak strain if the engine reports it
    (``TestResult.extra["sliding_at_strain"]``), otherwise at the start of loading (a lower
    bound of what slides during the test).
``not_returned``
    The unloading slope differs from the loading slope by more than 1%
    (``TestResult.returned is False``): the loading was not elastic.
``reequilibration_failed``, ``reequilibration_unconverged``, ``regularised``
    The engine fell back to a cruder answer and said so in ``TestResult.extra`` (the ``linear``
    engine: no equilibrium near the packing at the test stiffnesses, so the packing's own forces
    were used to first order; a re-equilibration that stopped between the tolerance and 1e-2 and
    whose best state was used; a singular system solved with a small regularisation).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .contacts import ContactList, PackingStats

#: Fraction of sliding contacts above which a test is flagged.
SLIDING_LIMIT = 0.03
#: Fraction of rattlers above which a packing is flagged.
RATTLER_LIMIT = 0.15


@dataclass(frozen=True)
class Diagnostic:
    """One warning about a packing, a test or a calibration.

    Attributes
    ----------
    code : str
        Stable name of the condition (``negative_porosity``, ``not_jammed``, ``sliding`` ...).
    message : str
        What was found and what it means for the result.
    value, limit : float
        The figure that was judged and the limit it crossed (NaN when not a number).
    test : str or None
        The test the warning is about, if any.
    """

    code: str
    message: str
    value: float = float("nan")
    limit: float = float("nan")
    test: str | None = None

    def as_dict(self) -> dict:
        """JSON-ready dict (NaN kept as NaN; the CLI's ``jsonable`` makes it null)."""
        return asdict(self)


def sliding_contacts(contacts: ContactList, friction: float, rtol: float = 1e-6) -> int:
    """Number of force-carrying contacts at the Coulomb limit ``|Fs| >= (1 - rtol) mu Fn``.

    Parameters
    ----------
    contacts : ContactList
        ``normal_force`` shape (M,) N, ``shear_force`` shape (M, dim) N.
    friction : float
        Coulomb coefficient mu.
    rtol : float
        Relative slack below the cap still counted as sliding (the engines clamp to the cap).
    """
    fn = np.asarray(contacts.normal_force, float)
    if fn.size == 0:  # a specimen that lost every contact: nothing slides
        return 0
    ft = np.linalg.norm(np.asarray(contacts.shear_force, float).reshape(len(fn), -1), axis=1)
    on = fn > 0
    return int(np.count_nonzero(ft[on] >= (1.0 - rtol) * friction * fn[on]))


def relative_overlap(contacts: ContactList, kn: float) -> float:
    """Mean overlap over mean contact diameter, ``mean(Fn / Kn) / mean(|l| + Fn / Kn)``, -.

    Parameters
    ----------
    contacts : ContactList
        Branch vectors shape (M, dim) m, normal forces shape (M,) N.
    kn : float
        Normal contact stiffness, N/m.
    """
    if contacts.n == 0:
        return 0.0
    delta = np.asarray(contacts.normal_force, float) / kn
    d = np.linalg.norm(contacts.branch, axis=1) + delta
    return float(delta.mean() / d.mean())


def packing_warnings(stats: PackingStats, dim: int, *, overlap: float | None = None,
                     stress: float | None = None, E: float | None = None) -> list[Diagnostic]:
    """Warnings about a packing's state: negative porosity, not jammed, many rattlers.

    Parameters
    ----------
    stats : PackingStats
    dim : int
    overlap : float, optional
        Mean relative overlap (:func:`relative_overlap`), quoted in the message.
    stress, E : float, optional
        Confining stress and (measured or target) Young's modulus, Pa, quoted in the message.
    """
    out = []
    if stats.porosity < 0:
        why = []
        if overlap is not None:
            why.append(f"the mean overlap is {100 * overlap:.2g}% of the contact diameter")
        if stress and E:
            why.append(f"E is only {E / stress:.3g} times the confining stress ({stress:.3g} Pa)")
        out.append(Diagnostic(
            "negative_porosity",
            f"nominal porosity {stats.porosity:.3f} < 0 (Eq. 32, 1 - particle volume / box volume, counts "
            "the overlaps twice): the overlaps are large" + (f" ({'; '.join(why)})" if why else "")
            + ". The overlap per contact grows like confining stress / E, so this specimen is far denser "
            "than a granular material and its E, nu belong to heavily overlapping particles; the "
            "porosity-based first guess (Eq. 34) does not hold and the stiffnesses do not carry over to "
            "a lower stress. A confining stress of E / 100 or less keeps the overlaps small.",
            value=stats.porosity, limit=0.0))
    live = stats.n_particles - stats.n_rattlers
    z = 2.0 * stats.n_contacts / live if live > 0 else 0.0
    z_iso = dim + 1.0
    if z < z_iso:
        out.append(Diagnostic(
            "not_jammed",
            f"mean coordination of the load-bearing particles z = {z:.2f} is below the isostatic value "
            f"{z_iso:g} of frictional {'discs' if dim == 2 else 'spheres'}: the contact network is a "
            "mechanism held by friction, not a jammed solid, so the test slopes are not elastic moduli. "
            "Compact to a higher stress or with a lower initial friction.",
            value=z, limit=z_iso))
    frac = stats.n_rattlers / max(stats.n_particles, 1)
    if frac > RATTLER_LIMIT:
        out.append(Diagnostic(
            "rattlers",
            f"{100 * frac:.0f}% of the particles carry no force (rattlers): the load-bearing skeleton is "
            "sparser than the particle count says, so contact densities and porosity-based estimates "
            "overstate it.", value=frac, limit=RATTLER_LIMIT))
    return out


def loading_warnings(result, friction: float | None = None) -> list[Diagnostic]:
    """Warnings about one small-strain test: sliding contacts, a loading branch that does not return.

    Parameters
    ----------
    result : TestResult
    friction : float, optional
        Test friction coefficient; needed to count sliding contacts at the start of loading when
        the engine does not report ``extra["sliding_at_strain"]``.
    """
    out = []
    nc = max(result.stats.n_contacts, 1)
    sliding = result.extra.get("sliding_at_strain") if result.extra else None
    where = "at the peak strain"
    if sliding is None and friction is not None:
        sliding, where = sliding_contacts(result.contacts, friction), "at the start of loading"
    if sliding is not None and sliding / nc > SLIDING_LIMIT:
        out.append(Diagnostic(
            "sliding",
            f"{result.test}: {sliding} of {result.stats.n_contacts} contacts ({100 * sliding / nc:.1f}%) are at "
            f"the Coulomb limit {where}: part of the strain is frictional slip, not elastic, so the slope "
            "underestimates the elastic modulus and depends on the strain amplitude. Test at a smaller "
            "strain (or check the friction).", value=sliding / nc, limit=SLIDING_LIMIT, test=result.test))
    if result.returned is False and result.slope_unload is not None:
        d = result.slope_unload / result.slope - 1.0 if result.slope else math.nan
        out.append(Diagnostic(
            "not_returned",
            f"{result.test}: the unloading slope differs from the loading slope by {100 * d:+.1f}% (more than "
            "1%): the loading was not elastic (sliding, contacts opening or a rate effect), so E and nu "
            "include irreversible deformation. Test at a smaller strain or a slower rate.",
            value=d, limit=0.01, test=result.test))
    return out


def elastic_warnings(result, friction: float | None = None, kn: float | None = None) -> list[Diagnostic]:
    """Every warning about both tests of an :class:`~simulators.results.ElasticResult`.

    Parameters
    ----------
    result : ElasticResult
    friction : float, optional
        Test friction coefficient (see :func:`loading_warnings`).
    kn : float, optional
        Test normal stiffness, N/m, to quote the mean overlap.
    """
    c = result.constant
    stress = float(c.lateral_stress[0]) if len(c.lateral_stress) else None
    overlap = relative_overlap(c.contacts, kn) if kn else None
    out = packing_warnings(c.stats, result.dim, overlap=overlap, stress=stress, E=result.E)
    for t in (result.constant, result.fixed):
        out += loading_warnings(t, friction)
    return out + fallback_warnings(result)


#: Engine fallbacks (``TestResult.extra`` flags) and what each means for the result.
FALLBACKS = {
    "reequilibration_failed": "the engine found no equilibrium near the packing at the test stiffnesses "
                              "(the packing rearranges) and fell back to the packing's own contact forces, "
                              "which is right only to first order in the change of stiffness: E and nu here "
                              "are approximate. Compact the packing at stiffnesses closer to these",
    "reequilibration_unconverged": "the engine's static re-equilibration at the test stiffnesses stopped "
                                   "short of the unbalanced-force tolerance (1e-4; nearly free particles or "
                                   "sliding contacts it could not settle) and its best state, within 1e-2, was "
                                   "tested: E and nu are those of a state slightly out of balance (extra: "
                                   "unbalanced, newton_steps, stalled)",
    "regularised": "the stiffness matrix was singular (a mechanism, e.g. an unjammed cluster) and was solved "
                   "with a small regularisation: the parts that carry no load were held by it",
}


def fallback_warnings(result) -> list[Diagnostic]:
    """One warning per engine fallback flagged in either test's ``extra`` (:data:`FALLBACKS`)."""
    out = []
    for code, why in FALLBACKS.items():
        tests = [t.test for t in (result.constant, result.fixed) if t.extra.get(code)]
        if tests:
            out.append(Diagnostic(code, f"{' and '.join(tests)}: {why}.", value=1.0, limit=0.0,
                                  test=tests[0] if len(tests) == 1 else None))
    return out
