"""An ensemble over a parameter in one call: Henon-Heiles orbits from one
initial state for 64 values of the coupling lam, integrated together in SIMD
packets, with the states at requested times.

    python examples/ensemble_params.py

Prints, per value of lam, the energy error at the end (iterating to round-off,
the default, keeps it at round-off level) and how far the orbit got from its
start; returns the result for tests/test_examples.py."""

import numpy as np

import symgen
from symgen import models


def main(n=64, steps=2000, dt=0.05, verbose=True):
    kernel = symgen.compile(models.henon_heiles(), scheme="gl8", hessian=False)
    lam = np.linspace(0.0, 1.2, n)  # one value per trajectory
    q0 = np.tile([0.1, -0.05], (n, 1))  # the same start for all
    p0 = np.tile([0.25, 0.15], (n, 1))
    t_eval = np.linspace(0.0, steps * dt, 11)  # states at these times
    r = kernel.integrate(q0, p0, dt, steps, params={"lam": lam}, solver="fixed_point", t_eval=t_eval)
    e0 = np.array([kernel.energy(q0[i], p0[i], params={"lam": lam[i]}) for i in range(n)])
    e1 = np.array([kernel.energy(r.q[i], r.p[i], params={"lam": lam[i]}) for i in range(n)])
    if verbose:
        print(f"{n} trajectories x {steps} steps, packets: {r.info['packets']}")
        print("   lam   |dE/E| at the end   distance from the start at t = 50")
        for i in range(0, n, n // 8):
            d = np.hypot(*(r.q_traj[i, 5] - q0[i]))
            print(f"  {lam[i]:5.2f}   {abs(e1[i] / e0[i] - 1):.1e}             {d:.4f}")
    return r, lam, e0, e1


if __name__ == "__main__":
    main()
