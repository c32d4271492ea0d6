"""Work-precision benchmarks: error against wall time and against Hamiltonian
evaluations for every scheme, like DifferentialEquations.jl's work-precision
diagrams.

    symgen bench [--quick] [--out DIR]          (or symgen.bench.run(...))

Problems (each against an exact or independent reference):

    kepler-e0.6, kepler-e0.9   one period of Kepler's problem from pericentre;
                               exact: Kepler's equation (symgen.exact.kepler_state)
    pendulum-k0.999            one period of the pendulum with modulus k = 0.999
                               (energy 0.996, the separatrix is at 1); exact:
                               Jacobi elliptic functions (symgen.exact.pendulum_state)
    nonseparable               H = (q^2 + 1)(p^2 + 1)/2 from (0, 2), one period;
                               exact: theta = 2 atan q, P = 2 c p with
                               c = 1/sqrt(2H) obey the pendulum equations in the
                               time tau = t/c (see nonseparable_product_state)
    schwarzschild-rays         eight rays of the paper's black-hole scene
                               (b = 1.05 .. 9 b_c, eight orbit planes) traced with
                               symgen.trace to the sky sphere; exact: the orbit
                               integral symgen.exact.schwarzschild_sweep
    mirage-rays                twelve rays of the paper's mirage scene, eight of them
                               in the mirage band (below the horizon, yet they end
                               on the sky), traced to the pavement or the sky; reference: gl6 with dt = 0.001 (100 times finer
                               than the scene's default), whose own error is
                               estimated against gl6 at dt = 0.002

Every series is one scheme, one implicit solver ("newton", and for the
Gauss-Legendre schemes also "fixed_point") and one mode ("symbolic", and
"autodiff" when compile_kernel(H, mode="autodiff") works). Times are medians of
several repeats (time.perf_counter) with threads=1, taken in interleaved rounds:
each round times every point of every series of a problem once, in a random
order, so that the load of other processes on a shared machine falls on all
series alike (the CPU time, time.process_time, is recorded too). For the ODE
problems the time is per trajectory, measured on a batch of identical
trajectories large enough to take about 2 ms (Python's call overhead would
otherwise dominate short runs); for the ray problems it is the time of
Kernel.trace on the set of rays (the C loop symgen.trace calls, without
symgen.trace's Python set-up; its results are checked to be identical),
measured on a batch of copies of the set in the same way.
"""

from __future__ import annotations

import csv
import json
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from symgen.integrators.registry import REGISTRY
from symgen.model import builtin as models
from symgen.runtime.kernel import compile as compile_kernel
from symgen.tools import exact
from symgen.tools.args import int_range
from symgen.tools.exact import nonseparable_product_period, nonseparable_product_state
from symgen.tracing.trace import trace

DEFAULT_OUT = "docs/bench"
TARGETS = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10)

QUICK = dict(
    schemes=("euler", "s2", "s4-sym", "gl4", "rk4"),
    ray_schemes=("gl4", "rk4"),
    solvers=("newton",),
    modes=("symbolic",),
    repeats=3,
    budget=0.01,
    max_points=6,
)
FULL = dict(
    schemes=tuple(REGISTRY),
    ray_schemes=tuple(REGISTRY),
    solvers=("newton", "fixed_point"),
    modes=("symbolic", "autodiff"),
    repeats=7,
    budget=0.08,
    max_points=12,
)


# --------------------------------------------------------------------------
# exact solution of the non-separable test problem
# --------------------------------------------------------------------------

# --------------------------------------------------------------------------
# problems
# --------------------------------------------------------------------------


@dataclass
class Series:
    scheme: str
    solver: str = "newton"
    mode: str = "symbolic"

    @property
    def label(self):
        return self.scheme + (" fp" if self.solver == "fixed_point" else "")

    @property
    def key(self):
        return f"{self.label} [{self.mode}]"


@dataclass
class OdeProblem:
    """One trajectory over [0, T]; error = max-norm of (q, p) - exact at T.
    The sweep is over the number of steps N = n0, 2 n0, 4 n0, ... (dt = T/N)."""

    name: str
    title: str
    ham: object
    q0: np.ndarray
    p0: np.ndarray
    T: float
    q_ref: np.ndarray
    p_ref: np.ndarray
    n0: int
    reference: str
    model: str = ""  # name in symgen.models.BUILTIN
    kind: str = "ode"
    error_label: str = "max |error| of (q, p) at t = T"

    def sweep(self, k):
        return self.n0 * 2**k


@dataclass
class RayProblem:
    """A set of rays traced to their objects; the sweep is over dt = dt0, dt0/2, ..."""

    name: str
    title: str
    scene: object
    origins: np.ndarray
    directions: np.ndarray
    dt0: float
    reference: str
    error: object = None  # callable(rays) -> (error, mismatched rays)
    kind: str = "rays"
    error_label: str = ""
    info: dict = field(default_factory=dict)

    def sweep(self, k):
        return self.dt0 / 2**k


def _kepler(e, n0):
    H = models.kepler()
    q0, p0 = exact.kepler_initial(e)
    T = 2 * math.pi
    qr, pr = exact.kepler_state(q0, p0, T)
    return OdeProblem(
        f"kepler-e{e}",
        f"Kepler, e = {e}, one period",
        H,
        q0,
        p0,
        T,
        qr,
        pr,
        n0,
        "exact: Kepler's equation (symgen.exact.kepler_state)",
        model="kepler",
    )


def _pendulum(k=0.999):
    H = models.pendulum()
    q0, p0 = exact.pendulum_initial(k)
    T = exact.pendulum_period(k)
    qr, pr = exact.pendulum_state(q0, p0, T)
    return OdeProblem(
        f"pendulum-k{k}",
        f"pendulum near the separatrix, k = {k} (H = {2 * k * k - 1:.4f}), one period",
        H,
        np.array([q0]),
        np.array([p0]),
        T,
        np.array([qr]),
        np.array([pr]),
        32,
        "exact: Jacobi elliptic functions (symgen.exact.pendulum_state)",
        model="pendulum",
    )


def _nonseparable():
    H = models.nonseparable_product()
    q0, p0 = 0.0, 2.0
    T = nonseparable_product_period(q0, p0)
    qr, pr = nonseparable_product_state(q0, p0, T)
    return OdeProblem(
        "nonseparable",
        "H = (q^2+1)(p^2+1)/2 from (0, 2), one period",
        H,
        np.array([q0]),
        np.array([p0]),
        T,
        np.array([float(qr)]),
        np.array([float(pr)]),
        16,
        "exact: mapped to a pendulum (symgen.tools.exact.nonseparable_product_state)",
        model="nonseparable_product",
    )


def impact_rays(scene, b, planes):
    """Directions from the scene's camera whose (exact, conserved) impact
    parameter L/E is b, in orbit planes rotated about the camera axis by the
    given angles; returns (origins, directions, L). The camera must sit on the
    negative x axis (the default of scenes.schwarzschild)."""
    cam = np.array(scene.camera.position, dtype=float)
    b = np.asarray(b, dtype=float)
    origins = np.repeat(cam[None], len(b), axis=0)
    lo, hi = np.zeros(len(b)), np.full(len(b), np.pi / 2)
    for _ in range(60):  # L/E grows with the angle from the axis: bisection
        mid = (lo + hi) / 2
        d = np.stack([np.cos(mid), np.sin(mid), 0 * mid], 1)
        q, p = scene.start(scene, origins, d)
        bb = np.abs(q[:, 0] * p[:, 1] - q[:, 1] * p[:, 0])
        lo, hi = np.where(bb < b, mid, lo), np.where(bb < b, hi, mid)
    a = (lo + hi) / 2
    d = np.stack([np.cos(a), np.sin(a) * np.cos(planes), np.sin(a) * np.sin(planes)], 1)
    q, p = scene.start(scene, origins, d)
    L = np.linalg.norm(np.cross(q, p), axis=1)
    return origins, d, L


def orbit_angle(origins, directions, points):
    """Azimuth of points in each ray's orbit plane, measured from its origin in
    the ray's direction of motion, in (-pi, pi]."""
    e1 = origins / np.linalg.norm(origins, axis=1, keepdims=True)
    n = np.cross(origins, directions)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    return np.arctan2(np.einsum("ij,ij->i", points, e2), np.einsum("ij,ij->i", points, e1))


def wrap(a):
    """Angle(s) reduced to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def _schwarzschild(rg=1.0):
    from symgen.tracing import scenes

    sc = scenes.schwarzschild(rg=rg)
    bc = exact.critical_impact_parameter(rg)
    b = bc * np.array([1.05, 1.1, 1.3, 1.6, 2.0, 3.0, 5.0, 9.0])
    planes = np.linspace(0, 2 * np.pi, len(b), endpoint=False)
    origins, d, L = impact_rays(sc, b, planes)
    r_cam = float(np.linalg.norm(sc.camera.position))
    R = sc.info["sky_radius"]
    swept = np.array([exact.schwarzschild_sweep(Li, rg, r_cam, R) for Li in L])

    def error(rays):
        bad = int(np.sum(rays.status != "sky"))
        if bad:
            return math.nan, bad
        got = orbit_angle(origins, d, rays.position)
        return float(np.max(np.abs(wrap(got - swept)))), 0

    return RayProblem(
        "schwarzschild-rays",
        "black hole (eq. 11): 8 rays, b = 1.05 .. 9 b_c, to the sky at r = 1000",
        sc,
        origins,
        d,
        0.64,
        "exact: orbit integral (symgen.exact.schwarzschild_sweep)",
        error=error,
        error_label="max |exit azimuth - exact| (rad)",
        info={"b_over_bc": (L / bc).tolist(), "swept": swept.tolist()},
    )


def _mirage(quick=False):
    from symgen.tracing import scenes

    sc = scenes.mirage()
    cam = sc.camera
    # rows 120-160 of the default camera look below the horizon (row 116.6) yet
    # reach the sky: the mirage band, which ends near row 172; 185, 200 reach
    # the pavement
    pix = [(r, c) for r in (120, 135, 150, 160, 185, 200) for c in (0, 200)]
    d = np.array([cam.pixel_direction(r, c) for r, c in pix])
    origins = np.repeat(np.array(cam.position, dtype=float)[None], len(d), axis=0)
    dt_ref = 0.001
    kw = dict(scheme="gl6", max_steps=10**7, threads=1, solver="newton")
    ref = trace(sc, origins, d, dt=dt_ref, **kw)
    ref2 = trace(sc, origins, d, dt=2 * dt_ref, **kw)
    if np.any(ref.status != ref2.status):
        raise RuntimeError("mirage reference: statuses differ between dt = 0.001 and 0.002")
    ref_err = float(np.max(np.linalg.norm(ref.position - ref2.position, axis=1)))
    status, pos = ref.status.copy(), ref.position.copy()

    def error(rays):
        bad = int(np.sum(rays.status != status))
        if bad:
            return math.nan, bad
        return float(np.max(np.linalg.norm(rays.position - pos, axis=1))), 0

    return RayProblem(
        "mirage-rays",
        "mirage (eq. 12-13): 12 rays, 8 of them in the mirage band, to pavement or sky",
        sc,
        origins,
        d,
        0.4,
        f"gl6 at dt = {dt_ref} (its own error, against gl6 at dt = {2 * dt_ref}: {ref_err:.1e})",
        error=error,
        error_label="max |end point - reference|",
        info={"reference_error": ref_err, "statuses": list(map(str, status))},
    )


PROBLEMS = {
    "kepler-e0.6": lambda quick: _kepler(0.6, 16),
    "kepler-e0.9": lambda quick: _kepler(0.9, 32),
    "pendulum-k0.999": lambda quick: _pendulum(0.999),
    "nonseparable": lambda quick: _nonseparable(),
    "schwarzschild-rays": lambda quick: _schwarzschild(),
    "mirage-rays": lambda quick: _mirage(quick),
}


# --------------------------------------------------------------------------
# measuring
# --------------------------------------------------------------------------


def batch_size(t_single, target=2e-3, cap=256):
    """How many identical copies make one timed call last about `target` seconds."""
    return int(min(cap, max(1, math.ceil(target / max(t_single, 1e-9)))))


class _Kernels:
    def __init__(self):
        self.cache = {}

    def ode(self, problem, scheme, mode):
        key = (problem.name, scheme, mode)
        if key not in self.cache:
            self.cache[key] = compile_kernel(problem.ham, scheme=scheme, mode=mode)
        return self.cache[key]

    def scene(self, problem, scheme, mode):
        try:
            from symgen.tracing.trace import scene_kernel

            return scene_kernel(problem.scene, scheme, mode)
        except ImportError:  # pragma: no cover - the same kernel through the public API
            key = (problem.name, scheme, mode)
            if key not in self.cache:
                self.cache[key] = compile_kernel(
                    problem.scene.traced, scheme=scheme, mode=mode, events=[o.expr for o in problem.scene.objects]
                )
            return self.cache[key]


def _status_summary(status):
    vals, counts = np.unique(np.atleast_1d(status), return_counts=True)
    return ";".join(f"{v}:{c}" for v, c in zip(vals, counts))


def measure_ode(problem, series, n, kernels, repeats, threads=1):
    """One point of an ODE sweep: N = n steps over [0, T]."""
    k = kernels.ode(problem, series.scheme, series.mode)
    dt = problem.T / n
    kw = dict(dt=dt, steps=int(n), threads=threads)
    if REGISTRY[series.scheme].implicit:
        kw["solver"] = series.solver
    t0 = time.perf_counter()
    r = k.integrate(problem.q0, problem.p0, **kw)
    t1 = time.perf_counter() - t0
    ok = str(r.status) == "ok"
    err = float(np.max(np.abs(np.r_[r.q - problem.q_ref, r.p - problem.p_ref]))) if ok else math.nan
    batch = batch_size(t1)
    qb, pb = np.tile(problem.q0, (batch, 1)), np.tile(problem.p0, (batch, 1))
    row = dict(
        problem=problem.name,
        scheme=series.scheme,
        solver=series.solver,
        mode=series.mode,
        series=series.label,
        sweep="steps",
        steps=int(n),
        dt=dt,
        error=err,
        seconds=t1,
        batch=batch,
        evaluations=int(r.evaluations),
        newton_iterations=int(r.newton_iterations),
        status=str(r.status),
        mismatched=0 if ok else 1,
    )
    return _finish(row, lambda: k.integrate(qb, pb, **kw), repeats)


def _finish(row, call, repeats):
    """Time call() now (repeats > 0), or keep it for interleaved rounds (time_rounds)."""
    row["_call"] = call
    if repeats:
        time_rounds([row], repeats)
    return row


def time_rounds(rows, repeats):
    """Time every row's call in `repeats` rounds, each round visiting the rows in
    a new random order, so that the load of other processes on a shared machine
    spreads over all series alike. Per row: median (seconds) and minimum
    (seconds_min) of the wall time (time.perf_counter), median of the CPU time
    (cpu_seconds, time.process_time), each divided by the batch size."""
    rng = np.random.default_rng(12345)
    wall = {id(r): [] for r in rows}
    cpu = {id(r): [] for r in rows}
    for _ in range(repeats):
        for i in rng.permutation(len(rows)):
            r = rows[i]
            c0, t0 = time.process_time(), time.perf_counter()
            r["_call"]()
            t1, c1 = time.perf_counter(), time.process_time()
            wall[id(r)].append(t1 - t0)
            cpu[id(r)].append(c1 - c0)
    for r in rows:
        b = r["batch"]
        r["seconds"] = statistics.median(wall[id(r)]) / b
        r["seconds_min"] = min(wall[id(r)]) / b
        r["cpu_seconds"] = statistics.median(cpu[id(r)]) / b
        r["repeats"] = repeats
        del r["_call"]
    return rows


def measure_rays(problem, series, dt, kernels, repeats, threads=1):
    """One point of a ray sweep: symgen.trace at this dt, and the time of the C loop."""
    sc = problem.scene
    solver = series.solver if REGISTRY[series.scheme].implicit else "newton"
    rays = trace(
        sc,
        problem.origins,
        problem.directions,
        scheme=series.scheme,
        mode=series.mode,
        dt=dt,
        max_steps=10**7,
        threads=threads,
        solver=solver,
    )
    err, bad = problem.error(rays)
    k = kernels.scene(problem, series.scheme, series.mode)
    dirs = problem.directions / np.linalg.norm(problem.directions, axis=1, keepdims=True)
    q0, p0 = sc.start(sc, problem.origins, dirs)
    params = {str(s): v for s, v in sc.traced.params.items()}
    kw = dict(dt=dt, max_steps=10**7, params=params, threads=threads, solver=solver)
    t0 = time.perf_counter()
    first = k.trace(q0, p0, **kw)
    t1 = time.perf_counter() - t0
    same = np.array_equal(first.q, rays.q)
    batch = batch_size(t1)
    qb, pb = np.tile(q0, (batch, 1)), np.tile(p0, (batch, 1))
    row = dict(
        problem=problem.name,
        scheme=series.scheme,
        solver=series.solver,
        mode=series.mode,
        series=series.label,
        sweep="dt",
        steps=int(np.sum(rays.steps)),
        dt=dt,
        error=err,
        seconds=t1,
        batch=batch,
        rays=len(rays.status),
        evaluations=int(np.sum(rays.evaluations)),
        newton_iterations=int(np.sum(rays.newton_iterations)),
        status=_status_summary(rays.status),
        mismatched=bad,
        timed_equals_trace=bool(same),
    )
    return _finish(row, lambda: k.trace(qb, pb, **kw), repeats)


def sweep(problem, series, kernels, cfg, log=None):
    """Points from coarse to fine until the error reaches round-off (1e-12, or it
    stops falling below 1e-9), one call takes longer than the budget, or
    max_points."""
    rows = []
    measure = measure_ode if problem.kind == "ode" else measure_rays
    for k in range(cfg["max_points"]):
        # timed later, in rounds over all series of the problem (time_rounds);
        # until then "seconds" is the time of one untimed first run
        row = measure(problem, series, problem.sweep(k), kernels, repeats=0)
        rows.append(row)
        if log:
            log(
                f"  {problem.name:18s} {series.key:22s} {row['sweep']}={problem.sweep(k):<10.4g} "
                f"error {row['error']:.2e}  (first run {row['seconds'] * 1e3:9.3f} ms)  "
                f"{row['evaluations']} evals  {row['status']}"
            )
        e = row["error"]
        prev = [r["error"] for r in rows[:-1] if np.isfinite(r["error"])]
        if np.isfinite(e) and (e < 1e-12 or (e < 1e-9 and prev and e > 0.5 * prev[-1])):
            break
        if row["seconds"] > cfg["budget"]:
            break
    return rows


def _ham(problem):
    return problem.ham if problem.kind == "ode" else problem.scene.traced


def series_for(problem, cfg, modes):
    from symgen.tools.cost import applicable

    schemes = cfg["ray_schemes"] if problem.kind == "rays" else cfg["schemes"]
    schemes = [s for s in schemes if applicable(s, _ham(problem))[0]]
    out = []
    for mode in modes:
        for s in schemes:
            out.append(Series(s, "newton", mode))
            if REGISTRY[s].fixed_point and "fixed_point" in cfg["solvers"]:
                out.append(Series(s, "fixed_point", mode))
    return out


# --------------------------------------------------------------------------
# summaries, files, plots
# --------------------------------------------------------------------------


def cheapest(rows, target, by="seconds"):
    """For each problem and mode: the measured point with error <= target and the
    least `by` (seconds or evaluations), as (series, value, error)."""
    best = {}
    for r in rows:
        if not (np.isfinite(r["error"]) and r["error"] <= target):
            continue
        key = (r["problem"], r["mode"])
        if key not in best or r[by] < best[key][by]:
            best[key] = r
    return best


def summary_rows(rows, targets=TARGETS):
    out = []
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    for prob in problems:
        for mode in modes:
            for t in targets:
                line = dict(problem=prob, mode=mode, target=t)
                for by in ("seconds", "evaluations"):
                    b = cheapest([r for r in rows if r["problem"] == prob and r["mode"] == mode], t, by).get(
                        (prob, mode)
                    )
                    line[f"cheapest_by_{by}"] = b["series"] if b else ""
                    line[f"{by}"] = b[by] if b else math.nan
                    line[f"error_by_{by}"] = b["error"] if b else math.nan
                # the cheapest point of each family at this target (by time)
                for fam, members in (
                    ("gauss", ("gl2", "gl4", "gl6", "gl8")),
                    ("split", ("euler", "s2", "s4", "s4-9", "s2-sym", "s4-sym")),
                ):
                    sub = [r for r in rows if r["problem"] == prob and r["mode"] == mode and r["scheme"] in members]
                    for by in ("seconds", "evaluations"):
                        b = cheapest(sub, t, by).get((prob, mode))
                        line[f"{fam}_{by}"] = b[by] if b else math.nan
                        line[f"{fam}_series_{by}"] = b["series"] if b else ""
                out.append(line)
    return out


FAMILIES = {
    "gl4": ("gl4 Newton (eq. 10)", lambda r: r["scheme"] == "gl4" and r["solver"] == "newton"),
    "split": ("s2/s4/s4-9 (eq. 5-9)", lambda r: r["scheme"] in ("s2", "s4", "s4-9")),
    "gauss": ("any Gauss-Legendre", lambda r: r["scheme"] in ("gl2", "gl4", "gl6", "gl8")),
    "sym": ("s2-sym/s4-sym", lambda r: r["scheme"] in ("s2-sym", "s4-sym")),
    "explicit": (
        "explicit splitting",
        lambda r: r["scheme"] in ("sv", "yoshida4", "bm4", "yoshida6", "kl6", "kl8", "ss10"),
    ),
    "any": ("cheapest of all", lambda r: True),
}


def _best(rows, target, by):
    ok = [r for r in rows if np.isfinite(r["error"]) and r["error"] <= target]
    return min(ok, key=lambda r: r[by]) if ok else None


def paper_table(rows, mode="symbolic", targets=TARGETS):
    """Markdown: per problem and target error, the cheapest measured point of
    each family by wall time and by evaluations (the paper's question: is
    Gauss-Legendre cheaper than the split schemes?)."""
    fams = ("any", "gl4", "split", "gauss", "sym", "explicit")
    out = []
    for prob in dict.fromkeys(r["problem"] for r in rows):
        sub = [r for r in rows if r["problem"] == prob and r["mode"] == mode]
        out += [
            f"**{prob}** ({mode}): cheapest measured point with error <= target, as series: time per run / evaluations",
            "",
            "| error <= | " + " | ".join(FAMILIES[f][0] for f in fams) + " |",
            "|---|" + "---|" * len(fams),
        ]
        for t in targets:
            cells = []
            for f in fams:
                fr = [r for r in sub if FAMILIES[f][1](r)]
                bt, be = _best(fr, t, "seconds"), _best(fr, t, "evaluations")
                if not bt:
                    cells.append("-")
                    continue
                cell = f"{bt['series']} {_ms(bt['seconds'])}"
                cell += f" / {be['series'] + ' ' if be['series'] != bt['series'] else ''}{be['evaluations']:,}"
                cells.append(cell)
            out.append(f"| {t:.0e} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def _ms(sec):
    return f"{sec * 1e3:.3g} ms" if sec >= 1e-4 else f"{sec * 1e6:.3g} us"


COLUMNS = [
    "problem",
    "scheme",
    "solver",
    "mode",
    "series",
    "sweep",
    "steps",
    "dt",
    "error",
    "seconds",
    "seconds_min",
    "cpu_seconds",
    "repeats",
    "batch",
    "rays",
    "evaluations",
    "newton_iterations",
    "status",
    "mismatched",
    "timed_equals_trace",
]


def write_csv(path, rows, columns=None):
    columns = columns or list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


_COLORS = {
    "euler": "#7f7f7f",
    "s2": "#bcbd22",
    "s4": "#ff7f0e",
    "s4-9": "#8c564b",
    "s2-sym": "#17becf",
    "s4-sym": "#1f77b4",
    "gl2": "#e377c2",
    "gl4": "#d62728",
    "gl6": "#9467bd",
    "gl8": "#8c564b",
    "rk4": "#2ca02c",
    "sv": "#aec7e8",
    "yoshida4": "#98df8a",
    "bm4": "#ffbb78",
    "yoshida6": "#c5b0d5",
    "kl6": "#000000",
}
_MARKERS = {
    "euler": ".",
    "s2": "v",
    "s4": "^",
    "s4-9": "<",
    "s2-sym": ">",
    "s4-sym": "s",
    "gl2": "p",
    "gl4": "o",
    "gl6": "D",
    "gl8": "d",
    "rk4": "x",
    "sv": "1",
    "yoshida4": "2",
    "bm4": "3",
    "yoshida6": "4",
    "kl6": "+",
}


def plot_problem(path, problem_rows, title, error_label):
    """error against time and against evaluations, log-log, one line per
    series; a third panel: error against time in autodiff mode, when measured."""
    from matplotlib.figure import Figure

    modes = list(dict.fromkeys(r["mode"] for r in problem_rows))
    panels = [("seconds", "symbolic"), ("evaluations", "symbolic")] + [("seconds", m) for m in modes if m != "symbolic"]
    fig = Figure(figsize=(5.2 * len(panels), 4.6), layout="constrained")
    axes = fig.subplots(1, len(panels), sharey=True)
    for ax, (x, mode) in zip(np.atleast_1d(axes), panels):
        rows = [r for r in problem_rows if r["mode"] == mode]
        for label in dict.fromkeys(r["series"] for r in rows):
            pts = [r for r in rows if r["series"] == label and np.isfinite(r["error"]) and r["error"] > 0]
            if not pts:
                continue
            scheme = pts[0]["scheme"]
            fp = pts[0]["solver"] == "fixed_point"
            ax.loglog(
                [r[x] for r in pts],
                [r["error"] for r in pts],
                label=label,
                color=_COLORS.get(scheme),
                marker=_MARKERS.get(scheme, "o"),
                markersize=4,
                linewidth=1.3,
                linestyle="--" if fp else "-",
                markerfacecolor="none" if fp else None,
            )
        ax.set_xlabel(
            "wall time per run (s), threads=1"
            if x == "seconds"
            else "Hamiltonian evaluations (gradient or Hessian at a point)"
        )
        ax.set_title(f"{mode}: error vs {'time' if x == 'seconds' else 'evaluations'}", fontsize=10)
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.1)
    first = np.atleast_1d(axes)[0]
    first.set_ylabel(error_label)
    first.legend(fontsize=7, ncol=2, loc="lower left")
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=100)


def machine_info():
    info = dict(python=sys.version.split()[0], platform=platform.platform(), cpus=os.cpu_count())
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        from symgen.build import cache as build

        info["compiler"] = build.compiler()[1]
        info["flags"] = " ".join(build.base_flags())
    except Exception:
        pass
    return info


# --------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------


def _prebuild(jobs, tasks, log):
    """Compile the kernels in `jobs` worker processes first (the compiler runs
    in parallel; the disk cache then serves the measuring process)."""
    if jobs <= 1 or not tasks:
        return
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        for f in [ex.submit(_build_one, *t) for t in tasks]:
            try:
                f.result()
            except Exception as e:  # the measuring process reports it properly
                if log:
                    log(f"  prebuild: {type(e).__name__}: {e}")
    if log:
        log(f"compiled {len(tasks)} kernels in {jobs} processes: {time.perf_counter() - t0:.1f} s")


def _build_one(kind, name, scheme, mode):
    if kind == "model":
        compile_kernel(models.BUILTIN[name](), scheme=scheme, mode=mode)
    else:
        from symgen.tracing import scenes

        sc = scenes.BUILTIN[name]()
        compile_kernel(sc.traced, scheme=scheme, mode=mode, events=[o.expr for o in sc.objects])


def _build_spec(problem, series):
    if problem.kind == "ode":
        return ("model", problem.model, series.scheme, series.mode)
    return ("scene", problem.scene.name, series.scheme, series.mode)


def run(
    quick=False,
    out=DEFAULT_OUT,
    problems=None,
    schemes=None,
    modes=None,
    repeats=None,
    jobs=2,
    plots=True,
    log=print,
    budget=None,
):
    """Measure, write out/bench.csv, out/summary.csv, out/meta.json and one PNG per
    problem; return (rows, summary, meta). budget: seconds of one call after which a
    sweep stops refining (default: the quick or full configuration's)."""
    cfg = dict(QUICK if quick else FULL)
    if budget is not None:
        cfg["budget"] = float(budget)
    if schemes:
        cfg["schemes"] = cfg["ray_schemes"] = tuple(schemes)
    if repeats:
        cfg["repeats"] = int(repeats)
    wanted = list(problems or PROBLEMS)
    unknown = [p for p in wanted if p not in PROBLEMS]
    if unknown:
        raise ValueError(f"unknown problems {unknown}; available: {', '.join(PROBLEMS)}")
    modes = list(modes or cfg["modes"])
    t_start = time.perf_counter()
    meta = dict(
        quick=quick,
        config={k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
        machine=machine_info(),
        load_average_start=_loadavg(),
        problems={},
    )
    meta["modes"] = modes
    probs = {}
    for name in wanted:
        prob = probs[name] = PROBLEMS[name](quick)
        from symgen.tools.cost import applicable

        allowed = cfg["ray_schemes"] if prob.kind == "rays" else cfg["schemes"]
        meta["problems"][name] = dict(
            title=prob.title,
            reference=prob.reference,
            kind=prob.kind,
            error=prob.error_label or OdeProblem.error_label,
            not_applicable={s: applicable(s, _ham(prob))[1] for s in allowed if not applicable(s, _ham(prob))[0]},
            **(
                {"T": prob.T, "q0": np.atleast_1d(prob.q0).tolist(), "p0": np.atleast_1d(prob.p0).tolist()}
                if prob.kind == "ode"
                else {}
            ),
            **getattr(prob, "info", {}),
        )
    tasks = list(dict.fromkeys(_build_spec(p, s) for p in probs.values() for s in series_for(p, cfg, modes)))
    _prebuild(jobs, tasks, log)
    t_built = time.perf_counter()
    kernels = _Kernels()
    rows = []
    for name, prob in probs.items():
        if log:
            log(f"{name}: {prob.title}; {prob.reference}")
        prows = []
        for s in series_for(prob, cfg, modes):
            prows.extend(sweep(prob, s, kernels, cfg, log))
        t0 = time.perf_counter()
        time_rounds(prows, cfg["repeats"])
        if log:
            log(f"  timed {len(prows)} points in {cfg['repeats']} interleaved rounds: {time.perf_counter() - t0:.1f} s")
        rows.extend(prows)
    meta["seconds_total"] = time.perf_counter() - t_start
    meta["seconds_until_compiled"] = t_built - t_start
    meta["load_average_end"] = _loadavg()
    summary = summary_rows(rows)
    if out:
        outdir = Path(out)
        outdir.mkdir(parents=True, exist_ok=True)
        write_csv(outdir / "bench.csv", rows, COLUMNS)
        write_csv(outdir / "summary.csv", summary)
        (outdir / "meta.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
        (outdir / "tables.md").write_text(
            "<!-- written by symgen bench; rows of bench.csv with error <= target, cheapest by time and by "
            "evaluations -->\n\n" + "\n".join(paper_table(rows, m) for m in modes) + "\n"
        )
        if plots:
            for name in wanted:
                pr = [r for r in rows if r["problem"] == name]
                info = meta["problems"][name]
                plot_problem(
                    outdir / f"{name}.png",
                    pr,
                    f"{name}: {info['title']}\nreference: {info['reference']}",
                    info["error"],
                )
    if log:
        log(format_summary(summary))
        log(f"total {meta['seconds_total']:.1f} s")
    return rows, summary, meta


def _loadavg():
    try:
        return list(os.getloadavg())
    except OSError:  # pragma: no cover
        return None


def format_summary(summary):
    lines = [
        "cheapest measured point reaching each error (symbolic mode unless marked):",
        f"{'problem':20s} {'mode':9s} {'error <=':>9s}  {'by time':24s} {'by evaluations':24s}",
    ]
    for s in summary:
        t = f"{s['cheapest_by_seconds']} {s['seconds'] * 1e3:.3g} ms" if s["cheapest_by_seconds"] else "-"
        e = f"{s['cheapest_by_evaluations']} {s['evaluations']:.4g}" if s["cheapest_by_evaluations"] else "-"
        lines.append(f"{s['problem']:20s} {s['mode']:9s} {s['target']:9.0e}  {t:24s} {e:24s}")
    return "\n".join(lines)


# --------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------


def add_bench_parser(subparsers):
    """Register `symgen bench` on an argparse subparsers object."""
    b = subparsers.add_parser(
        "bench",
        help="work-precision benchmarks: CSV and PNG plots",
        description="Error against wall time and against Hamiltonian evaluations "
        "for every scheme on problems with exact or independent references.",
    )
    b.add_argument("--quick", action="store_true", help="a small smoke run (about a minute)")
    b.add_argument("--out", default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")
    b.add_argument("--problems", nargs="+", choices=list(PROBLEMS), help="default: all")
    b.add_argument("--schemes", nargs="+", choices=list(REGISTRY), help="default: all (--quick: a few)")
    b.add_argument("--modes", nargs="+", choices=["symbolic", "autodiff"])
    b.add_argument("--repeats", type=int_range(1, 1000), help="timing repeats per point (median)")
    b.add_argument("--jobs", type=int_range(1, 64), default=2, help="processes that compile the kernels first")
    b.add_argument("--no-plots", action="store_true")
    b.set_defaults(func=cmd_bench)
    return b


def cmd_bench(args):
    run(
        quick=args.quick,
        out=args.out,
        problems=args.problems,
        schemes=args.schemes,
        modes=args.modes,
        repeats=args.repeats,
        jobs=args.jobs,
        plots=not args.no_plots,
    )
    print(f"wrote {args.out}/bench.csv, summary.csv, meta.json" + ("" if args.no_plots else " and *.png"))
    return 0


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(prog="python -m symgen.bench")
    sub = ap.add_subparsers(dest="command")
    p = add_bench_parser(sub)
    args = p.parse_args(argv)
    return cmd_bench(args)


if __name__ == "__main__":
    sys.exit(main())
