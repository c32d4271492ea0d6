"""Property tests: random expression trees of the supported functions, at random
points, give the same value, gradient and Hessian in the generated C
(Kernel.energy, Kernel.derivatives) as sympy's own differentiation evaluated at
30 digits, in symbolic and in autodiff mode.

Domains are kept valid by construction (log and fractional powers of 1 + u^2,
asin of 0.9 tanh(u), ...); points near a kink of Abs, sign, Min, Max or
Piecewise, and examples whose values overflow, are rejected."""

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, assume, example, given, note, settings
from hypothesis import strategies as st

import symgen
from symgen.codegen import cprint

q0, q1, p0, p1, a = sp.symbols("q0 q1 p0 p1 a", real=True)
QS, PS = [q0, q1], [p0, p1]
VARS = QS + PS
NINE_TENTHS = sp.Rational(9, 10)


def _pos(u):
    return 1 + u**2


# one entry per supported function (and the printer's special powers), domain-safe
UNARY = {
    "exp": sp.exp,
    "log": lambda u: sp.log(_pos(u)),
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": lambda u: sp.tan(sp.tanh(u)),
    "asin": lambda u: sp.asin(NINE_TENTHS * sp.tanh(u)),
    "acos": lambda u: sp.acos(NINE_TENTHS * sp.tanh(u)),
    "atan": sp.atan,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "tanh": sp.tanh,
    "asinh": sp.asinh,
    "acosh": lambda u: sp.acosh(sp.Rational(3, 2) + u**2),
    "atanh": lambda u: sp.atanh(NINE_TENTHS * sp.tanh(u)),
    "erf": sp.erf,
    "Abs": sp.Abs,
    "sqrt": lambda u: sp.sqrt(_pos(u)),
    "rsqrt": lambda u: 1 / sp.sqrt(_pos(u)),
    "pow2": lambda u: u**2,
    "pow3": lambda u: u**3,
    "pow9": lambda u: u**9,
    "inv": lambda u: 1 / _pos(u),
    "pow3/2": lambda u: _pos(u) ** sp.Rational(3, 2),
    "pow-5/2": lambda u: _pos(u) ** sp.Rational(-5, 2),
    "pow19/2": lambda u: _pos(u) ** sp.Rational(19, 2),
    "pow1/3": lambda u: _pos(u) ** sp.Rational(1, 3),
    "powf": lambda u: _pos(u) ** sp.Float(0.7),
    "neg": lambda u: -u,
}
BINARY = {
    "add": lambda u, v: u + v,
    "sub": lambda u, v: u - v,
    "mul": lambda u, v: u * v,
    "div": lambda u, v: u / _pos(v),
    "atan2": sp.atan2,  # (with v > 0 sympy would rewrite it as atan)
    "sign": lambda u, v: sp.sign(u) * v,
    "Min": sp.Min,
    "Max": sp.Max,
    "Piecewise": lambda u, v: sp.Piecewise((u, v > 0), (u * v, True)),
    "powsym": lambda u, v: _pos(u) ** (v / 3),
}
LEAVES = st.sampled_from([q0, q1, p0, p1, a, sp.Integer(2), sp.Rational(1, 3), sp.Float(0.75)])


def _extend(children):
    return st.one_of(
        st.tuples(st.sampled_from(sorted(UNARY)), children).map(lambda t: UNARY[t[0]](t[1])),
        st.tuples(st.sampled_from(sorted(BINARY)), children, children).map(lambda t: BINARY[t[0]](*t[1:])),
    )


_TREES = st.recursive(LEAVES, _extend, max_leaves=5)
# two subtrees under a binary node, depending on some q or p: no trivial examples
EXPRS = (
    st.tuples(st.sampled_from(sorted(BINARY)), _TREES, _TREES)
    .map(lambda t: BINARY[t[0]](*t[1:]))
    .filter(lambda e: bool(e.free_symbols & set(VARS)) and sp.count_ops(e) >= 3)
)
# every supported function at least once, whatever hypothesis draws
EVERYTHING = sum(f(q0 + p1 / 2) for f in UNARY.values()) * p0 + sum(f(q1, p0 - q0) for f in BINARY.values()) + a * p1**2


def _kinks(expr):
    """Expressions that vanish where expr is not smooth."""
    out = []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, (sp.Abs, sp.sign, sp.atan2)):  # atan2: the branch cut lies on y = 0
            out.append(node.args[0])
        elif isinstance(node, (sp.Min, sp.Max)):
            out += [x - y for i, x in enumerate(node.args) for y in node.args[i + 1 :]]
        elif isinstance(node, sp.Piecewise):
            out += [c.lhs - c.rhs for _, c in node.args if isinstance(c, sp.core.relational.Relational)]
    return out


def _n(expr, subs):
    v = sp.N(expr.xreplace(subs), 30)
    return complex(v) if not v.is_real else float(v)


_kernels = {}


def _kernel(expr, mode):
    """The kernel of H = expr. Its generated source (the code under test: energy,
    gradient, Hessian) depends on H, the mode and the parts of H, not on the scheme:
    euler (part 0, as gl4) with hessian=True generates the same source as gl4, and
    trace_only without objects compiles that source alone (energy and derivatives,
    no integrator: a seventh of a full euler kernel's compile time)."""
    key = (sp.srepr(expr), mode)
    if key not in _kernels:
        H = symgen.Hamiltonian(expr, QS, PS, params={a: 1.25})
        _kernels[key] = symgen.Kernel(H, scheme="euler", mode=mode, hessian=True, trace_only=True)
    return _kernels[key]


MODES = ["symbolic", "autodiff"]
_references = {}


def _points(expr, seed):
    """The example's points (q, p, a) and sympy's value, gradient and Hessian there at
    30 digits: the same for both modes (computed once per expression and seed). The
    example is rejected at a kink or where the values overflow."""
    key = (sp.srepr(expr), seed)
    if key not in _references:
        _references[key] = _reference_points(expr, seed)
    points = _references[key]
    assume(points is not None)
    return points


def _reference_points(expr, seed):
    rng = np.random.default_rng(seed)
    n = 3
    qv, pv = rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-1.5, 1.5, (n, 2))
    av = float(rng.uniform(0.5, 2.0))
    kinks = _kinks(expr)
    grads = [sp.diff(expr, v) for v in VARS]
    hessians = [[sp.diff(g, w) for w in VARS] for g in grads]
    refs = []
    for i in range(n):
        subs = {
            **{s: sp.Float(float(v), 30) for s, v in zip(QS, qv[i])},
            **{s: sp.Float(float(v), 30) for s, v in zip(PS, pv[i])},
            a: sp.Float(av, 30),
        }
        for kexpr in kinks:  # away from kinks: there the derivative is one-sided
            kv = _n(kexpr, subs)
            if not (isinstance(kv, float) and abs(kv) > 1e-6):
                return None
        value = _n(expr, subs)
        grad = [_n(g, subs) for g in grads]
        hess = [[_n(h, subs) for h in row] for row in hessians]
        allv = [value] + grad + [h for row in hess for h in row]
        if not all(isinstance(x, float) and abs(x) < 1e100 for x in allv):
            return None
        refs.append((value, np.array(grad), np.array(hess)))
    return qv, pv, av, refs


def _check(expr, mode, seed):
    note(f"H = {expr}")
    qv, pv, av, refs = _points(expr, seed)
    k = _kernel(expr, mode)
    energy = k.energy(qv, pv, params={"a": av})
    dq, dp, hqq, hqp, hpp = k.derivatives(qv, pv, params={"a": av})
    for i, (value, grad, hess) in enumerate(refs):
        got_g = np.r_[dq[i], dp[i]]
        got_h = np.block([[hqq[i], hqp[i]], [hqp[i].T, hpp[i]]])
        note(f"point {i}: q={qv[i]}, p={pv[i]}, a={av}")
        assert abs(energy[i] - value) <= 1e-10 * (1 + abs(value)), (energy[i], value)
        assert np.max(np.abs(got_g - grad)) <= 1e-10 * (1 + np.max(np.abs(grad))), (got_g, grad)
        assert np.max(np.abs(got_h - hess)) <= 1e-9 * (1 + np.max(np.abs(hess))), (got_h, hess)


@pytest.mark.parametrize("mode", MODES)
@settings(
    max_examples=16,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(expr=EXPRS, seed=st.integers(0, 2**32 - 1))
@example(expr=UNARY["asin"](q0 * p0) + BINARY["Piecewise"](p1, q1), seed=1)
@example(expr=BINARY["powsym"](q0, p1) * UNARY["pow-5/2"](p0), seed=2)
def test_random_expressions_match_sympy(mode, expr, seed):
    _check(expr, mode, seed)


@pytest.mark.parametrize("mode", MODES)
@settings(max_examples=3, deadline=None, derandomize=True, database=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_supported_function_matches_sympy(mode, seed):
    covered = {type(node).__name__ for node in sp.preorder_traversal(EVERYTHING)}
    assert set(cprint.SUPPORTED_FUNCTIONS) <= covered, set(cprint.SUPPORTED_FUNCTIONS) - covered
    _check(EVERYTHING, mode, seed)


def test_the_property_kernels_compile_gl4s_source():
    """_kernel's claim: euler and gl4 compile the same parts of H (so the same
    generated source; the scheme adds only its coefficient tables)."""
    from symgen.integrators.registry import get

    assert get("euler").parts == get("gl4").parts == (0,)
