"""The Hamiltonian's checks and structure analysis: bounded in time, and right.

"separable" must be a proof (the explicit schemes rely on it); "not separable"
is always safe, and must be given for every H that is not separable."""

import time

import mpmath
import numpy as np
import pytest
import sympy as sp

import symgen
from symgen.codegen.fingerprint import expression_digest, role_names
from symgen.errors import HamiltonianError, UnsupportedFunctionError
from symgen.model import structure

x, y, q, p, px, py = sp.symbols("x y q p p_x p_y")


def H(expr, qs=(x, y), ps=(px, py), **kw):
    return symgen.Hamiltonian(expr, list(qs), list(ps), **kw)


# --- separability ------------------------------------------------------------------------------
SEPARABLE = {
    "sum": (px**2 / 2 + py**2 / 2 - sp.cos(x) + y**4, px**2 / 2 + py**2 / 2),
    "constant-factor": (sp.Rational(1, 2) * (px**2 + py**2 + x**2 + y**2), (px**2 + py**2) / 2),
    "nested-factors": (3 * (px**2 + 2 * (x**2 + py**4)), 3 * px**2 + 6 * py**4),
    "cancelling-product": ((x + px) ** 2 - 2 * x * px + y, px**2),
    "cancelling-power": ((x + px) ** 3 - 3 * x**2 * px - 3 * x * px**2 + py**2, px**3 + py**2),
    "only-kinetic": (px**2 + py**2, px**2 + py**2),
}
NOT_SEPARABLE = {
    "product": ((x**2 + 1) * (px**2 + 1) / 2, "d2H/dq dp is not zero"),
    "tiny-coupling": (px**2 / 2 + x**2 / 2 + sp.Rational(1, 10**30) * x * px, "d2H/dq dp is not zero"),
    "optical": ((1 + x**2 / 10) * (px**2 + py**2) / 2, "d2H/dq dp is not zero"),
    "abs": (sp.Abs(x) * px + py**2, "d2H/dq dp is not zero"),
    "domain": (sp.acosh(x) * px + py**2, "d2H/dq dp is not zero"),  # some test points outside
    "53-characters": ((x + px + 1) ** 16 * (x - px + 2) ** 16, "d2H/dq dp is not zero"),
    "huge-power": ((x + px) ** (10**9), "d2H/dq dp is not zero"),
    # separable in truth (= 1 + px^2), but not shown by expansion: treated as not separable
    "identity-not-shown": (sp.sin(x + px) ** 2 + sp.cos(x + px) ** 2 + px**2, "after expansion"),
}


@pytest.mark.parametrize("name", list(SEPARABLE))
def test_separable_is_proved_and_split_exactly(name):
    expr, kinetic = SEPARABLE[name]
    st = H(expr).structure
    assert st.separable, st.reason
    assert sp.expand(st.kinetic - kinetic) == 0
    assert sp.expand(st.kinetic + st.potential - expr) == 0
    assert not (st.kinetic.free_symbols & {x, y}) and not (st.potential.free_symbols & {px, py})


@pytest.mark.parametrize("name", list(NOT_SEPARABLE))
def test_not_separable_is_found_quickly(name):
    expr, why = NOT_SEPARABLE[name]
    t0 = time.perf_counter()
    h = H(expr)
    st = h.structure
    h.parts()
    assert time.perf_counter() - t0 < 1.0
    assert not st.separable and why in st.reason


def test_the_53_character_hamiltonian_constructs_in_under_a_second():
    expr = (x + y + px + py + 1) ** 16 * (x - px + py + 12) ** 16
    assert len(str(expr)) == 53
    t0 = time.perf_counter()
    h = symgen.Hamiltonian(expr, [x, y], [px, py])
    assert not h.structure.separable
    ha, hb = h.parts()
    assert time.perf_counter() - t0 < 1.0
    assert ha + hb == expr


def test_explicit_schemes_refuse_a_non_separable_h_with_the_reason():
    with pytest.raises(symgen.InputError, match=r"explicit and needs a separable H"):
        symgen.compile(H((x**2 + 1) * (px**2 + 1) + py**2 + y**2), scheme="sv")


def test_cyclic_coordinates():
    st = H(px**2 + py**2 + sp.cos(x)).structure
    assert st.cyclic == (1,)


def test_witness_is_real_arithmetic_not_rounding():
    # (q + p)^2 - q^2 - 2 q p - p^2 is zero: its cross difference is pure rounding
    m = (x + px) ** 2 - x**2 - 2 * x * px
    assert structure.not_separable_witness(m, [x], [px], {}) is None
    assert structure.not_separable_witness(m + x * px * sp.Rational(1, 10**15), [x], [px], {}) is not None


def test_expansion_count_is_an_upper_bound():
    for e in ((x + px + 1) ** 4 * (x - px) ** 3, (x + y + px) ** 5 + (x * px + 1) ** 2, 3 * (x + 1) * (px + 2)):
        assert structure.expansion_terms(e) >= len(sp.Add.make_args(sp.expand(e)))
    assert structure.expansion_terms((x + px + 1) ** 16 * (x - px + 2) ** 16) > structure.EXPAND_TERMS


# --- the built-in large Hamiltonians ------------------------------------------------------------
def test_nbody_and_kerr_schild_hamiltonians_build_fast():
    h = symgen.models.nbody([1.0] * 40)
    t0 = time.perf_counter()
    h2 = symgen.Hamiltonian(h.expr, h.q, h.p, params=h.params)
    assert h2.structure.separable and h2.structure.cyclic == ()
    t1 = time.perf_counter()
    k = symgen.models.kerr_schild(a=0.9)
    assert not k.structure.separable and k.structure.cyclic == (3,)
    t2 = time.perf_counter()
    # targets 1 s each on 2 shared cores; measured 0.25 s and 0.08 s (docs/codegen.md)
    assert t1 - t0 < 3.0 and t2 - t1 < 3.0


def _ks_values(ham, values, M=1.0, a=0.9):
    return {**dict(zip(ham.q + ham.p, values)), sp.Symbol("M"): M, sp.Symbol("a"): a}


def test_kerr_schild_at_zero_spin_is_schwarzschild():
    k = symgen.models.kerr_schild(M=1.0, a=0.0)
    s = symgen.models.schwarzschild(rg=2.0, form="compact")
    rng = np.random.default_rng(3)
    for _ in range(4):
        v = rng.uniform(0.5, 3.0, 8)
        a = k.expr.evalf(30, subs=_ks_values(k, v, a=0.0))
        b = s.expr.evalf(30, subs={**dict(zip(s.q + s.p, v)), sp.Symbol("r_g"): 2.0})
        assert abs(a - b) < 1e-25 * abs(b)


@pytest.mark.parametrize("spin", [0.5, 0.9, 0.998])
def test_kerr_schild_horizon_is_a_null_surface(spin):
    """At r = r+ = M + sqrt(M^2 - a^2) the gradient of r is a null covector,
    H(q, p = (grad r, 0)) = 0; a little outside it is spacelike (H > 0)."""
    k = symgen.models.kerr_schild(M=1.0, a=spin)
    X, Y, Z = k.q[:3]
    a = sp.Symbol("a")
    w = X**2 + Y**2 + Z**2 - a**2
    r = sp.sqrt((w + sp.sqrt(w**2 + 4 * a**2 * Z**2)) / 2)
    grad = [sp.diff(r, v) for v in (X, Y, Z)]
    mpmath.mp.dps = 40
    rplus = 1 + mpmath.sqrt(1 - mpmath.mpf(spin) ** 2)
    for theta, phi in ((0.7, 0.3), (1.4, 2.0), (2.5, -1.0)):
        vals = []
        for rr in (rplus, rplus * 1.01):
            # Kerr-Schild: x + i y = (r + i a) sin(theta) e^(i phi), z = r cos(theta)
            c = (rr + 1j * spin) * mpmath.sin(theta) * mpmath.exp(1j * phi)
            pt = {X: c.real, Y: c.imag, Z: rr * mpmath.cos(theta), a: spin}
            g = [gi.evalf(40, subs=pt) for gi in grad]
            vals.append(k.expr.evalf(40, subs=_ks_values(k, [pt[X], pt[Y], pt[Z], 0, *g, 0], a=spin)))
        assert abs(vals[0]) < 1e-30 and vals[1] > 1e-4
    mpmath.mp.dps = 15


def test_kerr_schild_turns_counter_clockwise_seen_from_plus_z():
    """Far away g^{t phi} = -2 M a / R^3 (Boyer-Lindquist's, spin along +z)."""
    k = symgen.models.kerr_schild(M=1.0, a=0.9)
    pt_, py_ = k.p[3], k.p[1]
    R = 1e4
    coeff = sp.diff(k.expr, pt_, py_).evalf(30, subs=_ks_values(k, [R, 0, 0, 0, 0, 0, 0, 0]))
    # d2H/dp_t dp_y = g^{ty} = g^{t phi} dy/dphi = g^{t phi} R at (R, 0, 0)
    g_tphi = coeff / R
    assert abs(g_tphi - (-2 * 0.9 / R**3)) < 1e-3 * 2 * 0.9 / R**3


# --- checks of Hamiltonian() --------------------------------------------------------------------
def test_unsupported_functions_are_refused_by_the_constructor():
    with pytest.raises(UnsupportedFunctionError, match=r"uses besselj.*supported functions: Abs"):
        H(px**2 + sp.besselj(0, x))


@pytest.mark.parametrize(
    "const, why",
    [
        (sp.Rational(10**400, 3), "too large"),
        (sp.Rational(1, 10**400), "too small"),
        (sp.Float("1e-320"), "too small"),
        (sp.Integer(2) ** 1100, "too large"),
    ],
)
def test_constants_a_double_cannot_hold_are_refused(const, why):
    with pytest.raises(HamiltonianError, match=rf"contains the constant .*{why} for a double"):
        H(px**2 + const * x)


def test_large_fractions_with_a_value_in_range_are_computed_exactly():
    c = sp.Rational(10**400 + 1, 10**399)  # = 10 + 1e-399: the double 10.0
    big = sp.Integer(3**40)  # 2^63 < 3^40 < 2^64: not a C integer constant
    h = symgen.Hamiltonian(p**2 / 2 + c * q + big * q**2 / 3**40, [q], [p])
    k = symgen.compile(h, scheme="rk4")
    assert k.energy([0.5], [1.0]) == pytest.approx(0.5 + 10 * 0.5 + 0.25, rel=1e-15)
    assert "inf" not in k.source.split("sg_H_0", 1)[1].split("}", 1)[0]


def test_a_wrong_split_is_refused_and_an_identity_accepted():
    expr = px**2 / 2 + sp.cos(x)
    with pytest.raises(HamiltonianError, match=r"split parts do not add up to H.*at x ="):
        H(expr, split=[px**2 / 2, sp.sin(x)])
    h = H(expr, split=[px**2 / 2 + sp.sin(x) ** 2 + sp.cos(x) ** 2, sp.cos(x) - 1])
    assert h.parts()[1] == sp.cos(x) - 1


# --- the source-cache fingerprint ---------------------------------------------------------------
def test_fingerprint_names_roles_not_user_names_and_is_fast():
    a = H(px**2 + sp.cos(x) * y)
    u, v, pu, pv = sp.symbols("u v pu pv")
    b = symgen.Hamiltonian(pu**2 + sp.cos(u) * v, [u, v], [pu, pv])
    c = H(px**2 + sp.cos(y) * x)
    dig = lambda h: expression_digest(h.expr, role_names(h))
    assert dig(a) == dig(b) != dig(c)
    e = x
    for _ in range(14):  # 49152 operations as a tree, 45 distinct subexpressions
        e = e * e + sp.sin(e)
    t0 = time.perf_counter()
    expression_digest(e, {x: "q[0]"})
    assert time.perf_counter() - t0 < 0.5
