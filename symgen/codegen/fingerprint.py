"""Fingerprints of expressions for the source cache, in time linear in their
distinct subexpressions (sympy.srepr, which writes the whole tree in sorted
order, took 5 s for an N = 40 body H and 8 s for a deep shared expression)."""

from __future__ import annotations

import hashlib

import sympy as sp

from symgen.codegen import repeated
from symgen.model.dag import fold

_COMMUTATIVE = (sp.Add, sp.Mul)


def expression_digest(expr, names: dict) -> str:
    """Hex digest of expr's structure, with the symbols in `names` (Symbol ->
    str, e.g. q[0], p[1], par[2]) written by their role, not by the user's name.
    Other symbols (slots, bound variables) are written with their name and
    assumptions. Sums and products are hashed as multisets of their terms."""

    def leaf(e):
        if e.is_Symbol:
            text = "S:" + (names[e] if e in names else f"{e.name}{sorted(e.assumptions0.items())}")
        else:
            text = f"{type(e).__name__}:{sp.srepr(e)}"
        return hashlib.sha256(text.encode()).digest()

    def node(e, kids):
        if isinstance(e, _COMMUTATIVE):
            kids = sorted(kids)
        h = hashlib.sha256(type(e).__name__.encode())
        for k in kids:
            h.update(k)
        return h.digest()

    return fold(expr, leaf, node).hex()


def role_names(ham) -> dict:
    """The symbols of a Hamiltonian by role: q[i], p[i], par[k]."""
    out = {s: f"q[{i}]" for i, s in enumerate(ham.q)}
    out.update({s: f"p[{i}]" for i, s in enumerate(ham.p)})
    out.update({s: f"par[{k}]" for k, s in enumerate(ham.param_symbols())})
    return out


def generator_options() -> str:
    """The code generator's settings that change the source it prints (read when a
    key is made, so that a changed setting does not reuse another setting's C)."""
    return f"min_terms={repeated.MIN_TERMS}"
