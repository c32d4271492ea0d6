"""Ensemble throughput of Kernel.integrate: SIMD packets against one trajectory
at a time, on 1 and 2 threads, for an N-body Hamiltonian (a Sun and planets,
Cartesian coordinates, 3 dimensions) and Henon-Heiles. Medians of 5 runs,
measured side by side in one process.

    python benchmarks/ensembles.py           # 6 bodies (18 degrees of freedom), 512 trajectories
    python benchmarks/ensembles.py --quick   # CI smoke test: 3 bodies, 32 trajectories

Prints a markdown table: trajectory-steps per second and the packets' speed-up."""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import time

import numpy as np
import sympy as sp

import symgen
from symgen import models
from symgen.build import simd_width
from symgen.model.hamiltonian import Hamiltonian


def nbody(n_bodies: int) -> tuple[Hamiltonian, np.ndarray, np.ndarray]:
    """H = sum |p_i|^2 / (2 m_i) - sum_{i<j} m_i m_j / |x_i - x_j| (G = 1) for a
    unit Sun and planets of masses 1e-3 / i on near-circular orbits at radius
    1 + i / 2 (inclinations of a few degrees); returns (H, q0, p0)."""
    q = sp.symbols(f"x0:{3 * n_bodies}")
    p = sp.symbols(f"p0:{3 * n_bodies}")
    m = [1.0] + [1e-3 / i for i in range(1, n_bodies)]
    T = sum((p[3 * i] ** 2 + p[3 * i + 1] ** 2 + p[3 * i + 2] ** 2) / (2 * m[i]) for i in range(n_bodies))
    V = 0
    for i in range(n_bodies):
        for j in range(i + 1, n_bodies):
            V -= m[i] * m[j] / sp.sqrt(sum((q[3 * i + k] - q[3 * j + k]) ** 2 for k in range(3)))
    q0, p0 = np.zeros(3 * n_bodies), np.zeros(3 * n_bodies)
    for i in range(1, n_bodies):
        r, inc = 1.0 + 0.5 * i, 0.03 * i
        phase = 2.1 * i
        v = np.sqrt(1.0 / r)
        q0[3 * i : 3 * i + 3] = r * np.array([np.cos(phase), np.sin(phase) * np.cos(inc), np.sin(phase) * np.sin(inc)])
        p0[3 * i : 3 * i + 3] = (
            m[i] * v * np.array([-np.sin(phase), np.cos(phase) * np.cos(inc), np.cos(phase) * np.sin(inc)])
        )
    return Hamiltonian(T + V, q, p, name=f"nbody{n_bodies}"), q0, p0


def ensemble(q0, p0, n, scale, seed=1):
    """n copies of (q0, p0) perturbed by a relative `scale` (the Sun's state kept)."""
    rng = np.random.default_rng(seed)
    q = q0 * (1 + scale * rng.standard_normal((n, q0.size)))
    p = p0 * (1 + scale * rng.standard_normal((n, p0.size)))
    return q, p


def median_seconds(call, repeats):
    call()  # warm-up (threads, caches)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        call()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=os.path.dirname(os.path.abspath(__file__)),
        ).stdout.strip()
    except OSError:
        commit = "?"
    return f"{cpu}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d', time.gmtime())}, commit {commit or '?'}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, one repeat (CI smoke test)")
    ap.add_argument("--bodies", type=int, default=6)
    ap.add_argument("--trajectories", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    bodies, n, repeats = (3, 32, 1) if args.quick else (args.bodies, args.trajectories, args.repeats)
    ham, q0, p0 = nbody(bodies)
    qn, pn = ensemble(q0, p0, n, 1e-6)
    qh, ph = ensemble(np.array([0.1, -0.05]), np.array([0.25, 0.15]), n, 0.2)
    # (problem, H, q, p, scheme, solver, dt, steps)
    cases = [
        (f"N-body, {bodies} bodies", ham, qn, pn, "gl8", "fixed_point", 0.2, 100 if args.quick else 400),
        (f"N-body, {bodies} bodies", ham, qn, pn, "kl6", "newton", 0.05, 200 if args.quick else 1600),
        (f"N-body, {bodies} bodies", ham, qn, pn, "rk4", "newton", 0.02, 200 if args.quick else 2000),
        ("Henon-Heiles", models.henon_heiles(), qh, ph, "gl8", "fixed_point", 0.1, 500 if args.quick else 4000),
        ("Henon-Heiles", models.henon_heiles(), qh, ph, "kl6", "newton", 0.05, 500 if args.quick else 8000),
        ("Henon-Heiles", models.henon_heiles(), qh, ph, "rk4", "newton", 0.02, 500 if args.quick else 8000),
    ]
    print(
        f"Ensemble throughput of Kernel.integrate, {n} trajectories; {machine()}; "
        f"SIMD width {simd_width()} doubles; medians of {repeats}\n"
    )
    print("| problem | scheme | threads | one at a time (steps/s) | packets (steps/s) | packets / one |")
    print("|---|---|---|---|---|---|")
    for label, h, q, p, scheme, solver, dt, steps in cases:
        k = symgen.compile(h, scheme=scheme, hessian=False)
        for threads in (1, 2):
            rates = {}
            for packets in (False, True):
                kw = dict(solver=solver, threads=threads, packets=packets)
                sec = median_seconds(lambda: k.integrate(q, p, dt, steps, **kw), repeats)
                rates[packets] = n * steps / sec
            r1 = k.integrate(q, p, dt, steps, solver=solver, threads=1, packets=False)
            r2 = k.integrate(q, p, dt, steps, solver=solver, threads=threads, packets=True)
            same = np.array_equal(r1.q, r2.q) and np.array_equal(r1.evaluations, r2.evaluations)
            print(
                f"| {label} | {scheme} | {threads} | {rates[False]:.3g} | {rates[True]:.3g} | "
                f"{rates[True] / rates[False]:.2f}{'' if same else ' (results differ!)'} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
