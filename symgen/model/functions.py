"""The functions a Hamiltonian may use: one table, read by the constructor's
check (symgen.Hamiltonian), the C printer, the dual-number backend and the
structure analysis' numeric evaluator.

Each entry names the sympy class, the sg_dual.h routine of autodiff mode
(``None`` where that backend treats the function by a rule of its own:
Piecewise, Min, Max) and the mpmath function that evaluates it to high
precision. Functions defined implicitly (symgen.model.implicit, marked
``symgen_implicit``) are accepted besides these: they are checked, printed and
evaluated through their explicit forms."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mpmath


@dataclass(frozen=True)
class Function:
    name: str  #: sympy class name (type(f).__name__)
    arity: int  #: number of arguments (0: any, Piecewise)
    dual: str | None  #: sg_dual.h routine suffix (sg_d1_<dual>), None: special rule
    mp: Callable | None  #: mpmath evaluation (None: special rule)


def _sign(x):
    return mpmath.mpf(0) if x == 0 else mpmath.mpf(1 if x > 0 else -1)


_TABLE = [
    Function("exp", 1, "exp", mpmath.exp),
    Function("log", 1, "log", mpmath.log),
    Function("sin", 1, "sin", mpmath.sin),
    Function("cos", 1, "cos", mpmath.cos),
    Function("tan", 1, "tan", mpmath.tan),
    Function("asin", 1, "asin", mpmath.asin),
    Function("acos", 1, "acos", mpmath.acos),
    Function("atan", 1, "atan", mpmath.atan),
    Function("atan2", 2, "atan2", mpmath.atan2),
    Function("sinh", 1, "sinh", mpmath.sinh),
    Function("cosh", 1, "cosh", mpmath.cosh),
    Function("tanh", 1, "tanh", mpmath.tanh),
    Function("asinh", 1, "asinh", mpmath.asinh),
    Function("acosh", 1, "acosh", mpmath.acosh),
    Function("atanh", 1, "atanh", mpmath.atanh),
    Function("erf", 1, "erf", mpmath.erf),
    Function("Abs", 1, "abs", abs),
    Function("sign", 1, "sign", _sign),
    Function("Min", 0, None, min),
    Function("Max", 0, None, max),
    Function("Piecewise", 0, None, None),
]
FUNCTIONS: dict[str, Function] = {f.name: f for f in _TABLE}
SUPPORTED: frozenset[str] = frozenset(FUNCTIONS)
