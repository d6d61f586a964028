"""What a run will need before it allocates: memory estimates against the machine's free memory.

Each engine declares its memory per particle (:attr:`Simulator.bytes_per_particle`, measured:
see ``docs/dem.md`` and ``docs/linear.md``); :func:`check_memory` refuses a run whose estimate
exceeds the memory the machine has available, with both numbers, instead of allocating until
the machine runs out.
"""

from __future__ import annotations

import os

from .errors import SetupError

GiB = float(1 << 30)


def available_memory() -> float | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(what: str, needed: float, available: float | None = None) -> None:
    """Raise :class:`SetupError` if ``needed`` bytes exceed the available memory.

    Parameters
    ----------
    what : str
        The run, as the message should name it (``"numba: 1000000000 particles in 3D"``).
    needed : float
        Estimated peak bytes.
    available : float, optional
        Default: :func:`available_memory`.
    """
    avail = available_memory() if available is None else available
    if avail is not None and needed > avail:
        raise SetupError(f"{what} needs about {needed / GiB:.3g} GiB of memory and this machine has "
                         f"{avail / GiB:.3g} GiB available; use fewer particles or a larger machine")


#: Peak bytes per neighbour pair of ``cKDTree.query_pairs`` and the arrays callers derive from it
#: (the (M, 2) int64 pairs and their int64 copy, branch vectors, distances, masks).
BYTES_PER_PAIR = 96.0


def check_pair_memory(tree, cutoff: float, what: str, available: float | None = None) -> int:
    """Number of pairs of ``tree``'s points closer than ``cutoff``, refused before they are listed
    if listing them would exceed the available memory.

    ``cKDTree.count_neighbors`` counts without listing: a cloud of identical or nearly identical
    points (every pair within ``cutoff``, N^2/2 of them) is counted in a few node comparisons,
    so the refusal costs nothing where ``query_pairs`` would allocate until the machine runs out.

    Parameters
    ----------
    tree : scipy.spatial.cKDTree
    cutoff : float
        Search radius, m.
    what : str
        The search, as the message names it.
    available : float, optional
        Bytes available (default :func:`available_memory`).

    Returns
    -------
    int
        The number of unordered pairs ``i < j`` within ``cutoff``.

    Raises
    ------
    SetupError
        The pairs would not fit in memory.
    """
    n = int(tree.n)
    pairs = (int(tree.count_neighbors(tree, float(cutoff))) - n) // 2
    check_memory(f"{what}: {pairs} neighbour pairs among {n} particles (centres within {float(cutoff):.3g} m)",
                 BYTES_PER_PAIR * pairs, available)
    return pairs
