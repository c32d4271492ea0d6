"""Hard cases, each with numbers: rays that wind around the photon sphere, Kepler
at e = 0.99, the pendulum a hair below its separatrix, steps too large for
Newton, 10^6 steps of round-off, and the two derivative modes on one ray.

The bounds are measured values with a stated margin (typically 3x), and each
says why the measured value is what it is."""

import math

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import models, scenes
from symgen.tools import bench, exact
from symgen.tracing import trace as tracing

RG = 1.0
BC = exact.critical_impact_parameter(RG)


@pytest.fixture(scope="module")
def bh():
    return scenes.schwarzschild(rg=RG)


@pytest.fixture(scope="module")
def bh_kernel(bh):
    # the kernel symgen.trace uses (same source, so the same cached library)
    return symgen.compile(bh.traced, "gl4", events=[o.expr for o in bh.objects])


def _total_sweep(scene, kernel, origins, dirs, rays, dt):
    """Azimuth swept by each ray from the camera to the sky, unwrapped: the
    ray's own trajectory (integrate, save_every=1, up to the step before it
    meets the sky) gives the whole turns, the located end point the rest."""
    q0, p0 = scene.start(scene, origins, dirs)
    out = []
    for i in range(len(origins)):
        n = int(rays.steps[i])
        r = kernel.integrate(q0[i], p0[i], dt=dt, steps=n - 1, save_every=1, solver="fixed_point")
        rep = lambda a, i=i, n=n: np.repeat(a[i : i + 1], n, axis=0)
        phi = np.unwrap(bench.orbit_angle(rep(origins), rep(dirs), r.q_traj))
        end = bench.orbit_angle(origins[i : i + 1], dirs[i : i + 1], rays.position[i : i + 1])[0]
        out.append(phi[-1] + bench.wrap(end - phi[-1]))
    return np.array(out)


def test_rays_near_the_photon_sphere_wind_and_deflect_as_the_exact_integral(bh, bh_kernel):
    """b = b_c (1 + eps), eps = 1e-3 and 1e-6: the rays wind 1.5 and 2.6 times
    around the hole; total sweep against exact.schwarzschild_sweep(b, rg, 30, 1000).

    Why the error grows like 1/eps: near the photon sphere u = 1/r obeys
    u'' + u = (3/2) rg u^2, whose linearisation at u = 2/(3 rg) is
    du'' = +du: deviations grow like e^phi, and the ray spends
    phi ~ ln(1/eps) near the sphere, so a local error is amplified by ~1/eps
    (equivalently: the sweep ~ -ln(b - b_c) has d(sweep)/db = -1/(b - b_c), and
    any error that acts as an error in b is amplified so). Measured with gl4
    at its scene dt = 0.04 (g = r^2/(r + 3 rg)): 3.77e-7 rad (eps = 1e-3) and
    3.95e-4 rad (eps = 1e-6); error * eps = 3.8e-10 and 3.9e-10, the same
    constant, as the 1/eps law says; at dt = 0.02 both fall by 16 (order 4).
    With the scene's gl8 at dt = 0.75, iterated to 1e-14: 4.4e-8 and 4.1e-5,
    falling by 256 at dt = 0.375 (order 8). (At the default tolerance 1e-9
    the iteration error, amplified alike, is of the same size: 2.4e-8 and
    2.8e-5.) The bounds are 3x the measured values."""
    eps = np.array([1e-3, 1e-6])
    origins, d, L = bench.impact_rays(bh, BC * (1 + eps), np.array([0.3, 1.1]))
    np.testing.assert_allclose(L / BC - 1, eps, rtol=1e-6)
    R = bh.info["sky_radius"]
    want = np.array([exact.schwarzschild_sweep(Li, RG, 30.0, R) for Li in L])
    assert np.all(want > np.array([3 * np.pi, 5 * np.pi]))  # 1.5 and 2.6 turns
    errs = {}
    for dt in (0.04, 0.02):
        rays = symgen.trace(bh, origins, d, scheme="gl4", dt=dt, max_steps=100000)
        assert list(rays.status) == ["sky", "sky"]
        got = _total_sweep(bh, bh_kernel, origins, d, rays, dt)
        errs[dt] = np.abs(got - want)
    e = errs[0.04]
    assert e[0] < 1.2e-6 and e[1] < 1.2e-3, e
    amp = e * eps  # the amplification law: error * eps constant
    assert amp.max() / amp.min() < 3, amp
    assert np.all(errs[0.04] / errs[0.02] > 10), (errs[0.04], errs[0.02])  # 2^4 = 16 measured
    k8 = tracing.scene_kernel(bh, "gl8", "symbolic")
    e8 = {}
    for dt in (0.75, 0.375):
        rays = symgen.trace(bh, origins, d, scheme="gl8", dt=dt, newton_tol=1e-14, max_steps=100000)
        e8[dt] = np.abs(_total_sweep(bh, k8, origins, d, rays, dt) - want)
    assert e8[0.75][0] < 1.4e-7 and e8[0.75][1] < 1.3e-4, e8
    assert np.all(e8[0.75] / e8[0.375] > 100), e8  # 2^8 = 256 measured


def test_kepler_e099_constant_step_and_time_transformed():
    """e = 0.99: the pericentre r = 0.01 passes in ~1e-3 time units, so a
    constant step needs ~1e5 steps per period. Measured, one period, against
    Kepler's equation: gl6 with 2e5 steps 5.5e-6 (energy error 2.9e-11); gl4
    with 2e5 steps 5.8e-4. A Poincare time transformation K = r (H + p_t),
    dt/ds = r (the eccentric anomaly is then the time), makes the problem
    regular: gl4 with 1000 steps of s reaches 3.3e-5, |K| stays below 5.9e-10
    along the orbit (the O(dt^4) oscillation of a symplectic method) and
    returns to 1e-15 after the period. Bounds: 3x."""
    H = models.kepler()
    q0, p0 = exact.kepler_initial(0.99)
    T = 2 * np.pi
    qe, pe = exact.kepler_state(q0, p0, T)
    n = 200_000
    k6 = symgen.compile(H, "gl6")
    r = k6.integrate(q0, p0, dt=T / n, steps=n, save_every=n // 200)
    assert r.status == "ok"
    assert np.max(np.abs(np.r_[r.q - qe, r.p - pe])) < 2e-5
    E = k6.energy(r.q_traj, r.p_traj)
    assert np.max(np.abs(E + 0.5)) < 1e-10
    # the time-transformed problem in the extended phase space (x, y, t; px, py, pt)
    x, y, t, px, py, pt = sp.symbols("x y t px py pt")
    rr = sp.sqrt(x**2 + y**2)
    K = symgen.Hamiltonian(rr * ((px**2 + py**2) / 2 + pt) - 1, [x, y, t], [px, py, pt], name="kepler_tt")
    kk = symgen.compile(K, "gl4")
    m = 1000  # s runs over the eccentric anomaly: 2 pi per orbit for a = 1
    res = kk.integrate(np.r_[q0, 0.0], np.r_[p0, 0.5], dt=2 * np.pi / m, steps=m, save_every=10)
    assert res.status == "ok"
    t_end = res.q[2]
    assert abs(t_end - T) < 1e-8  # measured 3.3e-9
    qx, px_ = exact.kepler_state(q0, p0, t_end)
    assert np.max(np.abs(np.r_[res.q[:2] - qx, res.p[:2] - px_])) < 1e-4
    assert np.max(np.abs(kk.energy(res.q_traj, res.p_traj))) < 2e-9


def test_pendulum_a_hair_below_the_separatrix():
    """k = 0.999999: H = 1 - 4e-6, amplitude pi - 2.83e-3, period 31.7899.
    The period is very sensitive to energy: T = 4K(k) ~ 2 ln(16/k'^2) with
    k'^2 = 1 - k^2 = (1 - H)/2 = 2e-6, so dT/dH = 1/k'^2 = 5e5, and a
    symplectic method's trajectory lies on a level set of a modified energy
    H + O(dt^p): its period is off by ~5e5 times that offset. Measured over five
    periods (upward zero crossings of q, linearly interpolated, which is exact
    to O(dt^2 q''), and q'' = -sin q = 0 at q = 0): gl6, dt = 0.02: every period
    within 3.6e-8 of exact.pendulum_period, energy error 2e-14, max |q| =
    pi - 2.8284e-3 (libration kept); gl4, dt = 0.01: within 4.7e-6. Bounds 3x."""
    k = 0.999999
    q0, p0 = exact.pendulum_initial(k)
    P = exact.pendulum_period(k)
    amp = 2 * math.asin(k)
    for scheme, dt, tol in (("gl6", 0.02, 1e-7), ("gl4", 0.01, 1.5e-5)):
        kern = symgen.compile(models.pendulum(), scheme)
        n = int(math.ceil(5.2 * P / dt))
        r = kern.integrate([q0], [p0], dt=dt, steps=n, save_every=1)
        assert r.status == "ok"
        q = r.q_traj[:, 0]
        assert np.max(np.abs(q)) < math.pi  # still librating
        assert abs(np.max(np.abs(q)) - amp) < 1e-6
        i = np.nonzero((q[:-1] < 0) & (q[1:] >= 0))[0]
        crossings = r.t[i] + dt * (-q[i]) / (q[i + 1] - q[i])
        periods = np.diff(crossings)
        assert len(periods) >= 4
        assert np.max(np.abs(periods - P)) < tol, (scheme, periods - P)
        E = kern.energy(r.q_traj, r.p_traj)
        assert np.max(np.abs(E - E[0])) < (1e-13 if scheme == "gl6" else 2e-10)
    qe, pe = exact.pendulum_state(q0, p0, r.t[-1])
    assert abs(r.q[0] - qe) < 2e-4  # gl4, t = 5.2 periods: 4.6e-5 measured


def test_steps_too_large_for_newton_are_reported_per_trajectory():
    """gl4 with 2000 steps per period: the orbits e = 0.1, 0.5, 0.9 complete;
    at e = 0.99 a step covers 4.4 pericentre radii (dt |p| / r) and Newton does
    not converge in the first step: that trajectory alone says
    "newton_failed", stops at its last good state (here the start) after
    newton_maxiter iterations, and its evaluations are counted."""
    es = [0.1, 0.5, 0.9, 0.99]
    q0 = np.array([exact.kepler_initial(e)[0] for e in es])
    p0 = np.array([exact.kepler_initial(e)[1] for e in es])
    k = symgen.compile(models.kepler(), "gl4")
    T, n = 2 * np.pi, 2000
    r = k.integrate(q0, p0, dt=T / n, steps=n, newton_maxiter=50)
    assert list(r.status) == ["ok", "ok", "ok", "newton_failed"]
    assert list(r.steps[:3]) == [n] * 3 and r.steps[3] < n
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.p))
    assert r.newton_iterations[3] >= 50 and r.evaluations[3] > 0
    for i in range(3):  # the others are unaffected by their neighbour's failure
        qe, pe = exact.kepler_state(q0[i], p0[i], T)
        assert np.max(np.abs(np.r_[r.q[i] - qe, r.p[i] - pe])) < 1e-3
    # the benchmark records the failure as such (error NaN, status kept)
    prob = bench.OdeProblem(
        "kepler-e0.99",
        "",
        models.kepler(),
        q0[3],
        p0[3],
        T,
        *exact.kepler_state(q0[3], p0[3], T),
        n,
        "exact",
        model="kepler",
    )
    row = bench.measure_ode(prob, bench.Series("gl4"), n, bench._Kernels(), repeats=1)
    assert row["status"] == "newton_failed" and math.isnan(row["error"]) and row["mismatched"] == 1


def test_rays_with_steps_too_large_say_newton_failed(bh):
    """The black hole's rays with dt = 20 (the scene's is 0.04; dt = 2.5 still
    converges for these rays): every ray ends with status "newton_failed" at a
    finite last good state, never as sky; with the scene's dt they reach the sky."""
    origins, d, _ = bench.impact_rays(bh, BC * np.array([1.3, 2.0, 5.0]), np.zeros(3))
    for solver in ("newton", "fixed_point"):
        bad = symgen.trace(bh, origins, d, scheme="gl4", dt=20.0, solver=solver)
        assert list(bad.status) == ["newton_failed"] * 3, (solver, bad.status)
        assert np.all(np.isfinite(bad.position)) and np.all(bad.evaluations > 0)
    good = symgen.trace(bh, origins, d, scheme="gl4")
    assert list(good.status) == ["sky"] * 3


SYMPLECTIC_1E6 = ["euler", "s2", "s2-sym", "gl2", "gl4"]


@pytest.mark.parametrize("scheme", SYMPLECTIC_1E6)
def test_energy_bounded_over_a_million_steps(scheme):
    """Pendulum (q, p) = (0, 1.5), dt = 0.1, 10^6 steps (t = 10^5, ~13000
    periods): the energy error of a symplectic scheme oscillates and stays
    bounded; no trend between the first and the last tenth of the run."""
    k = symgen.compile(models.pendulum(), scheme)
    r = k.integrate([0.0], [1.5], dt=0.1, steps=10**6, save_every=1000, threads=1)
    assert r.status == "ok"
    e = np.abs(k.energy(r.q_traj, r.p_traj) - k.energy([0.0], [1.5]))
    first, last = e[1:101].max(), e[-100:].max()
    assert last < 1.5 * first + 1e-13, (first, last)


def _roundoff(scheme, dt, m=8, steps=10**6):
    """Energy error of the harmonic oscillator over `steps` steps for m
    trajectories of random phase. Gauss-Legendre conserves quadratic
    invariants exactly, so in exact arithmetic the error is zero: all of it is
    round-off. Returns (n, mean over trajectories, std over trajectories)."""
    k = symgen.compile(models.harmonic(), scheme)
    ph = np.random.default_rng(0).uniform(0, 2 * np.pi, m)
    r = k.integrate(np.cos(ph)[:, None], np.sin(ph)[:, None], dt=dt, steps=steps, save_every=1000, threads=2)
    assert np.all(r.status == "ok")
    E = np.array([k.energy(r.q_traj[i], r.p_traj[i]) for i in range(m)])
    dE = E - E[:, :1]
    return np.arange(E.shape[1]) * 1000, dE.mean(axis=0), dE.std(axis=0)


def _slope(n, y, lo=1e4):
    sel = n >= lo
    return np.polyfit(np.log(n[sel]), np.log(y[sel]), 1)[0]


def test_roundoff_grows_like_sqrt_t_implicit_midpoint():
    """gl2 (implicit midpoint) on the harmonic oscillator, dt = 0.1, 10^6 steps,
    32 trajectories: with the compensated state update and the double-double
    stage sums of templates/sg_gauss.h the energy error is a random walk
    (Brouwer's law). Measured: spread 3.6e-15 and mean 1.9e-15 at 10^6 steps,
    rms slope 0.53 (with long double sums on x86: 3.6e-15, slope 0.54;
    without compensation: rms 3.5e-14 at 10^6)."""
    n, mean, std = _roundoff("gl2", 0.1, m=32)
    rms = np.sqrt(mean**2 + std**2)
    s = _slope(n, rms)
    assert 0.3 < s < 0.7, s
    assert rms[-1] < 1.5e-14, (std[-1], mean[-1])


def test_roundoff_gl4_compensated():
    """gl4, same setting, 16 trajectories. Without compensation (measured
    before templates/sg_gauss.h had it): spread 3.3e-14 and mean -5.1e-14 at
    10^6 steps, a linear drift of about -5e-20 per step. With the Kahan state
    update (compensation kept in the scheme memory and used in the stage
    values) and the stage sums in double-double: spread 2.2e-15 and mean
    1.0e-14 at 10^6 steps (long double on x86: 3.0e-15 and 9.1e-15). The random
    part grows like sqrt(t) (slope 0.50); a drift of about 1e-20 per step remains, from the
    stage values and gradients, which are double: removing it would need them in
    extended precision too (docs/cost_and_bench.md). Bounds: rms at 10^6 below
    3e-14 (uncompensated: 6e-14), spread slope 0.3-0.75."""
    n, mean, std = _roundoff("gl4", 0.1, m=16)
    s = _slope(n, std)
    assert 0.3 < s < 0.75, s
    assert np.sqrt(mean[-1] ** 2 + std[-1] ** 2) < 3e-14, (std[-1], mean[-1])


def test_same_ray_in_symbolic_and_autodiff_mode():
    """Three black-hole rays (b = 1.05, 2 and 5 b_c) with gl4 in both modes:
    the same outcome and step counts, end points within 1e-12 of the sky radius
    (measured 6.6e-12 absolute on R = 1000, 6.6e-15 relative: round-off of two
    different derivative codes, amplified along the ray)."""
    sc = scenes.schwarzschild(rg=RG)
    origins, d, _ = bench.impact_rays(sc, BC * np.array([1.05, 2.0, 5.0]), np.array([0.0, 0.7, 2.0]))
    a = symgen.trace(sc, origins, d, scheme="gl4", mode="symbolic")
    b = symgen.trace(sc, origins, d, scheme="gl4", mode="autodiff")
    assert list(a.status) == list(b.status) == ["sky"] * 3
    np.testing.assert_array_equal(a.steps, b.steps)
    R = sc.info["sky_radius"]
    assert np.max(np.abs(a.position - b.position)) < 1e-12 * R
    assert np.max(np.abs(a.p - b.p)) < 1e-12
