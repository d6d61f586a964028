"""Cold start: compile the step loop in a second process while this one compiles the rest.

A fresh install compiles the numba kernels on its first run, one function at a time, in the
order the run needs them: the generator (:mod:`simulators.generate`), the cell-list pair search
(:mod:`._neighbours`), then the step loop (``_kernels.RUN[dim]`` with the force, integration and
wall kernels it calls). On a machine with a second core, :func:`ahead` starts a background
Python that compiles the step loop first: it steps a tiny packing whose Verlet list comes from
scipy (option ``neighbour = "kdtree"``), so it needs none of the cell-list kernels. Numba
writes what it compiles to its on-disk cache (``NUMBA_CACHE_DIR`` or ``__pycache__``), and before
this process reaches the step loop the engine waits for that process (:func:`settle`, called by
:class:`.simulator.NumbaDEM` once its :class:`~.state.DEMState` is built, before the first step)
and numba loads the loop from there instead of compiling it again.

Only the cache files are shared. Numba writes each file whole, so a lost race costs one
compile, never a wrong kernel. Results are unaffected: the kernels are the same functions
with the same argument types, whoever compiles them. ``STIFFCAL_NO_WARMUP=1`` turns this off.

This module is the parent's scheduler only; the background program is
:mod:`.warmup_child` (``python -m simulators.dem.warmup_child DIM``, what :func:`ahead` starts).
"""

from __future__ import annotations

import os
import subprocess
import sys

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
    proc = subprocess.Popen([sys.executable, "-m", "simulators.dem.warmup_child", str(int(dim))],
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
