"""Kernel.integrate's engine (templates/sg_engine.h): SIMD packets against one
trajectory at a time, per-trajectory parameters, output at requested times,
backward integration, the start time, and the default stopping rule's
bounded energy."""

import numpy as np
import pytest

from symgen.errors import InputError
from symgen.integrators.registry import REGISTRY

PACKET_SCHEMES = [
    ("gl4", "fixed_point"),
    ("gl8", "fixed_point"),
    ("rk4", "newton"),
    ("sv", "newton"),
    ("yoshida4", "newton"),
    ("bm4", "newton"),
    ("yoshida6", "newton"),
    ("kl6", "newton"),
]


def _hh_states(n, seed=0):
    rng = np.random.default_rng(seed)
    q = 0.1 * rng.standard_normal((n, 2))
    p = 0.2 * rng.standard_normal((n, 2))
    return q, p


def _assert_same(a, b):
    """Results of the two paths: the same numbers (to round-off) and counts."""
    assert np.array_equal(a.status, b.status)
    assert np.array_equal(a.gradient_evaluations, b.gradient_evaluations)
    assert np.array_equal(a.hessian_evaluations, b.hessian_evaluations)
    assert np.array_equal(a.newton_iterations, b.newton_iterations)
    assert np.array_equal(a.steps, b.steps)
    for x, y in ((a.q, b.q), (a.p, b.p)) + (((a.q_traj, b.q_traj), (a.p_traj, b.p_traj)) if a.t is not None else ()):
        np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("scheme,solver", PACKET_SCHEMES)
def test_packets_equal_one_trajectory_at_a_time(get_kernel, scheme, solver):
    """13 trajectories (not a multiple of the SIMD width: a last, partial packet
    and lane refill), with outputs inside steps: the packet path gives each
    trajectory the numbers and the evaluation counts it gets alone (converged
    lanes are frozen, no operation mixes lanes)."""
    k = get_kernel("henon_heiles", scheme)
    q, p = _hh_states(13)
    kw = dict(dt=0.05, steps=300, solver=solver, t_eval=np.linspace(0.0, 15.0, 37), threads=1)
    a = k.integrate(q, p, packets=True, **kw)
    b = k.integrate(q, p, packets=False, **kw)
    assert a.info["packets"] and not b.info["packets"]
    _assert_same(a, b)
    if REGISTRY[scheme].fixed_point:  # iteration counts differ between trajectories: lanes froze
        assert len(set(a.newton_iterations)) > 1


def test_packets_two_threads_equal_one(get_kernel):
    k = get_kernel("henon_heiles", "gl8")
    q, p = _hh_states(40, seed=3)
    a = k.integrate(q, p, 0.1, 200, solver="fixed_point", threads=2, save_every=10)
    b = k.integrate(q, p, 0.1, 200, solver="fixed_point", threads=1, packets=False, save_every=10)
    _assert_same(a, b)


@pytest.mark.parametrize("scheme", ["gl4", "gl8"])
def test_newton_packets_equal_one_trajectory_at_a_time(get_kernel, scheme):
    """Newton's method in packets (the lanes' LU batched, each lane with its own
    pivoting; a converged lane frozen): the numbers and counts of one trajectory
    at a time, also for a lane whose trajectory fails while the others go on."""
    k = get_kernel("henon_heiles", scheme)
    q, p = _hh_states(13)
    q[5], p[5] = [0.0, 2.0], [0.0, 1.0]  # escapes along y: its Newton solve fails at step 42
    kw = dict(dt=0.05, steps=300, solver="newton", t_eval=np.linspace(0.0, 15.0, 37), threads=1)
    a = k.integrate(q, p, packets=True, **kw)
    b = k.integrate(q, p, packets=False, **kw)
    assert a.info["packets"] and not b.info["packets"]
    _assert_same(a, b)
    assert a.status[5] != "ok" and np.all(np.delete(a.status, 5) == "ok")
    assert a.steps[5] < 300 and np.all(a.hessian_evaluations > 0)
    if scheme == "gl4":  # lanes converge after different numbers of iterations: some froze
        assert len(set(np.delete(a.newton_iterations, 5))) > 1
    # Newton's packets are not the default (docs/engine.md: they do not pay)
    assert not k.integrate(q[:2], p[:2], 0.05, 3, solver="newton").info["packets"]


def test_one_trajectory_runs_on_one_lane_by_default(get_kernel):
    """A packet computes its empty lanes too: one trajectory alone goes on one lane
    unless packets=True asks for a packet (the numbers are the same either way)."""
    k = get_kernel("henon_heiles", "kl6")
    one = k.integrate([0.1, 0.0], [0.0, 0.1], 0.1, 50)
    forced = k.integrate([0.1, 0.0], [0.0, 0.1], 0.1, 50, packets=True)
    assert not one.info["packets"] and forced.info["packets"]
    assert np.array_equal(one.q, forced.q) and np.array_equal(one.p, forced.p)
    q, p = _hh_states(2)
    assert k.integrate(q, p, 0.1, 5).info["packets"]


def test_packets_need_a_lane_step(get_kernel):
    with pytest.raises(InputError, match="packets=True"):
        get_kernel("henon_heiles", "s4-sym").integrate([0.1, 0.0], [0.0, 0.1], 0.1, 3, packets=True)


@pytest.mark.parametrize("scheme,solver", [("gl8", "fixed_point"), ("gl4", "newton"), ("kl6", "newton")])
def test_per_trajectory_parameters_equal_separate_calls(get_kernel, scheme, solver):
    k = get_kernel("henon_heiles", scheme)
    q, p = _hh_states(9, seed=5)
    lam = np.linspace(0.5, 1.5, 9)
    r = k.integrate(q, p, 0.05, 200, params={"lam": lam}, solver=solver, save_every=50)
    for i in range(9):
        one = k.integrate(q[i], p[i], 0.05, 200, params={"lam": lam[i]}, solver=solver, save_every=50)
        np.testing.assert_allclose(r.q[i], one.q, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(r.p_traj[i], one.p_traj, rtol=1e-14, atol=1e-15)
        assert r.evaluations[i] == one.evaluations
    # the parameter mattered: different lam, different orbits from the same start
    same = k.integrate(np.repeat(q[:1], 9, 0), np.repeat(p[:1], 9, 0), 0.05, 200, params={"lam": lam}, solver=solver)
    assert np.ptp(same.q[:, 0]) > 1e-4


def test_per_trajectory_parameters_refused_when_malformed(get_kernel):
    k = get_kernel("henon_heiles", "gl4")
    q, p = _hh_states(4)
    with pytest.raises(InputError, match=r"shape \(4,\)"):
        k.integrate(q, p, 0.1, 2, params={"lam": [1.0, 2.0]})
    with pytest.raises(InputError, match="non-finite"):
        k.integrate(q, p, 0.1, 2, params={"lam": [1.0, np.nan, 1.0, 1.0]})
    with pytest.raises(InputError, match="unknown parameter"):
        k.integrate(q, p, 0.1, 2, params={"mu": np.ones(4)})


def _oscillator_exact(q0, p0, t):
    return q0 * np.cos(t) + p0 * np.sin(t), p0 * np.cos(t) - q0 * np.sin(t)


@pytest.mark.parametrize(
    "scheme,solver,order",
    [
        ("gl4", "fixed_point", 4),
        ("gl6", "newton", 6),
        ("rk4", "newton", 4),
        ("kl6", "newton", 6),
        ("s4-sym", "newton", 4),
    ],
)
def test_t_eval_has_the_order_of_the_scheme(get_kernel, scheme, solver, order):
    """Output times inside steps (never on the grid): the error against the
    exact solution of the harmonic oscillator falls like dt^order."""
    k = get_kernel("harmonic", scheme)
    T = 4.0
    times = np.array([0.37, 1.13, 2.71, 3.333])
    errs, dts = [], []
    for n in (8, 16, 32):
        dt = T / n
        r = k.integrate([0.8], [0.3], dt, n, t_eval=times, solver=solver)
        assert np.array_equal(r.t, times)
        qe, pe = _oscillator_exact(0.8, 0.3, times)
        errs.append(max(np.max(np.abs(r.q_traj[:, 0] - qe)), np.max(np.abs(r.p_traj[:, 0] - pe))))
        dts.append(dt)
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(slope - order) < 0.35, (slope, errs)


def test_t_eval_on_the_grid_are_the_steps(get_kernel):
    k = get_kernel("henon_heiles", "gl8")
    q, p = _hh_states(5)
    a = k.integrate(q, p, 0.1, 50, solver="fixed_point", save_every=10)
    b = k.integrate(q, p, 0.1, 50, solver="fixed_point", t_eval=0.1 * np.arange(0, 51, 10))
    assert np.array_equal(a.q_traj, b.q_traj) and np.array_equal(a.evaluations, b.evaluations)
    assert np.array_equal(a.q, b.q)


def test_t_eval_does_not_change_the_trajectory(get_kernel):
    """The output steps are taken aside: the final state is that without outputs."""
    k = get_kernel("henon_heiles", "gl6")
    q, p = _hh_states(3)
    a = k.integrate(q, p, 0.1, 40)
    b = k.integrate(q, p, 0.1, 40, t_eval=[0.05, 1.234, 3.99])
    assert np.array_equal(a.q, b.q) and np.array_equal(a.p, b.p)
    assert np.all(b.evaluations > a.evaluations)  # the output steps are counted


@pytest.mark.parametrize(
    "scheme,solver",
    [
        ("gl4", "fixed_point"),
        ("gl8", "newton"),
        ("sv", "newton"),
        ("kl6", "newton"),
        ("s4-sym", "newton"),
        ("gl2", "fixed_point"),
    ],
)
def test_backward_returns_to_the_start(get_kernel, scheme, solver):
    """Symmetric schemes: forward n steps then backward n steps is the identity
    to round-off."""
    k = get_kernel("henon_heiles", scheme)
    q, p = _hh_states(6, seed=7)
    f = k.integrate(q, p, 0.05, 400, solver=solver)
    b = k.integrate(f.q, f.p, -0.05, 400, solver=solver)
    assert np.all(b.status == "ok")
    np.testing.assert_allclose(b.q, q, atol=1e-12)
    np.testing.assert_allclose(b.p, p, atol=1e-12)


@pytest.mark.parametrize("scheme", ["rk4", "gl6", "euler", "yoshida4"])
def test_backward_against_the_exact_solution(get_kernel, scheme):
    """Every scheme integrates backward: the harmonic oscillator at t < 0, with
    t0 and t_eval in the backward direction, converging at the scheme's order."""
    k = get_kernel("harmonic", scheme)
    order = REGISTRY[scheme].order_separable
    errs = []
    for n in (10, 20, 40):
        r = k.integrate([0.8], [0.3], -2.0 / n, n, t0=1.0, t_eval=[1.0, 0.3, -0.57, -1.0])
        np.testing.assert_array_equal(r.t, [1.0, 0.3, -0.57, -1.0])
        qe, pe = _oscillator_exact(0.8, 0.3, r.t - 1.0)
        errs.append(np.max(np.abs(r.q_traj[:, 0] - qe)) + np.max(np.abs(r.p_traj[:, 0] - pe)))
        assert np.array_equal(r.q_traj[-1], r.q) and abs(r.q_traj[0, 0] - 0.8) == 0
    slope = np.log(errs[0] / errs[-1]) / np.log(4)
    assert abs(slope - order) < 0.35, (slope, errs)


def test_start_time_and_save_every(get_kernel):
    k = get_kernel("harmonic", "gl4")
    r = k.integrate([1.0], [0.0], 0.25, 8, t0=10.0, save_every=4)
    np.testing.assert_array_equal(r.t, [10.0, 11.0, 12.0])
    assert r.q_traj.shape == (3, 1) and r.info["t0"] == 10.0


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(t_eval=[0.0, 2.0]), "between t0"),
        (dict(t_eval=[0.5, 0.2]), "sorted in the direction"),
        (dict(t_eval=[[0.1]]), "1-D"),
        (dict(t_eval=[0.1, np.nan]), "NaN"),
        (dict(t_eval=[0.1], save_every=2), "either save_every or t_eval"),
        (dict(dt=0.0), "dt must be finite and nonzero"),
        (dict(t0=np.inf), "t0 must be finite"),
    ],
)
def test_time_arguments_refused(get_kernel, bad, match):
    kw = dict(dt=0.1, steps=10)
    kw.update(bad)
    with pytest.raises(InputError, match=match):
        get_kernel("harmonic", "gl4").integrate([1.0], [0.0], **kw)


def test_saved_trajectories_checked_before_allocating(get_kernel):
    """2e12 saved states: refused with the size, not a MemoryError or a crash."""
    k = get_kernel("harmonic", "gl4")
    with pytest.raises(InputError, match="GiB"):
        k.integrate(np.zeros((1000, 1)), np.ones((1000, 1)), 1e-3, 2 * 10**9, save_every=1)


def _energy_growth(k, steps, newton_tol, n_traj=4):
    q0 = np.array([0.7, 1.0, 1.3, 2.0])[:n_traj, None]  # |E| well away from 0 (q0 = pi/2)
    r = k.integrate(
        q0,
        np.zeros((n_traj, 1)),
        0.1,
        steps,
        save_every=steps // 500,
        solver="fixed_point",
        newton_tol=newton_tol,
        threads=1,
    )
    E = np.array([k.energy(r.q_traj[i], r.p_traj[i]) for i in range(n_traj)])
    dE = np.abs(E - E[:, :1]) / np.abs(E[:, :1])
    t, rms = r.t[1:], np.sqrt(np.mean(dE[:, 1:] ** 2, axis=0))
    late = t >= t[-1] / 100
    return np.polyfit(np.log(t[late]), np.log(rms[late]), 1)[0], dE.max()


def test_default_tolerance_keeps_the_energy_bounded(get_kernel):
    """gl8 with fixed-point iteration at the defaults, 1e6 steps of the
    pendulum (dt = 0.1, where gl8's own energy error is below round-off):
    the energy error stays at round-off and grows no faster than a random walk
    (t^0.5; fitted over the last two decades). Stopping at newton_tol = 1e-14
    instead drifts linearly (t^1), 1000x larger."""
    k = get_kernel("pendulum", "gl8")
    growth, worst = _energy_growth(k, 10**6, None)
    assert growth < 0.55 and worst < 3e-13, (growth, worst)
    growth14, worst14 = _energy_growth(k, 2 * 10**5, 1e-14)
    assert growth14 > 0.9 and worst14 > 1e-11, (growth14, worst14)
