"""A Poincare section of Henon-Heiles in one call, against a Python restart
loop that locates the same crossings by re-taking steps; and the example
script that plots it."""

import numpy as np
from helpers import PNG, run_example

from symgen import Event

E = 1.0 / 8


def start(y):
    px = np.sqrt(2 * (E - (y**2 / 2 - y**3 / 3)))
    return np.array([0.0, y]), np.array([px, 0.0])


def restart_loop(k, q0, p0, dt, steps):
    """The reference: every step's state (save_every=1); where x rises through
    0, bisect theta with real steps of theta dt from the step's start."""
    full = k.integrate(q0, p0, dt, steps, save_every=1, solver="fixed_point")
    xs = full.q_traj[:, 0]
    pts = []
    # the start lies on the section (x = 0): moving into x > 0 is not a crossing
    for i in np.nonzero((xs[:-1] <= 0) & (xs[1:] > 0))[0]:
        if i == 0 and xs[0] == 0:
            continue
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            r = k.integrate(full.q_traj[i], full.p_traj[i], mid * dt, 1, solver="fixed_point")
            if r.q[0] > 0:
                hi = mid
            else:
                lo = mid
            if hi - lo < 1e-15:
                break
        r = k.integrate(full.q_traj[i], full.p_traj[i], hi * dt, 1, solver="fixed_point")
        pts.append((i * dt + hi * dt, r.q[1], r.p[1]))
    return np.array(pts)


def test_section_in_one_call_matches_the_restart_loop(get_kernel):
    k = get_kernel("henon_heiles", "gl8")
    q0, p0 = start(0.1)
    dt, steps = 0.1, 2000
    res = k.integrate(
        q0, p0, dt, steps, solver="fixed_point", events=[Event(k.hamiltonian.q[0], direction=1)], max_events=100
    )
    n = res.events.count
    ref = restart_loop(k, q0, p0, dt, steps)
    assert n == len(ref) and n > 15
    ev = res.events
    assert np.max(np.abs(ev.q[:n, 0])) < 1e-12  # on the section
    assert np.all(ev.p[:n, 0] > 0)  # crossing upwards
    assert np.max(np.abs(k.energy(ev.q[:n], ev.p[:n]) - E)) < 1e-12
    np.testing.assert_allclose(ev.t[:n], ref[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev.q[:n, 1], ref[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev.p[:n, 1], ref[:, 2], rtol=0, atol=1e-12)


def test_section_of_an_ensemble_in_packets(get_kernel):
    """Nine orbits in one call on SIMD packets: each orbit's section is the
    one it has alone (same count, times and points to round-off), on the
    section and on the energy surface."""
    k = get_kernel("henon_heiles", "gl8")
    ys = np.linspace(-0.25, 0.4, 9)
    q0, p0 = map(np.array, zip(*(start(y) for y in ys)))
    ev = [Event(k.hamiltonian.q[0], direction=1)]
    kw = dict(solver="fixed_point", events=ev, max_events=200, threads=1)
    res = k.integrate(q0, p0, 0.1, 4000, packets=True, **kw)
    assert res.info["packets"]
    for i in (0, 4, 8):
        one = k.integrate(q0[i], p0[i], 0.1, 4000, packets=False, **kw)
        n = one.events.count
        assert res.events.count[i] == n and n > 30
        np.testing.assert_allclose(res.events.t[i, :n], one.events.t[:n], rtol=1e-15, atol=0)
        np.testing.assert_allclose(res.events.q[i, :n], one.events.q[:n], rtol=0, atol=1e-15)
        np.testing.assert_allclose(res.events.p[i, :n], one.events.p[:n], rtol=0, atol=1e-15)
    m = res.events.count
    assert np.all(m > 30)
    on = np.concatenate([res.events.q[i, : m[i], 0] for i in range(9)])
    assert np.max(np.abs(on)) < 1e-12
    qs = np.concatenate([res.events.q[i, : m[i]] for i in range(9)])
    ps = np.concatenate([res.events.p[i, : m[i]] for i in range(9)])
    assert np.max(np.abs(k.energy(qs, ps) - E)) < 1e-12


def test_poincare_example_runs(tmp_path):
    out = tmp_path / "section.png"
    stdout = run_example("poincare_henon_heiles.py", "--quick", "--out", out)
    assert out.read_bytes()[:8] == PNG
    assert "section points" in stdout
