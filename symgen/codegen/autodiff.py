"""Autodiff mode: derivatives of H by forward-mode dual numbers (paper section 3.1).

symbolic mode (symgen.cprint) differentiates H with sympy and prints the
derivative expressions. This mode never differentiates anything symbolically:
it prints the expression tree of H itself, after sympy.cse, as a sequence of
dual-number operations of templates/sg_dual.h,

    const sg_d2 t3 = sg_d2_mul(&xq0, &t2);
    const sg_d2 t4 = sg_d2_sin(&t3);

and the C compiler evaluates values and derivatives together:

    sg_grad_<tag>   with sg_d1: value and the SG_NV = 2 d first partials
    sg_hess_<tag>   with sg_d2: also the upper triangle of the SG_NV x SG_NV
                    Hessian (the Newton Jacobian), by the second-order chain rule
    sg_H_<tag>      plain double code of H (nothing to differentiate)

Subexpressions that do not depend on q or p (numbers, parameters par[k] and
expressions of them) stay plain doubles: parameters are constants, not dual
variables.

Flop counting (the `flops` result, same keys as symbolic mode): the generated
dual code is a straight line of calls, and each call is charged the cost
written next to its definition in templates/sg_dual.h (OP_FLOPS, TC_FLOPS and
_ipow_flops below repeat those numbers). With n = SG_NV and m = n (n + 1) / 2:
every +, -, *, /, negation and libm call on a double counts one; comparisons,
copies, seeding of the variables and branch selection count zero; constant
subexpressions (of numbers and parameters) count sympy.count_ops, as in
symbolic mode. So a product costs 1 + 3n in a gradient and 1 + 3n + 7m in a
Hessian, a unary function c1 + n and c1 + c2 + 2n + 3m (c1: f and f', c2: f''
at the value): second derivatives cost O(n^2) per operation of H.
"""

from __future__ import annotations

import re

import sympy as sp
from sympy.logic.boolalg import Boolean

from symgen.codegen import cprint
from symgen.errors import ExpressionTooLargeError, UnsupportedFunctionError
from symgen.model.functions import FUNCTIONS, SUPPORTED

# Cost of one dual operation as (constant, coefficient of n, coefficient of m)
# for (sg_d1, sg_d2); templates/sg_dual.h gives the same numbers.
OP_FLOPS = {
    "const": ((0, 0, 0), (0, 0, 0)),
    "add": ((1, 1, 0), (1, 1, 1)),
    "sub": ((1, 1, 0), (1, 1, 1)),
    "neg": ((1, 1, 0), (1, 1, 1)),
    "csub": ((1, 1, 0), (1, 1, 1)),
    "scale": ((1, 1, 0), (1, 1, 1)),
    "addc": ((1, 0, 0), (1, 0, 0)),
    "mul": ((1, 3, 0), (1, 3, 7)),
    "div": ((2, 3, 0), (2, 3, 7)),
    "chain": ((0, 1, 0), (0, 2, 3)),  # plus the Taylor coefficients
    "chain2": ((0, 3, 0), (0, 9, 7)),  # plus the partials
    "select": ((0, 0, 0), (0, 0, 0)),  # Min, Max, Piecewise (conditions counted apart)
}

# Taylor coefficients: (c1 = flops for f and f', c2 = further flops for f'')
TC_FLOPS = {
    "sqrt": (2, 2),
    "exp": (1, 0),
    "log": (2, 2),
    "sin": (2, 1),
    "cos": (3, 1),
    "tan": (3, 2),
    "asin": (5, 2),
    "acos": (6, 3),
    "atan": (4, 3),
    "sinh": (2, 0),
    "cosh": (2, 0),
    "tanh": (3, 2),
    "asinh": (5, 3),
    "acosh": (5, 3),
    "atanh": (4, 3),
    "erf": (5, 2),
    "abs": (2, 0),
    "sign": (1, 0),
    "powr": (4, 4),
    "cpow": (3, 1),
    "cdiv": (3, 2),
    "scale": (2, 1),
    "atan2": (8, 9),
    "pow": (6, 7),
}


def _ipow_flops(k):
    """sg_ipow(x, k): repeated squaring, one division for k < 0."""
    a = abs(int(k))
    mults = 0 if a == 0 else a.bit_length() - 1 + bin(a).count("1") - 1
    return mults + (1 if k < 0 else 0)


def _tc_flops(name, arg=None):
    if name == "powi":
        return (2, 0) if arg == 2 else (_ipow_flops(arg - 2) + 3, 1)
    if name == "powh":
        return (_ipow_flops(arg) + _ipow_flops(arg - 2) + 2, _ipow_flops(arg - 4) + 1)
    return TC_FLOPS[name]


# sympy function -> sg_dual.h name, from the one table of supported functions;
# Min and Max select a branch by value (sg_dX_min/max), Piecewise by condition
UNARY = {f.name: f.dual for f in FUNCTIONS.values() if f.dual and f.arity == 1}
BINARY = {f.name: f.dual for f in FUNCTIONS.values() if f.dual and f.arity == 2}
SELECT = {"Min": "min", "Max": "max"}
HANDLED = set(UNARY) | set(BINARY) | set(SELECT) | {"Piecewise"}
assert HANDLED == SUPPORTED, "autodiff must support exactly the functions of symgen.model.functions"

_printer = cprint._printer

# Numbers of dual variables SG_NV for which sg_d2 stores and computes the whole
# square Hessian (SG_DUAL_FULL) rather than its upper triangle: with SG_NV = 8
# a row is one AVX-512 vector and the square code ran the Schwarzschild Hessian
# about 2.5 times faster than the triangle (docs/autodiff.md); for other sizes
# the triangle was as fast or faster.
FULL_HESSIAN_NV = frozenset({8})


class DualCode:
    """Straight-line dual-number code for one expression (already in symgen's
    names q[i], p[i], par[k]) at one order: 1 (sg_d1) or 2 (sg_d2)."""

    def __init__(self, expr, q, p, order, full=False, indent="    "):
        self.order = order
        self.T = "sg_d1" if order == 1 else "sg_d2"
        self.n = 2 * len(q)
        self.m = self.n * self.n if full else self.n * (self.n + 1) // 2
        self.indent = indent
        self.lines = []
        self.flops = 0
        self.dual = {}  # Symbol -> C name of a dual value (variables, dual CSE temps)
        self.value_of = {}  # dual CSE temp -> Symbol "tK.v" (its value, for conditions)
        self._memo = {}
        self._cmemo = {}
        self._isdual = {}
        self._k = 0
        self._emit_all(expr, list(q) + list(p))

    # --- bookkeeping ---------------------------------------------------------
    def _cost(self, op, tc=None):
        c0, cn, cm = OP_FLOPS[op][self.order - 1]
        self.flops += c0 + cn * self.n + cm * self.m
        if tc is not None:
            c1, c2 = tc
            self.flops += c1 + (c2 if self.order == 2 else 0)

    def _fresh(self):
        self._k += 1
        return f"u{self._k}"

    def _def(self, call, op, tc=None):
        name = self._fresh()
        self.lines.append(f"{self.indent}const {self.T} {name} = {call};")
        self._cost(op, tc)
        return name

    def is_dual(self, e):
        r = self._isdual.get(e)
        if r is None:
            r = any(s in self.dual for s in e.free_symbols)
            self._isdual[e] = r
        return r

    # --- constants (doubles) -------------------------------------------------
    def const(self, e):
        """C code of a constant subexpression: numbers, par[k], constant temps."""
        if e.is_Number or e.is_Symbol or isinstance(e, sp.NumberSymbol):
            return _printer.doprint(e)
        if e not in self._cmemo:
            name = self._fresh()
            self.lines.append(f"{self.indent}const double {name} = {_printer.doprint(e)};")
            self.flops += int(sp.count_ops(e))
            self._cmemo[e] = name
        return self._cmemo[e]

    def condition(self, c):
        """C code of a condition, on values (derivatives play no part in it)."""
        if c == sp.true:
            return "1"
        if c == sp.false:
            return "0"
        self.flops += int(sp.count_ops(c))
        return _printer.doprint(c.xreplace(self.value_of))

    # --- duals -----------------------------------------------------------------
    def dual_of(self, e):
        """Name of a dual holding e; constants are promoted (zero derivatives)."""
        if not self.is_dual(e):
            return self._def(f"{self.T}_const({self.const(e)})", "const")
        if e in self.dual:
            return self.dual[e]
        if e in self._memo:
            return self._memo[e]
        name = self._emit(e)
        self._memo[e] = name
        return name

    def _emit(self, e):
        T = self.T
        if e.is_Add:
            return self._add(e)
        if e.is_Mul:
            return self._mul(e)
        unary = self._unary(e)
        if unary is not None:
            return self._chain(unary)
        if e.is_Pow:  # dual ^ dual
            a, y = self.dual_of(e.base), self.dual_of(e.exp)
            return self._def(f"{T}_pow(&{a}, &{y})", "chain2", _tc_flops("pow"))
        fname = type(e).__name__
        if fname in BINARY:
            f = BINARY[fname]
            a, b = (self.dual_of(x) for x in e.args)
            return self._def(f"{T}_{f}(&{a}, &{b})", "chain2", _tc_flops(f))
        if fname in SELECT:
            f = SELECT[fname]
            args = [self.dual_of(x) for x in e.args]
            acc = args[0]
            for b in args[1:]:
                acc = self._def(f"{T}_{f}(&{acc}, &{b})", "select")
                self.flops += 1  # the comparison, as count_ops counts Min/Max
            return acc
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e)
        raise UnsupportedFunctionError(f"autodiff mode cannot evaluate {fname} with dual numbers")

    def _unary(self, e):
        """A function of one dual argument applied by the chain rule:
        (dual argument, sg_dual.h name, extra constant argument or None, Taylor
        coefficient flops); None when e is not one."""
        fname = type(e).__name__
        if fname in UNARY:
            f = UNARY[fname]
            return self.dual_of(e.args[0]), f, None, _tc_flops(f)
        if not e.is_Pow:
            return None
        b, x = e.base, e.exp
        if not self.is_dual(x):
            a = self.dual_of(b)
            if x.is_Integer:
                k = int(x)
                if k == -1:
                    return a, "cdiv", "1.0", _tc_flops("cdiv")
                return a, "powi", str(k), _tc_flops("powi", k)
            if x.is_Rational and x.q == 2:
                if x.p == 1:
                    return a, "sqrt", None, _tc_flops("sqrt")
                return a, "powh", str(int(x.p)), _tc_flops("powh", int(x.p))
            return a, "powr", self.const(x), _tc_flops("powr")
        if not self.is_dual(b):
            a = self.dual_of(x)
            if b == sp.E:
                return a, "exp", None, _tc_flops("exp")
            return a, "cpow", self.const(b), _tc_flops("cpow")
        return None

    def _chain(self, unary, scale=None):
        """sg_dX_<f>(&a[, arg]), or with a constant factor folded into f's
        Taylor coefficients, sg_dX_chain(&a, sg_tc_scale(sg_tc_<f>(a.v[, arg]), c))."""
        a, f, arg, tc = unary
        extra = "" if arg is None else f", {arg}"
        if scale is None:
            return self._def(f"{self.T}_{f}(&{a}{extra})", "chain", tc)
        if f == "cdiv" and arg == "1.0":  # c / x
            return self._def(f"{self.T}_cdiv(&{a}, {scale})", "chain", tc)
        c1, c2 = tc
        s1, s2 = TC_FLOPS["scale"]
        return self._def(
            f"{self.T}_chain(&{a}, sg_tc_scale(sg_tc_{f}({a}.v{extra}), {scale}))", "chain", (c1 + s1, c2 + s2)
        )

    def _add(self, e):
        consts, plus, minus = [], [], []
        for t in e.args:
            if not self.is_dual(t):
                consts.append(t)
            elif t.as_coeff_Mul()[0].is_negative:
                minus.append(self.dual_of(-t))
            else:
                plus.append(self.dual_of(t))
        T = self.T
        c = self.const(sp.Add(*consts)) if consts else None
        if plus:
            acc = plus[0]
            for b in plus[1:]:
                acc = self._def(f"{T}_add(&{acc}, &{b})", "add")
        elif c is not None:
            acc, c = self._def(f"{T}_csub({c}, &{minus[0]})", "csub"), None
            minus = minus[1:]
        else:
            acc = self._def(f"{T}_neg(&{minus[0]})", "neg")
            minus = minus[1:]
        for b in minus:
            acc = self._def(f"{T}_sub(&{acc}, &{b})", "sub")
        if c is not None:
            acc = self._def(f"{T}_addc(&{acc}, {c})", "addc")
        return acc

    def _mul(self, e):
        T = self.T
        coeff, num, den = [], [], []
        for f in e.args:
            if not self.is_dual(f):
                coeff.append(f)
            elif f.is_Pow and f.exp == -1:
                den.append(f.base)
            else:
                num.append(f)
        c = sp.Mul(*coeff)
        acc = None
        for f in num:
            if c != 1 and f not in self._memo and f not in self.dual:
                unary = self._unary(f)
                if unary is not None:  # c f(x): one chain rule with scaled coefficients
                    b = self._chain(unary, scale=self.const(c))
                    c = sp.S.One
                else:
                    b = self.dual_of(f)
            else:
                b = self.dual_of(f)
            acc = b if acc is None else self._def(f"{T}_mul(&{acc}, &{b})", "mul")
        if den:
            d = None
            for f in den:
                b = self.dual_of(f)
                d = b if d is None else self._def(f"{T}_mul(&{d}, &{b})", "mul")
            if acc is None:  # c / d: one chain rule, the coefficient absorbed
                acc, c = self._def(f"{T}_cdiv(&{d}, {self.const(c)})", "chain", _tc_flops("cdiv")), sp.S.One
            else:
                acc = self._def(f"{T}_div(&{acc}, &{d})", "div")
        if c == 1:
            return acc
        if c == -1:
            return self._def(f"{T}_neg(&{acc})", "neg")
        return self._def(f"{T}_scale(&{acc}, {self.const(c)})", "scale")

    def _piecewise(self, e):
        T = self.T
        branches = []
        default = None
        for expr, cond in e.args:
            if cond == sp.true:
                default = self.dual_of(expr)
                break
            if cond == sp.false:
                continue
            branches.append((self.condition(cond), self.dual_of(expr)))
        if default is None:
            default = self._def(f"{T}_const(NAN)", "const")
        call = default
        for c, d in reversed(branches):
            call = f"({c}) ? {d} : {call}"
        if not branches:
            return default
        return self._def(call, "select")

    # --- the whole expression -------------------------------------------------
    def _emit_all(self, expr, variables):
        T = self.T
        free = expr.free_symbols
        for k, s in enumerate(variables):
            if s in free:
                name = "x" + str(s).replace("[", "").replace("]", "")  # q[0] -> xq0
                self.lines.append(f"{self.indent}const {T} {name} = {T}_var({s}, {k});")
                self.dual[s] = name
        temps, (reduced,) = sp.cse([expr], symbols=sp.numbered_symbols("t", real=True), order="none")
        for sym, val in temps:
            name = str(sym)
            if isinstance(val, Boolean):
                self.lines.append(f"{self.indent}const int {name} = {self.condition(val)};")
            elif self.is_dual(val):
                self._name_as(self.dual_of(val), name)
                self.dual[sym] = name
                self.value_of[sym] = sp.Symbol(f"{name}.v", real=True)
            else:
                self.lines.append(f"{self.indent}const double {name} = {_printer.doprint(val)};")
                self.flops += int(sp.count_ops(val))
        self._name_as(
            self.dual_of(reduced) if self.is_dual(reduced) else self._def(f"{T}_const({self.const(reduced)})", "const"),
            "r",
        )

    def _name_as(self, name, target):
        """Give the dual `name` the C name `target`: rename the line that defined it
        when that is the last one (nothing refers to it yet), else copy."""
        head = f"{self.indent}const {self.T} {name} = "
        if name.startswith("u") and self.lines and self.lines[-1].startswith(head):
            self.lines[-1] = f"{self.indent}const {self.T} {target} = " + self.lines[-1][len(head) :]
            for k, v in list(self._memo.items()):
                if v == name:
                    self._memo[k] = target
        else:
            self.lines.append(f"{self.indent}const {self.T} {target} = {name};")


# Duals declared as locals live on the C stack: with 2 d = 100 variables one sg_d2
# holds 5151 doubles (41 kB) and a 50-dof H's Hessian function needed more than a
# thread's stack (it crashed the process). Above STACK_BUDGET bytes of duals a
# function keeps them in a per-thread heap arena (sg_dual.h, sg_dX_arena) instead;
# above ARENA_LIMIT, or a single dual above DUAL_LIMIT (it is still returned by
# value, on the stack), autodiff mode is refused.
STACK_BUDGET = 256 << 10
ARENA_LIMIT = 1 << 30
DUAL_LIMIT = 1 << 20
_DECL = re.compile(r"^(\s*)const (sg_d[12]) (\w+) = (.*);$")


def _dual_bytes(T, n, m):
    return 8 * (1 + n + (m if T == "sg_d2" else 0))


def _off_the_stack(lines, T, n, m, outputs):
    """The dual declarations of a function body moved into the thread's arena when
    they would take more than STACK_BUDGET of stack; lines unchanged otherwise."""
    names = [mo.group(3) for mo in map(_DECL.match, lines) if mo and mo.group(2) == T]
    size = _dual_bytes(T, n, m)
    total = size * len(names)
    if size > DUAL_LIMIT or total > ARENA_LIMIT:
        raise ExpressionTooLargeError(
            f"autodiff mode would need {len(names)} dual numbers of {size} bytes ({total / 1e6:.0f} MB per "
            f"thread) for {n // 2} degrees of freedom; the limits are {DUAL_LIMIT >> 10} kB per dual (about "
            f"{_max_dof(T)} degrees of freedom) and {ARENA_LIMIT >> 20} MB per thread: use mode='symbolic'"
        )
    if total <= STACK_BUDGET:
        return lines
    index = {name: k for k, name in enumerate(names)}
    ref = re.compile(r"\b(" + "|".join(map(re.escape, names)) + r")\b")
    out = [
        f"    {T} *const A = {T}_arena({len(names)});   /* {total} bytes of duals: off the stack */",
        f"    if (!A) {{ {outputs} return; }}",
    ]
    for line in lines:
        mo = _DECL.match(line)
        if mo and mo.group(2) == T:
            line = f"{mo.group(1)}A[{index[mo.group(3)]}] = {mo.group(4)};"
        out.append(ref.sub(lambda r: f"A[{index[r.group(1)]}]", line))
    return out


def _max_dof(T):
    n = 2
    while _dual_bytes(T, n + 2, (n + 2) * (n + 3) // 2) <= DUAL_LIMIT:
        n += 2
    return n // 2


def part_functions(expr, q, p, tag, hessian=True, full=False):
    """sg_H_<tag>, sg_grad_<tag>, sg_hess_<tag> for one expression in symgen's
    names, the derivatives by dual numbers (full: the header defines
    SG_DUAL_FULL). Returns (source, flops dict)."""
    sig, unused = cprint.SIGNATURE, cprint.UNUSED
    out, flops = [], {}
    lines, flops["H"] = cprint._body([("return_value", expr)])
    out.append(f"static inline double sg_H_{tag}({sig})\n{{\n{unused}")
    out.append("    double return_value;")
    out.extend(lines)
    out.append("    return return_value;\n}\n")

    g = DualCode(expr, q, p, order=1)
    flops["grad"] = g.flops
    out.append(f"static inline void sg_grad_{tag}({sig},\n    double *restrict dq, double *restrict dp)\n{{\n{unused}")
    out.extend(
        _off_the_stack(
            g.lines + ["    sg_d1_gradient(&r, dq, dp);"],
            "sg_d1",
            g.n,
            g.m,
            "sg_nan_fill(dq, SG_DIM); sg_nan_fill(dp, SG_DIM);",
        )
    )
    out.append("}\n")
    # No sg_grad_lanes: inside an `omp simd` loop over the rays of a packet gcc
    # 12 does not vectorise the dual code (it ran slower, 40 against 27 ns per
    # Schwarzschild gradient, than templates/sg_packet.h's gather / scalar call
    # / scatter fallback, which is therefore used).

    if hessian:
        h = DualCode(expr, q, p, order=2, full=full)
        flops["hess"] = h.flops
        out.append(
            f"static inline void sg_hess_{tag}({sig},\n"
            f"    double *restrict hqq, double *restrict hqp, double *restrict hpp)\n{{\n{unused}"
        )
        out.extend(
            _off_the_stack(
                h.lines + ["    sg_d2_hessian(&r, hqq, hqp, hpp);"],
                "sg_d2",
                h.n,
                h.m,
                "sg_nan_fill(hqq, SG_DIM * SG_DIM); sg_nan_fill(hqp, SG_DIM * SG_DIM); "
                "sg_nan_fill(hpp, SG_DIM * SG_DIM);",
            )
        )
        out.append("}\n")
    return "\n".join(out), flops


def full_layout(ham) -> bool:
    """Whether sg_d2 holds the whole square Hessian (SG_DUAL_FULL) for this H."""
    return 2 * ham.dim in FULL_HESSIAN_NV


def layout_define(ham) -> str:
    return "#define SG_DUAL_FULL 1   /* sg_d2 holds the whole square Hessian */\n" if full_layout(ham) else ""
