"""One pass over the distinct subexpressions of a user's expression: the checks
symgen.Hamiltonian makes before anything else (functions symgen can print,
constants a double can hold, no complex numbers) and its size."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.functions.elementary.piecewise import ExprCondPair

from symgen.errors import HamiltonianError, UnsupportedFunctionError
from symgen.model.dag import fold
from symgen.model.functions import SUPPORTED

DOUBLE_MAX = 1.7976931348623157e308
DOUBLE_MIN_NORMAL = 2.2250738585072014e-308
_BOOLEAN_OK = (sp.And, sp.Or, sp.Not, sp.core.relational.Relational, sp.logic.boolalg.BooleanAtom)


@dataclass(frozen=True)
class Scan:
    nodes: int  # distinct subexpressions
    operations: int  # operations of the expression written out as a tree (sympy.count_ops-like)
    functions: frozenset  # names of the functions used
    symbols: frozenset  # free symbols


def _number_problem(x) -> str | None:
    """Why the constant x cannot be a double in the C code, or None."""
    if x.is_Rational:
        p, q = int(x.p), int(x.q)
        if p == 0:
            return None
        try:
            v = abs(p / q)  # correctly rounded
        except OverflowError:
            return "too large"
    elif x.is_Float:
        v = abs(float(x))
        if v == float("inf"):
            return "too large"
        if v == 0.0 and x != 0:
            return "too small"
        if v == 0.0:
            return None
    else:
        return None
    if v > DOUBLE_MAX:
        return "too large"
    if v < DOUBLE_MIN_NORMAL:
        return "too small"
    return None


def scan(expr, what="H", functions_only_supported=True) -> Scan:
    """Check expr for what the C code cannot represent; raise a clear error
    naming the first problem. Linear in the number of distinct subexpressions.
    functions_only_supported=False: check the constants only."""
    seen = set()
    stack = [expr]
    functions, bad, symbols = set(), set(), set()
    while stack:
        e = stack.pop()
        if e in seen:
            continue
        seen.add(e)
        if e.is_Atom:
            if e.is_Symbol:
                symbols.add(e)
                continue
            if isinstance(e, (sp.NumberSymbol, sp.logic.boolalg.BooleanAtom)):
                continue
            if e is sp.nan or e is sp.zoo or e.is_infinite:
                raise HamiltonianError(
                    f"{what} contains the non-finite constant {e}; a Hamiltonian must be finite "
                    "(look for a division by zero or a limit sympy could not take)"
                )
            if e is sp.I or (e.is_number and e.is_real is False):
                raise HamiltonianError(f"{what} contains the complex constant {e}; a Hamiltonian must be real")
            if e.is_Number:
                why = _number_problem(e)
                if why is not None:
                    text = sp.sstr(e)
                    text = text if len(text) <= 40 else text[:37] + "..."
                    raise HamiltonianError(
                        f"{what} contains the constant {text}, {why} for a double "
                        f"(|x| must be 0 or between {DOUBLE_MIN_NORMAL:.4g} and {DOUBLE_MAX:.4g}); rescale H"
                    )
            else:
                bad.add(type(e).__name__)
            continue
        name = type(e).__name__
        if name in SUPPORTED:
            functions.add(name)
        elif getattr(type(e), "symgen_implicit", False):  # symgen.model.implicit: printed explicitly
            functions.add(name)
            stack.append(type(e).explicit_form(*e.args))
        elif isinstance(e, sp.Function):
            bad.add(name)
        elif not (
            e.is_Add
            or e.is_Mul
            or e.is_Pow
            or isinstance(e, (sp.Piecewise, ExprCondPair))
            or isinstance(e, _BOOLEAN_OK)
        ):
            bad.add(type(e).__name__)
        stack.extend(e.args)
    if bad and functions_only_supported:
        raise UnsupportedFunctionError(
            f"{what} uses {', '.join(sorted(bad))}, which symgen cannot print to C; "
            f"supported functions: {', '.join(sorted(SUPPORTED))}. "
            "Rewrite H with these (e.g. sympy's .rewrite) or substitute a numeric value"
        )
    return Scan(len(seen), tree_operations(expr), frozenset(functions), frozenset(symbols))


def tree_operations(expr) -> int:
    """Operations of expr written out as a tree (n - 1 per n-ary sum or product,
    one per power or function call), counted over the distinct subexpressions:
    shared subtrees cost their count once, so a deep DAG is counted quickly."""
    return fold(expr, lambda e: 0, lambda e, kids: (len(kids) - 1 if (e.is_Add or e.is_Mul) else 1) + sum(kids))


def check_constants(expr, what="H") -> None:
    """Refuse complex, non-finite and out-of-double-range constants in expr."""
    scan(expr, what, functions_only_supported=False)
