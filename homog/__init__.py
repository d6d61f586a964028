"""homog: homogenisation of linear-contact DEM packings (Qu et al. 2019, Sections 2, 3.1, 4.1-4.2).

Shipped formulas are plain numpy (no sympy import on this path):

* :mod:`homog.kinematic` - simplified kinematic (Voigt) solution, Eqs. 21-23 and 29-30 derived;
* :mod:`homog.static` - static (uniform-stress, Reuss-type) solution of Chang et al. (1995);
* :mod:`homog.generalised` - Eq. 13 and its static counterpart from a contact list, fabric, anisotropy;
* :mod:`homog.packing_rel` - Eqs. 31-34 (coordination, porosity, contact density);
* :mod:`homog.conventions`, :mod:`homog.testrel` - 2D conventions and the test relations Eqs. 24-27.

:mod:`homog.derivation` holds the sympy derivations they are tested against, :mod:`homog.printed`
the paper's equations as printed and :mod:`homog.compare` the printed-versus-derived table.
"""

from . import generalised, kinematic, packing_rel, static  # noqa: F401
from .conventions import CONVENTIONS_2D, from_intrinsic, to_intrinsic  # noqa: F401
from .errors import ConventionError, HomogError, OutOfRangeError  # noqa: F401
from .testrel import elastic_from_lateral, elastic_from_slopes, slopes_from_elastic  # noqa: F401
