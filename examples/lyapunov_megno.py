"""Chaos indicators of the Henon-Heiles system at E = 1/8 from the variational
equations: the mean MEGNO <Y> and the largest Lyapunov exponent of orbits
started across the section x = 0 (py = 0), in one call. Regular orbits have
<Y> -> 2 and a Lyapunov exponent -> 0; chaotic ones a growing <Y>. Writes a
PNG: <Y> and lambda against the starting y, and <Y>(t) of two orbits.

    python examples/lyapunov_megno.py [--out megno.png] [--quick]
"""

import argparse
import time

import numpy as np

import symgen

E = 1.0 / 8


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="lyapunov_megno.png")
    ap.add_argument("--quick", action="store_true", help="fewer orbits and steps (a smoke test)")
    args = ap.parse_args(argv)
    ham = symgen.models.henon_heiles()
    # the variational equations need the Hessian of H (hessian=True, the default)
    k = symgen.compile(ham, "gl8")
    y = np.linspace(-0.28, 0.42, 12 if args.quick else 120)
    v0 = y**2 / 2 - y**3 / 3
    y = y[v0 < E - 1e-3]
    px = np.sqrt(2 * (E - (y**2 / 2 - y**3 / 3)))
    q0 = np.stack([np.zeros_like(y), y], axis=1)
    p0 = np.stack([px, np.zeros_like(y)], axis=1)
    steps = 2_000 if args.quick else 20_000
    t = time.perf_counter()
    v = k.variational(q0, p0, dt=0.1, steps=steps, save_every=steps // 50, solver="fixed_point", stm=False)
    seconds = time.perf_counter() - t
    regular = int(np.sum(np.abs(v.megno - 2) < 0.2))
    print(
        f"{len(y)} orbits, t = {steps * 0.1:g}: {regular} with |<Y> - 2| < 0.2, "
        f"max <Y> {v.megno.max():.1f}, lambda from {v.lyapunov.min():.2e} to {v.lyapunov.max():.2e} "
        f"({seconds:.2f} s)"
    )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    a1.semilogy(y, v.megno, ".-", label="<Y> (MEGNO)")
    a1.semilogy(y, v.lyapunov * steps * 0.1 / 2, ".", alpha=0.6, label=r"$\lambda t / 2$")
    a1.axhline(2, color="grey", lw=0.8)
    a1.set_xlabel("y at the start (x = 0, $p_y$ = 0)")
    a1.set_title(f"Henon-Heiles E = 1/8, t = {steps * 0.1:g}")
    a1.legend()
    i_reg, i_cha = int(np.argmin(np.abs(v.megno - 2))), int(np.argmax(v.megno))
    for i, lab in ((i_reg, "regular"), (i_cha, "chaotic")):
        a2.plot(v.t[1:], v.megno_traj[i, 1:], label=f"{lab}: y = {y[i]:.3f}")
    a2.axhline(2, color="grey", lw=0.8)
    a2.set_yscale("log")
    a2.set_xlabel("t")
    a2.set_ylabel("<Y>(t)")
    a2.legend()
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    return v


if __name__ == "__main__":
    main()
