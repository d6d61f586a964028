"""The affine compaction (``compaction="affine"``) reaches the state the wall compaction does.

Both meet the same equilibrium criteria (every wall stress within the tolerance, the unbalanced
ratio below its own); the porosities they give at each initial friction are within 0.01 of each
other (measured at 3000 spheres: 0.3879 / 0.3907, 0.4168 / 0.4213, 0.4382 / 0.4460 and 0.4561 /
0.4617 at friction 0, 0.1, 0.3, 1), and both rise with friction as in Fig. 4.
"""

import numpy as np
import pytest

from simulators.dem.simulator import NumbaDEM
from simulators.errors import SetupError
from simulators.packing import Material
from simulators.spec import PackingSpec


def _pack(friction, method):
    spec = PackingSpec(dim=3, n=400, material=Material(kn=1e8, ks=5e7, friction=friction), seed=2,
                       options={"threads": 1, "compaction": method})
    return NumbaDEM().make_packing(spec), spec


def test_affine_and_wall_compaction_reach_the_same_state():
    por = {}
    for method in ("walls", "affine"):
        for mu in (0.1, 1.0):
            p, spec = _pack(mu, method)
            assert p.meta["unbalanced"] <= spec.unbalanced_tolerance
            por[method, mu] = p.porosity
    for mu in (0.1, 1.0):
        assert abs(por["affine", mu] - por["walls", mu]) < 0.015
    for method in ("walls", "affine"):
        assert por[method, 1.0] > por[method, 0.1] + 0.02  # friction loosens the packing (Fig. 4)


def test_unknown_compaction_is_refused():
    with pytest.raises(SetupError, match="compaction"):
        _pack(0.1, "shake")
