"""Kerr scene: time to a usable scene in a new process (cold: code generation and
compilation; warm: from the kernel cache), and the cost of a Kerr ray at a = 0.9
against a Schwarzschild ray, at the scenes' defaults and at equal accuracy.

    python benchmarks/kerr.py            # the figures of docs/guide/kerr.md
    python benchmarks/kerr.py --quick    # CI smoke test

Set-up times are measured inside a fresh interpreter after `import symgen`
(which itself takes about 0.5 s: sympy): building the scene, getting its kernel
and tracing 16 rays. Ray costs: one thread, the scenes interleaved, medians.
Accuracy: the largest angle between the exit directions at a step dt and at
dt = 0.1 (tolerance 1e-15), over the rays of a 64x64 image (fov 40 deg from
r = 30) whose screen radius is at least 1.05 times the shadow edge's (closer
rays wind around the photon orbit, where every integrator's error grows like
1/(b - b_c))."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

SETUP = r"""
import time, json, sys
import symgen
t0 = time.perf_counter()
sc = symgen.scenes.kerr(a=0.9, camera=symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), width=4, height=4))
t1 = time.perf_counter()
r = symgen.trace(sc, sc.camera.origins(16), sc.camera.directions())
t2 = time.perf_counter()
print(json.dumps({"scene": t1 - t0, "kernel_and_trace": t2 - t1, "total": t2 - t0}))
"""


def setup_times(repeat):
    """(cold, warm) dicts of seconds, each in a new process; cold with an empty cache."""
    env = dict(os.environ)
    colds, warms = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as cache:
            env["SYMGEN_CACHE_DIR"] = cache
            run = lambda: json.loads(
                subprocess.run(
                    [sys.executable, "-c", SETUP], env=env, check=True, capture_output=True, text=True
                ).stdout
            )
            colds.append(run())
            warms.append(run())
    med = lambda rows: {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    return med(colds), med(warms)


def _rays(a, size):
    import symgen
    from symgen.tracing import kerr

    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=40, width=size, height=size)
    sk = symgen.scenes.kerr(a=a, camera=cam)
    ss = symgen.scenes.schwarzschild(rg=2.0, camera=cam)
    d = cam.directions()
    o = cam.origins(len(d))
    qk, pk = sk.start(sk, o, d)
    xi, eta = kerr.ray_constants(qk, pk, a)
    far_k = kerr.shadow_edge_error(xi, eta, 1.0, a, np.pi / 2) > 0.05
    xs, es = kerr.ray_constants(*ss.start(ss, o, d), 0.0)
    far_s = kerr.shadow_edge_error(xs, es, 1.0, 0.0, np.pi / 2) > 0.05
    return (sk, o[far_k], d[far_k]), (ss, o[far_s], d[far_s])


def _exit_error(scene, o, d, dt):
    import symgen

    ref = symgen.trace(scene, o, d, dt=0.1, newton_tol=1e-15, max_steps=100000)
    got = symgen.trace(scene, o, d, dt=dt, threads=1)
    return float(np.max(2 * np.arcsin(np.linalg.norm(got.direction - ref.direction, axis=1) / 2))), float(
        got.evaluations.mean()
    )


def ray_costs(size, repeat, dts):
    import symgen

    (sk, ok, dk), (ss, os_, ds) = _rays(0.9, size)
    acc = {
        "kerr": [(dt, *_exit_error(sk, ok, dk, dt)) for dt in dts],
        "schwarzschild": [(dt, *_exit_error(ss, os_, ds, dt)) for dt in dts],
    }
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=60, width=size, height=size)
    d = cam.directions()
    o = cam.origins(len(d))
    scenes = {
        "kerr": symgen.scenes.kerr(a=0.9, camera=cam),
        "schwarzschild": symgen.scenes.schwarzschild(rg=2.0, camera=cam),
    }
    times = {k: {dt: [] for dt in dts} for k in scenes}
    evals = {k: {} for k in scenes}
    for _ in range(repeat):
        for dt in dts:
            for k, sc in scenes.items():
                t = time.perf_counter()
                r = symgen.trace(sc, o, d, dt=dt, threads=1)
                times[k][dt].append((time.perf_counter() - t) / len(d))
                evals[k][dt] = float(r.evaluations.mean())
    per_ray = {k: {dt: float(np.median(v)) for dt, v in times[k].items()} for k in scenes}
    return acc, per_ray, evals


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else 5
    cold, warm = setup_times(1 if args.quick else 3)
    print(
        f"set-up in a new process after import: cold {cold['total']:.2f} s "
        f"(scene {cold['scene']:.2f} s, codegen + compile + trace {cold['kernel_and_trace']:.2f} s), "
        f"from the cache {warm['total']:.3f} s (scene {warm['scene']:.3f} s, "
        f"kernel + trace {warm['kernel_and_trace']:.3f} s)"
    )
    dts = (0.75,) if args.quick else (0.5, 0.6, 0.75, 0.9)
    acc, per_ray, evals = ray_costs(16 if args.quick else 64, repeat, dts)
    print("dt | Kerr a=0.9: max exit error, evaluations/ray, us/ray | Schwarzschild: same | time ratio")
    for i, dt in enumerate(dts):
        ek, ak = acc["kerr"][i][1:], acc["schwarzschild"][i][1:]
        print(
            f"{dt} | {ek[0]:.2e}, {evals['kerr'][dt]:.0f}, {1e6 * per_ray['kerr'][dt]:.2f} | "
            f"{ak[0]:.2e}, {evals['schwarzschild'][dt]:.0f}, {1e6 * per_ray['schwarzschild'][dt]:.2f} | "
            f"{per_ray['kerr'][dt] / per_ray['schwarzschild'][dt]:.3f}"
        )


if __name__ == "__main__":
    main()
