"""Symbolic derivatives of H: the gradient and the Hessian blocks Newton needs."""

from __future__ import annotations

import sympy as sp


def _clean(expr):
    # d/dx Abs(x) = sign(x) and d/dx sign(x) = 2 DiracDelta(x): the delta is zero
    # almost everywhere, which is the value a floating-point kernel can use.
    if expr.has(sp.DiracDelta):
        expr = expr.replace(lambda e: isinstance(e, sp.DiracDelta), lambda e: sp.S.Zero)
    return expr


def gradient(expr, q, p):
    """(dH/dq, dH/dp) as lists of sympy expressions."""
    return ([_clean(sp.diff(expr, s)) for s in q], [_clean(sp.diff(expr, s)) for s in p])


def hessian_blocks(expr, q, p):
    """(Hqq, Hqp, Hpp) as lists of rows; Hqp[i][j] = d2H / dq_i dp_j.

    Hqq and Hpp are symmetric: only their upper triangles are differentiated and
    the lower ones filled by reference, halving the work."""
    dq, dp = gradient(expr, q, p)
    d = len(q)
    hqq = [[None] * d for _ in range(d)]
    hpp = [[None] * d for _ in range(d)]
    for i in range(d):
        for j in range(i, d):
            hqq[i][j] = hqq[j][i] = _clean(sp.diff(dq[i], q[j]))
            hpp[i][j] = hpp[j][i] = _clean(sp.diff(dp[i], p[j]))
    hqp = [[_clean(sp.diff(dq[i], p[j])) for j in range(d)] for i in range(d)]
    return hqq, hqp, hpp
