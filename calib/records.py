"""A finished run directory's JSON records read back and checked field by field.

``result.json`` and ``config.json`` are files a user can edit, truncate or replace; everything
that reads them back (``stiffcal scan``, ``stiffcal export``) goes through these functions, so
a record of the wrong JSON type (``[1]``, ``[]``, ``"x"``), a missing field or a field of the
wrong type (``settings.dim = "abc"``, ``x.kn = null``) is one :class:`RunDirectoryError` naming
the file and the field, never an exception from a ``float()`` or a dict lookup deeper down.

The files are read through :func:`simulators.reading.read_text`: regular files only, never
blocking, their size bounded by the available memory.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from .errors import CalibError, RunDirectoryError


def read_json_object(path: str | os.PathLike, what: str) -> dict:
    """The JSON object in ``path`` (a dict), or :class:`RunDirectoryError` naming the file.

    Parameters
    ----------
    path : str or PathLike
    what : str
        How the message names the file (``"result file"``).
    """
    from simulators.reading import read_text

    p = os.fspath(path)
    text = read_text(p, what, error=RunDirectoryError)
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:  # RecursionError: nesting deeper than the parser goes
        raise RunDirectoryError(f"{what} {p!r} is not valid JSON ({type(exc).__name__}: {str(exc)[:80]})") from None
    if not isinstance(data, dict):
        raise RunDirectoryError(f"{what} {p!r} holds a JSON {_json_type(data)}, not the object stiffcal writes")
    return data


def checked_result(result: Any, source: str) -> dict:
    """``result`` (a ``result.json``) if its fields have the types stiffcal writes.

    Checked: ``x`` is an object with ``kn`` > 0 and ``ks`` >= 0 finite numbers; ``success`` (if
    present) a boolean; ``convention``, ``message``, ``status_name`` (if present) text;
    ``warnings`` (if present) a list of objects whose ``code`` is text.

    Raises
    ------
    RunDirectoryError
        Naming ``source`` and the field.
    """
    if not isinstance(result, dict):
        raise RunDirectoryError(f"{source} holds a JSON {_json_type(result)}, not a result object")
    x = result.get("x")
    if not isinstance(x, dict):
        raise RunDirectoryError(f"{source}: 'x' must be an object {{\"kn\": ..., \"ks\": ...}}, got {_shown(x)}")
    for key, allow_zero in (("kn", False), ("ks", True)):
        v = x.get(key)
        ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
              and (v >= 0 if allow_zero else v > 0))
        if not ok:
            raise RunDirectoryError(f"{source}: x.{key} = {_shown(v)} must be a number in "
                                    f"{'[0, inf)' if allow_zero else '(0, inf)'} N/m")
    for key in ("convention", "message", "status_name"):
        if result.get(key) is not None and not isinstance(result[key], str):
            raise RunDirectoryError(f"{source}: '{key}' = {_shown(result[key])} must be text")
    if "success" in result and not isinstance(result["success"], bool):
        raise RunDirectoryError(f"{source}: 'success' = {_shown(result['success'])} must be true or false")
    warnings = result.get("warnings", [])
    if not isinstance(warnings, list) or not all(isinstance(w, dict) and isinstance(w.get("code", ""), str)
                                                 for w in warnings):
        raise RunDirectoryError(f"{source}: 'warnings' must be a list of objects with a text 'code', "
                                f"got {_shown(warnings)}")
    return result


def stored_settings(cfg: Any, source: str):
    """The :class:`~calib.settings.Settings` a ``config.json`` records, every field checked.

    A config without ``version`` (an older stiffcal) gets :data:`~calib.settings.LEGACY_DEFAULTS`
    for the fields it did not store.

    Raises
    ------
    RunDirectoryError
        ``cfg`` is no object, has no ``settings`` object, or a setting is missing, unknown or
        of the wrong type (the message names it).
    """
    from simulators.errors import SetupError

    from .settings import LEGACY_DEFAULTS, settings_from_dict

    if not isinstance(cfg, dict):
        raise RunDirectoryError(f"{source} holds a JSON {_json_type(cfg)}, not a run configuration object")
    stored = cfg.get("settings")
    if not isinstance(stored, dict):
        raise RunDirectoryError(f"{source}: 'settings' must be an object, got {_shown(stored)}; "
                                "it was not written by stiffcal calibrate")
    data = stored if "version" in cfg else {**LEGACY_DEFAULTS, **stored}
    try:
        return settings_from_dict(data, source)
    except RunDirectoryError:
        raise
    except (CalibError, SetupError) as exc:
        raise RunDirectoryError(str(exc) if str(exc).startswith(source) else f"{source}: {exc}") from None


def stored_fields(cfg: Any, source: str) -> dict:
    """The ``settings`` object of a ``config.json``, each field it holds of its :class:`Settings` type.

    Unlike :func:`stored_settings`, fields may be missing (a reader that needs a few of them,
    such as ``stiffcal export``, takes defaults for the rest).

    Raises
    ------
    RunDirectoryError
        ``cfg`` is no object, ``settings`` no object, or a field has the wrong type.
    """
    from .settings import Settings, _check_type

    if not isinstance(cfg, dict):
        raise RunDirectoryError(f"{source} holds a JSON {_json_type(cfg)}, not a run configuration object")
    stored = cfg.get("settings", {})
    if not isinstance(stored, dict):
        raise RunDirectoryError(f"{source}: 'settings' must be an object, got {_shown(stored)}")
    fields = Settings.__dataclass_fields__
    try:
        return {k: (_check_type(k, v, str(fields[k].type)) if k in fields else v) for k, v in stored.items()}
    except CalibError as exc:
        raise RunDirectoryError(f"{source}: {exc}") from None


def _json_type(value: Any) -> str:
    return {dict: "object", list: "array", str: "string", bool: "boolean", type(None): "null"}.get(
        type(value), "number")


def _shown(value: Any) -> str:
    if value is None:
        return "null"
    text = json.dumps(value, default=str)
    return f"{_json_type(value)} {text[:40]}{'...' if len(text) > 40 else ''}"
