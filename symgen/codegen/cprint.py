"""C printing of the generated header.

The header defines, for each part of H the scheme needs (0 = H, 1 = HA, 2 = HB):

    double sg_H(int part, const double *q, const double *p, const double *par)
    void   sg_grad(int part, q, p, par, double *dq, double *dp)
    void   sg_hess(int part, q, p, par, double *hqq, double *hqp, double *hpp)

Identifiers are symgen's own: q[i], p[i], par[k] and temporaries t0, t1, ...;
the user's symbol names are replaced before printing and never reach C.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

from symgen.codegen import budget, derivatives, latency, loops, reciprocals, repeated
from symgen.errors import UnsupportedFunctionError
from symgen.model.functions import SUPPORTED
from symgen.model.structure import terms_of
from symgen.model.validate import scan, tree_operations

# Functions the C printer and the dual-number header both implement (the one
# table is symgen.model.functions).
SUPPORTED_FUNCTIONS = SUPPORTED


def check_supported(expr, what="H"):
    """Raise UnsupportedFunctionError naming every function the C code cannot
    evaluate (and HamiltonianError for constants a double cannot hold)."""
    scan(expr, what)


def c_names(ham):
    """Map the user's symbols to symgen's identifiers q[i], p[i], par[k]."""
    m = {}
    for i, s in enumerate(ham.q):
        m[s] = sp.Symbol(f"q[{i}]", real=True)
    for i, s in enumerate(ham.p):
        m[s] = sp.Symbol(f"p[{i}]", real=True)
    for k, s in enumerate(ham.param_symbols()):
        m[s] = sp.Symbol(f"par[{k}]", real=True)
    return m


class SymgenCPrinter(C99CodePrinter):
    """C99 printer with integer powers as products (pow() is slow and inexact)."""

    def _print_Pow(self, expr):
        b, e = expr.base, expr.exp
        if e.is_Integer and 1 <= abs(int(e)) <= 8:
            base = self.parenthesize(b, 100)
            prod = "*".join([base] * abs(int(e)))
            return f"({prod})" if e > 0 else f"(1.0/({prod}))"
        if e == sp.S.Half:
            return f"sqrt({self._print(b)})"
        if e == -sp.S.Half:
            return f"(1.0/sqrt({self._print(b)}))"
        if e.is_Rational and e.q == 2 and abs(e.p) <= 17:
            n = int(e.p) // 2 if e.p > 0 else -((-int(e.p)) // 2)
            if n < 0:  # b^(-k-1/2) = 1/(b^k sqrt(b))
                return f"(1.0/({self._print(sp.Pow(b, -n, evaluate=False))}*sqrt({self._print(b)})))"
            return f"({self._print(sp.Pow(b, n, evaluate=False))}*sqrt({self._print(b)}))"
        return super()._print_Pow(expr)

    def _print_Float(self, expr):
        return repr(float(expr))

    # Integers and fractions whose parts a double holds exactly print as they are
    # (one correctly rounded division in C); larger ones as the correctly rounded
    # double of their value (C would overflow p.0 or q.0 to inf: inf/inf = NaN).
    # Values beyond the double range are refused by symgen.model.validate.
    def _print_Integer(self, expr):
        n = int(expr)
        return str(n) if abs(n) <= _EXACT else repr(float(n))

    def _print_Rational(self, expr):
        p, q = int(expr.p), int(expr.q)
        if abs(p) <= _EXACT and q <= _EXACT:
            return f"{p}.0/{q}.0"
        return repr(p / q)

    def _print_NumberSymbol(self, expr):  # pi, E, ...: literals, no M_PI macros
        return repr(float(expr))

    _print_Pi = _print_Exp1 = _print_GoldenRatio = _print_EulerGamma = _print_NumberSymbol


_EXACT = 2**53
_printer = SymgenCPrinter()
# every function of the table prints: as a libm call or by a rule of the printer
assert all(f in _printer.known_functions or hasattr(_printer, f"_print_{f}") for f in SUPPORTED), (
    "the C printer must print every function of symgen.model.functions"
)


def count_flops(exprs):
    """Floating-point operations of straight-line code (adds, muls, divs, calls)."""
    return int(sum(sp.count_ops(e) for e in exprs))


def _body(outputs, indent="    ", temps_out=None):
    """CSE-reduced assignments. outputs: list of (c_lvalue or list of lvalues, expr).
    temps_out: a list that receives the temporaries [(symbol, value), ...], one
    per leading line."""
    defs, exprs = reciprocals.share([e for _, e in outputs], sp.numbered_symbols("r", real=True))
    temps, reduced = sp.cse([d for _, d in defs] + exprs, symbols=sp.numbered_symbols("t", real=True), order="none")
    if defs:  # the reciprocals r_k are assignments too, between the temporaries they use
        temps = reciprocals.ordered(temps + [(w, d) for (w, _), d in zip(defs, reduced)])
        reduced = reduced[len(defs) :]
    if temps_out is not None:
        temps_out.extend(temps)
    lines = [f"{indent}const double {t} = {_printer.doprint(v)};" for t, v in temps]
    for (lhs, _), e in zip(outputs, reduced):
        first, *mirrors = lhs if isinstance(lhs, (list, tuple)) else [lhs]
        lines.append(f"{indent}{first} = {_printer.doprint(e)};")
        lines += [f"{indent}{m} = {first};" for m in mirrors]  # symmetric Hessian entries
    flops = count_flops([v for _, v in temps] + list(reduced))
    return lines, flops


SIGNATURE = "const double *restrict q, const double *restrict p, const double *restrict par"
UNUSED = "    (void)q; (void)p; (void)par;"


@dataclass(frozen=True)
class _Kit:
    """What symgen.codegen.loops prints straight-line code with."""

    body: object
    signature: str
    unused: str
    lane: object  # a scalar line -> the same line at lane l of nl
    par_lanes: bool  # parameters are per lane (par[k * nl + l]) in lane code


def part_functions(expr, q, p, tag, hessian=True, par=()):
    """C source of sg_H_<tag>, sg_grad_<tag>, sg_hess_<tag> for one expression,
    already in symgen's names (par: the parameter symbols par[k], in order).
    Families of repeated terms (symgen.codegen.repeated) are printed as loops;
    what is printed unrolled is bounded by symgen.codegen.budget.
    Returns (source, flops dict)."""
    fams, rest = repeated.families(terms_of(expr, frozenset(q) | frozenset(p)), q, p, par)
    # the rest's terms, the additions joining them, and each family's template once
    unrolled = sum(tree_operations(t) for t in rest) + max(len(rest) - 1, 0)
    unrolled += sum(tree_operations(f.template) for f in fams)
    budget.check(unrolled, {0: "H", 1: "HA", 2: "HB"}.get(tag, "H"))
    if fams:
        kit = _Kit(_body, SIGNATURE, UNUSED, _lane_line, "par" in _LANE_REF.pattern)
        return loops.part_functions(fams, rest, q, p, tag, kit, hessian=hessian)
    d = len(q)
    out = []
    flops = {}
    lines, flops["H"] = _body([("return_value", expr)])
    out.append(f"static inline double sg_H_{tag}({SIGNATURE})\n{{\n{UNUSED}")
    out.append("    double return_value;")
    out.extend(lines)
    out.append("    return return_value;\n}\n")

    dq, dp = derivatives.gradient(expr, q, p)
    outputs = [(f"dq[{i}]", e) for i, e in enumerate(dq)] + [(f"dp[{i}]", e) for i, e in enumerate(dp)]
    temps = []
    lines, flops["grad"] = _body(outputs, temps_out=temps)
    out.append(
        f"static inline void sg_grad_{tag}({SIGNATURE},\n    double *restrict dq, double *restrict dp)\n{{\n{UNUSED}"
    )
    out.extend(lines)
    out.append("}\n")
    out.append(lanes_function(lines, tag, latency.first_roots(temps)))

    if hessian:
        hqq, hqp, hpp = derivatives.hessian_blocks(expr, q, p)
        outputs = []
        for i in range(d):
            for j in range(i, d):
                outputs.append(
                    ([f"hqq[{i * d + j}]", f"hqq[{j * d + i}]"] if i != j else f"hqq[{i * d + j}]", hqq[i][j])
                )
                outputs.append(
                    ([f"hpp[{i * d + j}]", f"hpp[{j * d + i}]"] if i != j else f"hpp[{i * d + j}]", hpp[i][j])
                )
        for i in range(d):
            for j in range(d):
                outputs.append((f"hqp[{i * d + j}]", hqp[i][j]))
        lines, flops["hess"] = _body(outputs)
        out.append(
            f"static inline void sg_hess_{tag}({SIGNATURE},\n"
            f"    double *restrict hqq, double *restrict hqp, double *restrict hpp)\n{{\n{UNUSED}"
        )
        out.extend(lines)
        out.append("}\n")
    return "\n".join(out), flops


_LANE_REF = re.compile(r"(?<![\w\]])(q|p|dq|dp|par)\[(\d+)\]")


def _lane_line(line):
    return _LANE_REF.sub(lambda m: f"{m.group(1)}[{m.group(2)} * nl + l]", line)


def lanes_function(body_lines, tag=0, roots=((), ())):
    """sg_grad_lanes_<tag>: the gradient at nl points in structure-of-arrays
    layout (q[i * nl + l], and the parameters par[k * nl + l], one set per
    point: trajectories of a packet may have their own): the same
    straight-line code inside an `omp simd` loop, so that the compiler runs it
    on all lanes of a vector register at once. Called with a constant nl (all
    stages of a packet), it is inlined and specialised; several vectors per
    call keep the divider and the FMA pipes busy. roots: (heads, needed) of
    symgen.codegen.latency.first_roots, indices of body_lines: the heads (the
    first square roots) are computed for all lanes in a first loop, with the
    lines they need, and read by the loop that does the rest."""
    lane = lambda line: "    " + _lane_line(line)
    heads, needed = roots
    first = ""
    lines = list(body_lines)
    if heads:
        arrays = ", ".join(f"sg_root{k}[nl]" for k in range(len(heads)))
        pre = [lane(lines[i]) for i in needed]
        for k, i in enumerate(heads):
            name, value = lines[i].split(" = ", 1)
            pre.append(lane(f"    sg_root{k}[l] = {value}"))
            lines[i] = f"{name} = sg_root{k}[l];"
        first = (
            f"    double {arrays};\n#pragma omp simd\n    for (int l = 0; l < nl; l++) {{\n"
            + "\n".join(pre)
            + "\n    }\n"
        )
    body = "\n".join(lane(line) for line in lines)
    return (
        f"static inline void sg_grad_lanes_{tag}(int nl, {SIGNATURE},\n"
        "    double *restrict dq, double *restrict dp)\n{\n    (void)par;\n"
        + first
        + "#pragma omp simd\n    for (int l = 0; l < nl; l++) {\n"
        + body
        + "\n    }\n}\n"
    )


def lanes_dispatcher(tags):
    """sg_grad_lanes(int part, nl, ...): the templates' packets call it
    (templates/sg_lanes.h has a scalar fallback for headers without lanes)."""
    cases = "".join(f"    case {t}: sg_grad_lanes_{t}(nl, q, p, par, dq, dp); return;\n" for t in tags)
    return (
        "#define SG_HAVE_GRAD_LANES 1\n"
        f"static inline void sg_grad_lanes(int part, int nl, {SIGNATURE},\n"
        "    double *restrict dq, double *restrict dp)\n{\n    switch (part) {\n"
        + cases
        + '    default: for (int i = 0; i < SG_DIM * nl; i++) dq[i] = dp[i] = __builtin_nan("");\n    }\n}\n'
    )


def dispatchers(tags, hessian=True):
    """sg_H / sg_grad / sg_hess(int part, ...) switching on the generated parts;
    with a constant part the switch folds away after inlining. Without Hessians
    (kernels that only iterate by fixed point) sg_hess returns NaN, and the header
    does not define SG_HAVE_HESS: the templates then leave out the code that needs
    them (Newton's method, the variational equations)."""

    def switch(ret, call, fill, which=tags):
        cases = "".join(f"    case {t}: {ret}{call.format(t=t)}; {'' if ret else 'return;'}\n" for t in which)
        return f"    switch (part) {{\n{cases}    default: {fill}\n    }}\n"

    nan = '__builtin_nan("")'
    src = [
        *(["#define SG_HAVE_HESS 1"] if hessian else []),
        f"static inline double sg_H(int part, {SIGNATURE})\n{{\n"
        + switch("return ", "sg_H_{t}(q, p, par)", f"return {nan};")
        + "}\n",
        f"static inline void sg_grad(int part, {SIGNATURE},\n    double *dq, double *dp)\n{{\n"
        + switch("", "sg_grad_{t}(q, p, par, dq, dp)", f"for (int i = 0; i < SG_DIM; i++) dq[i] = dp[i] = {nan};")
        + "}\n",
        f"static inline void sg_hess(int part, {SIGNATURE},\n    double *hqq, double *hqp, double *hpp)\n{{\n"
        + switch(
            "",
            "sg_hess_{t}(q, p, par, hqq, hqp, hpp)",
            f"for (int i = 0; i < SG_DIM * SG_DIM; i++) hqq[i] = hqp[i] = hpp[i] = {nan};",
            tags if hessian else (),
        )
        + "}\n",
    ]
    return "\n".join(src)


def header_preamble(ham, mode, parts):
    return (
        f"/* Generated by symgen ({mode} mode): {ham.dim} degrees of freedom, "
        f"{len(ham.params)} parameters, parts {sorted(parts)}.\n"
        " * Do not edit: regenerate with symgen. */\n#include <math.h>\n"
        f"#define SG_DIM {ham.dim}\n#define SG_NPAR {max(len(ham.params), 1)}\n"
    )


def events_function(ham, events):
    """sg_events(q, p, par, g): the event functions g_k (for trace's objects:
    g_k > 0 while the ray is free), sg_event_grad(k, ...) their gradients
    (the rate at which a trajectory approaches one, for locating it) and
    sg_event_mask(k, ...) their masks (1 where an event has none).
    events: sympy expressions in the Hamiltonian's symbols, or (g, mask) pairs
    with mask None or an expression."""
    names = c_names(ham)
    exprs, masks = [], []
    for k, item in enumerate(events):
        g, m = item if isinstance(item, tuple) else (item, None)
        for what, e in (("object", g), ("the mask of object", m)):
            if e is None:
                continue
            if not isinstance(e, sp.Expr):  # strings are parsed before (model.events), never sympified
                raise UnsupportedFunctionError(f"{what} {k} must be a sympy expression, got {type(e).__name__}")
            unknown = e.free_symbols - set(names)
            if unknown:
                raise UnsupportedFunctionError(
                    f"{what} {k} uses symbols {', '.join(sorted(map(str, unknown)))} that are not "
                    "coordinates, momenta or parameters of the Hamiltonian"
                )
            check_supported(e, f"{what} {k}")
        exprs.append(g.xreplace(names))
        masks.append(None if m is None else m.xreplace(names))
    lines, _ = _body([(f"g[{k}]", e) for k, e in enumerate(exprs)])
    src = (
        f"#define SG_NEVENTS {len(exprs)}\n"
        f"static inline void sg_events({SIGNATURE}, double *restrict g)\n{{\n{UNUSED}\n" + "\n".join(lines) + "\n}\n"
    )
    # gradients of the objects: the rate at which a ray approaches one (event location)
    q = [names[s] for s in ham.q]
    p = [names[s] for s in ham.p]
    cases = []
    for k, e in enumerate(exprs):
        dq, dp = derivatives.gradient(e, q, p)
        body, _ = _body(
            [(f"gq[{i}]", d) for i, d in enumerate(dq)] + [(f"gp[{i}]", d) for i, d in enumerate(dp)], indent="        "
        )
        cases.append(f"    case {k}: {{\n" + "\n".join(body) + "\n        return;\n    }\n")
    src += (
        f"static inline void sg_event_grad(int k, {SIGNATURE}, double *restrict gq, double *restrict gp)\n"
        f"{{\n{UNUSED}\n    switch (k) {{\n"
        + "".join(cases)
        + '    default: for (int i = 0; i < SG_DIM; i++) gq[i] = gp[i] = __builtin_nan("");\n    }\n}\n'
    )
    mcases = []
    for k, m in enumerate(masks):
        if m is None:
            continue
        body, _ = _body([("mask_value", m)], indent="        ")
        mcases.append(
            f"    case {k}: {{\n        double mask_value;\n"
            + "\n".join(body)
            + "\n        return mask_value;\n    }\n"
        )
    src += (
        f"static inline double sg_event_mask(int k, {SIGNATURE})\n{{\n{UNUSED}\n"
        + (
            "    switch (k) {\n" + "".join(mcases) + "    default: return 1.0;\n    }\n"
            if mcases
            else "    (void)k;\n    return 1.0;\n"
        )
        + "}\n"
    )
    return src
