"""Why integrate's output times are real steps and not the collocation
polynomial: on the harmonic oscillator (exact solution known), the error at
an output time inside a step, for Gauss-Legendre with s stages,
  - of the step's collocation polynomial u(theta) (computed here with numpy from
    the exact stage solution of the linear problem): order s + 1,
  - of integrate(t_eval=...), a real step of theta dt from the step's start
    (templates/sg_engine.h): order 2s, the order of the scheme.

    python benchmarks/dense_output.py [--quick]
"""

from __future__ import annotations

import argparse

import numpy as np

import symgen
from symgen import models
from symgen.integrators.registry import get
from symgen.integrators.scheme import value

J = np.array([[0.0, 1.0], [-1.0, 0.0]])  # y = (q, p), y' = J y for H = (q^2 + p^2) / 2


def polynomial_error(s, dt, theta, t_end, y0):
    """Error of the collocation polynomial at theta inside the last step before t_end."""
    co = get(f"gl{2 * s}").coefficients
    A = np.array([[float(value(v)) for v in row] for row in co["a"]])
    b = np.array([float(value(v)) for v in co["b"]])
    c = np.array([float(value(v)) for v in co["c"]])
    n = int(round(t_end / dt))
    y = y0.copy()
    M = np.eye(2 * s) - dt * np.kron(A, J)
    for _ in range(n - 1):  # the steps before the last one
        Z = np.linalg.solve(M, dt * np.kron(A, J) @ np.tile(y, s)).reshape(s, 2)  # Z_i = h sum a_ij J (y + Z_j)
        y = y + dt * sum(b[i] * J @ (y + Z[i]) for i in range(s))
    Z = np.linalg.solve(M, dt * np.kron(A, J) @ np.tile(y, s)).reshape(s, 2)
    # u(theta) = y + sum_j L_j(theta) Z_j, L_j the basis on {0, c_1..c_s}, zero at 0
    L = [theta / c[j] * np.prod([(theta - c[m]) / (c[j] - c[m]) for m in range(s) if m != j]) for j in range(s)]
    u = y + sum(L[j] * Z[j] for j in range(s))
    t = (n - 1 + theta) * dt
    exact = np.array([y0[0] * np.cos(t) + y0[1] * np.sin(t), y0[1] * np.cos(t) - y0[0] * np.sin(t)])
    return np.max(np.abs(u - exact)), t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.parse_args(argv)
    y0 = np.array([0.8, 0.3])
    print("| scheme | stages s | polynomial: measured order | t_eval (real step): measured order |")
    print("|---|---|---|---|")
    for s in (2, 3, 4):
        k = symgen.compile(models.harmonic(), scheme=f"gl{2 * s}", hessian=False)
        ns = (4, 8, 16) if s < 4 else (2, 4, 8)
        pe, se, dts = [], [], []
        for n in ns:
            dt = 2.0 / n
            e, t = polynomial_error(s, dt, 0.37, 2.0, y0)
            r = k.integrate([y0[0]], [y0[1]], dt, n, t_eval=[t], solver="fixed_point")
            exact = np.array([y0[0] * np.cos(t) + y0[1] * np.sin(t), y0[1] * np.cos(t) - y0[0] * np.sin(t)])
            pe.append(e)
            se.append(np.max(np.abs(np.r_[r.q_traj[0], r.p_traj[0]] - exact)))
            dts.append(dt)
        op = np.polyfit(np.log(dts), np.log(pe), 1)[0]
        os_ = np.polyfit(np.log(dts), np.log(se), 1)[0]
        print(f"| gl{2 * s} | {s} | {op:.2f} (s + 1 = {s + 1}) | {os_:.2f} (2s = {2 * s}) |")


if __name__ == "__main__":
    main()
