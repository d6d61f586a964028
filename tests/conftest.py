"""Shared fixtures: small packings compacted once per test session by the numba engine."""

import pytest


def _compact(dim, n, seed):
    from simulators.packing import Material
    from simulators.registry import get_simulator
    from simulators.spec import PackingSpec, RadiusSpec

    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=n, radius=RadiusSpec("mono", r), seed=seed,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    return get_simulator("numba").make_packing(spec)


@pytest.fixture(scope="session")
def packing2d():
    """About 200 monodisperse discs (r = 0.1 m) compacted to 1 MPa with initial friction 0.1."""
    return _compact(2, 200, 11)


@pytest.fixture(scope="session")
def packing3d():
    """About 250 monodisperse spheres (r = 0.25 m) compacted to 1 MPa with initial friction 0.1."""
    return _compact(3, 250, 12)
