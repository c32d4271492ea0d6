"""Every key a scene file may contain: its table, type, default and meaning.

`SCHEMA` is the one list: the loader validates against it, docs/guide/scene-files.md
documents it (a test checks that the page lists exactly these keys), and the
tests try a bad value for every key. A key that is not in its table is
refused with the nearest valid key, or with the table it belongs in."""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from symgen.errors import InputError

REQUIRED = object()  # default of a key that must be given


@dataclass(frozen=True)
class Key:
    table: str  #: "" for the top level, "hamiltonian", "camera", ..., "objects" (each entry)
    name: str
    kind: str  #: the type as the docs state it
    default: Any  #: REQUIRED, None (absent: see doc) or the value used when absent
    doc: str
    check: Callable  #: value -> value (converted), or raises ValueError with the reason
    bad: Any  #: a value the check refuses (for the tests)


def _string(v):
    if not isinstance(v, str):
        raise ValueError("must be a string")
    return v


def _choice(*options):
    def check(v):
        if v not in options:
            raise ValueError("must be one of " + ", ".join(repr(o) for o in options))
        return v

    return check


def _positive(integer=False):
    def check(v):
        if (
            isinstance(v, bool)
            or not isinstance(v, numbers.Integral if integer else numbers.Real)
            or not math.isfinite(v)
            or v <= 0
        ):
            raise ValueError(f"must be a positive {'integer' if integer else 'number'}")
        return int(v) if integer else float(v)

    return check


def _names(v):
    if not isinstance(v, list) or not v or not all(isinstance(n, str) for n in v):
        raise ValueError("must be a non-empty list of names")
    for n in v:
        if not n.isidentifier():
            raise ValueError(f"{n!r} is not a valid symbol name")
    return v


def _numbers_table(v):
    if not isinstance(v, dict):
        raise ValueError("must be a table {name = number}")
    for k, x in v.items():
        if not k.isidentifier():
            raise ValueError(f"{k!r} is not a valid symbol name")
        if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x):
            raise ValueError(f"{k} must be a finite number")
    return {k: float(x) for k, x in v.items()}


def _expressions_table(v):
    if not isinstance(v, dict):
        raise ValueError('must be a table {name = "expression"}')
    for k, x in v.items():
        if not k.isidentifier():
            raise ValueError(f"{k!r} is not a valid name")
        if not isinstance(x, str):
            raise ValueError(f"{k} must be an expression string")
    return v


def _vector(v):
    if (
        not isinstance(v, list)
        or len(v) != 3
        or not all(isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    ):
        raise ValueError("must be a list of three finite numbers")
    return tuple(float(x) for x in v)


def _fov(v):
    v = _positive()(v)
    if not v < 180:
        raise ValueError("must satisfy 0 < fov_deg < 180")
    return v


def _sky(v):
    if isinstance(v, str):
        return v
    if isinstance(v, dict):
        return dict(v)
    raise ValueError('must be "procedural", an image path or a table {type = ..., ...}')


def _boolean(v):
    if not isinstance(v, bool):
        raise ValueError("must be true or false")
    return v


def _number(v):
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
        raise ValueError("must be a finite number")
    return float(v)


def _disk_edge(v):
    if v == "isco":
        return v
    if isinstance(v, str):
        raise ValueError('must be "isco" or a radius > 0')
    return _positive()(v)


def _emissivity(v):
    if v == "novikov-thorne":
        return v
    if isinstance(v, str):
        raise ValueError('must be "novikov-thorne" or a power-law index (a number)')
    return _number(v)


SCHEMA = [
    Key("", "name", "string", None, "the scene's name (default: the file name without .toml)", _string, 3),
    Key(
        "",
        "description",
        "string",
        None,
        "one line shown by `symgen scenes`-like listings (default: the file's path)",
        _string,
        ["x"],
    ),
    Key(
        "",
        "sky",
        "string or table",
        "procedural",
        '"procedural" (the default sky), the path of an equirectangular image, or a table '
        '{type = "procedural", grid_deg, stars, seed} / {type = "image", path}',
        _sky,
        5,
    ),
    Key("hamiltonian", "q", "list of names", REQUIRED, "the coordinates", _names, ["x", 3]),
    Key("hamiltonian", "p", "list of names", REQUIRED, "the momenta, one per coordinate", _names, "px"),
    Key(
        "hamiltonian",
        "params",
        "table of numbers",
        {},
        "runtime parameters {name = default value}: "
        "changed without recompiling (`scene.with_params`, `symgen render --param`)",
        _numbers_table,
        {"a": "fast"},
    ),
    Key("hamiltonian", "H", "expression", REQUIRED, "the Hamiltonian in q, p, params and definitions", _string, 1.5),
    Key(
        "definitions",
        "*",
        "expression",
        None,
        'named subexpressions {name = "expression"}, each '
        "usable in H, step_function, objects and later definitions (in the order written)",
        _expressions_table,
        {"r": 2},
    ),
    Key("camera", "position", "3 numbers", REQUIRED, "where the camera is", _vector, [0, 0]),
    Key("camera", "look_at", "3 numbers", REQUIRED, "the point at the image's centre", _vector, "origin"),
    Key("camera", "up", "3 numbers", (0.0, 0.0, 1.0), "the direction that is up in the image", _vector, [0, 0, "z"]),
    Key("camera", "fov_deg", "number", 60.0, "horizontal field of view in degrees, 0 < fov_deg < 180", _fov, 200),
    Key("camera", "width", "integer", 400, "image width in pixels", _positive(integer=True), 0),
    Key("camera", "height", "integer", 400, "image height in pixels", _positive(integer=True), 2.5),
    Key(
        "integration",
        "dt",
        "number",
        0.01,
        "step in the traced system's time (after the time transformation)",
        _positive(),
        -0.5,
    ),
    Key(
        "integration",
        "max_steps",
        "integer",
        20000,
        "steps per ray before it ends with max_steps",
        _positive(integer=True),
        2.5,
    ),
    Key(
        "integration",
        "start",
        "string",
        "optical",
        'the start rule: "optical" (H = 1/2 m(q)|p|^2, '
        'three coordinates) or "null" (a metric H = 1/2 g^{mu nu} p_mu p_nu traced into the past, '
        "p_t = +1, `time` removed)",
        _choice("optical", "null"),
        "teleport",
    ),
    Key("integration", "time", "name", None, 'the time coordinate (one of q); required by start = "null"', _string, 0),
    Key(
        "integration",
        "step_function",
        "expression",
        None,
        "a time transformation g(q) > 0: the kernel "
        "integrates K = g H (steps of g dt in the ray's own parameter); default none",
        _string,
        1,
    ),
    Key(
        "integration",
        "sky_lookup",
        "string",
        "direction",
        '"direction": the sky is looked up by the ray\'s final direction; "position": by where it ends (a sky sphere)',
        _choice("direction", "position"),
        "sideways",
    ),
    Key("integration", "scheme", "string", "gl4", "the integrator (`symgen.schemes()`)", _string, 4),
    Key("integration", "newton_tol", "number", 1e-14, "tolerance of the implicit iteration", _positive(), 0),
    Key(
        "objects",
        "name",
        "string",
        REQUIRED,
        "the status of rays that end on it (unique; not an outcome name such as max_steps)",
        _string,
        7,
    ),
    Key(
        "objects",
        "g",
        "expression",
        REQUIRED,
        "the surface g(q) = 0; rays are free where g > 0 and end where g crosses zero",
        _string,
        0.5,
    ),
    Key(
        "objects",
        "shade",
        "string",
        "black",
        'what it shows: "black", "sky" (the sky, as sky_lookup says) or "checker" (a checkerboard in x and y)',
        _choice("black", "sky", "checker"),
        "glitter",
    ),
    Key(
        "objects", "checker_size", "number", 1.0, 'the checker\'s square size (shade = "checker" only)', _positive(), 0
    ),
    Key(
        "objects",
        "mask",
        "expression",
        None,
        "a crossing counts only where mask > 0 (e.g. a disk between two radii); default none",
        _string,
        2,
    ),
    Key(
        "objects",
        "transparent",
        "boolean",
        False,
        "true: crossings are recorded and the ray goes on (it never ends here, and is not shaded by it)",
        _boolean,
        "yes",
    ),
    Key(
        "objects",
        "direction",
        "integer",
        -1,
        "which crossings count: -1 g falling through zero (from the free side), +1 rising, 0 both",
        _choice(-1, 0, 1),
        2,
    ),
    # --- the built-in Kerr scene (symgen.scenes.kerr) and its thin disk
    Key(
        "kerr",
        "a",
        "number",
        0.9,
        "spin parameter, |a| < M (a runtime parameter: `--param a=...`); spin along +z",
        _number,
        "fast",
    ),
    Key("kerr", "M", "number", 1.0, "mass (a runtime parameter)", _positive(), 0),
    Key("kerr", "sky_radius", "number", 1000.0, "radius of the sky sphere (beyond the camera)", _positive(), -5),
    Key(
        "disk",
        "inner",
        '"isco" or number',
        "isco",
        'inner edge: "isco" (of the disk\'s sense of rotation; follows `--param a=...`) or a radius',
        _disk_edge,
        "edge",
    ),
    Key("disk", "outer", "number", 20.0, "outer edge radius (> inner)", _positive(), 0),
    Key("disk", "prograde", "boolean", True, "true: the disk orbits with the hole's rotation", _boolean, "yes"),
    Key(
        "disk",
        "emissivity",
        "string or number",
        "novikov-thorne",
        '"novikov-thorne" (Page-Thorne flux, zero at the ISCO) or a power-law index q (I_em ~ r^-q)',
        _emissivity,
        "blackbody",
    ),
    Key(
        "disk",
        "opaque",
        "boolean",
        True,
        "true: rays end on the disk; false: optically thin, every crossing adds its light and the ray goes on",
        _boolean,
        1,
    ),
]

TABLES = {
    "": "the top level",
    "hamiltonian": "[hamiltonian]",
    "definitions": "[definitions]",
    "camera": "[camera]",
    "integration": "[integration]",
    "objects": "[[objects]]",
    "kerr": "[kerr]",
    "disk": "[disk]",
}
_BY_TABLE: dict[str, dict[str, Key]] = {}
for _k in SCHEMA:
    _BY_TABLE.setdefault(_k.table, {})[_k.name] = _k


def keys(table: str) -> dict[str, Key]:
    return _BY_TABLE.get(table, {})


def _where(table):
    return TABLES.get(table, f"[{table}]")


def check_keys(table: str, values: dict, where: str | None = None):
    """Refuse keys that do not belong in `table`, naming the nearest valid key or
    the table where the key belongs."""
    where = where or _where(table)
    valid = [k for k in keys(table) if k != "*"]
    for key in values:
        if key in valid:
            continue
        if table == "":
            if key in TABLES and key:
                continue
            close = difflib.get_close_matches(key, valid + [t for t in TABLES if t], n=1)
        else:
            close = difflib.get_close_matches(key, valid, n=1)
        home = [t for t, ks in _BY_TABLE.items() if key in ks and t != table]
        if home:
            raise InputError(f"{where}: '{key}' does not belong here; it belongs in {_where(home[0])}")
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise InputError(f"{where}: unknown key '{key}'{hint} (valid keys: {', '.join(valid)})")


def value(table: str, values: dict, name: str, where: str | None = None):
    """The checked value of key `name` in `table`, or its default (InputError for
    a missing required key or a bad value, naming the key, the value and what is allowed)."""
    where = where or _where(table)
    spec = keys(table)[name]
    if name not in values:
        if spec.default is REQUIRED:
            raise InputError(f"{where}: missing '{name}' ({spec.kind}: {spec.doc})")
        return spec.default
    try:
        return spec.check(values[name])
    except ValueError as e:
        raise InputError(f"{where}: '{name}' {e}, got {values[name]!r}") from None
