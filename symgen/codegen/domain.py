"""The domain of H as generated C: sg_in_domain(q, p, par) is 1 when every argument
of a function with a restricted domain (log, sqrt, non-integer powers, asin, acos,
acosh, atanh) is inside it, and every expression the Hamiltonian declares positive
(a time transformation's step function g) is > 0.

A state can leave H's domain while staying finite: H = p^2/2 + log(q) has the
force -1/q, finite for q < 0, where H itself is NaN. Checking the state alone, such
a trajectory ended "ok" with H NaN; the kernels now also check sg_in_domain after
every step and end the trajectory non_finite. Conditions that sympy proves always
hold (sqrt(x^2 + y^2), log of a positive symbol) are left out, so for most
Hamiltonians (the black hole's among them) the function is `return 1` and the
check costs nothing."""

from __future__ import annotations

import sympy as sp

from symgen.codegen import cprint, repeated
from symgen.model.structure import terms_of

SIGNATURE = "const double *restrict q, const double *restrict p, const double *restrict par"


def _holds(fact) -> bool:
    return fact is True


def conditions(expr: sp.Expr) -> list[sp.Basic]:
    """Relations that must hold for expr to be finite and real (beyond finiteness of
    the state, which the kernels check anyway), without those that always hold."""
    out = []
    for e in sp.preorder_traversal(expr):
        if isinstance(e, sp.log):
            a = e.args[0]
            if not _holds(a.is_positive):
                out.append(sp.StrictGreaterThan(a, 0, evaluate=False))
        elif isinstance(e, sp.Pow) and e.exp.is_number and not e.exp.is_integer:
            a = e.base
            if e.exp.is_negative and not _holds(a.is_positive):
                out.append(sp.StrictGreaterThan(a, 0, evaluate=False))
            elif not e.exp.is_negative and not _holds(a.is_nonnegative):
                out.append(sp.GreaterThan(a, 0, evaluate=False))
        elif isinstance(e, (sp.asin, sp.acos)):
            a = e.args[0]
            if not _holds((1 - a**2).is_nonnegative):
                out.append(sp.LessThan(sp.Abs(a), 1, evaluate=False))
        elif isinstance(e, sp.acosh):
            a = e.args[0]
            if not _holds((a - 1).is_nonnegative):
                out.append(sp.GreaterThan(a, 1, evaluate=False))
        elif isinstance(e, sp.atanh):
            a = e.args[0]
            if not _holds((1 - a**2).is_positive):
                out.append(sp.StrictLessThan(sp.Abs(a), 1, evaluate=False))
    unique = []
    for c in out:
        c = c.func(*c.args)  # evaluated: a relation sympy decides (True) is left out
        if c is not sp.true and c not in unique:
            unique.append(c)
    return unique


def _positive(b):
    """b > 0, cheap to evaluate: sqrt(A) k + B > 0 (k > 0) is written
    B > 0 || k^2 A > B^2, which needs no square root when B > 0 (the black hole's
    step function r^2 / (r + 3 r_g) with r_g > 0)."""
    for t in sp.Add.make_args(b):
        k, rest = t.as_coeff_Mul()
        if isinstance(rest, sp.Pow) and rest.exp == sp.Rational(1, 2) and k > 0:
            B = b - t
            if not B.has(sp.sqrt(rest.base)) and not any(
                isinstance(x, sp.Pow) and x.exp == sp.Rational(1, 2) for x in sp.preorder_traversal(B)
            ):
                return sp.Or(sp.StrictGreaterThan(B, 0), sp.StrictGreaterThan(k**2 * rest.base, B**2))
    return sp.StrictGreaterThan(b, 0)


def positive_conditions(g: sp.Expr) -> list[sp.Basic]:
    """Conditions for g > 0 factor by factor (the sign of b^e is that of b, or
    b != 0 for an even e), leaving out factors sympy proves positive."""
    out = []
    for f in sp.Mul.make_args(g):
        b, e = f.as_base_exp()
        if _holds(b.is_positive) or (e.is_number and f.is_positive):
            continue
        if b.is_number:
            out.append(sp.StrictGreaterThan(f, 0))
        elif e.is_integer and e.is_even:
            out.append(sp.Ne(b, 0))
        else:
            out.append(_positive(b))
    return [c for c in out if c is not sp.true] + [c for f in sp.Mul.make_args(g) for c in conditions(f)]


def _family_loops(fams):
    """C loops checking the conditions of each family of repeated terms
    (symgen.codegen.repeated) once per member, from an index table of the slots
    the conditions use: for the N-body H the |q_i - q_j|^2 > 0 of every pair
    (190 at 20 bodies, 780 at 40) is one loop, not 780 lines of C. The
    template's slots are real symbols without the user's assumptions, so a
    condition those assumptions would prove is kept: checked, never lost.
    Returns (C source, calls for sg_in_domain, conditions checked)."""
    src, calls, count = [], [], 0
    for n, fam in enumerate(fams):
        conds = conditions(fam.template)
        if not conds:
            continue
        count += len(conds) * len(fam.rows)
        used = [j for j, s in enumerate(fam.slots) if any(c.has(s) for c in conds)]
        nq, np_ = len(fam.q_slots), len(fam.p_slots)
        cols = ",\n".join("    {" + ", ".join(str(r[j]) for r in fam.rows) + "}" for j in used)
        src.append(f"static const int sg_dom{n}[{len(used)}][{len(fam.rows)}] = {{\n{cols}\n}};\n")
        loads = []
        for t, j in enumerate(used):
            arr = "q" if j < nq else "p" if j < nq + np_ else "par"
            loads.append(f"        const double {fam.slots[j]} = {arr}[sg_dom{n}[{t}][k]];")
        test = " &&\n            ".join(f"({cprint._printer.doprint(c)})" for c in conds)
        src.append(
            f"static inline int sg_in_domain_{n}({SIGNATURE})\n{{\n    (void)q; (void)p; (void)par;\n"
            f"    for (int k = 0; k < {len(fam.rows)}; k++) {{\n" + "\n".join(loads) + "\n"
            f"        if (!({test})) return 0;\n    }}\n    return 1;\n}}\n"
        )
        calls.append(f"sg_in_domain_{n}(q, p, par)")
    return "".join(src), calls, count


def domain_function(ham) -> str:
    """C source of sg_in_domain for ham (its expression and its `positive` list)."""
    q, p, par = list(ham.q), list(ham.p), list(ham.param_symbols())
    fams, rest = repeated.families(terms_of(ham.expr, frozenset(q) | frozenset(p)), q, p, par)
    conds = conditions(sp.Add(*rest)) if fams else conditions(ham.expr)
    for g in getattr(ham, "positive", ()):
        for c in positive_conditions(sp.sympify(g, strict=True)):
            if c not in conds:
                conds.append(c)
        conds += [c for c in conditions(g) if c not in conds]
    names = cprint.c_names(ham)
    in_c = []
    for c in conds:  # the C names are real symbols: some relations now decide themselves
        c = c.xreplace(names)
        if c is sp.false:
            in_c = [c]
            break
        if c is not sp.true and c not in in_c:
            in_c.append(c)
    conds = in_c
    helpers, calls, n_loop = _family_loops(fams) if sp.false not in conds else ("", [], 0)
    terms = ["(0)" if c is sp.false else f"({cprint._printer.doprint(c)})" for c in conds] + calls
    body = " &&\n        ".join(terms) or "1"
    n = len(conds) + n_loop
    note = (
        f"{n} condition{'s' * (n != 1)}" + (f", {n_loop} of them in loops over repeated terms" if n_loop else "")
        if n
        else "no condition: H is defined wherever the state is finite"
    )
    return helpers + (
        f"/* the domain of H ({note}): symgen/codegen/domain.py */\n"
        f"static inline int sg_in_domain({SIGNATURE})\n{{\n    (void)q; (void)p; (void)par;\n"
        f"    return {body};\n}}\n"
    )
