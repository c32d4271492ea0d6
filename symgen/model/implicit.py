"""Functions defined implicitly, with cheap derivatives.

The Kerr-Schild radius r(x, y, z; a) is the root r >= 0 of

    r^4 - (R^2 - a^2) r^2 - a^2 z^2 = 0,     R^2 = x^2 + y^2 + z^2.

Written out it is two nested square roots, and sympy's derivatives of that
form repeat them in every term (the Kerr Hamiltonian's gradient had 9 copies).
Implicit differentiation gives dr/dx = x r^3 / (r^4 + a^2 z^2) and so on:
expressions in r itself. `KerrSchildR` is a sympy Function with those
derivatives; the code generator treats every function marked
``symgen_implicit`` as a value computed once per routine (a temporary), prints
its explicit form once, and applies the chain rule through it
(`symgen.codegen.derivatives`). `explicit` replaces such functions by their
explicit forms, for the code paths that need plain expressions (autodiff mode,
numpy evaluation).
"""

from __future__ import annotations

import sympy as sp


class KerrSchildR(sp.Function):
    """r(x, y, z, a) of Kerr-Schild coordinates (see the module docstring).
    At a = 0 it is the Euclidean distance sqrt(x^2 + y^2 + z^2)."""

    nargs = 4
    is_real = True
    symgen_implicit = True

    @classmethod
    def explicit_form(cls, x, y, z, a):
        w = x**2 + y**2 + z**2 - a**2
        return sp.sqrt((w + sp.sqrt(w**2 + 4 * a**2 * z**2)) / 2)

    def fdiff(self, argindex=1):
        # F(r) = r^4 - (R^2 - a^2) r^2 - a^2 z^2 = 0, so dr/dv = -F_v / F_r, and
        # F_r = 4 r^3 - 2 (R^2 - a^2) r = 2 (r^4 + a^2 z^2) / r on F = 0.
        x, y, z, a = self.args
        r = self
        d = r**4 + a**2 * z**2
        if argindex == 1:
            return x * r**3 / d
        if argindex == 2:
            return y * r**3 / d
        if argindex == 3:
            return z * r * (r**2 + a**2) / d
        if argindex == 4:
            return -a * r * (r**2 - z**2) / d
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_evalf(self, prec):
        return self.explicit_form(*self.args)._eval_evalf(prec)


def _lambda(cls):
    v = sp.symbols("v0:4", real=True)
    return sp.Lambda(v, cls.explicit_form(*v))


# sympy's C printer inlines a function with a Lambda `_imp_`: the explicit form is
# printed once, where common-subexpression elimination has put the function's value
KerrSchildR._imp_ = _lambda(KerrSchildR)

IMPLICIT_FUNCTIONS = (KerrSchildR,)


def implicit_applications(expr):
    """The applications of implicit functions in expr, in a stable order."""
    return sorted(
        (f for f in expr.atoms(sp.Function) if getattr(type(f), "symgen_implicit", False)), key=sp.default_sort_key
    )


def explicit(expr):
    """expr with every implicit function replaced by its explicit form."""
    apps = implicit_applications(expr)
    if not apps:
        return expr
    return expr.xreplace({f: explicit(type(f).explicit_form(*f.args)) for f in apps})
