"""The sympy symbols shared by :mod:`homog.derivation` and :mod:`homog.printed`.

Kept apart so the printed and the derived expressions are built from the very same symbols
and can be subtracted. Importing this module imports sympy; the numpy modules never do.
"""

from __future__ import annotations

import sympy as sp

Kn, Ks = sp.symbols("K_n K_s", positive=True)
#: particle radius, m (branch length L = 2 r)
r = sp.Symbol("r", positive=True)
#: contact density: N_c / S in 2D (1/m^2), N_c / V in 3D (1/m^3)
rho = sp.Symbol("rho", positive=True)
E = sp.Symbol("E", positive=True)
nu = sp.Symbol("nu", real=True)
#: slope ratio of Eq. 26
n = sp.Symbol("n", positive=True)
#: porosity, coordination number, number of particles (Eqs. 31-34)
phi, Ncbar, Np = sp.symbols("phi Nbar_c N_p", positive=True)
lam, mu = sp.symbols("lambda mu", real=True)
#: the packing factor c = N_c r^2 / S (2D) or N_c r^2 / V (3D)
c = rho * r**2
