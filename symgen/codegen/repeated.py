"""Repeated terms of H printed as C loops instead of unrolled code.

An N-body H is a sum over N (N - 1) / 2 pairs of one term, -G m_i m_j / |q_i - q_j|,
with different indices. Differentiated and printed term by term, its gradient is
O(N^2) lines of straight-line C whose compilation grows faster than N^3. Here the
additive terms of H are put in families: a term's *template* replaces its
coordinates, momenta and parameters by slot symbols Q0, Q1, ..., P0, ..., C0, ...
(numbered in the order of the variables' indices), and terms with the same
template form a family. A family of at least MIN_TERMS members becomes one
loop over a table of indices (symgen.codegen.loops): the template is
differentiated once, and each member's contribution is added into the gradient
(or Hessian) entries its indices name. The derivatives are those of the
unrolled code (the same expressions, summed in another order).

Detection is linear in the number of terms: one substitution per term and a
dictionary lookup of the template.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

# Smallest family printed as a loop. One point's gradient through the loop was
# 9-10 % slower than unrolled code at 15-190 pair terms (docs/codegen.md), while
# unrolled code generation grows much faster (10 bodies, 45 pair terms: 5 s
# unrolled, 1.3 s as a loop): families below this size stay unrolled.
MIN_TERMS = 32


@dataclass(frozen=True)
class Family:
    """Terms of one template: template(slots) at the rows' indices."""

    template: sp.Expr
    q_slots: tuple  # slot symbols standing for coordinates, in column order
    p_slots: tuple
    c_slots: tuple  # slots standing for parameters
    rows: tuple  # one tuple of indices per term: q columns, p columns, c columns

    @property
    def slots(self):
        return self.q_slots + self.p_slots + self.c_slots


def _slots(kind, n):
    return tuple(sp.Symbol(f"{kind}{i}", real=True) for i in range(n))


def families(terms, q, p, par, min_terms=None):
    """Split additive terms into (families, rest): families of at least
    min_terms (default MIN_TERMS) terms with one template, and the remaining terms."""
    min_terms = MIN_TERMS if min_terms is None else min_terms
    qi = {s: i for i, s in enumerate(q)}
    pi = {s: i for i, s in enumerate(p)}
    ci = {s: i for i, s in enumerate(par)}
    groups = {}
    order = []
    for t in terms:
        fs = t.free_symbols
        qs = sorted((s for s in fs if s in qi), key=qi.get)
        ps = sorted((s for s in fs if s in pi), key=pi.get)
        cs = sorted((s for s in fs if s in ci), key=ci.get)
        if not qs and not ps:
            key = None  # constants: stay in the rest
        else:
            Qs, Ps, Cs = _slots("Q", len(qs)), _slots("P", len(ps)), _slots("C", len(cs))
            key = t.xreplace(dict(zip(qs + ps + cs, Qs + Ps + Cs)))
        row = tuple(qi[s] for s in qs) + tuple(pi[s] for s in ps) + tuple(ci[s] for s in cs)
        if key not in groups:
            groups[key] = ([], (len(qs), len(ps), len(cs)))
            order.append(key)
        groups[key][0].append((t, row))
    fams, rest = [], []
    for key in order:
        members, (nq, np_, nc) = groups[key]
        if key is not None and len(members) >= min_terms:
            fams.append(Family(key, _slots("Q", nq), _slots("P", np_), _slots("C", nc), tuple(r for _, r in members)))
        else:
            rest.extend(t for t, _ in members)
    return fams, rest
