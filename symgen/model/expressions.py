"""The whitelisting parser of expressions given as text (scene files, events):
a small translator of Python's own syntax tree into sympy. Nothing is ever
evaluated as Python (no eval, no sympify of strings)."""

from __future__ import annotations

import ast
import operator

import sympy as sp

from symgen.errors import InputError
from symgen.model.implicit import KerrSchildR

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
# implicit functions with cheap derivatives (symgen.model.implicit)
FUNCTIONS["kerr_schild_r"] = KerrSchildR
CONSTANTS = {"pi": sp.pi, "E": sp.E}
_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
MAX_LENGTH = 20000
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
        raise InputError(f"cannot parse expression {text!r}: {e.msg}") from None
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
                raise InputError(f"bad call {node.func.id}(...) in {text!r}: {e}") from None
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
        raise InputError(str(e)) from None
    return expr
