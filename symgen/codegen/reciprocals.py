"""Fewer divisions and square roots in the generated code.

A Hamiltonian like eq. 11 has r^2 = x^2 + y^2 + z^2 under many powers:
r^-1, r^-2, r^-3, r^-4, r^-5, sqrt(r^2). Printed one by one they cost a
division each (a division or a square root takes 10-20 times an add or a
multiply on current cores, and they do not pipeline as well). Here every base
b that occurs with two or more negative or half-integer exponents gets one
reciprocal, w = 1/b or, when some exponent is a half-integer, w = 1/sqrt(b),
and its powers become products: b^(-k) = w^k (or w^(2k)), b^(k+1/2) =
b^(k+1) w. On eq. 11's gradient this turns 7 divisions and a square root into
2 divisions and a square root. The rounding changes by a few units in the
last place, not the accuracy.
"""

from __future__ import annotations

import heapq

import sympy as sp


def _is_candidate(node):
    if not (node.is_Pow and node.exp.is_Rational) or node.base.is_Number:
        return False
    e = node.exp
    return e.q == 2 or (e.q == 1 and e.is_negative)


def _families(exprs):
    """base -> set of exponents of its candidate powers."""
    fam = {}
    for e in exprs:
        for node in sp.preorder_traversal(e):
            if _is_candidate(node):
                fam.setdefault(node.base, set()).add(node.exp)
    return fam


def share(exprs, symbols):
    """Rewrite exprs to share reciprocals. symbols: an iterator of fresh
    symbols for the reciprocals. Returns (defs, exprs): defs a list of
    (w, definition), each definition in terms of q, p, par and earlier w."""
    exprs = list(exprs)
    defs = []
    done = set()
    while True:
        fam = {b: ex for b, ex in _families(exprs + [d for _, d in defs]).items() if len(ex) >= 2 and b not in done}
        if not fam:
            return defs, exprs
        # innermost (smallest) base first: larger bases may contain it
        base = min(fam, key=lambda b: (sp.count_ops(b), sp.default_sort_key(b)))
        exps = fam[base]
        w = next(symbols)
        half = any(e.q == 2 for e in exps)
        repl = {}
        for e in exps:
            if half:  # b^e = w^(-2e) for e < 0; b^(k + 1/2) = b^(k + 1) w
                repl[sp.Pow(base, e)] = w ** int(-2 * e) if e < 0 else base ** int(e + sp.S.Half) * w
            else:
                repl[sp.Pow(base, e)] = w ** int(-e)
        exprs = [x.xreplace(repl) for x in exprs]
        defs = [(s, d.xreplace(repl)) for s, d in defs]
        defs.append((w, 1 / sp.sqrt(base) if half else 1 / base))
        done.add(base)


def ordered(items):
    """Topological order of assignments [(symbol, expr)] (each may use symbols
    assigned by others), ties broken by the given order."""
    names = {s: i for i, (s, _) in enumerate(items)}
    deps = [{names[x] for x in v.free_symbols if x in names} for _, v in items]
    users = [[] for _ in items]
    for i, d in enumerate(deps):
        for j in d:
            users[j].append(i)
    waiting = [len(d) for d in deps]
    ready = [i for i, n in enumerate(waiting) if n == 0]
    heapq.heapify(ready)
    out = []
    while ready:
        i = heapq.heappop(ready)
        out.append(items[i])
        for u in users[i]:
            waiting[u] -= 1
            if waiting[u] == 0:
                heapq.heappush(ready, u)
    if len(out) != len(items):
        raise ValueError("cyclic assignments")
    return out
