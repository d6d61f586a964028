"""Compacted packings of a study, cached as ``.npz`` files so a rerun (or another study) reuses them.

A packing is a function of the packing simulator's name and version and of its
:class:`~simulators.spec.PackingSpec` (size, size distribution, compaction stiffnesses, initial
friction, confining stress, seed). The cache file is named by a readable prefix and a hash of
exactly those, so a changed spec never picks up a stale packing.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from simulators.io import write_npz
from simulators.packing import Material, Packing
from simulators.spec import PackingSpec, RadiusSpec

#: Compaction stiffnesses of every study packing (Table 1: Kn = 1e8 N/m; Ks = Kn / 2), N/m.
PACK_KN = 1.0e8
PACK_KS = 5.0e7
#: Confining stress of the compaction, Pa (the paper's 1 MPa).
PACK_STRESS = 1.0e6


@dataclass(frozen=True)
class PackJob:
    """One packing to compact with simulator ``simulator`` and write to ``path``."""

    simulator: str
    spec: PackingSpec
    path: str


def radius_label(r: RadiusSpec) -> str:
    """``"r0.1"`` (mono) or ``"u0.08-0.1"`` (uniform) or ``"t<hash>"`` (table)."""
    if r.kind == "mono":
        return f"r{r.rmin:g}"
    if r.kind == "uniform":
        return f"u{r.rmin:g}-{r.rmax:g}"
    return "t" + hashlib.sha1(repr((r.sizes, r.passing)).encode()).hexdigest()[:6]


def study_spec(dim: int, n: int, radius: RadiusSpec, friction: float, seed: int) -> PackingSpec:
    """The packing spec every study uses: Table 1 stiffnesses, 1 MPa, ``friction`` as initial friction."""
    return PackingSpec(dim=dim, n=n, radius=radius, stress=PACK_STRESS, seed=seed,
                       material=Material(kn=PACK_KN, ks=PACK_KS, friction=friction))


def pack_job(simulator: str, spec: PackingSpec, folder: str | os.PathLike) -> PackJob:
    """The job (and cache file) of ``spec`` compacted by ``simulator`` in ``folder``."""
    from simulators.registry import get_simulator

    sim = get_simulator(simulator)
    digest = hashlib.sha1(repr((sim.name, sim.version, spec)).encode()).hexdigest()[:10]
    name = (f"{sim.name}_{spec.dim}d_n{spec.n}_{radius_label(spec.radius)}_f{spec.material.friction:g}"
            f"_s{spec.seed}_{digest}.npz")
    return PackJob(simulator=simulator, spec=spec, path=str(Path(folder) / name))


def compact(job: PackJob) -> str:
    """Compact ``job.spec`` and save it to ``job.path`` (runs in a worker); returns the path."""
    from simulators.registry import get_simulator

    sim = get_simulator(job.simulator)
    packing = sim.make_packing(job.spec)
    Path(job.path).parent.mkdir(parents=True, exist_ok=True)
    return write_npz(packing, job.path)  # atomic: a cache file is whole or absent


def load(path: str | os.PathLike) -> Packing:
    """Load a cached packing."""
    from simulators.io import load_packing

    return load_packing(path)
