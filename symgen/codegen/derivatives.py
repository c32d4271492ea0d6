"""Symbolic derivatives of H: the gradient and the Hessian blocks Newton needs."""

from __future__ import annotations

import sympy as sp

from symgen.model.implicit import implicit_applications


def _clean(expr):
    # d/dx Abs(x) = sign(x) and d/dx sign(x) = 2 DiracDelta(x): the delta is zero
    # almost everywhere, which is the value a floating-point kernel can use.
    if expr.has(sp.DiracDelta):
        expr = expr.replace(lambda e: isinstance(e, sp.DiracDelta), lambda e: sp.S.Zero)
    return expr


def diff(expr, s):
    """d expr / d s. Functions marked ``symgen_implicit`` (symgen.model.implicit)
    go through the chain rule in factored form, dH/ds|_f + dH/df df/ds, so that
    dH/df is one common subexpression of all components (sympy's own diff
    spreads df/ds over every term where f occurs)."""
    return _Chain(expr).diff(s)


class _Chain:
    """expr with its implicit functions as symbols f_k; dH/df_k once for all variables."""

    def __init__(self, expr):
        self.expr = expr
        self.apps = implicit_applications(expr)
        self.dummies = [sp.Dummy(f"f{k}", real=True) for k in range(len(self.apps))]
        self.to_dummy = dict(zip(self.apps, self.dummies))
        self.back = dict(zip(self.dummies, self.apps))
        self.e = expr.xreplace(self.to_dummy) if self.apps else expr
        self._dedf = {}

    def diff(self, s):
        if not self.apps:
            return _clean(sp.diff(self.expr, s))
        out = sp.diff(self.e, s)
        for f, d in zip(self.apps, self.dummies):
            df = sp.diff(f, s)
            if df != 0:
                if d not in self._dedf:
                    self._dedf[d] = sp.diff(self.e, d)
                out = out + self._dedf[d] * df.xreplace(self.to_dummy)
        return _clean(out.xreplace(self.back))


def _sparse_diff(expr, variables):
    """{v: d expr / d v} for the v of `variables` that expr depends on, summing
    the derivatives of each additive term over the variables that term contains
    (sympy.diff of a whole sum differentiates every term for every variable:
    d times the work for d variables). With implicit functions: their factored
    chain rule (_Chain), for the variables expr contains."""
    want = set(variables)
    if implicit_applications(expr):
        c = _Chain(expr)
        free = expr.free_symbols
        return {v: d for v in variables if v in free for d in [c.diff(v)] if d != 0}
    acc = {}
    for t in sp.Add.make_args(expr):
        for v in t.free_symbols & want:
            acc.setdefault(v, []).append(t.diff(v))
    return {v: _clean(sp.Add(*ts)) for v, ts in acc.items()}


def gradient(expr, q, p):
    """(dH/dq, dH/dp) as lists of sympy expressions."""
    g = _sparse_diff(expr, (*q, *p))
    return [g.get(s, sp.S.Zero) for s in q], [g.get(s, sp.S.Zero) for s in p]


def hessian_blocks(expr, q, p):
    """(Hqq, Hqp, Hpp) as lists of rows; Hqp[i][j] = d2H / dq_i dp_j.

    Hqq and Hpp are symmetric: only their upper triangles are differentiated and
    the lower ones filled by reference, halving the work."""
    dq, dp = gradient(expr, q, p)
    d = len(q)
    zero = sp.S.Zero
    hqq = [[zero] * d for _ in range(d)]
    hpp = [[zero] * d for _ in range(d)]
    hqp = [[zero] * d for _ in range(d)]
    col = {s: j for j, s in enumerate(q)}
    colp = {s: j for j, s in enumerate(p)}
    for i in range(d):
        for v, h in _sparse_diff(dq[i], q[i:]).items():
            hqq[i][col[v]] = hqq[col[v]][i] = h
        for v, h in _sparse_diff(dp[i], p[i:]).items():
            hpp[i][colp[v]] = hpp[colp[v]][i] = h
        for v, h in _sparse_diff(dq[i], p).items():
            hqp[i][colp[v]] = h
    return hqq, hqp, hpp
