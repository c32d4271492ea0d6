"""Scenes from TOML files. Expressions are strings parsed by a small
whitelisting translator of Python's own syntax tree into sympy: nothing in a
scene file is ever evaluated as Python (no eval, no sympify of strings)."""

from __future__ import annotations

import ast
import operator
from pathlib import Path

import sympy as sp

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package (a dependency there)
    import tomli as tomllib

from symgen.errors import InputError
from symgen.model.hamiltonian import Hamiltonian, reduce_cyclic

FUNCTIONS = {
    name: getattr(sp, name)
    for name in (
        "sqrt",
        "exp",
        "log",
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "atan2",
        "sinh",
        "cosh",
        "tanh",
        "asinh",
        "acosh",
        "atanh",
        "Abs",
        "sign",
        "Min",
        "Max",
        "erf",
    )
}
FUNCTIONS.update({"abs": sp.Abs, "min": sp.Min, "max": sp.Max})
CONSTANTS = {"pi": sp.pi, "E": sp.E}
_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
MAX_LENGTH = 20000
MAX_FILE_BYTES = 1_000_000
MAX_POWER_BITS = 4096  # a numeric power b**e with |e| log2|b| beyond this is refused (9**9**9)


def _power(base, exp, text):
    if isinstance(base, sp.Number) and isinstance(exp, sp.Number) and base not in (0, 1, -1):
        import math

        try:
            bits = abs(float(exp)) * abs(math.log2(abs(float(base))))
        except (OverflowError, ValueError, TypeError):
            bits = float("inf")
        if not bits <= MAX_POWER_BITS:
            raise InputError(
                f"the number {base}**{exp} in {text!r} is too large to compute; write the value as a float"
            )
    return base**exp


def parse_expression(text, symbols):
    """A sympy expression from text, using only numbers, the given symbols
    {name: Symbol}, + - * / ** and the functions in FUNCTIONS."""
    if not isinstance(text, str):
        raise InputError(f"expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.replace("^", "**"), mode="eval")
    except SyntaxError as e:
        raise InputError(f"cannot parse expression {text!r}: {e.msg}") from e
    except (RecursionError, MemoryError):
        raise InputError(f"expression {text[:60]!r}... is nested too deeply to parse; split it up") from None

    def conv(node):
        if isinstance(node, ast.Expression):
            return conv(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return sp.Integer(node.value) if isinstance(node.value, int) else sp.Float(node.value)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise InputError(f"unknown name {node.id!r} in {text!r}; declare it as a coordinate, momentum or parameter")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return _power(conv(node.left), conv(node.right), text)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](conv(node.left), conv(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = conv(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            f = FUNCTIONS.get(node.func.id)
            if f is None:
                raise InputError(
                    f"function {node.func.id!r} is not allowed in scene files; allowed: {', '.join(sorted(FUNCTIONS))}"
                )
            args = [conv(a) for a in node.args]
            try:
                return f(*args)
            except (TypeError, ValueError) as e:
                raise InputError(f"bad call {node.func.id}(...) in {text!r}: {e}") from e
        raise InputError(f"{type(node).__name__} is not allowed in scene expressions ({text!r})")

    try:
        expr = conv(tree)
    except RecursionError:
        raise InputError(f"expression {text[:60]!r}... is nested too deeply; split it up") from None
    from symgen.errors import HamiltonianError
    from symgen.model.hamiltonian import _free_of_complex

    try:  # 1/0, 1e400, sqrt(-1): refuse here, with the text, for objects as well as H
        _free_of_complex(expr, f"expression {text!r}")
    except HamiltonianError as e:
        raise InputError(str(e)) from e
    return expr


def _get(table, key, kind, where, default=None, required=True):
    if key not in table:
        if required and default is None:
            raise InputError(f"{where}: missing '{key}'")
        return default
    value = table[key]
    if not isinstance(value, kind):
        raise InputError(f"{where}: '{key}' must be {kind.__name__ if isinstance(kind, type) else kind}")
    return value


def _number(table, key, default, where, integer=False):
    v = table.get(key, default)
    if (
        isinstance(v, bool)
        or not isinstance(v, int if integer else (int, float))
        or not (abs(v) < float("inf"))
        or v <= 0
    ):
        raise InputError(f"{where}: '{key}' must be a positive {'integer' if integer else 'number'}, got {v!r}")
    return v if integer else float(v)


def load_scene(path):
    """Build a Scene from a TOML file (the format: the scene-file reference of the documentation)."""
    from symgen.tracing import scenes
    from symgen.tracing.camera import Camera

    path = Path(path)
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise InputError(f"scene file {path} is larger than {MAX_FILE_BYTES} bytes")
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"scene file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read scene file {path}: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML: {e}") from e
    hm = _get(data, "hamiltonian", dict, str(path))
    qn = _get(hm, "q", list, "[hamiltonian]")
    pn = _get(hm, "p", list, "[hamiltonian]")
    params = _get(hm, "params", dict, "[hamiltonian]", default={}, required=False)
    names = [str(n) for n in qn + pn + list(params)]
    for n in names:
        if not n.isidentifier():
            raise InputError(f"[hamiltonian]: {n!r} is not a valid symbol name")
    if len(set(names)) != len(names):
        raise InputError("[hamiltonian]: a name is used twice among q, p and params")
    symbols = {n: sp.Symbol(n) for n in names}
    H = Hamiltonian(
        parse_expression(_get(hm, "H", str, "[hamiltonian]"), symbols),
        [symbols[n] for n in qn],
        [symbols[n] for n in pn],
        params={symbols[k]: v for k, v in params.items()},
        name=data.get("name", path.stem),
    )
    cam = _get(data, "camera", dict, str(path))
    try:
        camera = Camera(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in cam.items()})
    except TypeError as e:
        raise InputError(f"[camera]: {e}") from e
    integ = _get(data, "integration", dict, str(path), default={}, required=False)
    start_rule = integ.get("start", "optical")
    traced = H
    if start_rule == "optical":
        start = scenes._optical_start(H)
        if H.dim != 3:
            raise InputError("start = 'optical' needs exactly three coordinates x, y, z")
    elif start_rule == "null":
        tname = _get(integ, "time", str, "[integration]")
        if tname not in qn:
            raise InputError(f"[integration]: time coordinate {tname!r} is not in q")
        ti = qn.index(tname)
        full_start = scenes._null_start_quadratic(H, ti, -1)
        traced, keep = reduce_cyclic(H, {ti: 1.0})

        def start(scene, origins, directions):
            q, p = full_start(scene, origins, directions)
            return q[:, keep], p[:, keep]
    else:
        raise InputError(f"[integration]: start must be 'optical' or 'null', got {start_rule!r}")
    tsym = {str(s): s for s in traced.q + traced.p + tuple(traced.params)}
    if "step_function" in integ:
        traced = scenes.time_transformed(traced, parse_expression(integ["step_function"], tsym))
    objects = []
    shades = {"sky": scenes.shade_sky, "black": None}
    for i, obj in enumerate(_get(data, "objects", list, str(path))):
        where = f"[[objects]] #{i + 1}"
        if not isinstance(obj, dict):
            raise InputError(f"{where}: must be a table with 'name' and 'g'")
        shade = obj.get("shade", "black")
        if shade == "checker":
            fn = scenes.shade_checker(_number(obj, "checker_size", 1.0, where))
        elif shade in shades:
            fn = shades[shade]
        else:
            raise InputError(f"{where}: shade must be 'sky', 'checker' or 'black'")
        objects.append(
            scenes.SceneObject(_get(obj, "name", str, where), parse_expression(_get(obj, "g", str, where), tsym), fn)
        )
    return scenes.Scene(
        data.get("name", path.stem),
        data.get("description", str(path)),
        H,
        traced,
        camera,
        objects,
        start,
        dt=_number(integ, "dt", 0.01, "[integration]"),
        max_steps=_number(integ, "max_steps", 20000, "[integration]", integer=True),
        sky=data.get("sky"),
        sky_lookup=integ.get("sky_lookup", "direction"),
        scheme=_get(integ, "scheme", str, "[integration]", default="gl4", required=False),
        newton_tol=_number(integ, "newton_tol", 1e-14, "[integration]"),
    )
