"""Random non-overlapping 2D assemblies (random sequential addition), from an explicit seed.

Discs are placed largest first at uniformly random points of a box whose area makes the cloud's
porosity ``initial_porosity``; a point is accepted when the disc overlaps neither a placed disc
nor a wall. Random sequential addition of discs jams at a covered fraction of about 0.547, so the
porosity must stay above about 0.47 (default 0.6).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SetupError
from ..spec import PackingSpec

#: Candidate points drawn at once per disc.
_BATCH = 64
#: Candidate batches tried per disc before giving up.
_TRIES = 200


def cloud_box(radii: np.ndarray, porosity: float, aspect: tuple[float, float]) -> np.ndarray:
    """Box (2, 2), m, with area ``pi sum r^2 / (1 - porosity)`` and side ratio ``aspect``."""
    area = math.pi * float(np.sum(radii**2)) / (1.0 - porosity)
    ax, ay = float(aspect[0]), float(aspect[1])
    s = math.sqrt(area / (ax * ay))
    return np.array([[0.0, ax * s], [0.0, ay * s]])


def random_assembly(spec: PackingSpec, porosity: float = 0.6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (N, 2), radii (N,) and box (2, 2) of a loose random cloud for ``spec``.

    Raises
    ------
    SetupError
        If the discs cannot be placed (porosity too low for random sequential addition).
    """
    if spec.dim != 2:
        raise SetupError(f"dim = {spec.dim} is not supported by the pymunk engine; it supports [2]")
    rng = np.random.default_rng(spec.seed)
    radii = np.sort(spec.radius.sample(spec.n, rng))[::-1].copy()
    aspect = (1.0, 1.0) if spec.aspect is None else tuple(spec.aspect)
    if len(aspect) != 2 or min(aspect) <= 0:
        raise SetupError(f"aspect = {spec.aspect!r} must be two positive side ratios in 2D")
    box = cloud_box(radii, porosity, aspect)
    cell = 2.0 * float(radii.max())
    nx = max(1, int((box[0, 1] - box[0, 0]) / cell))
    ny = max(1, int((box[1, 1] - box[1, 0]) / cell))
    cw, ch = box[0, 1] / nx, box[1, 1] / ny
    grid: dict[tuple[int, int], list[int]] = {}
    pos = np.empty((spec.n, 2))
    for k, r in enumerate(radii):
        placed = False
        for _ in range(_TRIES):
            cand = rng.uniform((r, r), (box[0, 1] - r, box[1, 1] - r), size=(_BATCH, 2))
            ok = np.ones(_BATCH, bool)
            gx = np.minimum((cand[:, 0] / cw).astype(int), nx - 1)
            gy = np.minimum((cand[:, 1] / ch).astype(int), ny - 1)
            for c in range(_BATCH):
                near = [m for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                        for m in grid.get((gx[c] + dx, gy[c] + dy), ())]
                if near:
                    d = np.linalg.norm(pos[near] - cand[c], axis=1)
                    ok[c] = bool(np.all(d >= radii[near] + r))
                if ok[c]:
                    pos[k] = cand[c]
                    grid.setdefault((int(gx[c]), int(gy[c])), []).append(k)
                    placed = True
                    break
            if placed:
                break
        if not placed:
            raise SetupError(f"could not place disc {k} of {spec.n} without overlap at initial_porosity "
                             f"= {porosity}; use a larger initial_porosity (random addition jams near 0.47)")
    return pos, radii, box
