"""Shared reciprocals in the generated code (symgen/codegen/reciprocals.py)."""

import re

import numpy as np
import pytest
import sympy as sp

from symgen import scenes
from symgen.codegen import reciprocals
from symgen.codegen.generate import generate


def _grad_body(source):
    start = source.index("static inline void sg_grad_0")
    return source[start : source.index("}\n", start)]


def test_eq11_gradient_has_two_divisions_and_one_square_root():
    """The time-transformed eq. 11 (the black-hole scene's traced K): r^-1 ...
    r^-5 and sqrt(r^2) share w = 1/sqrt(r^2), and 1/(r + 5 rg)^k shares
    1/(r + 5 rg). Before: 7 divisions (printed '/') and 3 square roots."""
    sc = scenes.schwarzschild()
    src = generate(sc.traced, hessian=False).source
    body = _grad_body(src)
    assert len(re.findall(r"sqrt\(", body)) == 1
    assert body.count("/") - body.count("1.0/2.0") - body.count("3.0/2.0") == 2, body


def test_powers_rewritten_exactly():
    """Values agree with the unshared expressions to round-off, for negative,
    half-integer (also positive) and nested bases."""
    x, y = sp.symbols("x y", real=True)
    b = x**2 + y**2 + 1
    c = 3 + sp.sqrt(b)
    exprs = [b ** sp.Rational(-3, 2) + b**-2, sp.sqrt(b) * x + b ** sp.Rational(3, 2), x / c + y / c**2, b**-1 * c**-3]
    defs, out = reciprocals.share(exprs, sp.numbered_symbols("w"))
    assert len(defs) == 2
    assigned = reciprocals.ordered(defs)
    rng = np.random.default_rng(0)
    for xv, yv in rng.normal(size=(20, 2)) * 3:
        env = {x: xv, y: yv}
        for w, d in assigned:
            env[w] = float(d.subs(env))
        for e, o in zip(exprs, out):
            assert float(o.subs(env)) == pytest.approx(float(e.subs({x: xv, y: yv})), rel=1e-14)


def test_single_powers_are_left_alone():
    x = sp.Symbol("x")
    defs, out = reciprocals.share([1 / (x**2 + 1), sp.sqrt(x**2 + 2)], sp.numbered_symbols("w"))
    assert defs == [] and out == [1 / (x**2 + 1), sp.sqrt(x**2 + 2)]


def test_ordered_refuses_cycles():
    a, b = sp.symbols("a b")
    with pytest.raises(ValueError, match="cyclic"):
        reciprocals.ordered([(a, b + 1), (b, a + 1)])
