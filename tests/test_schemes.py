"""Numerical facts about every scheme: exact solutions, convergence orders,
energy behaviour, symplecticity and the evaluation counts of the cost model."""

import numpy as np
import pytest

from symgen import schemes
from symgen.integrators.registry import REGISTRY
from symgen.tools import exact

ALL = list(REGISTRY)
SYMPLECTIC = [s for s in ALL if REGISTRY[s].symplectic]
ANY_H = [s for s in ALL if not REGISTRY[s].requires_separable]

# Orders measured on a separable H (every Euler substep of the splitting is then
# an exact flow) and on H = 1/2 n(q)|p|^2, whose split parts are not exactly
# solvable: there the paper's s2, s4, s4-9 fall to order 1 (docs/explanation/numerics.md).
ORDER_SEPARABLE = {
    "euler": 1,
    "s2": 2,
    "s4": 4,
    "s4-9": 4,
    "s2-sym": 2,
    "s4-sym": 4,
    "gl2": 2,
    "gl4": 4,
    "gl6": 6,
    "gl8": 8,
    "rk4": 4,
    "sv": 2,
    "yoshida4": 4,
    "bm4": 4,
    "yoshida6": 6,
    "kl6": 6,
    "kl8": 8,
    "ss10": 10,
}
ORDER_NONSEPARABLE = dict(ORDER_SEPARABLE, s2=1, s4=1, **{"s4-9": 1})


def test_registry_orders_are_the_measured_ones():
    for name, s in REGISTRY.items():
        assert s.order == ORDER_NONSEPARABLE[name]
        assert s.order_separable == ORDER_SEPARABLE[name]


# ss10 reaches round-off (1e-15) within 10 steps of 0.2; before that the next even
# error term still shows and the slopes are 10.2-10.6 (the local error of its
# declared digits falls like h^11.00: tests/test_explicit.py); a wrong digit leaves order 2
SS10_STEPS, SS10_TOL = [4, 5, 6, 8, 10], 0.3


def _fit_order(errors, steps):
    return np.polyfit(np.log(steps), np.log(errors), 1)[0]


def _orders_case(get_kernel, model, q0, p0, T, scheme):
    ref = get_kernel(model, "gl6").integrate(q0, p0, dt=T / 3000, steps=3000)
    k = get_kernel(model, scheme)
    # gl6 and gl8 reach round-off quickly: their sweeps start from larger steps
    # (gl8 on the optical H: 8.9e-8 at one step of 2.0, 1.2e-12 at four)
    sweeps = {
        "gl6": [2, 4, 8, 16, 32],
        "gl8": [1, 2, 3, 4] if model == "optical" else [4, 6, 8, 12, 16],
        "kl8": [4, 6, 8, 12, 16],
        "ss10": SS10_STEPS,
    }
    ns = np.array(sweeps.get(scheme, [8, 16, 32, 64, 128]))
    errs = []
    for n in ns:
        r = k.integrate(q0, p0, dt=T / n, steps=int(n))
        assert r.status == "ok"
        errs.append(np.max(np.abs(np.r_[r.q - ref.q, r.p - ref.p])))
    return _fit_order(np.array(errs), T / ns), errs


@pytest.mark.parametrize("scheme", ALL)
def test_convergence_order_separable(get_kernel, scheme):
    order, errs = _orders_case(get_kernel, "henon_heiles", [0.3, 0.2], [0.5, -0.4], 2.0, scheme)
    assert abs(order - ORDER_SEPARABLE[scheme]) <= (SS10_TOL if scheme == "ss10" else 0.1), (order, errs)


@pytest.mark.parametrize("scheme", ANY_H)
def test_convergence_order_nonseparable(get_kernel, scheme):
    order, errs = _orders_case(get_kernel, "optical", [0.3, 0.2], [0.5, -0.4], 2.0, scheme)
    assert abs(order - ORDER_NONSEPARABLE[scheme]) <= 0.1, (order, errs)


@pytest.mark.parametrize("scheme", ALL)
def test_harmonic_oscillator_exact(get_kernel, scheme):
    """Error at t = 10 against the exact flow is at the level the order predicts
    and shrinks by 2^order when dt is halved."""
    q0, p0 = np.array([1.0]), np.array([0.5])
    k = get_kernel("harmonic", scheme)
    errs = []
    for dt in {6: (0.2, 0.1), 8: (0.5, 0.25), 10: (1.0, 0.5)}.get(ORDER_SEPARABLE[scheme], (0.02, 0.01)):
        r = k.integrate(q0, p0, dt=dt, steps=int(round(10 / dt)))
        qe, pe = exact.harmonic(q0, p0, 10.0)
        errs.append(max(abs(r.q[0] - qe[0]), abs(r.p[0] - pe[0])))
    ratio = errs[0] / errs[1]
    assert abs(np.log2(ratio) - ORDER_SEPARABLE[scheme]) < 0.15, errs


@pytest.mark.parametrize(
    "scheme,tol", [("gl4", 2e-8), ("gl6", 1e-11), ("s4-sym", 6e-7), ("rk4", 1e-6), ("s2-sym", 1e-3)]
)
def test_kepler_e06_against_keplers_equation(get_kernel, scheme, tol):
    q0, p0 = exact.kepler_initial(0.6)
    steps = 2000
    T = 2 * np.pi
    r = get_kernel("kepler", scheme).integrate(q0, p0, dt=T / steps, steps=steps)
    qe, pe = exact.kepler_state(q0, p0, T)
    err = np.max(np.abs(np.r_[r.q - qe, r.p - pe]))
    assert err < tol, err


@pytest.mark.parametrize("scheme", ALL)
def test_energy_bounded_for_symplectic_drifts_for_rk4(get_kernel, scheme):
    """10^5 steps of the pendulum: the symplectic schemes' energy error stays
    bounded (no trend between the first and the last tenth of the run); RK4's grows."""
    k = get_kernel("pendulum", scheme)
    dt = 0.25
    r = k.integrate([0.0], [1.5], dt=dt, steps=100_000, save_every=100)
    e = np.abs(k.energy(r.q_traj, r.p_traj) - k.energy([0.0], [1.5]))
    first, last = e[1:11].max(), e[-100:].max()  # first 1% against last 10%
    if REGISTRY[scheme].symplectic:
        assert last < 1.5 * first + 1e-14, (first, last)
    else:
        assert last > 20 * first, (first, last)


def _one_step(k, x, dt):
    d = k.dim
    r = k.integrate(x[:, :d], x[:, d:], dt=dt, steps=1)
    return np.hstack([r.q, r.p])


def _step_jacobian(k, x0, dt, h=2e-3):
    """One-step Jacobian by central differences with two Richardson levels (error O(h^6))."""
    n = len(x0)

    def central(hh):
        pts = np.repeat(x0[None, :], 2 * n, axis=0)
        for i in range(n):
            pts[2 * i, i] += hh
            pts[2 * i + 1, i] -= hh
        y = _one_step(k, pts, dt)
        return np.array([(y[2 * i] - y[2 * i + 1]) / (2 * hh) for i in range(n)]).T

    d1, d2, d4 = central(h), central(h / 2), central(h / 4)
    r1, r2 = (4 * d2 - d1) / 3, (4 * d4 - d2) / 3
    return (16 * r2 - r1) / 15


@pytest.mark.parametrize("scheme", ALL)
def test_symplecticity_of_one_step(get_kernel, scheme):
    k = get_kernel("henon_heiles" if REGISTRY[scheme].requires_separable else "optical", scheme)
    x0 = np.array([0.3, 0.2, 0.5, -0.4])
    M = _step_jacobian(k, x0, dt=0.2)
    d = k.dim
    J = np.block([[np.zeros((d, d)), np.eye(d)], [-np.eye(d), np.zeros((d, d))]])
    defect = np.max(np.abs(M.T @ J @ M - J))
    if REGISTRY[scheme].symplectic:
        assert defect <= 1e-12, defect
    else:
        assert defect > 1e-9, defect


@pytest.mark.parametrize("scheme", ALL)
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_counts_equal_the_cost_formula(get_kernel, scheme, n):
    k = get_kernel("henon_heiles" if REGISTRY[scheme].requires_separable else "optical", scheme)
    r = k.integrate(np.tile([0.3, 0.2], (3, 1)), np.tile([0.5, -0.4], (3, 1)), dt=0.01, steps=7, newton_fixed=n)
    assert np.all(r.evaluations == 7 * REGISTRY[scheme].cost(n))
    if REGISTRY[scheme].implicit:
        assert np.all(r.newton_iterations == 7 * n * REGISTRY[scheme].newton_solves)


def test_paper_formulas_where_the_units_agree():
    """The paper's 2n, 6n, 18n and 54n are reproduced; gl4 is 4n+2 against the
    paper's 8n+4 (which counts dH/dq and dH/dp at a point as two)."""
    for name, f in [
        ("euler", lambda n: 2 * n),
        ("s2", lambda n: 6 * n),
        ("s4", lambda n: 18 * n),
        ("s4-9", lambda n: 54 * n),
        ("gl4", lambda n: (8 * n + 4) // 2),
    ]:
        for n in range(1, 6):
            assert REGISTRY[name].cost(n) == f(n)


def test_schemes_table():
    rows = {r["name"]: r for r in schemes()}
    assert set(rows) >= {"euler", "s2", "s4", "s4-9", "gl4", "rk4", "s2-sym", "s4-sym", "gl2", "gl6"}
    assert rows["gl4"]["implicit"] and not rows["rk4"]["implicit"]
    assert rows["s4"]["paper_formula"] == "18n"


@pytest.mark.parametrize("name", [n for n, s in REGISTRY.items() if s.family == "gauss"])
def test_gauss_legendre_declaration_to_50_digits(name, tmp_path):
    """The declared tableau (symgen/integrators/gauss.py) satisfies, in 50-digit
    arithmetic, the order conditions B(2s) and C(s) and the symplecticity
    condition b_i a_ij + b_j a_ji = b_i b_j to 1e-45, and the kernel's C tables
    are the nearest doubles (hi) and the remainders (lo) of those values."""
    import subprocess

    import mpmath

    from symgen.build import compiler
    from symgen.integrators.ctables import c_tables
    from symgen.integrators.scheme import value

    co = REGISTRY[name].coefficients
    s = len(co["b"])
    tiny = mpmath.mpf("1e-45")
    with mpmath.workdps(50):
        a = [[value(v) for v in row] for row in co["a"]]
        b, c = [value(v) for v in co["b"]], [value(v) for v in co["c"]]
        for k in range(1, 2 * s + 1):  # B(2s): the quadrature is exact to degree 2s - 1
            assert abs(sum(b[i] * c[i] ** (k - 1) for i in range(s)) - mpmath.mpf(1) / k) < tiny
        for k in range(1, s + 1):  # C(s): stage order s
            for i in range(s):
                assert abs(sum(a[i][j] * c[j] ** (k - 1) for j in range(s)) - c[i] ** k / k) < tiny
        for i in range(s):
            for j in range(s):
                assert abs(b[i] * a[i][j] + b[j] * a[j][i] - b[i] * b[j]) < tiny
    (tmp_path / "t.h").write_text(c_tables(REGISTRY[name]))
    (tmp_path / "t.c").write_text(
        '#include <stdio.h>\n#include "t.h"\nint main(void) { for (int i = 0; i < SG_GAUSS_S; i++) '
        "for (int j = 0; j < SG_GAUSS_S; j++) "
        'printf("%.17g %.17g\\n", sg_gl_a[i][j], sg_gl_alo[i][j]); return 0; }\n'
    )
    cc, _ = compiler()
    subprocess.run([cc, f"-I{tmp_path}", str(tmp_path / "t.c"), "-o", str(tmp_path / "t")], check=True)
    out = subprocess.run([str(tmp_path / "t")], check=True, capture_output=True, text=True).stdout.split()
    with mpmath.workdps(50):
        for k, (hi, lo) in enumerate(zip(out[0::2], out[1::2])):
            exact = a[k // s][k % s]
            assert float(hi) == float(exact)
            assert abs(mpmath.mpf(float(hi)) + mpmath.mpf(float(lo)) - exact) < mpmath.mpf("1e-30")
