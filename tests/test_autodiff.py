"""Autodiff mode (dual numbers, templates/sg_dual.h) against symbolic mode and
against sympy's own derivatives. Kernels are compiled once per test process (the
conftest cache), when a test first needs them: the suite's worker processes share
the work (and the compiled libraries, through the run's kernel cache)."""

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import build, models
from symgen.codegen import autodiff, cprint
from symgen.codegen.generate import generate
from symgen.errors import UnsupportedFunctionError
from symgen.integrators.registry import REGISTRY

MODES = ("symbolic", "autodiff")
MODELS = ["harmonic", "kepler", "henon_heiles", "optical", "nonseparable_product", "schwarzschild", "mirage"]
MIRAGE_SCHEMES = ["s2", "gl4", "rk4"]
DERIV_SCHEME = "gl4"  # derivatives do not depend on the scheme; gl4 (Newton) has Hessian code


_derivative_kernels = {}


def _derivative_kernel(get_kernel, name, mode):
    """A kernel of the model whose derivatives (with Hessians) are compared: the symbolic
    one is the session's gl4 kernel (other tests use it too); the autodiff one is
    euler with hessian=True, which generates the same source as gl4 (the parts of H,
    part 0, and the Hessian code), compiled alone (trace_only without objects: energy
    and derivatives, no integrator)."""
    if mode == "symbolic":
        return get_kernel(name, DERIV_SCHEME)
    if name not in _derivative_kernels:
        _derivative_kernels[name] = symgen.Kernel(
            models.BUILTIN[name](), "euler", mode="autodiff", hessian=True, trace_only=True
        )
    return _derivative_kernels[name]


@pytest.fixture(scope="session")
def model_kernels(get_kernel):
    """name, mode -> the kernel of _derivative_kernel."""
    return lambda name, mode: _derivative_kernel(get_kernel, name, mode)


def test_the_derivative_kernels_compile_the_same_parts():
    """_derivative_kernel's claim: euler and gl4 compile the same parts of H."""
    assert REGISTRY["euler"].parts == REGISTRY[DERIV_SCHEME].parts == (0,)


# --------------------------------------------------------------------------
# (a) derivatives agree between the modes
# --------------------------------------------------------------------------


def _points(name, dim, n, rng):
    q = rng.uniform(-1.5, 1.5, (n, dim))
    p = rng.uniform(-1.5, 1.5, (n, dim))
    if name == "kepler":  # away from the singularity at the origin
        q += np.sign(q) * 0.3
    if name == "schwarzschild":  # r in [3, 30], t anything
        u = rng.normal(size=(n, 3))
        q[:, :3] = u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(3, 30, (n, 1))
        q[:, 3] = rng.uniform(-10, 10, n)
    if name == "mirage":  # n(x, y, z) > 0 for z > -1.4
        q[:, 2] = rng.uniform(-1.0, 1.0, n)
    return q, p


def _relerr(a, b, n):
    """Per point: max |a - b| / max |b| over the whole gradient or Hessian."""
    a, b = a.reshape(n, -1), b.reshape(n, -1)
    scale = np.max(np.abs(b), axis=1)
    return np.max(np.abs(a - b), axis=1) / np.where(scale > 0, scale, 1.0)


@pytest.mark.parametrize("name", MODELS)
def test_derivatives_agree_between_modes(model_kernels, name):
    ks, ka = (model_kernels(name, mode) for mode in MODES)
    rng = np.random.default_rng(sum(map(ord, name)))
    n = 200
    q, p = _points(name, ks.dim, n, rng)
    dqs, dps, *hs = ks.derivatives(q, p)
    dqa, dpa, *ha = ka.derivatives(q, p)
    grad_err = _relerr(np.c_[dqa, dpa], np.c_[dqs, dps], n)
    hess_err = _relerr(
        np.concatenate([h.reshape(n, -1) for h in ha], axis=1),
        np.concatenate([h.reshape(n, -1) for h in hs], axis=1),
        n,
    )
    assert grad_err.max() < 1e-13, grad_err.max()
    assert hess_err.max() < 1e-13, hess_err.max()


@pytest.mark.parametrize("name", ["henon_heiles", "mirage"])
@pytest.mark.parametrize("part", [1, 2])
def test_split_parts_agree_between_modes(get_kernel, name, part):
    ks, ka = (get_kernel(name, "s2", mode) for mode in MODES)
    rng = np.random.default_rng(part)
    n = 100
    q, p = _points(name, ks.dim, n, rng)
    for a, b in zip(ka.derivatives(q, p, part=part), ks.derivatives(q, p, part=part)):
        assert _relerr(a, b, n).max() < 1e-13


def test_flops_have_the_symbolic_keys_and_grow_with_the_order(model_kernels):
    for name in MODELS:
        ks, ka = (model_kernels(name, mode) for mode in MODES)
        assert set(ka.flops) == set(ks.flops) == {0}
        assert set(ka.flops[0]) == set(ks.flops[0]) == {"H", "grad", "hess"}
        assert ka.flops[0]["H"] == ks.flops[0]["H"]  # the same plain double code
        assert 0 < ka.flops[0]["grad"] < ka.flops[0]["hess"]


def test_flop_count_of_a_product_follows_the_documented_rule():
    """H = q0 p0 with d = 1 (n = SG_NV = 2, m = 3): one sg_d1_mul costs 1 + 3n = 7,
    one sg_d2_mul 1 + 3n + 7m = 28."""
    q, p = sp.symbols("q p")
    fl = generate(symgen.Hamiltonian(q * p, [q], [p]), (0,), "autodiff").flops
    assert fl[0]["grad"] == 7 and fl[0]["hess"] == 28
    x = sp.symbols("x0:3")
    k = sp.symbols("k0:3")
    # sin of a sum of three variables, d = 3 (n = 6, m = 21): two adds, one chain rule
    fl = generate(symgen.Hamiltonian(sp.sin(x[0] + x[1] + k[2]), x, k), (0,), "autodiff").flops
    n, m = 6, 21
    assert fl[0]["grad"] == 2 * (1 + n) + 2 + n
    assert fl[0]["hess"] == 2 * (1 + n + m) + 3 + 2 * n + 3 * m
    # q^5 (d = 1): x^3 by squaring (2 multiplications), then x^4, x^5 and 5 x^4 (3),
    # f'' = 20 x^3 (1); the chain rule n and 2n + 3m
    fl = generate(symgen.Hamiltonian(q**5 + p, [q], [p]), (0,), "autodiff").flops
    assert fl[0]["grad"] == 5 + 2 + (1 + 2)  # powi, chain, the add
    assert fl[0]["hess"] == 6 + 2 * 2 + 3 * 3 + (1 + 2 + 3)


def _parse_cost(text):
    """'1+3n+7m' -> (1, 3, 7); 'tc + 2n+3m' -> (0, 2, 3)."""
    c = [0, 0, 0]
    for term in text.replace(" ", "").split("+"):
        if term in ("", "tc"):
            continue
        k = "nm".find(term[-1]) + 1
        c[k] += int(term[:-1] or 1) if k else int(term)
    return tuple(c)


def test_flop_tables_match_the_comments_in_sg_dual_h():
    """symgen/codegen/autodiff.py charges what templates/sg_dual.h says each operation costs."""
    import re

    text = (build.templates_dir() / "sg_dual.h").read_text()
    ops = re.findall(r"flops: ([^|*]+)\|([^*]+)\*/\s*static inline sg_d1 sg_d1_(\w+)\(", text)
    names = {"min": "select"}
    assert len(ops) >= 11
    for first, second, fname in ops:
        key = names.get(fname, fname)
        assert autodiff.OP_FLOPS[key] == (_parse_cost(first), _parse_cost(second)), fname
    tcs = re.findall(r"flops: (\d+) \+ (\d+)\s*\*/\s*static inline sg_tc2? sg_tc2?_(\w+)\(", text)
    assert {f for _, _, f in tcs} == set(autodiff.TC_FLOPS)
    for c1, c2, fname in tcs:
        assert autodiff.TC_FLOPS[fname] == (int(c1), int(c2)), fname


# --------------------------------------------------------------------------
# (b) the integrators in both modes: the same trajectories and the same counts
# --------------------------------------------------------------------------
# A scheme's C is its family's template with its coefficient tables, and the mode
# reaches it only through the generated derivative functions (grad, hess and the
# lane gradient of each part; autodiff has no lane routine, so sg_lanes.h gathers
# lanes through the scalar one). So one scheme per family and per solver path runs
# every mode-dependent call a scheme makes: Newton on H (euler, gl4), Newton on the
# split parts (s2), fixed-point iteration in packets (gl4), explicit drifts and
# kicks (sv), and the explicit Runge-Kutta stages (rk4). The schemes' own numbers
# are tested in symbolic mode (test_schemes, test_explicit, test_engine).
MODE_RUNS = [("euler", "newton", False), ("s2", "newton", False), ("gl4", "newton", False),
             ("gl4", "fixed_point", True), ("sv", None, None), ("rk4", None, None)]  # fmt: skip


def _compare_runs(ks, ka, q0, p0, dt, steps, **kw):
    rs = ks.integrate(q0, p0, dt=dt, steps=steps, save_every=10, **kw)
    ra = ka.integrate(q0, p0, dt=dt, steps=steps, save_every=10, **kw)
    assert np.all(rs.status == "ok") and np.all(ra.status == "ok")
    assert ra.info["packets"] == rs.info["packets"] == kw.get("packets", rs.info["packets"])
    for a, b in ((ra.q_traj, rs.q_traj), (ra.p_traj, rs.p_traj)):
        err = np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))
        assert err < 1e-12, err
    np.testing.assert_array_equal(ra.gradient_evaluations, rs.gradient_evaluations)
    np.testing.assert_array_equal(ra.hessian_evaluations, rs.hessian_evaluations)
    np.testing.assert_array_equal(ra.newton_iterations, rs.newton_iterations)
    np.testing.assert_array_equal(ra.steps, rs.steps)


def test_the_mode_runs_cover_every_family():
    assert {REGISTRY[s].family for s, _, _ in MODE_RUNS} == {s.family for s in REGISTRY.values()}


@pytest.mark.parametrize("scheme, solver, packets", MODE_RUNS)
def test_each_family_henon_heiles_both_modes(get_kernel, scheme, solver, packets):
    ks, ka = (get_kernel("henon_heiles", scheme, mode) for mode in MODES)
    assert ka.mode == "autodiff" and ks.mode == "symbolic"
    q0 = np.array([[0.3, 0.2], [0.1, -0.25], [-0.2, 0.1]])
    p0 = np.array([[0.1, -0.15], [0.3, 0.0], [0.05, 0.2]])
    kw = {} if solver is None else {"solver": solver, "packets": packets}
    if solver == "fixed_point":  # a set tolerance: iterating to round-off, the two modes' last digits decide the count
        kw["newton_tol"] = 1e-10
    _compare_runs(ks, ka, q0, p0, dt=0.05, steps=1000, **kw)


@pytest.mark.parametrize("scheme", MIRAGE_SCHEMES)
def test_schemes_on_mirage_both_modes(get_kernel, scheme):
    ks, ka = (get_kernel("mirage", scheme, mode) for mode in MODES)
    # rays from the camera at the origin, slightly downward toward the hot ground
    d = np.array([[1.0, 0.0, -0.12], [0.9, 0.3, -0.08], [1.0, -0.2, -0.15]])
    p0 = d / np.linalg.norm(d, axis=1)[:, None]
    q0 = np.zeros_like(p0)
    _compare_runs(ks, ka, q0, p0, dt=0.005, steps=1000)


# --------------------------------------------------------------------------
# (c) no symbolic differentiation on the autodiff path
# --------------------------------------------------------------------------


class _NoDiff(AssertionError):
    pass


def _forbidden(*args, **kwargs):
    raise _NoDiff("symbolic differentiation called in autodiff mode")


@pytest.fixture
def no_sympy_diff(monkeypatch):
    monkeypatch.setattr(sp, "diff", _forbidden)
    monkeypatch.setattr(sp.core.function, "diff", _forbidden)
    monkeypatch.setattr(sp.Expr, "diff", _forbidden)
    monkeypatch.setattr(sp.Basic, "diff", _forbidden, raising=False)
    monkeypatch.setattr(sp.Derivative, "__new__", _forbidden)


def test_compile_without_sympy_diff(no_sympy_diff):
    x, y, z, px, py, pz = sp.symbols("x y z p_x p_y p_z")
    b = sp.Symbol("b")
    H = (sp.Rational(17, 20) - b * z**3 + sp.cos(3 * sp.pi * x) / 30) * (px**2 + py**2 + pz**2) / 2 + sp.exp(
        -(y**2)
    ) * sp.atan2(y, 1 + x**2)
    ham = symgen.Hamiltonian(H, [x, y, z], [px, py, pz], params={b: 0.3})
    # the patch is effective: symbolic mode needs sympy.diff and fails
    with pytest.raises(_NoDiff):
        symgen.compile(ham, scheme="rk4", mode="symbolic")
    for scheme in ("rk4", "s2"):  # H alone, and H with its split parts HA, HB
        k = symgen.compile(ham, scheme=scheme, mode="autodiff")
        r = k.integrate([0.1, 0.2, 0.0], [1.0, 0.0, -0.1], dt=0.01, steps=20)
        assert r.status == "ok"
    dq, dp = k.derivatives([0.1, 0.2, 0.0], [1.0, 0.0, -0.1], hessian=False)
    assert np.all(np.isfinite(dq)) and np.all(np.isfinite(dp))


def test_builtin_scenes_generate_without_sympy_diff(no_sympy_diff):
    for name in ("schwarzschild", "mirage", "kepler"):
        ham = models.BUILTIN[name]()
        g = generate(ham, (0, 1, 2), "autodiff")
        src, flops = g.source, g.flops
        assert "sg_hess_2" in src and flops[2]["hess"] > 0


# --------------------------------------------------------------------------
# (d) unsupported functions: refused by Hamiltonian(), for both modes alike
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make,fname",
    [
        (lambda q: sp.besselj(0, q), "besselj"),
        (lambda q: sp.Function("f")(q), "f"),
        (lambda q: sp.gamma(q), "gamma"),
    ],
)
def test_unsupported_function_is_named(make, fname):
    q, p = sp.symbols("q p")
    with pytest.raises(UnsupportedFunctionError, match=rf"\b{fname}\b"):
        symgen.Hamiltonian(p**2 / 2 + make(q), [q], [p])


def test_autodiff_supports_exactly_the_printer_functions():
    assert autodiff.HANDLED == cprint.SUPPORTED_FUNCTIONS


# --------------------------------------------------------------------------
# (e) every elementary function of sg_dual.h against sympy's derivatives
# --------------------------------------------------------------------------

Q, P = sp.symbols("q p", real=True)
A = sp.Symbol("a", real=True)  # a parameter: constant, not a dual variable
U = Q + Q * P / 4  # an inner argument with a mixed second derivative

# (term in q and p, range of q, range of p); each term gets its own (q_i, p_i),
# so the Hessian of the sum is block diagonal and every block checks one function.
TERMS = {
    "sqrt": (sp.sqrt(U), (0.5, 2), (0.2, 1)),
    "exp": (sp.exp(U), (-1, 1), (-1, 1)),
    "log": (sp.log(U), (0.5, 2), (0.2, 1)),
    "sin": (sp.sin(U), (-2, 2), (-1, 1)),
    "cos": (sp.cos(U), (-2, 2), (-1, 1)),
    "tan": (sp.tan(U), (-0.8, 0.8), (-0.5, 0.5)),
    "asin": (sp.asin(U), (-0.6, 0.6), (-0.5, 0.5)),
    "acos": (sp.acos(U), (-0.6, 0.6), (-0.5, 0.5)),
    "atan": (sp.atan(U), (-2, 2), (-1, 1)),
    "atan2": (sp.atan2(Q, P), (-1, 1), (0.3, 1.2)),
    "atan2_const": (sp.atan2(U, 2) + sp.atan2(-3, P), (-1, 1), (0.3, 1.2)),
    "sinh": (sp.sinh(U), (-1, 1), (-1, 1)),
    "cosh": (sp.cosh(U), (-1, 1), (-1, 1)),
    "tanh": (sp.tanh(U), (-1, 1), (-1, 1)),
    "asinh": (sp.asinh(U), (-2, 2), (-1, 1)),
    "acosh": (sp.acosh(U), (1.5, 3), (0.2, 1)),
    "atanh": (sp.atanh(U), (-0.6, 0.6), (-0.5, 0.5)),
    "erf": (sp.erf(U), (-1.5, 1.5), (-1, 1)),
    "Abs": (sp.Abs(U) * P, (-2, 2), (0.5, 1)),
    "sign": (sp.sign(Q) * Q * P**2, (-2, 2), (-1, 1)),
    "Min": (sp.Min(Q, P**2, sp.Rational(1, 3)) * P, (-1, 1), (-1, 1)),
    "Max": (sp.Max(Q * P, Q), (-1, 1), (-1, 1)),
    "Piecewise": (sp.Piecewise((Q**2 * P, Q > P), (sp.sin(Q) * P**3, Q**2 < 0.5), (Q * P, True)), (-1, 1), (-1, 1)),
    "powi": (U**3 + U**-2 + 1 / U, (0.5, 2), (0.2, 1)),
    "powh": (U ** sp.Rational(3, 2) + U ** sp.Rational(-3, 2) + U ** sp.Rational(5, 2), (0.5, 2), (0.2, 1)),
    "powr": (U ** sp.Rational(1, 3) + U ** sp.Float(0.7) + U**A, (0.5, 2), (0.2, 1)),
    "cpow": (2**U + A**P, (-1, 1), (-1, 1)),
    "pow": (U**P, (0.5, 2), (0.2, 1)),
    "div": (Q / (1 + P**2) - 3 / (2 + Q * P) + A * P / Q, (0.5, 2), (-1, 1)),
    "arith": (A * Q**2 * P - Q + 2 - P**2 / 3 - (1 - Q) * (P + A), (-1, 1), (-1, 1)),
}
A_VALUE = 1.7
GROUPS = [list(TERMS)[i::3] for i in range(3)]


def _group_ham(names):
    qs = sp.symbols(f"q0:{len(names)}", real=True)
    ps = sp.symbols(f"p0:{len(names)}", real=True)
    H = sum(TERMS[f][0].subs({Q: qi, P: pi}, simultaneous=True) for f, qi, pi in zip(names, qs, ps))
    return symgen.Hamiltonian(H, qs, ps, params={A: A_VALUE}), qs, ps


_function_kernels = {}


def _function_kernel(group):
    """The autodiff kernel of group's terms (euler with hessian=True: the cheapest kernel
    to compile that has the Hessian code)."""
    if group not in _function_kernels:
        ham = _group_ham(GROUPS[group])[0]
        _function_kernels[group] = symgen.Kernel(ham, scheme="euler", mode="autodiff", hessian=True, trace_only=True)
    return _function_kernels[group]


def _reference(term, qv, pv):
    """Gradient and Hessian of a term from sympy.diff, at 30 digits."""
    subs = {Q: qv, P: pv, A: A_VALUE}
    clean = lambda e: e.replace(lambda x: isinstance(x, sp.DiracDelta), lambda x: sp.S.Zero)
    val = lambda e: float(clean(e).evalf(30, subs=subs))
    g = [sp.diff(term, v) for v in (Q, P)]
    hqq, hqp, hpp = sp.diff(g[0], Q), sp.diff(g[0], P), sp.diff(g[1], P)
    return val(g[0]), val(g[1]), val(hqq), val(hqp), val(hpp)


def _check_terms(k, names, q, p):
    """Autodiff derivatives of the group kernel k at the points (q, p) against sympy."""
    d = len(names)
    dq1, dp1 = k.derivatives(q, p, hessian=False)  # sg_d1 code
    dq, dp, hqq, hqp, hpp = k.derivatives(q, p)  # sg_d2 code (gradient again)
    np.testing.assert_array_equal(dq, dq1)
    np.testing.assert_array_equal(dp, dp1)
    off = ~np.eye(d, dtype=bool)
    for j in range(q.shape[0]):
        # separate terms do not couple: exactly zero off the diagonal blocks
        assert np.all(hqq[j][off] == 0) and np.all(hpp[j][off] == 0) and np.all(hqp[j][off] == 0)
        for i, f in enumerate(names):
            if f is None:
                continue
            got = (dq1[j, i], dp1[j, i], hqq[j, i, i], hqp[j, i, i], hpp[j, i, i])
            ref = _reference(TERMS[f][0], q[j, i], p[j, i])
            np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-14, err_msg=f"{f} at q={q[j, i]!r}, p={p[j, i]!r}")


@pytest.mark.parametrize("group", range(len(GROUPS)))
def test_elementary_functions_against_sympy(group):
    names = GROUPS[group]
    rng = np.random.default_rng(group)
    npts = 4
    q = np.empty((npts, len(names)))
    p = np.empty((npts, len(names)))
    for i, f in enumerate(names):
        _, qr, pr = TERMS[f]
        q[:, i] = rng.uniform(*qr, npts)
        p[:, i] = rng.uniform(*pr, npts)
    _check_terms(_function_kernel(group), names, q, p)


BRANCHES = {
    "Piecewise": lambda q, p: 0 if q > p else (1 if q**2 < 0.5 else 2),
    "Min": lambda q, p: int(np.argmin([q, p**2, 1 / 3])),
    "Max": lambda q, p: int(np.argmax([q * p, q])),
    "Abs": lambda q, p: int(q > 0),
}


@pytest.mark.parametrize("fname", list(BRANCHES))
def test_branches_are_selected_by_value(fname):
    """Every branch of Piecewise, Min, Max, Abs is reached, and each gives the
    derivatives of the branch taken."""
    group = next(g for g, names in enumerate(GROUPS) if fname in names)
    names = GROUPS[group]
    i = names.index(fname)
    _, qr, pr = TERMS[fname]
    grid = [(qv, pv) for qv in np.linspace(*qr, 6) + 0.013 for pv in np.linspace(*pr, 5) + 0.007]
    assert len({BRANCHES[fname](qv, pv) for qv, pv in grid}) >= 2
    rng = np.random.default_rng(7)
    q = np.empty((len(grid), len(names)))
    p = np.empty((len(grid), len(names)))
    for j, f in enumerate(names):
        q[:, j] = rng.uniform(*TERMS[f][1], len(grid))
        p[:, j] = rng.uniform(*TERMS[f][2], len(grid))
    q[:, i], p[:, i] = np.array(grid).T
    only = [f if j == i else None for j, f in enumerate(names)]
    _check_terms(_function_kernel(group), only, q, p)
