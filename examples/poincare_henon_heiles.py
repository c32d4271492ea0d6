"""Poincare section of the Henon-Heiles system at energy E = 1/8 in one call:
every crossing of x = 0 with px > 0, recorded by the kernel, for a set of
orbits started on the section. Writes a PNG of the (y, py) section.

    python examples/poincare_henon_heiles.py [--out section.png] [--quick]
"""

import argparse
import time

import numpy as np

import symgen
from symgen import Event

E = 1.0 / 8


def start_states(n):
    """Orbits on the section x = 0 with py = 0 at energy E: y spread over the
    allowed range, px > 0 from the energy."""
    y = np.linspace(-0.3, 0.45, n)
    v = y**2 / 2 - y**3 / 3  # H(0, y, 0, 0)
    y = y[v < E - 1e-3]
    px = np.sqrt(2 * (E - (y**2 / 2 - y**3 / 3)))
    q0 = np.stack([np.zeros_like(y), y], axis=1)
    p0 = np.stack([px, np.zeros_like(y)], axis=1)
    return q0, p0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="poincare_henon_heiles.png")
    ap.add_argument("--quick", action="store_true", help="fewer orbits and steps (a smoke test)")
    args = ap.parse_args(argv)
    ham = symgen.models.henon_heiles()
    x = ham.q[0]
    # gl8 by fixed-point iteration needs no Hessian code
    k = symgen.compile(ham, "gl8", hessian=False)
    q0, p0 = start_states(8 if args.quick else 24)
    steps = 5_000 if args.quick else 100_000
    t = time.perf_counter()
    res = k.integrate(
        q0,
        p0,
        dt=0.1,
        steps=steps,
        solver="fixed_point",
        events=[Event(x, direction=+1, name="x = 0, px > 0")],
        max_events=steps // 20,
    )
    seconds = time.perf_counter() - t
    ev = res.events
    n_points = int(np.minimum(ev.count, ev.capacity).sum())
    energy_error = 0.0
    for i in range(len(q0)):
        n = min(ev.count[i], ev.capacity)
        if n:
            energy_error = max(energy_error, float(np.max(np.abs(k.energy(ev.q[i, :n], ev.p[i, :n]) - E))))
    print(
        f"{len(q0)} orbits, {steps} steps each, {n_points} section points in {seconds:.2f} s; "
        f"max |x| on the section {np.nanmax(np.abs(ev.q[..., 0])):.1e}, max |H - E| {energy_error:.1e}"
    )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6), dpi=120)
    colours = plt.cm.viridis(np.linspace(0, 1, len(q0)))
    for i in range(len(q0)):
        n = min(ev.count[i], ev.capacity)
        ax.plot(ev.q[i, :n, 1], ev.p[i, :n, 1], ".", ms=1.2, color=colours[i])
    ax.set_xlabel("y")
    ax.set_ylabel("$p_y$")
    ax.set_title(f"Henon-Heiles, E = 1/8: section x = 0, $p_x$ > 0 ({n_points} points)")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    return res


if __name__ == "__main__":
    main()
