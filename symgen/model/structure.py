"""What the code generator may exploit in H, decided in bounded time.

H = T(p) + V(q) (separable) is what the explicit splitting schemes need. The
decision never expands H as a whole:

1. Constant factors are distributed over sums (c (T + V) -> c T + c V), a
   linear rewrite, and each additive term is classified by its free symbols.
   No term mixing q and p: separable, proved.
2. Otherwise the terms that mix q and p, M, are evaluated at random points in
   40-digit arithmetic: M(q1, p1) - M(q1, p0) - M(q0, p1) + M(q0, p0) is zero
   for every separable M, so a value far above the arithmetic's rounding is a
   witness that H is not separable (this is what settles metrics such as
   Kerr-Schild's at once).
3. If no point gives a witness, the mixed terms are expanded, but only when the
   number of terms of the expansion, counted beforehand from the expression
   tree, is at most EXPAND_TERMS; terms that cancel then show the separation.
   Otherwise, or if mixed terms remain, H is reported not separable: a safe
   answer (only the explicit schemes are refused), with the reason stated.

The answer "separable" is therefore always a structural proof; "not
separable" is proved when `reason` names a witness point, and otherwise the
safe answer (the reason says so).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import mpmath
import sympy as sp

from symgen.model.functions import FUNCTIONS

EXPAND_TERMS = 4000  # largest expansion attempted in step 3 (terms after expansion)
DIGITS = 40  # working precision of the numeric test
_WITNESS = 1e-20  # |cross difference| / scale above which M is not separable
_BOXES = ((0.3, 1.7), (1.1, 2.9), (-1.7, 1.7), (0.02, 0.9), (-2.9, -1.1))


@dataclass(frozen=True)
class Structure:
    """What the code generator may exploit."""

    separable: bool  # H = T(p) + V(q), proved
    cyclic: tuple  # indices i with dH/dq_i == 0 (p_i is conserved)
    kinetic: sp.Expr | None  # T(p) when separable
    potential: sp.Expr | None
    reason: str = ""  # how the answer was reached (why not separable)


# --- linear rewrites -------------------------------------------------------------
def terms_of(expr, variables):
    """Additive terms of expr with factors free of `variables` distributed over
    sums (2 (a + b) -> 2 a + 2 b, recursively): linear in the size of expr."""
    out = []
    stack = [expr]
    while stack:
        e = stack.pop()
        if e.is_Add:
            stack.extend(reversed(e.args))
            continue
        if e.is_Mul:
            sums = [a for a in e.args if a.is_Add]
            if len(sums) == 1:
                coeff = sp.Mul(*[a for a in e.args if a is not sums[0]])
                if not (coeff.free_symbols & variables):
                    stack.extend(reversed([coeff * t for t in sums[0].args]))
                    continue
        out.append(e)
    return out


def expansion_terms(expr, limit=EXPAND_TERMS):
    """Number of terms of sympy.expand(expr), counted from the tree without
    expanding (an upper bound), or limit + 1 as soon as it exceeds limit."""
    memo = {}

    def count(e):
        if e in memo:
            return memo[e]
        if e.is_Add:
            n = sum(count(a) for a in e.args)
        elif e.is_Mul:
            n = 1
            for a in e.args:
                n *= count(a)
                if n > limit:
                    break
        elif e.is_Pow and e.exp.is_Integer and e.exp > 1:
            k = count(e.base)
            n = math.comb(int(e.exp) + k - 1, k - 1) if k <= limit and e.exp <= 4 * limit else limit + 1
        else:
            n = 1
            for a in e.args:  # expand also works inside functions and denominators
                if a.is_Add or a.is_Mul or a.is_Pow:
                    if count(a) > limit:
                        n = limit + 1
        memo[e] = n = min(n, limit + 1)
        return n

    return count(expr)


# --- high-precision evaluation ----------------------------------------------------
class _Outside(Exception):
    """The point is outside the domain of H (complex value, pole, ...)."""


def evaluate(expr, values, digits=DIGITS):
    """expr at {Symbol: mpf} in `digits`-digit arithmetic, each distinct
    subexpression once. Raises _Outside where H is not real and finite."""
    memo = dict(values)
    with mpmath.workdps(digits):
        return _ev(expr, memo)


def _real(v):
    if isinstance(v, mpmath.mpc):
        if v.imag != 0:
            raise _Outside()
        v = v.real
    if not mpmath.isfinite(v):
        raise _Outside()
    return v


def _ev(e, memo):
    try:
        return memo[e]
    except KeyError:
        pass
    if e.is_Number or isinstance(e, sp.NumberSymbol):
        if e.is_Rational:
            v = mpmath.mpf(int(e.p)) / int(e.q)
        else:
            v = mpmath.mpf(sp.Float(e, DIGITS + 5)._mpf_)
    elif e.is_Add:
        v = mpmath.fsum(_ev(a, memo) for a in e.args)
    elif e.is_Mul:
        v = mpmath.mpf(1)
        for a in e.args:
            v *= _ev(a, memo)
    elif e.is_Pow:
        b, x = _ev(e.base, memo), _ev(e.exp, memo)
        if b == 0 and x <= 0:
            raise _Outside()
        v = b**x
    elif isinstance(e, sp.Piecewise):
        for expr_, cond in e.args:
            if _cond(cond, memo):
                v = _ev(expr_, memo)
                break
        else:
            raise _Outside()
    elif getattr(type(e), "symgen_implicit", False):  # symgen.model.implicit
        v = _ev(type(e).explicit_form(*e.args), memo)
    elif isinstance(e, sp.Function) and type(e).__name__ in FUNCTIONS:
        f = FUNCTIONS[type(e).__name__]
        try:
            v = f.mp(*[_ev(a, memo) for a in e.args])
        except (ValueError, ZeroDivisionError):
            raise _Outside() from None
    elif e.is_Symbol:
        raise _Outside()  # not given a value: cannot decide here
    else:
        raise _Outside()
    v = _real(v)
    memo[e] = v
    return v


def _cond(c, memo):
    if c is sp.true:
        return True
    if c is sp.false:
        return False
    if isinstance(c, sp.And):
        return all(_cond(a, memo) for a in c.args)
    if isinstance(c, sp.Or):
        return any(_cond(a, memo) for a in c.args)
    if isinstance(c, sp.Not):
        return not _cond(c.args[0], memo)
    if isinstance(c, sp.core.relational.Relational):
        a, b = _ev(c.lhs, memo), _ev(c.rhs, memo)
        return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b, "==": a == b, "!=": a != b}[c.rel_op]
    raise _Outside()


def not_separable_witness(mixed, q, p, params, tries=4, seed=20261216):
    """A point (as text) at which the mixed part is numerically not separable,
    or None if none of the tries found one (or H could not be evaluated)."""
    rng = random.Random(seed)
    par = {s: mpmath.mpf(v) for s, v in params.items()}
    found = 0
    for k in range(tries * len(_BOXES)):
        lo, hi = _BOXES[k % len(_BOXES)]
        pt = {s: [mpmath.mpf(rng.uniform(lo, hi)) for _ in range(2)] for s in (*q, *p)}

        def at(iq, ip, pt=pt):
            vals = dict(par)
            vals.update({s: pt[s][iq] for s in q})
            vals.update({s: pt[s][ip] for s in p})
            return evaluate(mixed, vals)

        try:
            with mpmath.workdps(DIGITS):
                m11, m10, m01, m00 = at(1, 1), at(1, 0), at(0, 1), at(0, 0)
                cross = m11 - m10 - m01 + m00
                scale = max(abs(m11), abs(m10), abs(m01), abs(m00), mpmath.mpf(1e-300))
        except _Outside:
            continue
        if abs(cross) > _WITNESS * scale:
            return f"at q = {[float(pt[s][1]) for s in q]}, p = {[float(pt[s][1]) for s in p]}"
        found += 1
        if found >= tries:
            return None
    return None


def nonzero_witness(expr, variables, params, tries=3, seed=20261217):
    """None if expr is zero (shown by expansion where EXPAND_TERMS allows it,
    else at random points in DIGITS-digit arithmetic), else a text saying
    where it is not (or that no test point could be evaluated)."""
    if expr == 0:
        return None
    if expansion_terms(expr) <= EXPAND_TERMS and sp.expand(expr) == 0:
        return None
    rng = random.Random(seed)
    par = {s: mpmath.mpf(v) for s, v in params.items()}
    terms = sp.Add.make_args(expr)
    done = 0
    for k in range(tries * len(_BOXES)):
        lo, hi = _BOXES[k % len(_BOXES)]
        vals = dict(par)
        vals.update({s: mpmath.mpf(rng.uniform(lo, hi)) for s in variables})
        try:
            with mpmath.workdps(DIGITS):
                memo = dict(vals)
                parts = [_ev(t, memo) for t in terms]
                total = mpmath.fsum(parts)
                scale = max([abs(x) for x in parts] + [mpmath.mpf(1e-300)])
        except _Outside:
            continue
        if abs(total) > _WITNESS * scale:
            return f"(it is {float(total):.3g} at {', '.join(f'{s} = {float(vals[s]):.6g}' for s in variables)})"
        done += 1
        if done >= tries:
            return None
    return "(it could not be evaluated to a real number at any test point)" if done == 0 else None


# --- the analysis -------------------------------------------------------------------
def analyse(expr, q, p, params=None, free=None) -> Structure:
    """The Structure of H = expr(q, p; params); see the module docstring.
    free: expr's free symbols, if known."""
    qs, ps = frozenset(q), frozenset(p)
    free = expr.free_symbols if free is None else free
    cyclic = tuple(i for i, s in enumerate(q) if s not in free)
    terms = terms_of(expr, qs | ps)
    fs = [t.free_symbols for t in terms]
    mixed = [t for t, f in zip(terms, fs) if f & qs and f & ps]
    if mixed:
        m = sp.Add(*mixed)
        where = not_separable_witness(m, q, p, params or {})
        if where is not None:
            return Structure(
                False, cyclic, None, None, f"d2H/dq dp is not zero: the terms mixing q and p do not separate {where}"
            )
        n = expansion_terms(m)
        if n > EXPAND_TERMS:
            return Structure(
                False,
                cyclic,
                None,
                None,
                f"undecided, treated as not separable: terms mix q and p and expanding them would give more than "
                f"{EXPAND_TERMS} terms (symgen.model.structure.EXPAND_TERMS); "
                "write H as T(p) + V(q) if it is separable",
            )
        rest = [t for t in terms if not any(t is x for x in mixed)]
        terms = rest + list(sp.Add.make_args(sp.expand(m)))
        fs = [t.free_symbols for t in terms]
        left = [t for t, f in zip(terms, fs) if f & qs and f & ps]
        if left:
            return Structure(
                False,
                cyclic,
                None,
                None,
                f"treated as not separable: terms mixing q and p remain after expansion (e.g. {sp.sstr(left[0])[:80]})",
            )
    kinetic = sp.Add(*[t for t, f in zip(terms, fs) if not f & qs])
    potential = sp.Add(*[t for t, f in zip(terms, fs) if f & qs])
    how = "after expansion of the terms mixing q and p" if mixed else "no term mixes q and p"
    return Structure(True, cyclic, kinetic, potential, f"separable: {how}")
