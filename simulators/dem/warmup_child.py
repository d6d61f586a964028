"""The background program of the cold-start warm-up: compile the numba step loop of one dimension.

``python -m simulators.dem.warmup_child DIM`` (started by :func:`.warmup.ahead`) steps a tiny
packing whose Verlet list comes from scipy (option ``neighbour = "kdtree"``), so it compiles the
step loop and the kernels a run calls beside it, and none of the cell-list kernels; numba writes
them to its on-disk cache, where the parent loads them (see :mod:`.warmup`).
"""

from __future__ import annotations

import sys

import numpy as np

from ..packing import Material
from . import _kernels as K
from .options import resolve
from .state import DEMState


def tiny_state(dim: int):
    """A 3^dim lattice of slightly overlapping particles between walls, listed by scipy.

    Its arrays have the types of every engine run (the state builds them), so what it compiles
    is what a run loads.
    """
    r = 0.1
    g = np.stack(np.meshgrid(*[np.arange(3.0)] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = (g + 0.5) * (2.0 * r * 0.999)
    box = np.stack([np.zeros(dim), np.full(dim, 3 * 2.0 * r * 0.999)], axis=1)
    return DEMState(x, np.full(len(x), r), box, Material(kn=1e7, ks=5e6, friction=0.5),
                    resolve({"neighbour": "kdtree"}))


def compile_step_loop(dim: int) -> None:
    """Compile (or load) the step loop of ``dim`` and the kernels a run calls beside it."""
    s = tiny_state(dim)
    s.wall_mode[:] = K.WALL_SERVO
    s.wall_target[:] = 1e5
    s.run(5)
    s.affine = True
    s.run(5)
    s.balance()
    s.refresh_forces()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0] not in ("2", "3"):
        print("usage: python -m simulators.dem.warmup_child {2,3}", file=sys.stderr)
        return 2
    compile_step_loop(int(args[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
