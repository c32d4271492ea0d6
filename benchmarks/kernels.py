"""Measurements behind the documentation's "Kernels and step control" page, on the paper's black
hole (eq. 11): implicit-solve iterations with and without the extrapolated
starting guess, the steps the Poincare time transformation saves at equal
accuracy, packets against one ray at a time, work distribution, 1 and 2 threads,
and compile times. Medians of repeated runs, all in one process.

    python benchmarks/kernels.py [--quick]
"""

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile

import numpy as np
import sympy as sp

import symgen
from symgen import models, scenes
from symgen.model.hamiltonian import reduce_cyclic
from symgen.tools import exact, timing
from symgen.tracing import trace as tracing


def median_time(fn, repeats):
    return timing.median_time(fn, repeats)[0]


def ray_set(scene, n, seed=0):
    """Rays from the camera with impact parameters in [1.05 b_c, 20 rg] in random planes."""
    rng = np.random.default_rng(seed)
    bc = exact.critical_impact_parameter(1.0)
    b = rng.uniform(1.05 * bc, 20.0, n)
    a = np.arcsin(b / 30.0 / np.sqrt(1 - 1 / 30))  # flat-space guess, refined by the exact L below
    ph = rng.uniform(0, 2 * np.pi, n)
    d = np.stack([np.cos(a), np.sin(a) * np.cos(ph), np.sin(a) * np.sin(ph)], 1)
    o = np.repeat(np.array([[-30.0, 0, 0]]), n, 0)
    q, p = scene.start(scene, o, d)
    return o, d, np.linalg.norm(np.cross(q, p), axis=1)


def exit_error(rays, L, R=1000.0):
    err = []
    for i in range(len(L)):
        sw = exact.schwarzschild_sweep(L[i], 1.0, 30.0, R)
        c = np.dot(rays.position[i], [-30.0, 0, 0]) / (30.0 * np.linalg.norm(rays.position[i]))
        got = np.arccos(np.clip(c, -1, 1))
        want = np.arccos(np.cos(sw))
        err.append(np.hypot(np.cos(got) - np.cos(want), np.sin(got) - np.sin(want)))
    return max(err)


def with_g(g_of_r):
    base = scenes.schwarzschild(rg=1.0)
    red, _ = reduce_cyclic(models.schwarzschild(1.0, form="compact"), {3: 1.0})  # as the scene
    x, y, z = red.q
    r = sp.sqrt(x**2 + y**2 + z**2)
    return dataclasses.replace(base, traced=scenes.time_transformed(red, g_of_r(r)))


def steps_at_accuracy(scene, o, d, L, target=1e-8):
    """The largest dt (by bisection in log dt) whose maximum exit error is <= target."""
    lo, hi = 1e-4, 2.0
    for _ in range(14):
        mid = np.sqrt(lo * hi)
        rays = symgen.trace(scene, o, d, dt=mid, max_steps=10**6)
        ok = np.all(rays.status == "sky") and exit_error(rays, L) <= target
        lo, hi = (mid, hi) if ok else (lo, mid)
    rays = symgen.trace(scene, o, d, dt=lo, max_steps=10**6)
    return lo, rays.steps.mean(), rays.evaluations.mean(), exit_error(rays, L)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a smoke test: small sizes, one repeat")
    args = ap.parse_args(argv)
    reps = 1 if args.quick else 5
    nrays = 16 if args.quick else 64
    sc = scenes.schwarzschild(rg=1.0)
    o, d, L = ray_set(sc, nrays)
    print(
        f"machine: {os.cpu_count()} cores; SIMD width {symgen.build.simd_width()} doubles; "
        f"load average {os.getloadavg()[0]:.2f}"
    )

    scheme, dt0, tol0 = sc.integration()
    print(
        f"\n== Poincare time transformation: steps per ray at exit error <= 1e-8 rad ({scheme}, tolerance {tol0:g}) =="
    )
    print(f"{'g(r)':>14s} {'dt':>9s} {'steps/ray':>10s} {'evals/ray':>10s} {'max err':>9s}")
    gs = [
        ("1 (no control)", lambda r: sp.Integer(1)),
        ("r", lambda r: r),
        ("r^2/(r+5)", lambda r: r**2 / (r + 5)),
        ("r^2/(r+3)", lambda r: r**2 / (r + 3)),
    ]
    if args.quick:
        gs = gs[3:]
    for name, g in gs:
        dt, st, ev, err = steps_at_accuracy(with_g(g), o, d, L)
        print(f"{name:>14s} {dt:9.3g} {st:10.0f} {ev:10.0f} {err:9.2e}")

    print(
        f"\n== implicit solves: iterations per step on the default render ({scheme}, dt = {dt0:g}, "
        f"tolerance {tol0:g}) =="
    )
    k = tracing.scene_kernel(sc, scheme, "symbolic")
    q0, p0 = sc.start(sc, o, d)
    par = {str(s): v for s, v in sc.traced.params.items()}
    for solver in ("newton", "fixed_point"):
        for guess in (False, True):
            r = k.trace(
                q0,
                p0,
                dt=dt0,
                max_steps=sc.max_steps,
                params=par,
                solver=solver,
                guess=guess,
                packets=False,
                newton_tol=tol0,
            )
            t = median_time(
                lambda: k.trace(
                    q0,
                    p0,
                    dt=dt0,
                    max_steps=sc.max_steps,
                    params=par,
                    newton_tol=tol0,
                    solver=solver,
                    guess=guess,
                    packets=False,
                    threads=1,
                ),
                reps,
            )
            print(
                f"{solver:12s} guess={'extrapolated' if guess else 'zero':12s} iterations/step "
                f"{(r.newton_iterations / r.steps).mean():5.2f}  evaluations/ray {r.evaluations.mean():7.0f}"
                f"  {1e6 * t / len(q0):8.1f} us/ray (1 thread)"
            )

    print(f"\n== packets (SIMD across rays) against one ray at a time, {scheme} fixed point ==")
    cam = symgen.Camera(
        position=(-30, 0, 0),
        look_at=(0, 0, 0),
        fov_deg=60,
        width=40 if args.quick else 100,
        height=40 if args.quick else 100,
    )
    img_scene = sc.with_camera(cam)
    dirs = cam.directions()
    qi, pi = sc.start(sc, cam.origins(len(dirs)), dirs)
    rows = {}
    for label, kw in [
        ("one ray at a time, dynamic", dict(packets=False)),
        ("one ray at a time, scanline blocks in order", dict(packets=False, static_chunk=cam.width * cam.height // 2)),
        ("packets, lanes refilled (default)", dict(packets=True)),
    ]:
        for th in (1, 2):
            rows[(label, th)] = median_time(
                lambda: k.trace(
                    qi,
                    pi,
                    dt=dt0,
                    max_steps=sc.max_steps,
                    params=par,
                    solver="fixed_point",
                    newton_tol=tol0,
                    threads=th,
                    **kw,
                ),
                reps,
            )
        t1, t2 = rows[(label, 1)], rows[(label, 2)]
        print(
            f"{label:46s} 1 thread {t1:7.3f} s   2 threads {t2:7.3f} s   speed-up {t1 / t2:4.2f}"
            f"   {len(qi) / t2:9.0f} rays/s"
        )
    base = rows[("one ray at a time, dynamic", 2)]
    print(
        f"packets against one ray at a time (2 threads): {base / rows[('packets, lanes refilled (default)', 2)]:.2f}x"
    )
    img = symgen.render(img_scene)
    print(f"render {cam.width}x{cam.height}: {img.meta['seconds']:.3f} s")

    print(f"\n== compile time of the eq. 11 ray kernel ({scheme}, fixed point: no Hessian) ==")
    code = (
        "import time, symgen\nfrom symgen import scenes\nfrom symgen.tracing import trace as tracing\nsc = scenes.schwarzschild()\n"
        "t=time.perf_counter()\n"
        "k, _ = tracing.kernel_for(sc, None, 'symbolic')\n"
        "print(time.perf_counter()-t, k.build_info['cached'], k.build_info['seconds'])\n"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "SYMGEN_CACHE_DIR": cache}
        for label in ("cold (empty cache)", "from the cache, new process"):
            out = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            ).stdout.split()
            print(
                f"{label:30s} Kernel(...) {float(out[0]):6.3f} s (code generation + build, or "
                f"cache lookup + dlopen); of which compiler/cache {float(out[2]):6.3f} s"
            )


if __name__ == "__main__":
    main()
