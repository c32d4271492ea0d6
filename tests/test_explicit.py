"""The explicit splitting schemes for separable H = T(p) + V(q) (templates/sg_explicit.h):
measured orders (which confirm the published coefficients: a wrong digit drops
the order), bounded energy, symplecticity, evaluation counts, no Newton, thread
independence, and the refusal of a non-separable H."""

import numpy as np
import pytest

import symgen
from symgen import build, models
from symgen.errors import InputError
from symgen.integrators.registry import REGISTRY
from symgen.tools import exact

# name: (nominal order, drifts + kicks per step, kicks per step)
EXPLICIT = {
    "sv": (2, 3, 1),
    "yoshida4": (4, 7, 3),
    "bm4": (4, 13, 6),
    "yoshida6": (6, 15, 7),
    "kl6": (6, 19, 9),
    "kl8": (8, 35, 17),
    "ss10": (10, 71, 35),
}
NAMES = list(EXPLICIT)


def _fit_order(errors, dts):
    return np.polyfit(np.log(dts), np.log(errors), 1)[0]


def _err(r, q, p):
    return np.max(np.abs(np.r_[r.q - q, r.p - p]))


def test_registry_entries():
    for name, (order, evals, kicks) in EXPLICIT.items():
        s = REGISTRY[name]
        assert s.order == s.order_separable == order
        assert s.newton_solves == 0 and not s.implicit
        assert s.symplectic
        assert s.parts == (0, 1, 2)
        assert s.stages == kicks
        assert [s.cost(n) for n in range(1, 6)] == [evals] * 5
        assert s.cost_formula == str(evals)
        assert s.family == "split" and s.separable_only and not s.needs_hessian("newton")
        assert len(s.coefficients["flows"]) == evals


@pytest.mark.parametrize("scheme", NAMES)
def test_convergence_order_henon_heiles(get_kernel, scheme):
    """Against gl6 at a tiny step, as tests/test_schemes.py does."""
    q0, p0, T = [0.3, 0.2], [0.5, -0.4], 2.0
    ref = get_kernel("henon_heiles", "gl6").integrate(q0, p0, dt=T / 3000, steps=3000)
    k = get_kernel("henon_heiles", scheme)
    order = EXPLICIT[scheme][0]
    # stop before round-off: the sixth-order schemes reach 1e-13 at 128 steps, kl8
    # 2e-14 at 32, ss10 1e-14 at 10 (see tests/test_schemes.py)
    ns = {6: [8, 16, 32, 64], 8: [8, 16, 32], 10: SS10_STEPS}.get(order, [8, 16, 32, 64, 128])
    ns = np.array(ns)
    errs = []
    for n in ns:
        r = k.integrate(q0, p0, dt=T / n, steps=int(n))
        assert r.status == "ok"
        errs.append(_err(r, ref.q, ref.p))
    measured = _fit_order(np.array(errs), T / ns)
    assert abs(measured - order) <= (SS10_TOL if order == 10 else 0.1), (measured, errs)


# Step counts over one period of Kepler e = 0.6, in the asymptotic range and
# above the round-off floor (about 1e-12 there).
KEPLER_STEPS = {
    "sv": [400, 800, 1600, 3200, 6400],
    "yoshida4": [400, 800, 1600, 3200, 6400],
    "bm4": [150, 300, 600, 1200, 2400],
    "yoshida6": [240, 340, 480, 680, 960],
    "kl6": [240, 300, 380, 480, 600],
}


# kl8 and ss10: their errors on this orbit reach round-off before they fall
# smoothly (kl8's local slopes 5-9 between 100 and 400 steps); their orders are
# measured on Henon-Heiles above and in 50 digits below
@pytest.mark.parametrize("scheme", list(KEPLER_STEPS))
def test_convergence_order_kepler_e06(get_kernel, scheme):
    """Against Kepler's equation (symgen.tools.exact.kepler_state) after one period."""
    q0, p0 = exact.kepler_initial(0.6)
    T = 2 * np.pi
    qe, pe = exact.kepler_state(q0, p0, T)
    k = get_kernel("kepler", scheme)
    ns = np.array(KEPLER_STEPS[scheme])
    errs = []
    for n in ns:
        r = k.integrate(q0, p0, dt=T / n, steps=int(n))
        assert r.status == "ok"
        errs.append(_err(r, qe, pe))
    measured = _fit_order(np.array(errs), T / ns)
    assert abs(measured - EXPLICIT[scheme][0]) <= 0.1, (measured, errs)
    assert min(errs) > 1e-11, errs  # the fit stayed above round-off


@pytest.mark.parametrize("scheme", NAMES)
def test_energy_bounded_over_1e5_steps(get_kernel, scheme):
    """10^5 steps of the pendulum: no trend of the energy error between the
    first 1% and the last 10% of the run, and an error of the size the order
    predicts (far below that of the first-order drift)."""
    k = get_kernel("pendulum", scheme)
    r = k.integrate([0.0], [1.5], dt=0.25, steps=100_000, save_every=100)
    assert r.status == "ok"
    e = np.abs(k.energy(r.q_traj, r.p_traj) - k.energy([0.0], [1.5]))
    first, last = e[1:11].max(), e[-100:].max()
    assert last < 1.5 * first + 1e-14, (first, last)
    assert e.max() < 0.05, e.max()


@pytest.mark.parametrize("scheme", NAMES)
@pytest.mark.parametrize("n", [None, 1, 3])
def test_counts_equal_the_formula_and_no_newton(get_kernel, scheme, n):
    """One gradient per drift and per kick, no Hessian, no Newton iteration,
    whatever newton_fixed says."""
    k = get_kernel("henon_heiles", scheme)
    r = k.integrate(np.tile([0.3, 0.2], (3, 1)), np.tile([0.5, -0.4], (3, 1)), dt=0.01, steps=7, newton_fixed=n)
    s = REGISTRY[scheme]
    assert np.all(r.evaluations == 7 * s.cost(n or 1))
    assert np.all(r.evaluations == 7 * EXPLICIT[scheme][1])
    assert np.all(r.gradient_evaluations == r.evaluations)
    assert np.all(r.hessian_evaluations == 0)
    assert np.all(r.newton_iterations == 0)


@pytest.mark.parametrize("scheme", NAMES)
def test_one_and_two_threads_identical(get_kernel, scheme):
    k = get_kernel("henon_heiles", scheme)
    rng = np.random.default_rng(7)
    q0 = rng.uniform(-0.2, 0.2, (64, 2))
    p0 = rng.uniform(-0.2, 0.2, (64, 2))
    r1 = k.integrate(q0, p0, dt=0.05, steps=400, threads=1)
    r2 = k.integrate(q0, p0, dt=0.05, steps=400, threads=2)
    assert np.array_equal(r1.q, r2.q) and np.array_equal(r1.p, r2.p)
    assert np.array_equal(r1.evaluations, r2.evaluations)
    assert np.all(r1.status == "ok")


from test_schemes import SS10_STEPS, SS10_TOL, _step_jacobian  # noqa: E402  (the same sweeps and differences)


@pytest.mark.parametrize("scheme", NAMES)
@pytest.mark.parametrize("model,x0", [("henon_heiles", [0.3, 0.2, 0.5, -0.4]), ("kepler", [0.8, 0.3, -0.2, 1.1])])
def test_symplecticity_of_one_step(get_kernel, scheme, model, x0):
    k = get_kernel(model, scheme)
    M = _step_jacobian(k, np.array(x0), dt=0.2)
    d = k.dim
    J = np.block([[np.zeros((d, d)), np.eye(d)], [-np.eye(d), np.zeros((d, d))]])
    defect = np.max(np.abs(M.T @ J @ M - J))
    assert defect <= 1e-12, defect
    assert np.max(np.abs(M - np.eye(2 * d))) > 1e-2  # the step really moved


def test_sv_is_s2_without_newton(get_kernel):
    """On a separable H the paper's s2 (SA(h/2) SB(h) SA(h/2) by Newton-solved
    Euler substeps) is Stormer-Verlet; sv computes the same map explicitly."""
    q0, p0 = [0.3, 0.2], [0.5, -0.4]
    a = get_kernel("henon_heiles", "sv").integrate(q0, p0, dt=0.05, steps=40)
    b = get_kernel("henon_heiles", "s2").integrate(q0, p0, dt=0.05, steps=40)
    assert _err(a, b.q, b.p) < 1e-13
    assert a.newton_iterations == 0 < b.newton_iterations


def test_yoshida4_is_s4_sym_on_a_separable_h(get_kernel):
    """s4-sym is the triple jump over s2-sym, which on H = T + V is Stormer-Verlet
    with the kick in two halves: the same map as yoshida4 up to round-off
    (a check of yoshida4's closed-form digits against sg_compose.h's)."""
    q0, p0 = [0.3, 0.2], [0.5, -0.4]
    a = get_kernel("henon_heiles", "yoshida4").integrate(q0, p0, dt=0.05, steps=40)
    b = get_kernel("henon_heiles", "s4-sym").integrate(q0, p0, dt=0.05, steps=40)
    assert _err(a, b.q, b.p) < 1e-12


def test_higher_order_is_more_accurate_at_equal_work(get_kernel):
    """Kepler e = 0.6 over one period with about 10^4 evaluations each: the
    order-6 and the optimised order-4 scheme beat the triple jump and leapfrog."""
    q0, p0 = exact.kepler_initial(0.6)
    T = 2 * np.pi
    qe, pe = exact.kepler_state(q0, p0, T)
    err = {}
    for s in NAMES:
        n = 10_000 // EXPLICIT[s][1]
        r = get_kernel("kepler", s).integrate(q0, p0, dt=T / n, steps=n)
        err[s] = _err(r, qe, pe)
    assert err["kl6"] < err["bm4"] < err["yoshida4"] < err["sv"], err
    assert err["yoshida6"] < err["yoshida4"], err


# --- the compiled tables themselves, in high precision --------------------------

_TABLE_PROGRAM = r"""
#include <stdio.h>
#include "tables.h"
int main(void)
{
    for (int i = 0; i < SG_NFLOWS; i++) printf("%d %.17g\n", sg_flow_part[i], sg_flow_coef[i]);
    return 0;
}
"""


def _compiled_table(name, tmp_path):
    """The (part, coefficient) table a kernel of this scheme compiles, exactly as
    the C compiler sees it (every double printed with 17 digits, hence exactly):
    the tables symgen.integrators.ctables writes from the declaration."""
    import subprocess

    from symgen.integrators.ctables import c_tables

    cc, _ = build.compiler()
    (tmp_path / "tables.h").write_text(c_tables(REGISTRY[name]))
    src, exe = tmp_path / "table.c", tmp_path / "table"
    src.write_text(_TABLE_PROGRAM)
    subprocess.run([cc, f"-I{tmp_path}", str(src), "-o", str(exe)], check=True, capture_output=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return [(int(a), float(b)) for a, b in (line.split() for line in out.splitlines())]


def _mp_step(table, x, h):
    """One step of a drift/kick table in mpmath, on a separable H with a
    non-quadratic T (so that no order condition degenerates, unlike the
    Runge-Kutta-Nystrom case T = |p|^2/2):
        T = (p1^2 + p2^2)/2 + p1^3/6 + p1^2 p2^2/4
        V = (q1^2 + q2^2)/2 + q1^2 q2 - q2^3/3 + q1^4/4"""
    q1, q2, p1, p2 = x
    for part, a in table:
        c = a * h
        if part == 1:
            q1, q2 = q1 + c * (p1 + p1**2 / 2 + p1 * p2**2 / 2), q2 + c * (p2 + p1**2 * p2 / 2)
        else:
            p1, p2 = p1 - c * (q1 + 2 * q1 * q2 + q1**3), p2 - c * (q2 + q1**2 - q2**2)
    return [q1, q2, p1, p2]


# ss10 in doubles: the ~1e-17 rounding of its coefficients leaves third-order
# terms ~1e-17 h^3 that hide h^11 at every h where h^11 is not pre-asymptotic;
# its declared digits are checked below, and that the compiled doubles are theirs
@pytest.mark.parametrize("scheme", [n for n in NAMES if n != "ss10"])
def test_compiled_digits_satisfy_the_order_conditions(scheme, tmp_path):
    """The local error |Phi_h - Phi_{h/2}^2| of the compiled table, computed
    in 50-digit arithmetic, falls like h^(order+1). A coefficient off by delta
    (the middle one, fixed by consistency, compensating) violates the
    third-order conditions by ~delta: a local error term ~delta h^3 that takes
    over from C h^(order+1) once delta > ~C h^(order-2). With h = 1e-3, 1e-4
    (h = 1e-2, 1e-3 at order 6, where the doubles' own ~1e-17 violation shows
    below h ~ 1e-4) this sees a wrong digit down to about 1e-10 (order 4) and
    1e-13 (order 6); the double-precision convergence orders above, about 1e-5."""
    import mpmath

    table = _compiled_table(scheme, tmp_path)
    order, evals, kicks = EXPLICIT[scheme]
    assert len(table) == evals and sum(1 for p, _ in table if p == 2) == kicks
    assert all(c != 0.0 for _, c in table)
    with mpmath.workdps(50):
        mt = [(p, mpmath.mpf(c)) for p, c in table]
        for part in (1, 2):  # consistency
            assert abs(sum(c for p, c in mt if p == part) - 1) < 1e-15
        x0 = [mpmath.mpf(v) for v in ("0.3", "0.2", "0.5", "-0.4")]
        errs = []
        hs = {6: ("1e-2", "1e-3"), 8: ("0.1", "0.03")}.get(order, ("1e-3", "1e-4"))
        for h in map(mpmath.mpf, hs):
            one = _mp_step(mt, x0, h)
            two = _mp_step(mt, _mp_step(mt, x0, h / 2), h / 2)
            errs.append(max(abs(a - b) for a, b in zip(one, two)))
        slope = float(mpmath.log(errs[0] / errs[1]) / mpmath.log(mpmath.mpf(hs[0]) / mpmath.mpf(hs[1])))
    assert abs(slope - (order + 1)) < 0.05, (slope, errs)


@pytest.mark.parametrize("scheme", NAMES)
def test_nonseparable_h_is_refused(scheme):
    with pytest.raises(InputError, match=r"T\(p\) \+ V\(q\)") as info:
        symgen.compile(models.optical(), scheme=scheme)
    msg = str(info.value)
    assert scheme in msg and "gl4" in msg and "s4-sym" in msg


@pytest.mark.parametrize("scheme", NAMES)
def test_declared_digits_satisfy_the_order_conditions(scheme, tmp_path):
    """The declaration's own 50-digit coefficients: local error falling like
    h^(order+1) down to h = 1e-4 (order 6: the 26 published digits of g_i carry
    the order conditions to ~1e-26), and the compiled doubles are the nearest
    doubles to them."""
    import mpmath

    from symgen.integrators.scheme import value

    order, evals, kicks = EXPLICIT[scheme]
    with mpmath.workdps(50):
        mt = [(p, value(c)) for p, c in REGISTRY[scheme].coefficients["flows"]]
        for part in (1, 2):  # consistency to the declared precision
            assert abs(sum(c for p, c in mt if p == part) - 1) < mpmath.mpf("1e-45")
        x0 = [mpmath.mpf(v) for v in ("0.3", "0.2", "0.5", "-0.4")]
        errs = []
        # orders 8, 10: h = 1e-2, 1e-3 (their 26 and 32 published digits hold the
        # order conditions to ~1e-26, ~1e-32: at h = 1e-4, h^9 and h^11 sink below)
        for h in map(mpmath.mpf, ("1e-2", "1e-3") if order >= 8 else ("1e-3", "1e-4")):
            one = _mp_step(mt, x0, h)
            two = _mp_step(mt, _mp_step(mt, x0, h / 2), h / 2)
            errs.append(max(abs(a - b) for a, b in zip(one, two)))
        slope = float(mpmath.log(errs[0] / errs[1]) / mpmath.log(10))
        assert abs(slope - (order + 1)) < 0.05, (slope, errs)
    assert _compiled_table(scheme, tmp_path) == [(p, float(c)) for p, c in mt]


def test_compensated_updates_keep_round_off_from_growing(get_kernel):
    """1e5 kl6 steps of 1e-3 on the harmonic oscillator: the truncation error is
    ~1e-20, so what is left is round-off. The 19 updates per step are summed
    with compensation (templates/sg_explicit.h): 1.1e-14 at t = 100; summed
    plainly they gave 1.1e-13 (measured before the compensation)."""
    q0, p0 = np.array([1.0]), np.array([0.5])
    r = get_kernel("harmonic", "kl6").integrate(q0, p0, dt=1e-3, steps=100_000)
    qe, pe = exact.harmonic(q0, p0, 100.0)
    assert max(abs(r.q[0] - qe[0]), abs(r.p[0] - pe[0])) < 3e-14
