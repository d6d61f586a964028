"""Verlet lists (numba cell list, cKDTree) against brute force; history carried over rebuilds."""

import numpy as np
import pytest

from simulators.dem._neighbours import build_pairs, csr, merge_history


def brute(x, r, skin):
    n = len(r)
    out = [(i, j) for i in range(n) for j in range(i + 1, n)
           if np.sum((x[j] - x[i]) ** 2) < (r[i] + r[j] + skin) ** 2]
    return np.array(out, np.int64).reshape(-1, 2)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["cells", "kdtree"])
def test_pairs_equal_brute_force(dim, method):
    rng = np.random.default_rng(dim)
    n = 300
    x = rng.uniform(0, 2.0, (n, dim)) * np.array([1.0, 0.5, 0.7][:dim])
    r = rng.uniform(0.03, 0.09, n)
    i, j = build_pairs(x, r, 0.02, method)
    ref = brute(x, r, 0.02)
    assert len(ref) > n / 2
    assert np.array_equal(np.stack([i, j], 1), ref)  # same pairs, same (i, j) order


def test_history_merge_and_csr():
    oi, oj = np.array([0, 0, 2, 3]), np.array([1, 4, 3, 4])
    os_ = np.arange(8.0).reshape(4, 2) + 1
    ni, nj = np.array([0, 1, 2, 3]), np.array([4, 2, 3, 4])
    s = merge_history(oi, oj, os_, ni, nj)
    assert np.array_equal(s, [[3, 4], [0, 0], [5, 6], [7, 8]])
    istart, jstart, jidx = csr(5, ni, nj)
    # particle 4 is j of pairs 0 and 3; particle 0 is i of pair 0 only, particle 4 of none
    assert jidx[jstart[4]:jstart[5]].tolist() == [0, 3]
    assert (istart[0], istart[1]) == (0, 1) and istart[4] == istart[5] == 4
    assert jstart[1] - jstart[0] == 0


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("case", ["one_cell", "line", "polydisperse", "two"])
def test_cell_list_edge_cases_equal_brute_force(dim, case):
    """Clouds that stress the cell list's binning and its per-particle slots: everything in one
    cell, a zero-width axis, radii spanning 20x (cells sized by the largest), two particles."""
    rng = np.random.default_rng(7)
    if case == "one_cell":
        x = rng.uniform(0, 0.05, (60, dim))
        r = np.full(60, 0.04)
    elif case == "line":
        x = np.zeros((80, dim))
        x[:, 0] = np.sort(rng.uniform(0, 4.0, 80))
        r = rng.uniform(0.02, 0.06, 80)
    elif case == "polydisperse":
        x = rng.uniform(0, 2.0, (400, dim))
        r = np.where(rng.random(400) < 0.05, 0.4, 0.02)
    else:
        x = np.zeros((2, dim))
        x[1, 0] = 0.1
        r = np.array([0.05, 0.06])
    i, j = build_pairs(x, r, 0.01, "cells")
    assert np.array_equal(np.stack([i, j], 1), brute(x, r, 0.01))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("method", ["cells", "kdtree"])
def test_per_particle_half_skins_equal_brute_force(dim, method):
    """A tenth of the particles with half skins of their own, up to 3x the largest radius (they
    scan more cells than their neighbours): pairs within ``r_i + r_j + h_i + h_j``, sorted."""
    rng = np.random.default_rng(10 + dim)
    n, skin = 500, 0.01
    x = rng.uniform(0, 2.0, (n, dim))
    r = rng.uniform(0.03, 0.09, n)
    h = np.full(n, 0.5 * skin)
    wide = rng.random(n) < 0.1
    h[wide] = rng.uniform(0.002, 0.27, int(wide.sum()))  # some below the base: the base wins
    i, j = build_pairs(x, r, skin, method, h)
    hr = r + np.maximum(h, 0.5 * skin)
    d2 = np.sum((x[:, None] - x[None]) ** 2, axis=-1)
    ref = np.argwhere(np.triu(d2 < (hr[:, None] + hr[None]) ** 2, 1))
    assert len(ref) > n // 2 and np.count_nonzero(wide[ref].any(axis=1)) > 50
    assert np.array_equal(np.stack([i, j], 1), ref)
