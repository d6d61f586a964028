"""Independent calls run side by side: the first in this process, the others in forked children.

A forked child starts with the parent's memory shared copy-on-write, so a large read-only
object built once (the linear engine's stiffness matrix and its AMG hierarchy, several GB at a
million spheres) is used by both processes without being copied or pickled. Only each child's
return value travels back, pickled through a pipe. This is how the second core works on the
second test's solve while the first core works on the first (:mod:`simulators.linear.simulator`):
scipy's and pyamg's kernels are serial and pyamg holds the GIL, so threads would not do.

Rules the calls must keep:

* they must not use numba's parallel kernels or a thread pool of this process (a forked child has
  only the thread that forked; GNU OpenMP in particular is not fork-safe);
* a child's result must pickle; an exception raised in a child is re-raised here, the same type
  if it pickles, else as :class:`~simulators.errors.RunError` with the child's traceback text.

If this process is interrupted or one call fails, every child still running is killed and
reaped, so no orphan keeps computing. Fork is used only on Linux (:func:`can_fork`); elsewhere
the calls run one after another.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import sys
import traceback
from typing import Any, Callable, Sequence

from .errors import RunError


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def can_fork() -> bool:
    """Whether :func:`run_side_by_side` forks here (Linux only: fork without exec is unsafe with
    macOS system libraries, and Windows has no fork)."""
    return sys.platform.startswith("linux") and hasattr(os, "fork")


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_all(fd: int) -> bytes:
    parts = []
    while True:
        b = os.read(fd, 1 << 20)
        if not b:
            return b"".join(parts)
        parts.append(b)


def _child(call: Callable[[], Any], fd: int) -> None:
    """Run ``call`` in the forked child, send ``(ok, value)`` through ``fd`` and leave at once."""
    code = 0
    try:
        try:
            msg = pickle.dumps((True, call()), protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # noqa: BLE001  (everything goes back to the parent)
            tb = traceback.format_exc()
            try:
                msg = pickle.dumps((False, (exc, tb)), protocol=pickle.HIGHEST_PROTOCOL)
                pickle.loads(msg)  # some exceptions pickle but cannot be rebuilt
            except Exception:  # an unpicklable exception: its text
                msg = pickle.dumps((False, (None, tb)), protocol=pickle.HIGHEST_PROTOCOL)
        _write_all(fd, struct.pack("<Q", len(msg)) + msg)
    except BaseException:  # noqa: BLE001  (the pipe broke: the parent is gone or gave up)
        code = 1
    finally:
        os._exit(code)  # no atexit handlers, no flushing of the parent's buffers twice


def run_side_by_side(calls: Sequence[Callable[[], Any]], workers: int = 2) -> list[Any]:
    """Results of ``calls``, computed at most ``workers`` at a time.

    The first call runs in this process, up to ``workers - 1`` others in forked children, started
    before it; further calls wait for the next free worker. With ``workers <= 1``, one call, or
    no fork (:func:`can_fork`), the calls run here one after another.

    Parameters
    ----------
    calls : sequence of callables taking no argument
        Independent of each other (a child's side effects are lost: only its return value comes
        back).
    workers : int
        Processes at a time, this one included.

    Returns
    -------
    list
        ``[call() for call in calls]``, in order.

    Raises
    ------
    Exception
        The first failing call's exception (children's in order after this process's own).
    """
    calls = list(calls)
    if workers <= 1 or len(calls) <= 1 or not can_fork():
        return [c() for c in calls]
    results: list[Any] = [None] * len(calls)
    running: dict[int, tuple[int, int]] = {}  # call index -> (pid, read end)

    def start(k: int) -> None:
        r, w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # child
            os.close(r)
            signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C stops the child, the parent reports
            _child(calls[k], w)
        os.close(w)
        running[k] = (pid, r)

    def collect(k: int) -> None:
        pid, r = running.pop(k)
        try:
            data = _read_all(r)
        finally:
            os.close(r)
            _, status = os.waitpid(pid, 0)
        if len(data) < 8 or len(data) != 8 + struct.unpack("<Q", data[:8])[0]:
            raise RunError(f"a forked worker (pid {pid}) ended without a result (exit status "
                           f"{status}; killed, or out of memory?)")
        ok, value = pickle.loads(data[8:])
        if ok:
            results[k] = value
            return
        exc, tb = value
        if exc is None:
            raise RunError(f"a forked worker failed:\n{tb}")
        raise exc

    pending = list(range(1, len(calls)))
    try:
        while pending and len(running) < workers - 1:
            start(pending.pop(0))
        results[0] = calls[0]()
        while running:
            collect(min(running))
            while pending and len(running) < workers - 1:
                start(pending.pop(0))
    finally:
        for pid, r in running.values():  # an error or interrupt here: no orphan keeps computing
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.close(r)
            os.waitpid(pid, 0)
    return results
