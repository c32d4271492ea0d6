"""Scenes from TOML files. Expressions are strings parsed by a small
whitelisting translator of Python's own syntax tree into sympy: nothing in a
scene file is ever evaluated as Python (no eval, no sympify of strings). A scene
file is untrusted data: the paths it names (a sky image) resolve against its own
folder and must stay inside it unless the caller passes allow_outside=True, and
only regular files are read, with size limits (symgen.files)."""

from __future__ import annotations

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package (a dependency there)
    import tomli as tomllib
import os
import unicodedata
from pathlib import Path
from typing import TYPE_CHECKING

import sympy as sp

from symgen.errors import InputError
from symgen.files import confined, read_limited
from symgen.model.expressions import (  # noqa: F401 (FUNCTIONS, CONSTANTS: the scene-file vocabulary)
    CONSTANTS,
    FUNCTIONS,
    MAX_LENGTH,
    MAX_POWER_BITS,
    parse_expression,
)
from symgen.model.hamiltonian import Hamiltonian, reduce_cyclic

if TYPE_CHECKING:
    from symgen.tracing.scenes import Scene
from symgen.tracing import sceneschema as schema

MAX_FILE_BYTES = 1_000_000


def read_file(path):
    """The parsed TOML of a scene file (every read of a scene file goes through here)."""
    path = Path(path)
    raw = read_limited(path, MAX_FILE_BYTES, "scene file")  # regular files only; st_size is not trusted
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise InputError(f"cannot read scene file {path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML: {e}") from None


def _table(data, name, required):
    if name not in data:
        if required:
            raise InputError(
                f"missing table [{name}]"
                if name != "objects"
                else "missing [[objects]]: a scene needs at least one object (e.g. a sky sphere)"
            )
        return {}
    t = data[name]
    if name == "objects":
        if not isinstance(t, list) or not t:
            raise InputError("'objects' must be a non-empty list of tables [[objects]]")
        return t
    if not isinstance(t, dict):
        raise InputError(f"'{name}' must be a table [{name}], got {t!r}")
    return t


def _definitions(table, symbols):
    """Named subexpressions, in the order written: each may use the symbols and
    the definitions before it."""
    schema.value("definitions", {"*": table}, "*", "[definitions]")
    out = {}
    for name, text in table.items():
        name = unicodedata.normalize("NFKC", name)  # as expressions will read it
        if name in symbols or name in CONSTANTS or name in FUNCTIONS or name in out:
            raise InputError(f"[definitions]: '{name}' is already a symbol, constant or function name")
        out[name] = parse_expression(text, {**symbols, **out})
    return out


def load_scene(path: str | os.PathLike, allow_outside: bool = False) -> Scene:
    """Build a Scene from a TOML file (every key: docs/guide/scene-files.md). Paths
    in the file resolve against its folder; allow_outside=True lets them leave it."""
    path = Path(path)
    return scene_from_data(read_file(path), path, allow_outside)


def _declared_names(names):
    """The declared names as Python's parser reads them in expressions (NFKC: 'ﬁ'
    is read as 'fi', a fullwidth 'ｚ' as 'z'); two names that become one are refused."""
    seen = {}
    for n in names:
        norm = unicodedata.normalize("NFKC", n)
        if norm in seen:
            other = seen[norm]
            if other == n:
                raise InputError(f"[hamiltonian]: a name is used twice among q, p and params ({n!r})")
            raise InputError(
                f"[hamiltonian]: the names {other!r} and {n!r} are the same name {norm!r} once "
                "Unicode-normalised (NFKC), as Python's parser reads them; rename one"
            )
        seen[norm] = n
    return [unicodedata.normalize("NFKC", n) for n in names]


def _sky_spec(sky, folder, allow_outside):
    """The scene's sky entry with an image path confined to the scene's folder."""
    if isinstance(sky, str) and sky.strip().lower() != "procedural":
        return str(confined(sky, folder, allow_outside, "sky image"))
    if isinstance(sky, dict) and str(sky.get("type", "procedural")).lower() == "image" and "path" in sky:
        return {**sky, "path": str(confined(sky["path"], folder, allow_outside, "sky image"))}
    return sky


def _camera(data):
    from symgen.tracing.camera import Camera

    cam = _table(data, "camera", True)
    schema.check_keys("camera", cam)
    return Camera(**{k: schema.value("camera", cam, k) for k in schema.keys("camera")})


# with [kerr] the scene is symgen.scenes.kerr: these [integration] keys are its arguments
KERR_INTEGRATION = ("dt", "max_steps")


def _kerr_scene(data, top, path, allow_outside):
    """The built-in Kerr scene (symgen.scenes.kerr) with the file's [kerr], [disk],
    [camera], sky and [integration] dt, max_steps; its Hamiltonian, step function
    and objects are the built-in ones, so the file may not set them."""
    from symgen.tracing import scenes
    from symgen.tracing.disk import ThinDisk

    for t in ("hamiltonian", "definitions", "objects"):
        if t in data:
            raise InputError(
                f"{schema.TABLES[t]} does not go with [kerr]: the built-in Kerr scene has its own "
                "Hamiltonian (Kerr-Schild coordinates) and objects (sky, captured, disk)"
            )
    kt = _table(data, "kerr", True)
    schema.check_keys("kerr", kt)
    kw = {k: schema.value("kerr", kt, k) for k in schema.keys("kerr")}
    if "disk" in data:
        dt_ = _table(data, "disk", True)
        schema.check_keys("disk", dt_)
        kw["disk"] = ThinDisk(**{k: schema.value("disk", dt_, k) for k in schema.keys("disk")})
    integ = _table(data, "integration", False)
    schema.check_keys("integration", integ)
    for k in integ:
        if k not in KERR_INTEGRATION:
            raise InputError(
                f"[integration]: '{k}' is set by the built-in Kerr scene; with [kerr] a file may give "
                f"only {' and '.join(KERR_INTEGRATION)}"
            )
        kw[k] = schema.value("integration", integ, k)
    scene = scenes.kerr(camera=_camera(data), sky=_sky_spec(top["sky"], path.parent, allow_outside), **kw)
    return scenes.renamed(scene, top["name"] or path.stem, top["description"] or str(path))


def scene_from_data(data, path, allow_outside: bool = False):
    """A Scene from the parsed TOML of the file at path (keys: sceneschema.SCHEMA)."""
    from symgen.tracing import scenes
    from symgen.tracing.start import null_start, optical_start

    schema.check_keys("", data)
    top = {k: schema.value("", data, k) for k in ("name", "description", "sky")}
    if "kerr" in data:
        return _kerr_scene(data, top, path, allow_outside)
    if "disk" in data:
        raise InputError("[disk] needs a [kerr] table: the thin disk orbits a Kerr hole (the built-in Kerr scene)")
    hm = _table(data, "hamiltonian", True)
    schema.check_keys("hamiltonian", hm)
    qn, pn = schema.value("hamiltonian", hm, "q"), schema.value("hamiltonian", hm, "p")
    params = schema.value("hamiltonian", hm, "params")
    names = _declared_names([str(n) for n in qn + pn + list(params)])
    nq, npm = len(qn), len(pn)
    qn, pn = names[:nq], names[nq : nq + npm]
    params = dict(zip(names[nq + npm :], params.values()))
    symbols = {n: sp.Symbol(n) for n in names}
    defs = _definitions(_table(data, "definitions", False), symbols)
    H = Hamiltonian(
        parse_expression(schema.value("hamiltonian", hm, "H"), {**symbols, **defs}),
        [symbols[n] for n in qn],
        [symbols[n] for n in pn],
        params={symbols[k]: v for k, v in params.items()},
        name=top["name"] or path.stem,
    )
    camera = _camera(data)
    integ = _table(data, "integration", False)
    schema.check_keys("integration", integ)
    opt = {k: schema.value("integration", integ, k) for k in schema.keys("integration")}
    traced = H
    if opt["start"] == "optical":
        if H.dim != 3:
            raise InputError("start = 'optical' needs exactly three coordinates x, y, z")
        start = optical_start(H)
    else:
        if opt["time"] is None:
            raise InputError("[integration]: start = 'null' needs 'time', the time coordinate (one of q)")
        opt["time"] = unicodedata.normalize("NFKC", opt["time"])
        if opt["time"] not in qn:
            raise InputError(f"[integration]: time coordinate {opt['time']!r} is not in q = {qn}")
        ti = qn.index(opt["time"])
        start = null_start(H, ti, -1)
        traced, _ = reduce_cyclic(H, {ti: 1.0})
    tsym = {str(s): s for s in traced.q + traced.p + tuple(traced.params)}
    tsym.update({k: v for k, v in defs.items() if v.free_symbols <= set(tsym.values())})
    if opt["step_function"] is not None:
        traced = scenes.time_transformed(traced, parse_expression(opt["step_function"], tsym))
    objects = []
    for i, obj in enumerate(_table(data, "objects", True)):
        where = f"[[objects]] #{i + 1}"
        if not isinstance(obj, dict):
            raise InputError(f"{where}: must be a table with 'name' and 'g'")
        schema.check_keys("objects", obj, where)
        shade = schema.value("objects", obj, "shade", where)
        if "checker_size" in obj and shade != "checker":
            raise InputError(f"{where}: 'checker_size' needs shade = \"checker\", got shade = {shade!r}")
        fn = {"sky": scenes.shade_sky, "black": None}.get(shade) or scenes.shade_checker(
            schema.value("objects", obj, "checker_size", where)
        )
        mask = schema.value("objects", obj, "mask", where)
        objects.append(
            scenes.SceneObject(
                schema.value("objects", obj, "name", where),
                parse_expression(schema.value("objects", obj, "g", where), tsym),
                fn,
                mask=None if mask is None else parse_expression(mask, tsym),
                transparent=schema.value("objects", obj, "transparent", where),
                direction=schema.value("objects", obj, "direction", where),
            )
        )
    return scenes.Scene(
        top["name"] or path.stem,
        top["description"] or str(path),
        H,
        traced,
        camera,
        objects,
        start,
        dt=opt["dt"],
        max_steps=opt["max_steps"],
        sky=_sky_spec(top["sky"], path.parent, allow_outside),
        sky_lookup=opt["sky_lookup"],
        scheme=opt["scheme"],
        newton_tol=opt["newton_tol"],
        info={"definitions": {k: str(v) for k, v in defs.items()}},
    )
