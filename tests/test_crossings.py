"""Objects a ray can cross (Kernel.trace): masks, transparent and opaque
objects, every crossing recorded, on the SIMD packet path and one ray at a
time. The rays are orbits of the 3-D harmonic oscillator, q(s) = q0 cos s +
p0 sin s, whose crossings of the plane z = 0 are known exactly."""

import numpy as np
import pytest

import symgen
from symgen import Event
from symgen.errors import InputError

R_IN, R_OUT = 0.5, 1.5


@pytest.fixture(scope="module")
def disk_kernel(get_ham):
    ham = get_ham("harmonic", dim=3)
    x, y, z = ham.q
    r2 = x**2 + y**2
    events = [
        Event(z, mask=(r2 - R_IN**2) * (R_OUT**2 - r2), name="disk"),
        Event(x**2 + y**2 + z**2 - 0.01, direction=-1, terminal=True, name="core"),
    ]
    return symgen.compile(ham, "gl8", events=events, hessian=False)


def rays(n, seed=1):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-1.5, 1.5, (n, 3))
    p0 = rng.uniform(-1.0, 1.0, (n, 3))
    return q0, p0


def exact_disk_crossings(q0, p0, s_max):
    """Times in (0, s_max] where z = 0 and R_IN < r < R_OUT, in order."""
    z0, pz = q0[2], p0[2]
    s = np.arctan2(-z0, pz) % np.pi
    s = s if s > 0 else np.pi
    out = []
    while s <= s_max:
        q = q0 * np.cos(s) + p0 * np.sin(s)
        r = np.hypot(q[0], q[1])
        if R_IN < r < R_OUT:
            out.append(s)
        s += np.pi
    return np.array(out)


def ends_in_core(q0, p0, s_max):
    """Does the orbit reach |q| = 0.1 before s_max? (|q|^2 = A + B cos 2s + C sin 2s)"""
    s = np.linspace(0, s_max, 200001)
    q = np.outer(np.cos(s), q0) + np.outer(np.sin(s), p0)
    return np.min(np.sum(q**2, axis=1)) < 0.0101


@pytest.mark.parametrize("packets", [True, False])
def test_every_masked_crossing_is_recorded_at_its_exact_parameter(disk_kernel, packets):
    q0, p0 = rays(40)
    dt, max_steps = 0.05, 400  # s up to 20: about 6 crossings of z = 0 per ray
    res = disk_kernel.trace(q0, p0, dt, max_steps, solver="fixed_point", packets=packets, max_crossings=16)
    ev = res.events
    checked = 0
    for i in range(len(q0)):
        if ends_in_core(q0[i], p0[i], dt * max_steps):
            continue  # the opaque core ends it: checked below
        assert res.status[i] == "max_steps"
        exact = exact_disk_crossings(q0[i], p0[i], dt * max_steps)
        n = ev.count[i]
        assert n == len(exact), (i, n, exact)
        np.testing.assert_allclose(ev.t[i, :n], exact, rtol=0, atol=1e-11)
        assert np.all(ev.index[i, :n] == 0)
        if n == 0:
            continue
        assert np.max(np.abs(ev.q[i, :n, 2])) < 1e-13
        r = np.hypot(ev.q[i, :n, 0], ev.q[i, :n, 1])
        assert np.all((r > R_IN) & (r < R_OUT))
        # the direction is the sign of dz/ds = p_z at the crossing
        np.testing.assert_array_equal(ev.direction[i, :n], np.sign(ev.p[i, :n, 2]))
        checked += 1
    assert checked > 15


def test_packets_and_one_ray_at_a_time_record_the_same(disk_kernel):
    q0, p0 = rays(64, seed=2)
    a = disk_kernel.trace(q0, p0, 0.05, 400, solver="fixed_point", packets=True, max_crossings=16)
    b = disk_kernel.trace(q0, p0, 0.05, 400, solver="fixed_point", packets=False, max_crossings=16)
    np.testing.assert_array_equal(a.events.count, b.events.count)
    np.testing.assert_array_equal(a.events.index, b.events.index)
    np.testing.assert_allclose(a.events.t, b.events.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.events.q, b.events.q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.info["event"], b.info["event"])


@pytest.mark.parametrize("packets", [True, False])
def test_opaque_disk_stops_the_ray_at_the_first_masked_crossing(disk_kernel, packets):
    q0, p0 = rays(40, seed=3)
    dt, max_steps = 0.05, 400
    see = disk_kernel.trace(q0, p0, dt, max_steps, solver="fixed_point", packets=packets, max_crossings=16)
    stop = disk_kernel.trace(
        q0, p0, dt, max_steps, solver="fixed_point", packets=packets, max_crossings=16, terminal=[True, True]
    )
    for i in range(len(q0)):
        first = see.events.t[i, 0]
        if see.events.count[i] and see.events.index[i, 0] == 0:
            assert stop.status[i] == "event" and stop.info["event"][i] == 0
            assert stop.events.count[i] == 1 and stop.events.t[i, 0] == pytest.approx(first, abs=1e-12)
            np.testing.assert_allclose(stop.q[i], see.events.q[i, 0], rtol=0, atol=1e-12)
        else:
            assert stop.status[i] == see.status[i]


def test_core_is_opaque_and_counts_stay_without_capacity(disk_kernel):
    """A ray through the origin (p0 parallel to q0) reaches the core at s = atan(|q0|/...)."""
    q0 = np.array([[1.0, 0.0, 0.0]])
    p0 = np.array([[-1.0, 0.0, 0.0]])  # q(s) = (cos s - sin s, 0, 0): |q| = 0.1 at cos s - sin s = 0.1
    res = disk_kernel.trace(q0, p0, 0.05, 400, solver="fixed_point")
    s_exact = np.pi / 4 - np.arcsin(0.1 / np.sqrt(2))
    assert res.status[0] == "event" and res.info["event"][0] == 1
    assert res.events.capacity == 0 and res.events.count[0] == 1  # counted, not stored
    assert abs(np.linalg.norm(res.q[0]) - 0.1) < 1e-13
    # the crossing's parameter: recorded with capacity
    res = disk_kernel.trace(q0, p0, 0.05, 400, solver="fixed_point", max_crossings=2)
    assert abs(res.events.t[0, 0] - s_exact) < 1e-12


def test_trace_overrides_are_checked(disk_kernel):
    q0, p0 = rays(2)
    with pytest.raises(InputError, match="terminal"):
        disk_kernel.trace(q0, p0, 0.05, 10, solver="fixed_point", terminal=[True])
    with pytest.raises(InputError, match="direction"):
        disk_kernel.trace(q0, p0, 0.05, 10, solver="fixed_point", direction=[0, 3])
    with pytest.raises(InputError, match="max_crossings"):
        disk_kernel.trace(q0, p0, 0.05, 10, solver="fixed_point", max_crossings=-2)
