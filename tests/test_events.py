"""Events on Kernel.integrate against exact facts: the zero crossings of the
harmonic oscillator, Kepler's pericentre passages, direction filters, masks,
terminal stops, and the Henon-Heiles Poincare section against a restart loop."""

import math

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import Event
from symgen.errors import InputError


def osc(get_kernel, scheme):
    return get_kernel("harmonic", scheme)


def solver_of(scheme):
    return "fixed_point" if scheme.startswith("gl") else "newton"


def test_harmonic_zero_crossings_at_exact_times(get_kernel):
    """q = cos t: zeros at pi/2 + k pi, alternately falling and rising; the
    located states lie on q = 0 with the energy of the orbit."""
    k = osc(get_kernel, "gl8")
    q0 = k.hamiltonian.q[0]
    res = k.integrate([1.0], [0.0], dt=0.1, steps=1000, solver="fixed_point", events=[Event(q0)], max_events=64)
    ev = res.events
    assert ev.count == 32 and res.status == "ok" and res.event == -1
    exact = np.pi / 2 + np.pi * np.arange(32)
    assert np.max(np.abs(ev.t[:32] - exact)) < 1e-12
    assert np.all(ev.direction[:32] == np.where(np.arange(32) % 2 == 0, -1, 1))
    assert np.max(np.abs(ev.q[:32, 0])) < 1e-14
    assert np.max(np.abs(np.abs(ev.p[:32, 0]) - 1.0)) < 1e-12
    assert np.all(ev.index[:32] == 0) and np.all(np.isnan(ev.t[32:]))


@pytest.mark.parametrize("scheme,order", [("sv", 2), ("rk4", 4), ("s4-sym", 4)])
def test_event_time_error_has_the_order_of_the_scheme(get_kernel, scheme, order):
    """The located time is a point of the numerical solution: its error against
    the exact pi/2 + k pi falls like dt^order."""
    k = osc(get_kernel, scheme)
    errs = []
    for dt in (0.02, 0.01):
        res = k.integrate(
            [1.0], [0.0], dt=dt, steps=int(round(20 / dt)), solver="newton", events=[Event(k.hamiltonian.q[0])]
        )
        n = ev_n = res.events.count
        assert ev_n == 6
        errs.append(np.max(np.abs(res.events.t[:n] - (np.pi / 2 + np.pi * np.arange(n)))))
    assert abs(math.log2(errs[0] / errs[1]) - order) < 0.2, errs


def test_direction_filters(get_kernel):
    k = osc(get_kernel, "gl8")
    q0 = k.hamiltonian.q[0]
    up = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(q0, direction=1)])
    down = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(q0, direction=-1)])
    assert up.events.count == 16 and down.events.count == 16
    assert np.all(up.events.direction[:16] == 1) and np.all(down.events.direction[:16] == -1)
    assert np.max(np.abs(up.events.t[:16] - (1.5 * np.pi + 2 * np.pi * np.arange(16)))) < 1e-12
    assert np.max(np.abs(down.events.t[:16] - (0.5 * np.pi + 2 * np.pi * np.arange(16)))) < 1e-12


def test_mask_selects_crossings(get_kernel):
    """A mask p > 0 on q = 0 keeps exactly the rising crossings."""
    k = osc(get_kernel, "gl8")
    q0, p0 = k.hamiltonian.q[0], k.hamiltonian.p[0]
    masked = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(q0, mask=p0)])
    up = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(q0, direction=1)])
    assert masked.events.count == 16
    np.testing.assert_array_equal(masked.events.t, up.events.t)


def test_terminal_event_stops_on_the_surface(get_kernel):
    k = osc(get_kernel, "gl8")
    res = k.integrate(
        [1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(k.hamiltonian.q[0], direction=-1, terminal=True)]
    )
    assert res.status == "event" and res.event == 0 and res.events.count == 1
    assert abs(res.t_end - np.pi / 2) < 1e-13 and res.events.t[0] == res.t_end
    assert abs(res.q[0]) < 1e-14 and abs(res.p[0] + 1.0) < 1e-13
    assert res.steps == math.ceil((np.pi / 2) / 0.1)  # the crossing step counts


def test_terminal_after_transparent_in_time_order(get_kernel):
    """Two events: q = 0 (recorded) and q = -0.5 falling (terminal): the record
    holds the first zero, then the stop, in that order."""
    k = osc(get_kernel, "gl8")
    q0 = k.hamiltonian.q[0]
    res = k.integrate(
        [1.0],
        [0.0],
        0.1,
        1000,
        solver="fixed_point",
        events=[Event(q0 + 0.5, direction=-1, terminal=True, name="stop"), Event(q0, name="zero")],
    )
    assert res.events.count == 2 and list(res.events.index[:2]) == [1, 0]
    assert res.events.names == ("stop", "zero")
    np.testing.assert_allclose(res.events.t[:2], [np.pi / 2, 2 * np.pi / 3], atol=1e-12)
    t, q, p = res.events.select("stop")
    assert len(t) == 1 and abs(q[0, 0] + 0.5) < 1e-14


def test_non_terminal_events_leave_the_trajectory_unchanged(get_kernel):
    k = get_kernel("henon_heiles", "gl8")
    x = k.hamiltonian.q[0]
    q0, p0 = np.array([[0.0, 0.1], [0.0, -0.2]]), np.array([[0.3, 0.0], [0.25, 0.1]])
    a = k.integrate(q0, p0, 0.1, 3000, solver="fixed_point", save_every=100)
    b = k.integrate(q0, p0, 0.1, 3000, solver="fixed_point", save_every=100, events=[Event(x)])
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.q_traj, a.q_traj, rtol=0, atol=1e-12)
    assert np.all(b.events.count > 10)


def test_capacity_overflow_counts_everything(get_kernel):
    k = osc(get_kernel, "gl8")
    res = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", events=[Event(k.hamiltonian.q[0])], max_events=5)
    assert res.events.count == 32 and res.events.capacity == 5 and res.events.overflow
    assert np.max(np.abs(res.events.t - (np.pi / 2 + np.pi * np.arange(5)))) < 1e-12


def test_string_events_and_per_trajectory_parameters(get_kernel):
    """omega per trajectory: q = cos(omega t) first vanishes at pi / (2 omega)."""
    k = osc(get_kernel, "gl8")
    w = np.array([0.5, 1.0, 2.0])
    res = k.integrate(
        np.ones((3, 1)),
        np.zeros((3, 1)),
        0.01,
        400,
        solver="fixed_point",
        params={"omega": w},
        events=[Event("q0", direction=-1, terminal=True)],
    )
    assert list(res.status) == ["event"] * 3
    np.testing.assert_allclose(res.t_end, np.pi / (2 * w), rtol=0, atol=1e-12)


def test_backward_integration_finds_earlier_crossings(get_kernel):
    k = osc(get_kernel, "gl8")
    res = k.integrate([1.0], [0.0], -0.1, 100, solver="fixed_point", events=[Event(k.hamiltonian.q[0])])
    n = res.events.count
    assert n == 3
    np.testing.assert_allclose(res.events.t[:n], -(np.pi / 2 + np.pi * np.arange(n)), atol=1e-12)


def test_start_on_the_surface_is_not_a_crossing(get_kernel):
    k = osc(get_kernel, "gl8")
    res = k.integrate([0.0], [1.0], 0.1, 40, solver="fixed_point", events=[Event(k.hamiltonian.q[0])])
    np.testing.assert_allclose(res.events.t[: res.events.count], [np.pi], atol=1e-12)


def test_kepler_pericentre_passages(get_kernel):
    """e = 0.5, a = 1, mu = 1: period 2 pi. From the pericentre r = 0.5, the
    radial velocity x px + y py rises through 0 at every passage, t = 2 pi k,
    where r = a (1 - e)."""
    k = get_kernel("kepler", "gl8")
    x, y = k.hamiltonian.q
    px, py = k.hamiltonian.p
    res = k.integrate(
        [0.5, 0.0],
        [0.0, math.sqrt(3.0)],
        dt=2 * np.pi / 400,
        steps=3900,
        solver="fixed_point",
        events=[Event(x * px + y * py, direction=1, name="pericentre")],
    )
    n = res.events.count
    assert n == 9  # 9.75 periods; the start itself is not a crossing
    np.testing.assert_allclose(res.events.t[:n], 2 * np.pi * np.arange(1, n + 1), rtol=0, atol=1e-9)
    r = np.hypot(res.events.q[:n, 0], res.events.q[:n, 1])
    np.testing.assert_allclose(r, 0.5, rtol=0, atol=1e-10)


def test_bad_events_are_refused(get_kernel):
    k = osc(get_kernel, "gl8")
    q0 = k.hamiltonian.q[0]
    with pytest.raises(InputError, match="direction"):
        Event(q0, direction=2)
    with pytest.raises(InputError, match="terminal"):
        Event(q0, terminal="yes")
    with pytest.raises(InputError, match="sympy expression or a string"):
        Event([q0])
    with pytest.raises(symgen.UnsupportedFunctionError, match="not coordinates"):
        k.integrate([1.0], [0.0], 0.1, 10, events=[Event(sp.Symbol("zz"))])
    with pytest.raises(InputError, match="not allowed|unknown name"):
        k.integrate([1.0], [0.0], 0.1, 10, events=[Event("__import__('os').system('true')")])
    with pytest.raises(InputError, match="max_events"):
        k.integrate([1.0], [0.0], 0.1, 10, events=[Event(q0)], max_events=-1)
    with pytest.raises(InputError, match="dt"):
        k.integrate([1.0], [0.0], 0.0, 10, events=[Event(q0)])
    with pytest.raises(InputError, match="omega"):
        k.integrate(np.ones((2, 1)), np.zeros((2, 1)), 0.1, 10, params={"omega": [1.0, 2.0, 3.0]}, events=[Event(q0)])
    with pytest.raises(InputError, match="empty"):
        k.integrate([1.0], [0.0], 0.1, 10, events=[])


# --- events in the engine: packets, t0, t_eval, backward --------------------------------


def _records_equal(a, b):
    """The event records and outcomes of two runs: identical counts, the same
    crossings to round-off."""
    for f in ("count", "index", "direction"):
        np.testing.assert_array_equal(getattr(a.events, f), getattr(b.events, f))
    for f in ("t", "q", "p"):
        np.testing.assert_allclose(getattr(a.events, f), getattr(b.events, f), rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.event, b.event)
    np.testing.assert_allclose(a.t_end, b.t_end, rtol=1e-15, atol=0)
    for f in ("gradient_evaluations", "newton_iterations", "steps"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    np.testing.assert_allclose(a.q, b.q, rtol=1e-14, atol=1e-15)
    if a.t is not None:
        np.testing.assert_allclose(a.q_traj, b.q_traj, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(a.p_traj, b.p_traj, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("scheme,solver", [("gl8", "fixed_point"), ("kl6", "newton"), ("rk4", "newton")])
def test_events_in_packets_equal_one_trajectory_at_a_time(get_kernel, scheme, solver):
    """13 Henon-Heiles orbits (a partial last packet, lane refill), a transparent
    section and a terminal event that ends some orbits and not others, with t0
    and output times: each lane locates its own crossings, and the record, the
    outputs and the counts are those of one trajectory at a time."""
    k = get_kernel("henon_heiles", scheme)
    x, y = k.hamiltonian.q
    n = 13
    yy = np.linspace(-0.25, 0.4, n)
    px = np.sqrt(2 * (1 / 8 - (yy**2 / 2 - yy**3 / 3)))
    q0, p0 = np.stack([np.zeros(n), yy], 1), np.stack([px, np.zeros(n)], 1)
    ev = [Event(x, direction=1, name="section"), Event(y - 0.45, direction=1, terminal=True, name="high")]
    kw = dict(solver=solver, threads=1, events=ev, t0=2.0, t_eval=np.linspace(2.0, 152.0, 41), max_events=100)
    a = k.integrate(q0, p0, 0.05, 3000, packets=True, **kw)
    b = k.integrate(q0, p0, 0.05, 3000, packets=False, **kw)
    assert a.info["packets"] and not b.info["packets"]
    _records_equal(a, b)
    stopped = a.status == "event"
    assert 0 < stopped.sum() < n and np.all(a.event[stopped] == 1) and np.all(a.event[~stopped] == -1)
    assert np.all(a.events.count[~stopped] > 10)
    np.testing.assert_allclose(a.t_end[~stopped], 152.0, rtol=0, atol=1e-12)
    # an orbit ended by the terminal event: its last record is the stop, on y = 0.45
    i = int(np.argmax(stopped))
    last = a.events.count[i] - 1
    assert a.events.index[i, last] == 1 and a.events.t[i, last] == a.t_end[i]
    assert abs(a.q[i, 1] - 0.45) < 1e-13
    # outputs after the stop are not written, those before are
    after = a.t > a.t_end[i]
    assert np.all(np.isnan(a.q_traj[i, after])) and np.all(np.isfinite(a.q_traj[i, ~after]))


def test_events_with_t0_and_t_eval_in_one_run(get_kernel):
    """q = cos(t - t0): the crossings at t0 + pi/2 + k pi and the states at the
    requested times, both from one run, against the exact solution."""
    k = osc(get_kernel, "gl8")
    t0 = 3.0
    te = np.linspace(t0, t0 + 100.0, 57)
    res = k.integrate(
        [1.0], [0.0], 0.1, 1000, solver="fixed_point", t0=t0, t_eval=te, events=[Event(k.hamiltonian.q[0])]
    )
    n = res.events.count
    assert n == 32
    np.testing.assert_allclose(res.events.t[:n], t0 + np.pi / 2 + np.pi * np.arange(n), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.t, te)
    np.testing.assert_allclose(res.q_traj[:, 0], np.cos(te - t0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.p_traj[:, 0], -np.sin(te - t0), rtol=0, atol=1e-12)
    # the outputs are those of the same run without events
    plain = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point", t0=t0, t_eval=te)
    np.testing.assert_allclose(res.q_traj, plain.q_traj, rtol=0, atol=1e-15)


def test_terminal_event_inside_a_step_with_output_times(get_kernel):
    """A terminal crossing between two output times of the same step: the
    earlier output is written, the later one is not."""
    k = osc(get_kernel, "gl8")
    dt = 0.1
    k0 = int(np.pi / 2 / dt)  # the step that holds pi/2
    te = np.array([0.0, (k0 + 0.05) * dt, (k0 + 0.95) * dt, 2.0])
    assert te[1] < np.pi / 2 < te[2]
    res = k.integrate(
        [1.0],
        [0.0],
        dt,
        100,
        solver="fixed_point",
        t_eval=te,
        events=[Event(k.hamiltonian.q[0], direction=-1, terminal=True)],
    )
    assert res.status == "event" and abs(res.t_end - np.pi / 2) < 1e-13
    assert np.all(np.isfinite(res.q_traj[:2])) and np.all(np.isnan(res.q_traj[2:]))
    assert abs(res.q_traj[1, 0] - np.cos(te[1])) < 1e-13


@pytest.mark.parametrize("packets", [False, True])
def test_backward_events_from_t0(get_kernel, packets):
    """Backward from t0 = 5 with omega per trajectory: q = cos(w (t - 5)) vanishes
    at t = 5 - (pi/2 + k pi) / w; a falling crossing backward in time is where
    q rises forward (and the other way round)."""
    k = osc(get_kernel, "gl8")
    w = np.array([0.5, 1.0, 1.5, 2.0, 3.0])
    res = k.integrate(
        np.ones((5, 1)),
        np.zeros((5, 1)),
        -0.05,
        400,
        solver="fixed_point",
        t0=5.0,
        params={"omega": w},
        packets=packets,
        events=[Event(k.hamiltonian.q[0])],
    )
    assert res.info["packets"] == packets
    for i, wi in enumerate(w):
        n = res.events.count[i]
        assert n == int((20 * wi - np.pi / 2) // np.pi) + 1
        exact = 5.0 - (np.pi / 2 + np.pi * np.arange(n)) / wi
        np.testing.assert_allclose(res.events.t[i, :n], exact, rtol=0, atol=1e-11)
        # backward, q = cos(w (t - 5)) first falls through 0 (as t decreases)
        assert np.all(res.events.direction[i, :n] == np.where(np.arange(n) % 2 == 0, -1, 1))


def test_kepler_pericentres_of_an_ensemble_in_packets(get_kernel):
    """Eccentricities 0.1 ... 0.7 in one call (packets): every orbit has period
    2 pi; its pericentre passages are at 2 pi k, where r = 1 - e."""
    k = get_kernel("kepler", "gl8")
    x, y = k.hamiltonian.q
    px, py = k.hamiltonian.p
    e = np.array([0.1, 0.3, 0.5, 0.6, 0.7])
    q0 = np.stack([1 - e, np.zeros(5)], 1)
    p0 = np.stack([np.zeros(5), np.sqrt((1 + e) / (1 - e))], 1)
    kw = dict(solver="fixed_point", events=[Event(x * px + y * py, direction=1)], threads=1)
    res = k.integrate(q0, p0, 2 * np.pi / 1000, 5500, packets=True, **kw)
    assert res.info["packets"] and np.all(res.events.count == 5)
    for i in range(5):
        np.testing.assert_allclose(res.events.t[i, :5], 2 * np.pi * np.arange(1, 6), rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.hypot(*res.events.q[i, :5].T), 1 - e[i], rtol=0, atol=1e-10)
    _records_equal(res, k.integrate(q0, p0, 2 * np.pi / 1000, 5500, packets=False, **kw))


def test_events_on_two_threads_and_newton_packets(get_kernel):
    """The record does not depend on the threads nor, for Newton's method, on
    packets=True: each trajectory's crossings are its own."""
    k = get_kernel("henon_heiles", "gl4")
    x = k.hamiltonian.q[0]
    n = 11
    yy = np.linspace(-0.2, 0.35, n)
    px = np.sqrt(2 * (1 / 8 - (yy**2 / 2 - yy**3 / 3)))
    q0, p0 = np.stack([np.zeros(n), yy], 1), np.stack([px, np.zeros(n)], 1)
    kw = dict(events=[Event(x, direction=1)], max_events=100, save_every=50)
    ref = k.integrate(q0, p0, 0.05, 2000, solver="newton", packets=False, threads=1, **kw)
    assert np.all(ref.events.count > 10)
    _records_equal(k.integrate(q0, p0, 0.05, 2000, solver="newton", packets=True, threads=1, **kw), ref)
    _records_equal(k.integrate(q0, p0, 0.05, 2000, solver="newton", packets=True, threads=2, **kw), ref)
    a = k.integrate(q0, p0, 0.05, 2000, solver="fixed_point", packets=True, threads=2, **kw)
    _records_equal(a, k.integrate(q0, p0, 0.05, 2000, solver="fixed_point", packets=False, threads=1, **kw))


def test_an_event_call_without_newton_compiles_no_hessians():
    """The kernel holding a call's events has Hessian code only if the call's solver
    needs it; one with Hessians then serves both kinds of call, and all find the
    same harmonic zero crossings, near t = pi/2 + k pi."""
    k = symgen.compile(symgen.models.harmonic(), "gl2")  # Newton by default: Hessians
    x = k.hamiltonian.q[0]
    ev = [Event(x, direction=0, name="zero")]
    fixed = k.integrate([1.0], [0.0], 0.01, 700, solver="fixed_point", newton_tol=1e-13, events=ev)
    assert [h for (_, h) in k._event_kernels] == [False]
    assert not next(iter(k._event_kernels.values())).hessian
    newton = k.integrate([1.0], [0.0], 0.01, 700, solver="newton", events=ev)
    assert sorted(h for (_, h) in k._event_kernels) == [False, True]
    again = k.integrate([1.0], [0.0], 0.01, 700, solver="fixed_point", newton_tol=1e-13, events=ev)
    assert len(k._event_kernels) == 2  # the Hessian kernel serves the fixed-point call
    for r in (fixed, newton, again):  # gl2's phase error at dt = 0.01: 1e-5 by t = 3 pi / 2
        assert r.events.count == 2
        np.testing.assert_allclose(r.events.t[:2], [np.pi / 2, 1.5 * np.pi], rtol=0, atol=1e-4)
    np.testing.assert_allclose(newton.events.t[:2], fixed.events.t[:2], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(again.events.t, fixed.events.t)
