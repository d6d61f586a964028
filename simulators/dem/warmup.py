"""Cold start: compile the step loop in a second process while this one compiles the rest.

A fresh install compiles the numba kernels on its first run, one function at a time, in the
order the run needs them: the generator (:mod:`.generate`), the cell-list pair search
(:mod:`._neighbours`), then the step loop (``_kernels.RUN[dim]`` with the force, integration and
wall kernels it calls). On a machine with a second core, :func:`ahead` starts a background
Python that compiles the step loop first: it steps a tiny packing whose Verlet list comes from
scipy (option ``neighbour = "kdtree"``), so it needs none of the cell-list kernels. Numba
writes what it compiles to its on-disk cache (``NUMBA_CACHE_DIR`` or ``__pycache__``), and when
this process reaches the step loop it waits for that process (:func:`settle`, called by
:meth:`.state.DEMState.run`) and numba loads the loop from there instead of compiling it again.

Only the cache files are shared. Numba writes each file whole, so a lost race costs one
compile, never a wrong kernel. Results are unaffected: the kernels are the same functions
with the same argument types, whoever compiles them. ``STIFFCAL_NO_WARMUP=1`` turns this off.

Run as ``python -m simulators.dem.warmup DIM`` (what :func:`ahead` starts).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

_started: set[int] = set()
_running: dict[int, subprocess.Popen] = {}


def step_loop_cached(dim: int) -> bool:
    """Whether numba's cache holds a step loop of ``dim`` for this machine and this source.

    Reads numba's own cache index (``Dispatcher._cache``: its keys hold the signature, the
    target machine and hashes of the code and of the closure's values, which tell the two
    dimensions apart). On a numba without it, or with caching off, the answer is ``True``
    (nothing to warm).
    """
    from . import _kernels as K

    run = K.RUN[dim]
    try:
        cache = run._cache
        mine = cache._index_key(None, run.targetctx.codegen())
        return any(tuple(k[1:]) == tuple(mine[1:]) for k in cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals moved: do not guess, do not warm
        return True


def ahead(dim: int) -> subprocess.Popen | None:
    """Start compiling the step loop of ``dim`` in a background process, if it is worth it.

    It is worth it once per process and dimension, when the step loop is not cached, the machine
    has a second core and ``STIFFCAL_NO_WARMUP`` is unset. Returns the process (or ``None``);
    the first step of a run of ``dim`` waits for it (:func:`settle`).
    """
    if dim in _started or os.environ.get("STIFFCAL_NO_WARMUP") or (os.cpu_count() or 1) < 2:
        return None
    _started.add(dim)
    if step_loop_cached(dim):
        return None
    proc = subprocess.Popen([sys.executable, "-m", "simulators.dem.warmup", str(int(dim))],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, close_fds=True)
    _running[dim] = proc
    return proc


def settle(dim: int, timeout: float = 120.0) -> None:
    """Wait (at most ``timeout`` s) for a background compile of the step loop of ``dim`` started
    by this process, before the loop's first call: loading it beats compiling it a second time."""
    proc = _running.pop(dim, None)
    if proc is not None:
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pass


def tiny_state(dim: int):
    """A 3^dim lattice of slightly overlapping particles between walls, listed by scipy.

    Its arrays have the types of every engine run (the state builds them), so what it compiles
    is what a run loads.
    """
    from ..packing import Material
    from .options import resolve
    from .state import DEMState

    r = 0.1
    g = np.stack(np.meshgrid(*[np.arange(3.0)] * dim, indexing="ij"), -1).reshape(-1, dim)
    x = (g + 0.5) * (2.0 * r * 0.999)
    box = np.stack([np.zeros(dim), np.full(dim, 3 * 2.0 * r * 0.999)], axis=1)
    return DEMState(x, np.full(len(x), r), box, Material(kn=1e7, ks=5e6, friction=0.5),
                    resolve({"neighbour": "kdtree"}))


def compile_step_loop(dim: int) -> None:
    """Compile (or load) the step loop of ``dim`` and the kernels a run calls beside it."""
    from . import _kernels as K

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
        print("usage: python -m simulators.dem.warmup {2,3}", file=sys.stderr)
        return 2
    compile_step_loop(int(args[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
