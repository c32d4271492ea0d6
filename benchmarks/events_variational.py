"""Costs of events and of the variational equations, measured side by side in
one process (medians of repeated runs, one thread):

  * a Henon-Heiles Poincare section (x = 0, px > 0) in one integrate call with
    events, against the same integrate call without events, both on SIMD
    packets (the default) and one trajectory at a time, and against a Python
    restart loop (every step's state saved, each crossing bisected with real
    steps from Python);
  * integrate against variational (Lyapunov + MEGNO only, and with the full
    state-transition matrix), per step, for gl8, kl6 and s4-sym.

    python benchmarks/events_variational.py [--quick]
"""

import argparse
import statistics
import time

import numpy as np

import symgen
from symgen import Event

E = 1.0 / 8


def timed(f, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def starts(n):
    y = np.linspace(-0.25, 0.4, n)
    px = np.sqrt(2 * (E - (y**2 / 2 - y**3 / 3)))
    return np.stack([np.zeros(n), y], 1), np.stack([px, np.zeros(n)], 1)


def restart_loop(k, q0, p0, dt, steps):
    pts = 0
    for i in range(len(q0)):
        full = k.integrate(q0[i], p0[i], dt, steps, save_every=1, solver="fixed_point", threads=1)
        xs = full.q_traj[:, 0]
        for j in np.nonzero((xs[:-1] <= 0) & (xs[1:] > 0))[0]:
            if j == 0 and xs[0] == 0:
                continue
            lo, hi = 0.0, 1.0
            while hi - lo > 1e-15:
                mid = 0.5 * (lo + hi)
                r = k.integrate(full.q_traj[j], full.p_traj[j], mid * dt, 1, solver="fixed_point", threads=1)
                lo, hi = (lo, mid) if r.q[0] > 0 else (mid, hi)
            pts += 1
    return pts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 5
    ham = symgen.models.henon_heiles()
    x = ham.q[0]
    k = symgen.compile(ham, "gl8")
    n, steps, dt = (4, 2000, 0.1) if args.quick else (16, 20000, 0.1)
    q0, p0 = starts(n)
    ev = [Event(x, direction=1)]
    k.integrate(q0, p0, dt, 10, solver="fixed_point", events=ev)  # build the event kernel first
    run = lambda packets, events: k.integrate(
        q0, p0, dt, steps, solver="fixed_point", threads=1, packets=packets, events=events, max_events=steps
    )
    t_one, _ = timed(lambda: run(False, None), repeat)
    t_one_ev, r1 = timed(lambda: run(False, ev), repeat)
    t_plain, _ = timed(lambda: run(True, None), repeat)
    t_ev, r = timed(lambda: run(True, ev), repeat)
    pts = int(r.events.count.sum())
    assert np.array_equal(r.events.count, r1.events.count)
    dtimes = np.nanmax(np.abs(r.events.t - r1.events.t))
    nr = min(n, 2) if args.quick else 4
    t_loop, pts_loop = timed(lambda: restart_loop(k, q0[:nr], p0[:nr], dt, steps), 1)
    print(f"Poincare section, gl8 fixed point, dt {dt}, {n} orbits x {steps} steps, {pts} section points:")
    print(f"  one at a time, without events          {t_one:8.3f} s")
    print(
        f"  one at a time, with the section        {t_one_ev:8.3f} s  ({t_one_ev / t_one:.2f}x; "
        f"{(t_one_ev - t_one) / pts * 1e6:.1f} us per located crossing)"
    )
    print(f"  packets, without events                {t_plain:8.3f} s")
    print(
        f"  packets, with the section              {t_ev:8.3f} s  ({t_ev / t_plain:.2f}x; "
        f"{(t_ev - t_plain) / pts * 1e6:.1f} us per located crossing)"
    )
    print(
        f"  packets / one at a time, with events:  {t_one_ev / t_ev:.2f}x "
        f"(the same {pts} crossings, times within {dtimes:.1e})"
    )
    print(
        f"  Python restart loop ({nr} orbits) {t_loop:8.3f} s  ({t_loop / nr / (t_ev / n):.0f}x the one-call time "
        f"per orbit, {pts_loop} points)"
    )
    print()
    print(f"variational equations, Henon-Heiles, {n} orbits x {steps} steps, median of {repeat}:")
    for scheme, solver in (("gl8", "fixed_point"), ("kl6", "newton"), ("s4-sym", "newton")):
        kk = symgen.compile(ham, scheme)
        t_i, _ = timed(lambda: kk.integrate(q0, p0, dt, steps, solver=solver, threads=1), repeat)
        t_l, _ = timed(lambda: kk.variational(q0, p0, dt, steps, solver=solver, threads=1, stm=False), repeat)
        t_m, _ = timed(lambda: kk.variational(q0, p0, dt, steps, solver=solver, threads=1), repeat)
        per = 1e9 / (n * steps)
        print(
            f"  {scheme}: integrate {t_i * per:7.0f} ns/step, Lyapunov+MEGNO {t_l * per:7.0f} ns/step "
            f"({t_l / t_i:.2f}x), with the STM {t_m * per:7.0f} ns/step ({t_m / t_i:.2f}x)"
        )


if __name__ == "__main__":
    main()
