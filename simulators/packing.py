"""Packings as plain data, loadable by any engine.

A packing is the whole mechanical state of an assembly of discs (2D, unit thickness) or spheres
(3D) between ``2*dim`` rigid, frictionless, axis-aligned walls: positions, radii, velocities,
spins, wall positions, the contact history (tangential springs) and the material. It is a frozen
dataclass of numpy arrays and knows no file format: :mod:`simulators.io` writes it (one
``.npz``, :func:`simulators.io.write_npz`, holds all of it) so that a packing made by one engine
can be tested by another (the engines cross-check each other this way).

Conventions
-----------
* SI units. In 2D every extensive quantity is per unit thickness (1 m): a disc's mass is
  ``density * pi * r**2 * 1 m``, forces are N per metre of thickness... numerically N for the
  1 m thick disc, and stresses are force / wall length, in Pa.
* ``box[a] = (lo, hi)`` are the positions of the two walls normal to axis ``a``. Axis ``dim-1``
  (y in 2D, z in 3D) is the axial (loading) direction of the small-strain tests.
* Wall ``w = 2*a + s`` is the wall normal to axis ``a`` on side ``s`` (0 = lo, 1 = hi). In the
  contact history a particle-wall contact is stored with ``j = -1 - w``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import SetupError, check_dim, check_positive, check_range


def particle_volumes(radii: np.ndarray, dim: int) -> np.ndarray:
    """Volume of each particle (Eq. 33's V_p): disc area ``pi r^2`` per unit thickness (2D, m^2)
    or sphere volume ``4/3 pi r^3`` (3D, m^3).

    Parameters
    ----------
    radii : ndarray, shape (N,)
        m.
    dim : {2, 3}
    """
    r = np.asarray(radii, dtype=np.float64)
    return math.pi * r**2 if dim == 2 else (4.0 / 3.0) * math.pi * r**3


def solid_volume(radii: np.ndarray, dim: int) -> float:
    """Total particle volume (Eq. 33 summed): ``pi sum r^2`` (2D, m^2) or ``4/3 pi sum r^3`` (3D, m^3).

    The constant is factored out of the sum (fewer roundings than summing
    :func:`particle_volumes`).
    """
    r = np.asarray(radii, dtype=np.float64)
    return float(math.pi * np.sum(r**2)) if dim == 2 else float(4.0 / 3.0 * math.pi * np.sum(r**3))


def numeric_array(name: str, value: Any, dtype: Any = np.float64) -> np.ndarray:
    """``value`` as a contiguous ``dtype`` array, or :class:`SetupError` naming ``name``.

    Real numbers only: strings, objects (``None``, ragged lists), complex and boolean values are
    refused, so nothing is silently converted (complex to its real part, ``True`` to 1).
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise SetupError(f"{name} must be an array of numbers; {type(value).__name__} {value!r:.40} is not "
                         f"({exc})") from None
    if arr.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "text", "S": "bytes", "O": "Python objects"}.get(
            arr.dtype.kind, f"dtype {arr.dtype}")
        raise SetupError(f"{name} must hold real numbers, got {what} (dtype {arr.dtype})")
    if np.dtype(dtype).kind in "iu" and arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise SetupError(f"{name} must hold integers, got non-integer values")
    return np.ascontiguousarray(arr, dtype=dtype)


def _shaped(name: str, value: Any, shape: tuple[int, ...], *, flat: bool = False, empty: bool = False,
            dtype: Any = np.float64) -> np.ndarray:
    """``value`` as an array of exactly ``shape``; ``flat`` also accepts it flattened, ``empty``
    accepts any empty array when ``shape`` holds nothing. Else :class:`SetupError` naming ``name``."""
    arr = numeric_array(name, value, dtype)
    if arr.shape == shape:
        return arr
    size = int(np.prod(shape))
    if (flat and arr.ndim == 1 and arr.size == size) or (empty and size == 0 and arr.size == 0):
        return arr.reshape(shape)
    raise SetupError(f"{name} must have shape {shape}, got {arr.shape}")


def _finite(name: str, arr: np.ndarray) -> np.ndarray:
    """``arr`` if every value is finite, else :class:`SetupError` naming ``name``."""
    if not np.all(np.isfinite(arr)):
        raise SetupError(f"{name} contain NaN or infinite values")
    return arr


def _contact_pairs(value: Any, n: int, dim: int) -> np.ndarray:
    """The contact history's pairs (M, 2) int64: ``0 <= i < j < n`` or a wall ``-2 dim <= j <= -1``."""
    if value is None:
        return np.zeros((0, 2), np.int64)
    arr = numeric_array("contact_pairs", value, np.int64)
    if arr.size == 0:
        return np.zeros((0, 2), np.int64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise SetupError(f"contact_pairs must have shape (M, 2), got {arr.shape}")
    i, j = arr[:, 0], arr[:, 1]
    bad = (i < 0) | (i >= n) | (j >= n) | (j < -2 * dim) | ((j >= 0) & (j <= i))
    if bad.any():
        k = int(np.argmax(bad))
        raise SetupError(f"contact_pairs row {k} = ({int(i[k])}, {int(j[k])}) names no contact of {n} particles: "
                         f"valid are 0 <= i < j < {n} (particle pairs) and 0 <= i < {n}, -{2 * dim} <= j <= -1 "
                         "(walls)")
    return arr


#: Fields of the contact law, shared by :class:`Material` and ``simulators.spec.TestParams``.
LAW_FIELDS = ("kn", "ks", "friction", "damping", "wall_kn")


@dataclass(frozen=True)
class ContactLaw:
    """The linear contact law of Qu et al. (2019) Eqs. 1-3, as one record validated once.

    Attributes
    ----------
    kn, ks : float
        Normal and tangential contact stiffness, N/m (2D: per unit thickness).
    friction : float
        Coulomb friction coefficient of particle-particle contacts (walls are frictionless),
        in [0, 10].
    damping : float
        Local non-viscous damping coefficient (PFC/YADE), in [0, 1).
    wall_kn : float or None
        Wall normal stiffness, N/m; ``None`` means ``kn``.
    """

    kn: float
    ks: float
    friction: float = 1.0
    damping: float = 0.7
    wall_kn: float | None = None

    def __post_init__(self) -> None:
        # stored as the checked floats, so a numpy scalar or an int becomes a plain float
        object.__setattr__(self, "kn", check_positive("kn", self.kn))
        object.__setattr__(self, "ks", check_positive("ks", self.ks, allow_zero=True))
        object.__setattr__(self, "friction", check_range("friction", self.friction, 0.0, 10.0))
        object.__setattr__(self, "damping", check_range("damping", self.damping, 0.0, 0.999))
        if self.wall_kn is not None:
            object.__setattr__(self, "wall_kn", check_positive("wall_kn", self.wall_kn))

    @property
    def kw(self) -> float:
        """Wall normal stiffness actually used, N/m."""
        return float(self.kn if self.wall_kn is None else self.wall_kn)

    def law(self) -> dict[str, Any]:
        """The contact-law fields alone (:data:`LAW_FIELDS`)."""
        return {f: getattr(self, f) for f in LAW_FIELDS}

    def replace(self, **changes: Any):
        """Return a copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Material(ContactLaw):
    """A contact law and the particles' material: what a packing is made of.

    Attributes
    ----------
    kn, ks, friction, damping, wall_kn
        The contact law (:class:`ContactLaw`).
    density : float
        Particle density, kg/m^3.
    """

    density: float = 2650.0

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "density", check_positive("density", self.density))


@dataclass(frozen=True)
class Packing:
    """The full state of an assembly between walls.

    Attributes
    ----------
    positions : ndarray, shape (N, dim)
        Particle centres, m.
    radii : ndarray, shape (N,)
        Particle radii, m.
    box : ndarray, shape (dim, 2)
        Wall positions ``(lo, hi)`` per axis, m.
    material : Material
        Contact model and particle material.
    stress : float
        Confining stress the packing was compacted to (and is held at), Pa.
    velocities : ndarray, shape (N, dim)
        Translational velocities, m/s.
    spins : ndarray, shape (N, 1) in 2D, (N, 3) in 3D
        Angular velocities, rad/s.
    contact_pairs : ndarray of int64, shape (M, 2)
        Contact history: ``(i, j)`` with ``i < j`` for particle pairs, ``j = -1 - w`` for walls.
    contact_shear : ndarray, shape (M, dim)
        Tangential spring force of each contact in ``contact_pairs``, N, global frame.
    meta : dict
        Provenance (engine, seed, friction used in compaction, steps...); JSON-compatible values.
    """

    positions: np.ndarray
    radii: np.ndarray
    box: np.ndarray
    material: Material
    stress: float = 1.0e6
    velocities: np.ndarray | None = None
    spins: np.ndarray | None = None
    contact_pairs: np.ndarray | None = None
    contact_shear: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Every array is checked here, the one door into a Packing (files, engines, scripts): its
        # type, its exact shape, finite values; the contact history's indices must name
        # particles or walls. A failed check is a SetupError naming the array.
        if not isinstance(self.material, Material):
            raise SetupError(f"material must be a Material, got {type(self.material).__name__} {self.material!r:.60}")
        pos = numeric_array("positions", self.positions)
        if pos.ndim != 2:
            raise SetupError(f"positions must have shape (N, dim), got {pos.shape}")
        n, dim = pos.shape
        check_dim(dim)
        rad = numeric_array("radii", self.radii)
        if rad.shape == (n, 1):
            rad = rad.reshape(n)
        if rad.shape != (n,):
            raise SetupError(f"radii must have shape ({n},) like the {n} positions, got {rad.shape}")
        if n and (not np.all(np.isfinite(rad)) or rad.min() <= 0):
            raise SetupError(f"radii must be positive and finite; smallest is {rad.min()!r}")
        _finite("positions", pos)
        box = _shaped("box", self.box, (dim, 2), flat=True)
        _finite("box", box)
        if np.any(box[:, 1] <= box[:, 0]):
            raise SetupError(f"box must have lo < hi on every axis, got {box.tolist()}")
        vel = np.zeros((n, dim)) if self.velocities is None else _finite(
            "velocities", _shaped("velocities", self.velocities, (n, dim)))
        nrot = 1 if dim == 2 else 3
        spins = np.zeros((n, nrot)) if self.spins is None else _finite(
            "spins", _shaped("spins", self.spins, (n, nrot), flat=dim == 2))
        pairs = _contact_pairs(self.contact_pairs, n, dim)
        shear = np.zeros((len(pairs), dim)) if self.contact_shear is None else _finite(
            "contact_shear", _shaped("contact_shear", self.contact_shear, (len(pairs), dim), empty=True))
        stress = check_positive("stress", self.stress, allow_zero=True)
        if not isinstance(self.meta, dict):
            raise SetupError(f"meta must be a dict, got {type(self.meta).__name__} {self.meta!r:.60}")
        for name, arr in (("positions", pos), ("radii", rad), ("box", box), ("velocities", vel),
                          ("spins", spins), ("contact_pairs", pairs), ("contact_shear", shear)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "stress", stress)
        object.__setattr__(self, "meta", dict(self.meta))

    # ------------------------------------------------------------------ derived geometry
    @property
    def dim(self) -> int:
        """Spatial dimension, 2 or 3."""
        return int(self.positions.shape[1])

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.positions.shape[0])

    @property
    def lengths(self) -> np.ndarray:
        """Specimen side lengths ``hi - lo`` per axis, m, shape (dim,)."""
        return self.box[:, 1] - self.box[:, 0]

    @property
    def volume(self) -> float:
        """Specimen area S (2D, m^2 per unit thickness) or volume V (3D, m^3)."""
        return float(np.prod(self.lengths))

    @property
    def solid_volume(self) -> float:
        """Total particle area (2D) or volume (3D) (Eq. 33 summed over particles)."""
        return solid_volume(self.radii, self.dim)

    @property
    def porosity(self) -> float:
        """Porosity phi = void volume / total volume (Eq. 32)."""
        return 1.0 - self.solid_volume / self.volume

    @property
    def masses(self) -> np.ndarray:
        """Particle masses, kg (2D: per unit thickness), shape (N,)."""
        return self.material.density * particle_volumes(self.radii, self.dim)

    @property
    def inertias(self) -> np.ndarray:
        """Moments of inertia about the centre, kg m^2: m r^2/2 (disc), 2 m r^2/5 (sphere)."""
        f = 0.5 if self.dim == 2 else 0.4
        return f * self.masses * self.radii**2

    def replace(self, **changes: Any) -> "Packing":
        """Return a copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)
