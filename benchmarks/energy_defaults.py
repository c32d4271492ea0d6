"""Energy behaviour of the implicit schemes at integrate's default stopping rule
(newton_tol=None: iterate until the update stops shrinking at round-off) and at
a fixed newton_tol = 1e-14, over 1e6 steps: the largest relative energy error
and the growth exponent of its RMS over 4 trajectories (fitted over the last
two decades of time; a random walk, Brouwer's law, is 0.5; a drift is 1).

    python benchmarks/energy_defaults.py            # 1e6 steps
    python benchmarks/energy_defaults.py --quick    # 1e5 steps (CI smoke test)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import symgen
from symgen import models

# (model, scheme, dt, initial positions; momenta 0 for the pendulum)
CASES = [
    ("pendulum", "gl8", 0.1),
    ("henon_heiles", "gl8", 0.1),
    ("henon_heiles", "gl4", 0.002),
]


def starts(model):
    if model == "pendulum":
        return np.array([[0.7], [1.0], [1.3], [2.0]]), np.zeros((4, 1))
    q = np.array([[0.1, 0.05], [0.05, 0.1], [0.12, -0.03], [0.0, 0.15]])
    p = np.array([[0.2, -0.1], [0.15, 0.2], [-0.2, 0.1], [0.25, 0.0]])
    return q, p


def growth(k, q0, p0, dt, steps, solver, tol):
    t0 = time.perf_counter()
    r = k.integrate(q0, p0, dt, steps, save_every=steps // 1000, solver=solver, newton_tol=tol, threads=1)
    sec = time.perf_counter() - t0
    E = np.array([k.energy(r.q_traj[i], r.p_traj[i]) for i in range(len(q0))])
    dE = np.abs(E - E[:, :1]) / np.abs(E[:, :1])
    t, rms = r.t[1:], np.sqrt(np.mean(dE[:, 1:] ** 2, axis=0))
    late = t >= t[-1] / 100
    slope = np.polyfit(np.log(t[late]), np.log(rms[late]), 1)[0]
    return dE.max(), slope, r.evaluations.mean() / steps, sec


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    steps = 10**5 if args.quick else 10**6
    print(f"{steps} steps, 4 trajectories per row\n")
    print("| H | scheme, dt | solver | newton_tol | max dE/E | RMS growth exponent | evaluations/step | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for model, scheme, dt in CASES:
        k = symgen.compile(models.BUILTIN[model](), scheme=scheme)
        q0, p0 = starts(model)
        for solver in ("fixed_point", "newton"):
            for tol in (None, 1e-14):
                worst, slope, evals, sec = growth(k, q0, p0, dt, steps, solver, tol)
                print(
                    f"| {model} | {scheme}, {dt} | {solver} | {tol} | {worst:.2g} | {slope:.2f} | "
                    f"{evals:.1f} | {sec:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
