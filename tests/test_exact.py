"""Tests for symgen.tools.exact: each check would fail if the reference were wrong."""

import math

import mpmath
import numpy as np
import pytest

from symgen.tools import exact as ex

# --------------------------------------------------------------------------
# harmonic oscillator
# --------------------------------------------------------------------------


def test_harmonic_known_values_and_energy():
    w = 2.0
    q, p = ex.harmonic(1.0, 0.0, math.pi / 4, omega=w)  # quarter period
    assert q == pytest.approx(0.0, abs=1e-15)
    assert p == pytest.approx(-2.0, abs=1e-15)
    t = np.linspace(0, 50, 101)
    q, p = ex.harmonic(0.3, -1.2, t, omega=w)
    energy = p**2 / 2 + w**2 * q**2 / 2
    np.testing.assert_allclose(energy, energy[0], rtol=1e-14)


def test_harmonic_broadcast_group_property_and_free_limit():
    q0 = np.array([1.0, -0.5, 2.0])
    p0 = np.array([0.0, 0.7, -1.0])
    t = np.array([[0.3], [1.1]])
    q, p = ex.harmonic(q0, p0, t, omega=1.5)
    assert q.shape == p.shape == (2, 3)
    # flow(t1) then flow(t2) == flow(t1 + t2)
    q1, p1 = ex.harmonic(q0, p0, 0.4, omega=1.5)
    q2, p2 = ex.harmonic(q1, p1, 0.7, omega=1.5)
    q3, p3 = ex.harmonic(q0, p0, 1.1, omega=1.5)
    np.testing.assert_allclose(q2, q3, atol=1e-14)
    np.testing.assert_allclose(p2, p3, atol=1e-14)
    # omega = 0: free particle
    q, p = ex.harmonic(q0, p0, 2.0, omega=0.0)
    np.testing.assert_allclose(q, q0 + 2.0 * p0, atol=1e-15)
    np.testing.assert_allclose(p, p0, atol=0)


@pytest.mark.parametrize(
    "args",
    [
        (1.0, 0.0, 1.0, -1.0),  # negative omega
        (np.nan, 0.0, 1.0, 1.0),
        (np.ones(3), np.ones(2), 1.0, 1.0),  # no broadcast
        ("a", 0.0, 1.0, 1.0),
    ],
)
def test_harmonic_rejects_bad_input(args):
    with pytest.raises(ValueError):
        ex.harmonic(*args)


# --------------------------------------------------------------------------
# Kepler problem
# --------------------------------------------------------------------------


def _kepler_energy(q, p):
    return 0.5 * np.sum(p**2, axis=-1) - 1.0 / np.linalg.norm(q, axis=-1)


def _kepler_reference(e, E_values):
    """Independent reference: the orbit parametrised by the eccentric anomaly.

    The elements are those of the *float* start state kepler_initial(e)
    (computed in 40 digits), not of the nominal e, because at high e the
    rounding of q0, p0 changes the period visibly.  The time t(E) is rounded
    to float and the state shifted to that float time to first order.
    """
    q0, p0 = ex.kepler_initial(e)
    with mpmath.workdps(40):
        rp, vp = mpmath.mpf(q0[0]), mpmath.mpf(p0[1])
        a = 1 / (2 / rp - vp**2)
        ee = 1 - rp / a
        sq = mpmath.sqrt(1 - ee**2)
        ts, Q, P = [], [], []
        for E in E_values:
            E = mpmath.mpf(E)
            t = a**1.5 * (E - ee * mpmath.sin(E))
            r = a * (1 - ee * mpmath.cos(E))
            q = [a * (mpmath.cos(E) - ee), a * sq * mpmath.sin(E)]
            p = [-mpmath.sqrt(a) * mpmath.sin(E) / r, mpmath.sqrt(a) * sq * mpmath.cos(E) / r]
            tf = float(t)
            dt = tf - t
            ts.append(tf)
            Q.append([float(q[i] + dt * p[i]) for i in range(2)])
            P.append([float(p[i] - dt * q[i] / r**3) for i in range(2)])
    return q0, p0, np.array(ts), np.array(Q), np.array(P)


# (e, absolute tolerance on q, relative tolerance on p); measured errors are
# roughly 10x below these (e=0.99: 1.4e-14 in q, 1.4e-13 relative in p).
@pytest.mark.parametrize(
    "e,tol_q,tol_p",
    [
        (0.0, 1e-14, 1e-14),
        (0.3, 1e-14, 1e-14),
        (0.6, 1e-13, 1e-13),
        (0.9, 1e-13, 1e-13),
        (0.99, 1e-12, 1e-11),
        (0.999, 1e-12, 1e-10),
    ],
)
def test_kepler_against_eccentric_anomaly_parametrisation(e, tol_q, tol_p):
    E = np.linspace(-3 * np.pi, 3 * np.pi, 121)  # three revolutions
    q0, p0, t, Q, P = _kepler_reference(e, E)
    q, p = ex.kepler_state(q0, p0, t)
    assert q.shape == p.shape == (len(t), 2)
    assert np.max(np.abs(q - Q)) < tol_q
    rel_p = np.max(np.linalg.norm(p - P, axis=1) / np.linalg.norm(P, axis=1))
    assert rel_p < tol_p


def _generic_state(e):
    """A non-pericentre start, rotated, so no special alignment is assumed."""
    q0, p0 = ex.kepler_initial(e)
    q, p = ex.kepler_state(q0, p0, 0.9)
    c, s = math.cos(0.7), math.sin(0.7)
    rot = np.array([[c, -s], [s, c]])
    return rot @ q, rot @ p


@pytest.mark.parametrize("e", [0.0, 0.6, 0.9, 0.99])
def test_kepler_invariants_conserved(e):
    q0, p0 = _generic_state(e)
    t = np.array([0.1, 1.0, 2.5, 7.3, 40.0, 123.4])
    q, p = ex.kepler_state(q0, p0, t)
    h0 = q0[0] * p0[1] - q0[1] * p0[0]
    h = q[:, 0] * p[:, 1] - q[:, 1] * p[:, 0]
    np.testing.assert_allclose(h, h0, rtol=1e-12)
    np.testing.assert_allclose(_kepler_energy(q, p), _kepler_energy(q0, p0), rtol=1e-11)

    # Laplace-Runge-Lenz vector fixes the orbit's orientation
    def lrl(q, p):
        h = q[..., 0] * p[..., 1] - q[..., 1] * p[..., 0]
        return np.stack([p[..., 1] * h, -p[..., 0] * h], -1) - q / np.linalg.norm(q, axis=-1, keepdims=True)

    np.testing.assert_allclose(lrl(q, p), np.broadcast_to(lrl(q0, p0), q.shape), atol=1e-11)


@pytest.mark.parametrize("e", [0.6, 0.9, 0.99])
def test_kepler_periodicity_apocentre_reversal_and_group(e):
    q0, p0 = ex.kepler_initial(e)
    # the period of the *rounded* start state, not the nominal 2 pi: at
    # e = 0.99 they differ by ~1e-13 relative, visible after 10 periods
    with mpmath.workdps(30):
        r0, v0 = mpmath.mpf(q0[0]), mpmath.mpf(p0[1])
        T = float(2 * mpmath.pi * (2 / r0 - v0**2) ** -1.5)
    q, p = ex.kepler_state(q0, p0, np.array([T, 10 * T]))
    np.testing.assert_allclose(q, [q0, q0], atol=1e-11)
    np.testing.assert_allclose(p, [p0, p0], atol=1e-11 * np.linalg.norm(p0))
    qa, pa = ex.kepler_state(q0, p0, T / 2)
    np.testing.assert_allclose(qa, [-(1 + e), 0.0], atol=1e-13)
    np.testing.assert_allclose(pa, [0.0, -math.sqrt((1 - e) / (1 + e))], atol=1e-13)

    g0, k0 = _generic_state(e)
    q1, p1 = ex.kepler_state(g0, k0, 2.3)
    # time reversal: run back with flipped momentum
    qb, pb = ex.kepler_state(q1, -p1, 2.3)
    np.testing.assert_allclose(qb, g0, atol=1e-12)
    np.testing.assert_allclose(pb, -k0, atol=1e-11)
    # flow(2.3) then flow(-5.1) == flow(-2.8)
    q2, p2 = ex.kepler_state(q1, p1, -5.1)
    q3, p3 = ex.kepler_state(g0, k0, -2.8)
    np.testing.assert_allclose(q2, q3, atol=1e-12)
    np.testing.assert_allclose(p2, p3, atol=1e-11)


def test_kepler_against_taylor_ode_integration():
    # mpmath.odefun integrates the equations of motion to ~18 digits
    q0, p0 = _generic_state(0.6)
    with mpmath.workdps(18):

        def rhs(_, y):
            r3 = (y[0] ** 2 + y[1] ** 2) ** 1.5
            return [y[2], y[3], -y[0] / r3, -y[1] / r3]

        sol = mpmath.odefun(rhs, 0, [mpmath.mpf(v) for v in (*q0, *p0)])
        y = [float(v) for v in sol(2.0)]
    q, p = ex.kepler_state(q0, p0, 2.0)
    np.testing.assert_allclose(q, y[:2], atol=1e-14)
    np.testing.assert_allclose(p, y[2:], atol=1e-14)


def test_kepler_mu_scaling():
    mu = 4.0
    q0, p0 = ex.kepler_initial(0.5, mu=mu)
    q, p = ex.kepler_state(q0, p0, 2 * math.pi / math.sqrt(mu), mu=mu)  # period
    np.testing.assert_allclose(q, q0, atol=1e-13)
    np.testing.assert_allclose(p, p0, atol=1e-13)


def test_solve_kepler_residual_high_eccentricity():
    M = np.linspace(-20, 20, 4001)
    for e in (0.0, 0.5, 0.999):
        E = ex.solve_kepler(M, e)
        np.testing.assert_allclose(E - e * np.sin(E), M, atol=1e-13)


def test_kepler_rejects_bad_input():
    with pytest.raises(ValueError):
        ex.kepler_initial(1.0)
    with pytest.raises(ValueError):
        ex.kepler_initial(-0.1)
    with pytest.raises(ValueError):
        ex.kepler_initial(0.5, mu=0.0)
    with pytest.raises(ValueError, match="not bound"):
        ex.kepler_state([1.0, 0.0], [0.0, 1.5], 1.0)  # hyperbolic
    with pytest.raises(ValueError, match="angular momentum"):
        ex.kepler_state([1.0, 0.0], [0.5, 0.0], 1.0)  # radial
    with pytest.raises(ValueError):
        ex.kepler_state([0.0, 0.0], [0.0, 1.0], 1.0)  # at the singularity
    with pytest.raises(ValueError):
        ex.kepler_state([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        ex.kepler_state([1.0, 0.0], [0.0, 1.0], np.ones((2, 2)))
    with pytest.raises(ValueError):
        ex.kepler_state([1.0, 0.0], [0.0, 1.0], np.inf)


# --------------------------------------------------------------------------
# pendulum
# --------------------------------------------------------------------------

KS = [0.1, 0.9, 0.999999]


@pytest.mark.parametrize("k", KS)
def test_pendulum_quarter_period_amplitude_and_energy(k):
    q0, p0 = ex.pendulum_initial(k)
    assert (q0, p0) == (0.0, 2 * k)
    T = ex.pendulum_period(k)
    amp = 2 * math.asin(k)
    q, p = ex.pendulum_state(q0, p0, [T / 4, T / 2, 3 * T / 4, T, 5.5 * T])
    np.testing.assert_allclose(q, [amp, 0, -amp, 0, 0], atol=1e-13)
    np.testing.assert_allclose(p, [0, -2 * k, 0, 2 * k, -2 * k], atol=1e-13)
    t = np.linspace(-30, 30, 61)
    q, p = ex.pendulum_state(q0, p0, t)
    np.testing.assert_allclose(p**2 / 2 - np.cos(q), 2 * k * k - 1, atol=1e-14)
    assert np.all(np.abs(q) <= amp + 1e-14)


@pytest.mark.parametrize("k", KS)
def test_pendulum_solves_equations_of_motion(k):
    # central differences: dq/dt = p, dp/dt = -sin q (error ~ h^2)
    h = 1e-4
    t = np.array([0.37, 2.0, 5.1, 13.0])
    qm, pm = ex.pendulum_state(0.0, 2 * k, t - h)
    qp, pp = ex.pendulum_state(0.0, 2 * k, t + h)
    q, p = ex.pendulum_state(0.0, 2 * k, t)
    np.testing.assert_allclose((qp - qm) / (2 * h), p, atol=1e-7)
    np.testing.assert_allclose((pp - pm) / (2 * h), -np.sin(q), atol=1e-7)


def test_pendulum_generic_start_group_property_and_shift():
    q0, p0 = 2 * math.pi + 0.4, -1.1  # librating about q = 2 pi
    q1, p1 = ex.pendulum_state(q0, p0, 1.7)
    q2, p2 = ex.pendulum_state(q1, p1, 2.2)
    q3, p3 = ex.pendulum_state(q0, p0, 3.9)
    assert abs(q2 - q3) < 1e-13 and abs(p2 - p3) < 1e-13
    assert abs(q3 - 2 * math.pi) < math.pi
    # time reversal
    qb, pb = ex.pendulum_state(q1, -p1, 1.7)
    assert abs(qb - q0) < 1e-13 and abs(pb + p0) < 1e-13
    # resting at the bottom stays there
    q, p = ex.pendulum_state(0.0, 0.0, [0.0, 3.0])
    assert np.all(q == 0) and np.all(p == 0)


def test_pendulum_period_limits():
    # small amplitude series: T = 2 pi (1 + k^2/4 + 9 k^4/64 + ...)
    k = 1e-3
    assert ex.pendulum_period(k) == pytest.approx(2 * math.pi * (1 + k**2 / 4 + 9 * k**4 / 64), rel=1e-15)
    assert ex.pendulum_period(0.0) == pytest.approx(2 * math.pi, rel=1e-15)
    # k -> 1: K ~ L + (k'^2/4)(L - 1), L = ln(4/k'), error O(k'^4 L)
    k = 0.999999
    kp = math.sqrt(1 - k * k)
    L = math.log(4 / kp)
    assert ex.pendulum_period(k) == pytest.approx(4 * (L + kp**2 / 4 * (L - 1)), rel=1e-10)
    # the parameter-vs-modulus trap: 4 K(m=k) would be far off
    assert abs(ex.pendulum_period(0.9) - 4 * float(mpmath.ellipk(0.9))) > 0.5


def test_pendulum_rejects_bad_input():
    for k in (1.0, -0.1, math.nan):
        with pytest.raises(ValueError):
            ex.pendulum_period(k)
        with pytest.raises(ValueError):
            ex.pendulum_initial(k)
    with pytest.raises(ValueError, match="librating"):
        ex.pendulum_state(0.0, 2.0, 1.0)  # separatrix energy
    with pytest.raises(ValueError):
        ex.pendulum_state([0.0, 1.0], 0.5, 1.0)


# --------------------------------------------------------------------------
# Schwarzschild light rays (rg = 2M)
# --------------------------------------------------------------------------

RG = 1.0
BC = 1.5 * math.sqrt(3.0) * RG


def test_critical_impact_parameter_and_capture():
    assert ex.critical_impact_parameter(2.0) == pytest.approx(3 * math.sqrt(3))
    cap = ex.schwarzschild_captured([1.0, BC * (1 - 1e-9), BC * (1 + 1e-9), 10.0], RG)
    assert cap.dtype == bool and cap.tolist() == [True, True, False, False]
    with pytest.raises(ValueError):
        ex.critical_impact_parameter(-1.0)


def test_periapsis_is_root_of_orbit_cubic():
    b = np.array([BC * (1 + 1e-6), 3.0, 5.0, 100.0])
    rp = ex.schwarzschild_periapsis(b, RG)
    u = 1 / rp
    np.testing.assert_allclose(b**2 * (1 / b**2 - u**2 + RG * u**3), 0, atol=1e-12)
    assert np.all(rp > 1.5 * RG)  # outside the photon sphere
    assert rp[0] == pytest.approx(1.5 * RG, rel=1e-3)
    assert ex.schwarzschild_periapsis(3.0, 0.0) == pytest.approx(3.0, rel=1e-15)


def test_deflection_weak_field_series():
    # alpha = 4x + 15 pi/4 x^2 + 128/3 x^3 + 3465 pi/64 x^4 + O(x^5), x = M/b;
    # at b = 1000 rg the x^5 term is 2e-14, so this checks ~1e-13 accuracy
    for b in (1e3, 1e5):
        x = 0.5 * RG / b
        series = 4 * x + 15 * math.pi / 4 * x**2 + 128 / 3 * x**3 + 3465 * math.pi / 64 * x**4
        assert abs(ex.schwarzschild_deflection(b, RG) - series) < 5e-14
    assert ex.schwarzschild_deflection(7.0, 0.0) == pytest.approx(0.0, abs=1e-15)


def test_deflection_strong_field_logarithm():
    # Bozza (2002): alpha = -log(b/b_c - 1) + log(216 (7 - 4 sqrt 3)) - pi + O(d log d)
    for d, tol in ((1e-6, 1e-4), (1e-8, 1e-6)):
        alpha = ex.schwarzschild_deflection(BC * (1 + d), RG)
        expect = -math.log(d) + math.log(216 * (7 - 4 * math.sqrt(3))) - math.pi
        assert abs(alpha - expect) < tol


def test_deflection_stable_under_precision_increase(monkeypatch):
    b = np.array([BC * (1 + 1e-6), 3.0, 10.0, 1000.0])
    a30 = ex.schwarzschild_deflection(b, RG)
    monkeypatch.setattr(ex, "_DPS", 50)
    a50 = ex.schwarzschild_deflection(b, RG)
    np.testing.assert_allclose(a30, a50, rtol=1e-14, atol=0)


def test_deflection_rejects_captured_and_bad_input():
    for b in (BC, BC * 0.5, -1.0, 0.0):
        with pytest.raises(ValueError):
            ex.schwarzschild_deflection(b, RG)
    with pytest.raises(ValueError):
        ex.schwarzschild_deflection(3.0, -1.0)
    with pytest.raises(ValueError):
        ex.schwarzschild_sweep(2.0, RG, 10.0, 10.0)  # captured
    with pytest.raises(ValueError):
        ex.schwarzschild_sweep(4.0, RG, 1.0, 10.0)  # start inside periapsis
    with pytest.raises(ValueError):
        ex.schwarzschild_periapsis(BC, RG)


def test_sweep_flat_space_is_straight_line():
    b, r0, r1 = 5.0, 7.0, 9.0
    expect = math.pi - math.asin(b / r0) - math.asin(b / r1)
    assert ex.schwarzschild_sweep(b, 0.0, r0, r1) == pytest.approx(expect, abs=1e-15)


def test_sweep_limits_and_symmetry():
    b = 4.0
    defl = ex.schwarzschild_deflection(b, RG)
    assert ex.schwarzschild_sweep(b, RG, math.inf, math.inf) == pytest.approx(defl + math.pi, abs=1e-15)
    # far from the hole each end is short of the asymptote by ~ b/R
    R = 1e8
    assert ex.schwarzschild_sweep(b, RG, R, R) == pytest.approx(defl + math.pi - 2 * b / R, abs=1e-14)
    # starting at periapsis: half of the symmetric path
    # (phi grows like sqrt(r - r_p) there, so rounding r_p to float alone
    # gives ~1e-8; a value one ulp below r_p must be accepted, not crash)
    rp = ex.schwarzschild_periapsis(b, RG)
    for r in (rp, np.nextafter(rp, 0)):
        assert ex.schwarzschild_sweep(b, RG, r, math.inf) == pytest.approx((defl + math.pi) / 2, abs=1e-7)
    s = ex.schwarzschild_sweep(b, RG, [20.0, 30.0], [30.0, 20.0])
    assert s.shape == (2,) and s[0] == pytest.approx(s[1], abs=1e-15)


def test_sweep_winding_ray_near_critical():
    # close to b_c the ray winds around the hole more than once
    s = ex.schwarzschild_sweep(BC * (1 + 1e-6), RG, 50.0, 50.0)
    assert s > 2 * math.pi
    assert s < ex.schwarzschild_deflection(BC * (1 + 1e-6), RG) + math.pi


def test_sweep_against_orbit_ode():
    # integrate u'' = -u + 1.5 rg u^2 from u = 1/r_start (moving inward,
    # u' = +sqrt(P(u))) through the swept angle; must land on u = 1/r_end
    b, rs, re = 4.0, 20.0, 30.0
    phi = ex.schwarzschild_sweep(b, RG, rs, re)
    with mpmath.workdps(20):

        def P(u):
            return 1 / mpmath.mpf(b) ** 2 - u * u + RG * u**3

        u0 = 1 / mpmath.mpf(rs)
        sol = mpmath.odefun(lambda _, y: [y[1], -y[0] + 1.5 * RG * y[0] ** 2], 0, [u0, mpmath.sqrt(P(u0))])
        u_end, du_end = sol(phi)
        du_expect = -mpmath.sqrt(P(1 / mpmath.mpf(re)))
    assert abs(float(u_end) - 1 / re) < 1e-14
    assert abs(float(du_end - du_expect)) < 1e-14


# --------------------------------------------------------------------------
# Maxwell fish-eye
# --------------------------------------------------------------------------


def _fisheye_ray(x0, d, R, step, n_steps):
    """RK4 on H = (|p|^2 - n^2)/2 with n = 1/(1 + r^2/R^2): dx = p, dp = n grad n."""

    def rhs(y):
        x, p = y[:3], y[3:]
        n = 1 / (1 + (x @ x) / R**2)
        return np.concatenate([p, -2 * x * n**3 / R**2])

    x0 = np.asarray(x0, float)
    d = np.asarray(d, float) / np.linalg.norm(d)
    y = np.concatenate([x0, d / (1 + (x0 @ x0) / R**2)])  # |p| = n
    out = [y[:3]]
    for _ in range(n_steps):
        k1 = rhs(y)
        k2 = rhs(y + step / 2 * k1)
        k3 = rhs(y + step / 2 * k2)
        k4 = rhs(y + step * k3)
        y = y + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y[:3])
    return np.array(out)


CASES = [
    ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0),
    ([0.3, -0.8, 0.5], [1.0, 2.0, -0.5], 2.0),
    ([3.0, 1.0, -2.0], [-0.2, 0.1, 1.0], 0.7),
]


@pytest.mark.parametrize("x0,d,R", CASES)
def test_fisheye_circle_geometry(x0, d, R):
    x0, d = np.array(x0), np.array(d)
    c, rho, n = ex.fisheye_circle(x0, d, R)
    conj = -(R**2) * x0 / (x0 @ x0)
    dist = ex.fisheye_distance_to_circle(np.array([x0, conj]), c, rho, n)
    np.testing.assert_allclose(dist, 0, atol=1e-12 * max(1, rho))
    assert abs((x0 - c) @ d) < 1e-12 * rho * np.linalg.norm(d)  # tangent at x0
    assert abs(n @ x0) < 1e-12 and abs(n @ d) < 1e-12 and abs(n @ c) < 1e-12
    assert np.linalg.norm(n) == pytest.approx(1.0)
    # every fish-eye ray cuts the sphere r = R in antipodal points:
    # power of the origin w.r.t. the circle is -R^2
    assert c @ c - rho**2 == pytest.approx(-(R**2), rel=1e-12)


@pytest.mark.parametrize("x0,d,R", CASES)
def test_fisheye_ray_integration_stays_on_circle(x0, d, R):
    c, rho, n = ex.fisheye_circle(x0, d, R)
    pts = _fisheye_ray(x0, d, R, step=2e-3 * R, n_steps=1500)
    assert np.max(ex.fisheye_distance_to_circle(pts, c, rho, n)) < 1e-9 * max(1, rho)
    # direction of travel: counter-clockwise about the returned normal
    assert np.cross(pts[0] - c, pts[1] - c) @ n > 0


def test_fisheye_distance_known_values():
    c, rho, n = np.zeros(3), 2.0, np.array([0.0, 0.0, 1.0])
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 0, 1.5], [3, 0, 1], [0, -1, 0]], float)
    np.testing.assert_allclose(ex.fisheye_distance_to_circle(pts, c, rho, n), [2, 0, 2.5, math.sqrt(2), 1], atol=1e-15)
    assert ex.fisheye_distance_to_circle([2.0, 0, 0], c, rho, n) == pytest.approx(0.0)


def test_fisheye_rejects_degenerate_and_bad_input():
    with pytest.raises(ValueError, match="straight"):
        ex.fisheye_circle([1.0, 2.0, 3.0], [2.0, 4.0, 6.0], 1.0)
    with pytest.raises(ValueError):
        ex.fisheye_circle([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        ex.fisheye_circle([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        ex.fisheye_circle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], -1.0)
    with pytest.raises(ValueError):
        ex.fisheye_circle([1.0, 0.0], [0.0, 1.0], 1.0)
    with pytest.raises(ValueError):
        ex.fisheye_distance_to_circle(np.ones((4, 2)), np.zeros(3), 1.0, [0, 0, 1])
    with pytest.raises(ValueError):
        ex.fisheye_distance_to_circle(np.ones((4, 3)), np.zeros(3), 1.0, [0, 0, 0])
