"""homog: homogenisation of linear-contact DEM packings (Qu et al. 2019, Sections 2, 3.1, 4.1-4.2).

Shipped formulas are plain numpy; :mod:`homog.derivation` holds the sympy derivations they are
tested against.
"""

from .conventions import CONVENTIONS_2D, from_intrinsic, to_intrinsic  # noqa: F401
from .errors import ConventionError, HomogError, OutOfRangeError  # noqa: F401
from .testrel import elastic_from_lateral, elastic_from_slopes, slopes_from_elastic  # noqa: F401
