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


@pytest.mark.parametrize("scheme,order", [("sv", 2), ("rk4", 4)])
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
