"""Calibration settings: one frozen dataclass, built-in presets and ``--config run.toml`` files.

Presets ``paper-1`` ... ``paper-4`` are the four cases of Section 4.4 of Qu et al. (2019) with
the paper's alpha, eta and beta; ``default`` is a small 2D case that runs in well under a minute
(E = 30 MPa, nu = 0.2 at 1 MPa: no warning, one numba evaluation).
"""

from __future__ import annotations

import dataclasses
import numbers
import tomllib
from dataclasses import dataclass, field
from typing import Any

from .errors import CalibError
from .method_specs import METHOD_SPECS

ESTIMATES = ("fit", "packing", "parameter")

#: Values of settings that older run directories (config.json without a version) did not store:
#: what those runs did.
LEGACY_DEFAULTS = {"surrogate": "none", "box": None}

#: Packing parameter 1/((1-phi) Nc_bar) implied by the paper's row-0 guesses (Tables 3 and 6)
#: through the derived Eqs. 29-30 in the ``intrinsic`` 2D convention (see docs/calibration.md).
PAPER_PACKING_PARAMETER = {2: 0.34002, 3: 0.31868}


@dataclass(frozen=True)
class Settings:
    """Everything a calibration run needs.

    Target: ``E`` (Pa), ``nu`` (None: E only), ``dim``, ``convention`` (2D), ``beta1``, ``beta2``.
    First guess: ``estimate`` (``fit`` Fig. 10, ``packing`` the actual packing, ``parameter``
    an explicit ``packing_parameter`` 1/((1-phi) Nc_bar)), ``guess_convention`` (default:
    ``convention``), ``nu_for_guess`` (E-only targets).
    Packing: ``packing`` (a packing file in any format :mod:`simulators.io` reads, with ``box``
    ``[xlo, xhi, ylo, yhi(, zlo, zhi)]`` for formats without walls) or ``n``, ``radius`` (and
    ``rmax`` for a uniform distribution), ``initial_friction``, ``stress``, ``seed``.
    Tests: ``friction``, ``strain``, ``damping``.
    Method: ``method`` (``scaled`` or ``paper``), ``surrogate`` (``auto``: the ``linear`` engine
    searches and the chosen simulator judges, :mod:`calib.twostage`, whenever the simulator is a
    dynamic one and the mode is ``retest``; ``none``: the method runs on the simulator alone; or
    a simulator name), ``mode`` (``retest`` or ``recompact``),
    ``alpha_n, alpha_s, eta_n, eta_s`` (paper), ``tol``, ``max_evals``.
    ``options``: engine-specific options passed to the simulator.
    """

    simulator: str = "numba"
    dim: int = 2
    E: float = 1.0e7
    nu: float | None = 0.2
    convention: str = "paper"
    beta1: float = 0.5
    beta2: float = 0.5
    estimate: str = "packing"
    packing_parameter: float | None = None
    guess_convention: str | None = None
    nu_for_guess: float = 0.2
    packing: str | None = None
    box: list | None = None
    n: int = 600
    radius: float = 0.1
    rmax: float | None = None
    initial_friction: float = 0.1
    stress: float = 1.0e6
    seed: int = 1
    friction: float = 1.0
    strain: float = 5e-4
    damping: float = 0.7
    method: str = "scaled"
    surrogate: str = "auto"
    mode: str = "retest"
    alpha_n: float = 0.22
    alpha_s: float = 0.22
    eta_n: float = 1e-3
    eta_s: float = 1e-3
    tol: float = 1e-4
    max_evals: int = 10
    options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _check_type(f.name, getattr(self, f.name), str(f.type)))
        if self.method not in METHOD_SPECS:
            raise CalibError(f"method = {self.method!r} is unknown; valid: {', '.join(METHOD_SPECS)}")
        for m in METHOD_SPECS.values():  # every method's own settings, whichever runs (they are stored)
            for o in m.options:
                o.check(getattr(self, o.field))
        if not isinstance(self.options, dict):
            raise CalibError(f"options = {self.options!r} must be a table of engine options (KEY = value)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CalibError(f"seed = {self.seed!r} must be an integer >= 0")
        if self.estimate not in ESTIMATES:
            raise CalibError(f"estimate = {self.estimate!r} is unknown; valid: {', '.join(ESTIMATES)}")
        if self.estimate == "parameter" and not (self.packing_parameter and self.packing_parameter > 0):
            raise CalibError("estimate 'parameter' needs packing_parameter > 0 (1/((1-phi) Nc_bar))")
        if self.nu is None and self.beta2 != 0:
            object.__setattr__(self, "beta1", 1.0)
            object.__setattr__(self, "beta2", 0.0)
        if not (isinstance(self.max_evals, int) and self.max_evals >= 1):
            raise CalibError(f"max_evals = {self.max_evals!r} must be an integer >= 1")
        if not (self.tol > 0):
            raise CalibError(f"tol = {self.tol!r} is outside the valid range (0, inf)")

    def replace(self, **changes: Any) -> "Settings":
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


_KINDS = {"float": (numbers.Real,), "int": (numbers.Integral,), "str": (str,), "dict": (dict,), "list": (list, tuple)}


def _check_type(name: str, value: Any, annotation: str) -> Any:
    """Refuse a value of the wrong type (from a TOML file, a config.json or a script) by name.

    Returns the value as plain Python (``np.int64(600)`` -> ``600``, ``np.float32`` -> float), so
    the settings write to JSON and compare equal however the number was made. A Python ``int`` in
    a float field stays an ``int``: the stored settings (and their hash in a run directory) are
    what they always were.
    """
    kinds = [k.strip() for k in annotation.split("|")]
    if value is None and "None" in kinds:
        return None
    ok = tuple(t for k in kinds for t in _KINDS.get(k, ()))
    if not ok:
        return value
    if isinstance(value, ok) and not isinstance(value, bool) and type(value).__name__ not in ("bool", "bool_"):
        if isinstance(value, numbers.Integral):
            return int(value)
        if isinstance(value, numbers.Real):
            v = float(value)
            if v != v:  # NaN
                raise CalibError(f"{name} = nan is not a number")
            return v
        return value
    raise CalibError(f"{name} = {value!r:.60} must be of type {annotation}, not {type(value).__name__}")


_PAPER_COMMON = dict(method="paper", mode="recompact", convention="paper", guess_convention="intrinsic",
                     estimate="parameter", initial_friction=0.1, stress=1e6, E=1e7, max_evals=12)

PRESETS: dict[str, dict] = {
    # A small 2D case a DEM engineer would call sound: E = 30 MPa at 1 MPa confinement (30 times,
    # inside the 20-1e5 that calib.diagnostics.target_warnings checks; overlaps about 5% of the
    # radius, porosity 0.075 as compacted and 0.085 tested) on a packing compacted without friction (the densest
    # random one, coordination about 5.3, so the network holds when the test stiffens the contacts).
    # It starts from the intrinsic-convention guess (Ks/Kn = 1/3 at nu = 0.2) and converges after
    # one numba evaluation (two-stage). Stiffer targets on this packing are fragile (measured, seed
    # 1): at 40-100 times the stress the test's Kn is 1.4-2 times the guess at which the packing
    # was compacted, weak contacts open, the linear surrogate finds no nearby equilibrium and the
    # run falls back to 4-10 numba evaluations. The paper's cases (paper-1 ... paper-4) keep their
    # printed E = 10 MPa at 1 MPa (10 times: warned of, porosity near 0 or below).
    "default": dict(dim=2, n=600, radius=0.1, E=3e7, nu=0.2, initial_friction=0.0, method="scaled",
                    mode="retest", estimate="packing", guess_convention="intrinsic"),
    # Case 1: 1833 monodisperse discs r = 0.1 m, E and nu, Table 3.
    "paper-1": dict(_PAPER_COMMON, dim=2, n=1833, radius=0.1, nu=0.2, beta1=0.5, beta2=0.5,
                    alpha_n=0.22, alpha_s=0.22, eta_n=1e-3, eta_s=1e-3,
                    packing_parameter=PAPER_PACKING_PARAMETER[2]),
    # Case 2: 1655 discs, r uniform in [0.05, 0.1] m, E and nu, Table 4.
    "paper-2": dict(_PAPER_COMMON, dim=2, n=1655, radius=0.05, rmax=0.1, nu=0.2, beta1=0.5, beta2=0.5,
                    alpha_n=0.2, alpha_s=0.2, eta_n=1e-3, eta_s=1e-3,
                    packing_parameter=PAPER_PACKING_PARAMETER[2]),
    # Case 3: E only, Table 5 (its row 0 is Table 3's: the case-1 packing, although the text says
    # polydisperse).
    "paper-3": dict(_PAPER_COMMON, dim=2, n=1833, radius=0.1, nu=None, beta1=1.0, beta2=0.0,
                    alpha_n=0.24, alpha_s=0.24, eta_n=1e-3, eta_s=1e-3,
                    packing_parameter=PAPER_PACKING_PARAMETER[2]),
    # Case 4: 4369 monodisperse spheres r = 0.25 m, E only, Table 6.
    "paper-4": dict(_PAPER_COMMON, dim=3, n=4369, radius=0.25, nu=None, beta1=1.0, beta2=0.0,
                    alpha_n=0.1, alpha_s=-0.5, eta_n=1e-2, eta_s=1e-2,
                    packing_parameter=PAPER_PACKING_PARAMETER[3]),
}


def from_preset(name: str, **overrides: Any) -> Settings:
    """Settings of preset ``name`` with ``overrides`` applied."""
    if name not in PRESETS:
        raise CalibError(f"case = {name!r} is unknown; valid cases: {', '.join(PRESETS)}")
    return Settings(**{**PRESETS[name], **overrides})


def settings_from_dict(data: dict, source: str) -> Settings:
    """:class:`Settings` from a stored dict that must name every field exactly once.

    Raises
    ------
    CalibError
        Naming unknown and missing keys, or the bad value.
    """
    fields = set(Settings.__dataclass_fields__)
    unknown, missing = sorted(set(data) - fields), sorted(fields - set(data))
    if unknown or missing:
        raise CalibError(f"{source}: " + "; ".join(
            ([f"unknown settings: {', '.join(unknown)}"] if unknown else [])
            + ([f"missing settings: {', '.join(missing)}"] if missing else [])))
    try:
        return Settings(**data)
    except CalibError as exc:
        raise CalibError(f"{source}: {exc}") from None
    except (TypeError, ValueError, AttributeError) as exc:  # a value of the wrong JSON type
        raise CalibError(f"{source}: a setting has a value of the wrong type ({exc})") from None


def load_config(path: str) -> dict:
    """Read a TOML file of settings (same names as :class:`Settings`; a ``case`` key selects a preset,
    ``seeds`` and ``workers`` make it an ensemble, :mod:`calib.ensemble`).

    The file is read through :func:`simulators.reading.read_text` (a regular file, never blocking,
    size-bounded, UTF-8) and every value is checked for its type here, so a wrong type is one
    line naming the key, never an exception from deeper down.

    Raises
    ------
    CalibError
        Missing, not a regular file, not UTF-8 (binary, UTF-16), not TOML, an unknown key or a
        value of the wrong type.
    """
    from simulators.reading import read_text

    text = read_text(path, "config file", error=CalibError)
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:  # RecursionError: arrays nested too deep
        raise CalibError(f"config file {path!r} cannot be read as TOML: {str(exc)[:120]}") from None
    known = set(Settings.__dataclass_fields__) | {"case", "seeds", "workers"}  # seeds, workers: an ensemble
    unknown = sorted(set(data) - known)
    if unknown:
        raise CalibError(f"config file {path!r} has unknown settings: {', '.join(unknown)}; "
                         f"valid: {', '.join(sorted(known))}")
    try:
        for name, value in data.items():
            if name in Settings.__dataclass_fields__:
                _check_type(name, value, str(Settings.__dataclass_fields__[name].type))
        _check_config_keys(data)
    except CalibError as exc:
        raise CalibError(f"config file {path!r}: {exc}") from None
    return data


def _check_config_keys(data: dict) -> None:
    """Types of the keys of a config file that are not :class:`Settings` fields."""
    if "case" in data and not isinstance(data["case"], str):
        raise CalibError(f"case = {data['case']!r} must be a preset name (text), one of {', '.join(PRESETS)}")
    if "workers" in data:
        w = data["workers"]
        if isinstance(w, bool) or not isinstance(w, int) or w < 1:
            raise CalibError(f"workers = {w!r} must be an integer >= 1 (parallel processes)")
    if "seeds" in data:
        v = data["seeds"]
        ok = (isinstance(v, str) or (isinstance(v, int) and not isinstance(v, bool))
              or (isinstance(v, list) and all(isinstance(k, int) and not isinstance(k, bool) for k in v)))
        if not ok:
            raise CalibError(f"seeds = {v!r} must be seeds like \"1-8\" or \"1,3,5\", or a list of integers")
