"""Newton's method in SIMD packets against one trajectory at a time, for the
Gauss-Legendre schemes (solver="newton"): time per trajectory-step, side by
side in one process (medians, one thread), at d = 2 (Henon-Heiles) and for
N-body problems of 2, 3, 4 and 6 bodies (d = 6, 9, 12, 18). Both paths give
the same numbers and counts (tests/test_engine.py); this measures whether the
packets pay, which decides Scheme.packets("newton").

    python benchmarks/newton_packets.py [--quick]
"""

from __future__ import annotations

import argparse

import numpy as np
from ensembles import ensemble, nbody  # benchmarks/ensembles.py (the script's directory)

import symgen
from symgen import models
from symgen.tools.timing import median_time


def timed(f, repeat):
    return median_time(f, repeat)[0]


def problems(quick):
    hh = models.henon_heiles()
    rng = np.random.default_rng(0)
    yield "Henon-Heiles", hh, 0.1 * rng.standard_normal((64, 2)), 0.2 * rng.standard_normal((64, 2)), 0.05
    for nb in (2, 3) if quick else (2, 3, 4, 6):
        ham, q0, p0 = nbody(nb)
        q, p = ensemble(q0, p0, 64, 1e-6)
        yield f"N-body, {nb} bodies", ham, q, p, 0.05


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 5
    schemes = ("gl4",) if args.quick else ("gl4", "gl8")
    print("| problem | d | scheme | one at a time (us per trajectory-step) | packets | packets / one |")
    print("|---|---|---|---|---|---|")
    for name, ham, q, p, dt in problems(args.quick):
        for scheme in schemes:
            k = symgen.compile(ham, scheme)
            steps = max(10, int(2e5 / (q.shape[0] * ham.dim**2)))
            n = q.shape[0] if not args.quick else 16
            kw = dict(solver="newton", threads=1)
            a = k.integrate(q[:n], p[:n], dt, steps, packets=True, **kw)
            b = k.integrate(q[:n], p[:n], dt, steps, packets=False, **kw)
            assert np.array_equal(a.evaluations, b.evaluations) and np.allclose(a.q, b.q, rtol=1e-10, atol=1e-15)
            t_one = timed(lambda: k.integrate(q[:n], p[:n], dt, steps, packets=False, **kw), repeat)
            t_pack = timed(lambda: k.integrate(q[:n], p[:n], dt, steps, packets=True, **kw), repeat)
            per = 1e6 / (n * steps)
            print(
                f"| {name} | {ham.dim} | {scheme} | {t_one * per:.2f} | {t_pack * per:.2f} | {t_one / t_pack:.2f}x |",
                flush=True,
            )


if __name__ == "__main__":
    main()
