"""Code generation that scales: repeated terms as loops (exact derivatives, the
same numbers as unrolled code), Hessians only where something calls them, and
the code-generation budget."""

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen.codegen import budget, repeated
from symgen.errors import ExpressionTooLargeError, InputError
from symgen.model.structure import terms_of

N_BODIES = 5  # 10 pairs, 15 kinetic terms: loops when MIN_TERMS is lowered to 8
MASSES = list(np.random.default_rng(5).uniform(0.5, 2.0, N_BODIES))


@pytest.fixture(scope="module")
def nbody():
    return symgen.models.nbody(MASSES, G=1.3)


def _with_min_terms(n, make):
    mp = pytest.MonkeyPatch()
    mp.setattr(repeated, "MIN_TERMS", n)
    try:
        return make()
    finally:
        mp.undo()


# euler with Hessians: the derivative code of any implicit scheme, and a quarter of gl4's
# compile time at 15 degrees of freedom (the scheme's own code grows with the dimension)
@pytest.fixture(scope="module")
def rolled(nbody):
    return _with_min_terms(8, lambda: symgen.compile(nbody, scheme="euler", hessian=True))


@pytest.fixture(scope="module")
def unrolled(nbody):
    return symgen.compile(nbody, scheme="euler", hessian=True)  # 10 and 15 terms < MIN_TERMS = 32


def _state(seed, n=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (n, 3 * N_BODIES)), rng.uniform(-1, 1, (n, 3 * N_BODIES))


def test_pair_sum_is_found_as_one_family():
    n = 12  # 66 pairs and 36 kinetic terms
    h = symgen.models.nbody([1.0] * n)
    q, p = h.q, h.p
    terms = terms_of(h.expr, frozenset(q + p))
    fams, rest = repeated.families(terms, q, p, h.param_symbols(), min_terms=64)
    assert [len(f.rows) for f in fams] == [n * (n - 1) // 2]
    assert len(rest) == 3 * n  # the kinetic terms: a family of 36 < 64
    assert fams[0].rows[0] == (0, 1, 2, 3, 4, 5, 0, 1, n)  # x0..z1, m0, m1, G
    fams, rest = repeated.families(terms, q, p, h.param_symbols())  # MIN_TERMS = 32
    assert sorted(len(f.rows) for f in fams) == [36, 66] and rest == []


def test_loops_are_generated(rolled, unrolled):
    assert "for (int k0 = 0; k0 < 10; k0 += 10)" in rolled.source  # the pairs, scalar
    assert "for (int k = 0; k < 15; k++)" in rolled.source  # the kinetic terms, lanes
    assert "sg_fam0_1" in rolled.source and "sg_fam0" not in unrolled.source


def test_looped_derivatives_are_sympys_at_30_digits(nbody, rolled):
    q0, p0 = _state(1)
    dq, dp, hqq, hqp, hpp = rolled.derivatives(q0, p0)
    subs = {**dict(zip(nbody.q, q0[0])), **dict(zip(nbody.p, p0[0])), **nbody.params}
    val = lambda e: float(e.evalf(30, subs=subs))
    for i, v in enumerate(nbody.q):
        assert dq[0, i] == pytest.approx(val(sp.diff(nbody.expr, v)), rel=1e-13, abs=1e-15)
    for i, v in enumerate(nbody.p):
        assert dp[0, i] == pytest.approx(val(sp.diff(nbody.expr, v)), rel=1e-15)
    for i, j in ((0, 1), (0, 3), (2, 5), (4, 4), (7, 13), (14, 0)):
        ref = val(sp.diff(nbody.expr, nbody.q[i], nbody.q[j]))
        assert hqq[0, i, j] == pytest.approx(ref, rel=1e-12, abs=1e-14)
        assert hqq[0, j, i] == hqq[0, i, j]
    assert hpp[0, 3, 3] == pytest.approx(1 / MASSES[1], rel=1e-15) and hpp[0, 3, 4] == 0
    assert np.all(hqp == 0)
    assert rolled.energy(q0[0], p0[0]) == pytest.approx(val(nbody.expr), rel=1e-14)


def test_loops_and_unrolled_code_agree_to_round_off(rolled, unrolled):
    q0, p0 = _state(2, n=8)
    for a, b in zip(rolled.derivatives(q0, p0, hessian=False), unrolled.derivatives(q0, p0, hessian=False)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13 * np.abs(b).max())
    args = dict(dt=1e-3, steps=50, newton_tol=1e-15)  # Newton on the Hessians of each
    ra, rb = rolled.integrate(q0, 0.1 * p0, **args), unrolled.integrate(q0, 0.1 * p0, **args)
    np.testing.assert_allclose(ra.q, rb.q, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(ra.status, "ok")


def test_packets_use_the_looped_lane_gradient(nbody):
    """trace's SIMD packets call the lane routine (loops over lanes inside the
    family loop); one ray at a time calls the scalar one: the same rays."""
    k = _with_min_terms(
        8,
        lambda: symgen.compile(
            nbody, scheme="gl2", solver="fixed_point", events=[36 - nbody.q[0] ** 2 - nbody.q[1] ** 2]
        ),
    )
    assert "sg_grad_lanes" in k.source and "#pragma omp simd" in k.source
    q0, p0 = _state(3, n=16)
    p0 *= 0.3
    a = k.trace(q0 / 3, p0, 0.01, 300, packets=True, newton_tol=1e-14)
    b = k.trace(q0 / 3, p0, 0.01, 300, packets=False, newton_tol=1e-14)
    np.testing.assert_allclose(a.q, b.q, rtol=1e-11, atol=1e-11)
    np.testing.assert_array_equal(a.steps, b.steps)


# --- Hessians only where something calls them ---------------------------------------------------
@pytest.mark.parametrize(
    "scheme, solver, has",
    [
        ("kl6", None, False),
        ("sv", None, False),
        ("rk4", None, False),
        ("gl8", "fixed_point", False),
        ("gl4", None, True),
        ("s2", None, True),
        ("euler", None, True),
    ],
)
def test_hessian_auto(scheme, solver, has):
    ham = symgen.models.henon_heiles()
    k = symgen.compile(ham, scheme=scheme, solver=solver)
    assert k.hessian is has
    assert ("static inline void sg_hess_0" in k.source) is has


def test_hessian_true_and_false_still_work():
    ham = symgen.models.henon_heiles()
    assert symgen.compile(ham, scheme="sv", hessian=True).hessian is True
    k = symgen.compile(ham, scheme="gl8", hessian=False)  # test_hessian_auto's kernel
    with pytest.raises(InputError, match="compiled without Hessians"):
        k.integrate([0.1, 0.0], [0.0, 0.2], dt=0.1, steps=2, solver="newton")
    with pytest.raises(InputError, match="hessian must be 'auto', True or False"):
        symgen.compile(ham, scheme="gl4", hessian="yes")


def test_a_kernel_compiled_for_fixed_point_iterates_by_fixed_point():
    ham = symgen.models.henon_heiles()
    k = symgen.compile(ham, scheme="gl8", solver="fixed_point")
    r = k.integrate([0.1, 0.0], [0.0, 0.2], dt=0.1, steps=10)
    assert r.status == "ok" and r.hessian_evaluations == 0
    ref = symgen.compile(ham, scheme="gl8").integrate([0.1, 0.0], [0.0, 0.2], dt=0.1, steps=10, solver="fixed_point")
    np.testing.assert_array_equal(r.q, ref.q)
    with pytest.raises(InputError, match="unknown solver 'picard'"):
        symgen.compile(ham, scheme="gl8", solver="picard")


# --- the budget -----------------------------------------------------------------------------------
def test_repeated_terms_do_not_count_against_the_budget(monkeypatch):
    monkeypatch.setattr(budget, "MAX_UNROLLED_OPS", 1000)
    h = symgen.models.nbody([1.0] * 12)
    assert h.scan.operations > 1000
    # unrolled: the kinetic and the pair templates once each
    gen = symgen.generate(h, (0,), hessian=False)
    assert "sg_fam0_0" in gen.source
    x = sp.symbols("x0:12")
    px = sp.symbols("p0:12")
    distinct = sp.Add(
        *[px[i] ** 2 / 2 for i in range(12)],
        *[sp.Rational(k + 1, k + 3) * sp.cos(x[k % 12] + sp.Rational(k, 7) * x[(k + 1) % 12]) for k in range(300)],
    )
    with pytest.raises(
        ExpressionTooLargeError,
        match=r"operations to print unrolled, more than the "
        r"code-generation budget of 1000",
    ):
        symgen.generate(symgen.Hamiltonian(distinct, x, px), (0,), hessian=False)


def test_hessians_are_compiled_when_first_needed():
    ham = symgen.models.henon_heiles()
    k = symgen.compile(ham, scheme="kl6")
    assert not k.hessian
    q, p = [[0.1, 0.2]], [[0.3, -0.1]]
    _, _, hqq, hqp, hpp = k.derivatives(q, p)  # compiles a sibling with Hessian code
    _, _, hqq4, hqp4, hpp4 = symgen.compile(ham, scheme="gl4").derivatives(q, p)
    np.testing.assert_array_equal(hqq, hqq4)
    np.testing.assert_array_equal(hpp, hpp4)
    v = k.variational([0.0, 0.1], [0.39, 0.0], 0.1, 50)
    assert np.all(np.isfinite(v.stm))
    with pytest.raises(InputError, match="compiled with hessian=False"):
        symgen.compile(ham, scheme="kl6", hessian=False).derivatives(q, p)
