"""Kerr scene: time to a usable scene in a new process (cold: code generation and
compilation; warm: from the kernel cache), and the cost of a Kerr ray at a = 0.9
against a Schwarzschild ray, at equal step and at equal accuracy.

    python benchmarks/kerr.py            # the figures of docs/guide/kerr.md
    python benchmarks/kerr.py --quick    # CI smoke test

Set-up: a fresh interpreter runs `import symgen`, builds the scene, gets its kernel
and traces 16 rays; the whole process is timed from outside (interpreter start-up
included) and its parts from inside. Cold: an empty cache directory.

Ray costs: one thread, CPU time of the process per ray (less sensitive than wall
time to other processes on a shared machine), the two scenes interleaved,
medians. Accuracy: the exit-direction error against dt = 0.1 at tolerance 1e-15,
over the rays of a 64x64 image (fov 40 deg from r = 30) whose screen radius is at
least 1.05 times the shadow edge's (closer rays wind around the photon orbit,
where every integrator's error grows like 1/(b - b_c)): the largest (worst ray),
the 99th percentile (the hard rays, less erratic than the one worst) and the
median (typical ray). Equal accuracy, for each of the three measures, the Kerr
cost at the dt where its error equals Schwarzschild's at Schwarzschild's default
dt (0.75), found two ways: "fit", error and cost fitted as powers of dt over the
whole dt grid (least squares in logs); "bracket", between the largest grid step
whose error is at most the target and the next larger one (a power law through
those two points; cost likewise), which a single ray's error that is not
monotonic in dt does not bend."""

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
t0 = time.perf_counter()
import symgen
t1 = time.perf_counter()
sc = symgen.scenes.kerr(a=0.9, camera=symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), width=4, height=4))
t2 = time.perf_counter()
r = symgen.trace(sc, sc.camera.origins(16), sc.camera.directions())
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "scene": t2 - t1, "kernel_and_trace": t3 - t2, "after_import": t3 - t1}))
"""


def setup_times(repeat):
    """(cold, warm) dicts of seconds, each in a new process; cold with an empty cache.
    'process': the whole process, timed from outside (interpreter start-up included)."""
    env = dict(os.environ)
    colds, warms = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as cache:
            env["SYMGEN_CACHE_DIR"] = cache

            def run():
                t = time.perf_counter()
                out = subprocess.run(
                    [sys.executable, "-c", SETUP], env=env, check=True, capture_output=True, text=True
                ).stdout
                return {**json.loads(out), "process": time.perf_counter() - t}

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


def _exit_errors(scene, o, d, dt):
    """(largest, 99th percentile, median) exit-direction error (rad) at step dt, against
    dt = 0.1 at tolerance 1e-15."""
    import symgen

    ref = symgen.trace(scene, o, d, dt=0.1, newton_tol=1e-15, max_steps=100000)
    got = symgen.trace(scene, o, d, dt=dt, threads=1)
    err = 2 * np.arcsin(np.linalg.norm(got.direction - ref.direction, axis=1) / 2)
    return float(np.max(err)), float(np.percentile(err, 99)), float(np.median(err))


def ray_costs(size, repeat, dts):
    """Per scene: {dt: (max, 99th percentile, median error)}, {dt: CPU s/ray}, {dt: evaluations/ray}."""
    import symgen

    (sk, ok, dk), (ss, os_, ds) = _rays(0.9, size)
    acc = {
        "kerr": {dt: _exit_errors(sk, ok, dk, dt) for dt in dts},
        "schwarzschild": {dt: _exit_errors(ss, os_, ds, dt) for dt in dts},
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
                t = time.process_time()  # the kernel runs in a worker thread: the process's CPU time
                r = symgen.trace(sc, o, d, dt=dt, threads=1)
                times[k][dt].append((time.process_time() - t) / len(d))
                evals[k][dt] = float(r.evaluations.mean())
    per_ray = {k: {dt: float(np.median(v)) for dt, v in times[k].items()} for k in scenes}
    return acc, per_ray, evals


def equal_accuracy_ratio(acc, per_ray, which, dt_ref=0.75):
    """Kerr's cost at the dt where its fitted error (which: 0 worst ray, 1 99th percentile, 2 median)
    equals Schwarzschild's at dt_ref, over Schwarzschild's cost at dt_ref; and that dt."""
    dts = sorted(acc["kerr"])
    x = np.log(dts)
    fit = lambda y: np.polyfit(x, np.log(y), 1)
    pe = fit([acc["kerr"][dt][which] for dt in dts])
    pc = fit([per_ray["kerr"][dt] for dt in dts])
    target = np.log(acc["schwarzschild"][dt_ref][which])
    ldt = (target - pe[1]) / pe[0]
    return float(np.exp(np.polyval(pc, ldt)) / per_ray["schwarzschild"][dt_ref]), float(np.exp(ldt))


def bracket_ratio(acc, per_ray, which, dt_ref=0.75):
    """As equal_accuracy_ratio, from the two grid steps around the target: the
    largest dt whose error is at most the target and the next larger dt. None if
    no step of the grid (or only its largest) reaches the target."""
    dts = sorted(acc["kerr"])
    target = acc["schwarzschild"][dt_ref][which]
    ok = [i for i, dt in enumerate(dts) if acc["kerr"][dt][which] <= target]
    if not ok or ok[-1] == len(dts) - 1:
        return None, None
    a, b = dts[ok[-1]], dts[ok[-1] + 1]
    slope = lambda f: np.log(f(b) / f(a)) / np.log(b / a)
    ea = lambda dt: acc["kerr"][dt][which]
    ca = lambda dt: per_ray["kerr"][dt]
    dt = a * (target / ea(a)) ** (1 / slope(ea))
    return float(ca(a) * (dt / a) ** slope(ca) / per_ray["schwarzschild"][dt_ref]), float(dt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else 5
    print(f"load average {os.getloadavg()[0]:.1f}")
    cold, warm = setup_times(1 if args.quick else 3)
    for name, t in (("cold", cold), ("from the cache", warm)):
        print(
            f"set-up {name}: process {t['process']:.2f} s = import {t['import']:.2f} s + scene {t['scene']:.3f} s "
            f"+ kernel and 16 rays {t['kernel_and_trace']:.3f} s (after import {t['after_import']:.3f} s; "
            "the rest is interpreter start-up and exit)"
        )
    dts = (0.6, 0.75) if args.quick else (0.5, 0.6, 0.67, 0.75, 0.9)
    acc, per_ray, evals = ray_costs(16 if args.quick else 64, repeat, dts)
    print("dt | Kerr a=0.9: max, p99, median exit error, evaluations/ray, CPU us/ray | Schwarzschild: same | ratio")
    for dt in dts:
        row = []
        for k in ("kerr", "schwarzschild"):
            e = acc[k][dt]
            row.append(f"{e[0]:.2e}, {e[1]:.2e}, {e[2]:.2e}, {evals[k][dt]:.0f}, {1e6 * per_ray[k][dt]:.2f}")
        print(f"{dt} | {row[0]} | {row[1]} | {per_ray['kerr'][dt] / per_ray['schwarzschild'][dt]:.3f}")
    for which, name in ((0, "worst ray"), (1, "99th percentile"), (2, "median ray")):
        ratio, dt = equal_accuracy_ratio(acc, per_ray, which)
        b_ratio, b_dt = bracket_ratio(acc, per_ray, which)
        bracket = f"{b_ratio:.3f}x at dt {b_dt:.3f}" if b_ratio else "not bracketed by the grid"
        print(
            f"equal accuracy ({name}, Schwarzschild at dt 0.75): Kerr costs {ratio:.3f}x at dt {dt:.3f} (fit), "
            f"{bracket} (bracket)"
        )


if __name__ == "__main__":
    main()
