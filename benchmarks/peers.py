"""symgen against its peers on the paper's black hole, at equal accuracy.

    python benchmarks/peers.py [--quick] [--out FILE.json] [--markdown FILE.md] [--rays N]
                               [--repeats R] [--render-sizes 100,1000] [--no-tune] [--threads-only]

The rays: N (default 2000) rays of the paper's Schwarzschild scene
(symgen.scenes.schwarzschild(): rg = 1, camera at (-30, 0, 0), sky sphere
r = 1000), leaving the camera with impact parameters b log-uniform over
[1.05 b_c, 20] (b_c = 3 sqrt(3)/2 rg; the two ends included) in random orbit
planes (seed 1). Every ray escapes to the sky sphere. The reference is the
exact orbit integral symgen.tools.exact.schwarzschild_sweep(b, rg, 30, 1000) (mpmath,
cached on disk after the first run). The error of a ray is the angle between
where it meets the sky sphere and where the exact solution meets it (in-plane
and out-of-plane error together); the error of a peer is the maximum over the
set. Every peer is tuned, by bisection in log space on its step or tolerance,
to the largest setting whose maximum error is <= 1e-8 rad (the tuned setting is
printed), and then timed.

Peers, all integrating the same Hamiltonian:
  symgen   symgen.trace(scene, origins, directions, scheme=...): the generated
           Gauss-Legendre kernel on K = g(q) H (t removed, the scene's time
           transformation g = r^2/(r + 3 rg)), SIMD packets, fixed-point
           iteration. "default" is the default render setting (the scene's
           own: gl8, dt 0.75, iteration tolerance 1e-9); the tuned rows bisect
           dt for gl4, gl6 and gl8 iterated to 1e-14.
  heyoka   heyoka.py's Taylor integrator in batch mode (taylor_adaptive_batch),
           Hamilton's equations of the same K, converted from the sympy
           expression (heyoka.from_sympy) and differentiated by heyoka
           (heyoka.diff); terminal events r^2 = R^2 and r^2 = rg^2; lanes are
           refilled with the next ray when theirs ends. Tuned: tol (with
           compact_mode, batch = heyoka.recommended_simd_size(), for quick JIT);
           then that batch, 4 and 8 without compact mode (heyoka's default)
           are tried at that tol and the fastest is timed. JIT compilation is not
           timed (reported apart; heyoka caches it on disk).
  scipy    scipy.integrate.solve_ivp(method="DOP853") on sympy.lambdify of
           Hamilton's equations of K (math module, cse=True), terminal events
           r = R and r = rg. Tuned: rtol (= atol). Slow: tuned and timed on a
           subset (the first 50 rays, which include the hardest, b = 1.05 b_c).
  numpy    classical RK4, all rays at once as numpy arrays, fixed step dt in
           the transformed time of K (the right-hand side: sympy.lambdify of
           the same equations, numpy module); finished rays are dropped from
           the arrays; the sky crossing is located by regula falsi on the
           fraction of the last step. Tuned: dt.
  c-rk4    benchmarks/peer_rk4.c, "the kernel one would write by hand": plain C
           RK4 on Hamilton's equations of the reduced eq. 11 written out by hand,
           in the affine parameter, step h = eps r; cc -O3 -march=native
           -fopenmp, called through cffi; OpenMP over rays. Tuned: eps.

Timing: wall time of the whole call that traces the set (for symgen,
symgen.trace including its Python set-up and post-processing; for the others
their own loop), from initial states to exit points (the initial states are
made once by scene.start and shared). The peers are run in interleaved rounds
(R rounds, default 5; scipy 3), so that a change of machine load hits all of
them alike, and the median per peer is reported. Threads: symgen and c-rk4 at
1 and 2 threads (OpenMP), heyoka at 1 and 2 (one integrator per Python thread:
it gains only while heyoka's C++ runs without the GIL; the lane-refill loop is
Python), numpy and scipy at 1.

symgen's fastest configuration: gl6 and gl8 x newton_tol 1e-14 ... 1e-8, dt
tuned for each, the fastest by CPU time at 1 thread ("symgen fastest"); the
"Kernel.trace only" rows call the same kernel without symgen.trace's Python.

Also reported: the CPU time the process got (a shared machine gives it less
than a core per thread; "CPU use" = CPU seconds / wall seconds); symgen's
1 -> 2 thread speed-up, also on the set tiled 10x (--threads-only runs just
that, for a quiet moment); flops per ray (symgen: the
generated gradient's flop count, Kernel.flops, times the gradient evaluations
per ray, plus the Gauss-Legendre stage arithmetic counted from the loops of
templates/sg_packet.h; c-rk4: counted by hand in peer_rk4.c); the fraction of
the machine's peak double-precision rate that is (see --peak-* options; the
clock, where /proc/cpuinfo does not give it, is estimated by a loop of
dependent integer adds, one per cycle); and the seconds of symgen.render of
the paper's scene at the given sizes (the scene's defaults, all threads). --quick (a smoke test, well under a
minute once the kernels are cached): 100 rays, fixed settings (no bisection;
the accuracy is still checked), 1 round, a 40x40 render; peers whose package
is missing (heyoka, scipy) are skipped with a message.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import sympy as sp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import symgen  # noqa: E402
from symgen import scenes  # noqa: E402
from symgen.tools import bench, exact  # noqa: E402
from symgen.tracing import trace as tracing  # noqa: E402

RG = 1.0
CAM = np.array([-30.0, 0.0, 0.0])
R_SKY = 1000.0
B_MAX = 20.0
TARGET = 1e-8
SEED = 1
# settings used by --quick and --no-tune (the results of a tuning run of this
# script on the development machine, rounded down to a safe side; a run
# without --no-tune re-tunes and prints its own)
PRESET = {
    "symgen-gl4": 0.03,
    "symgen-gl6": 0.32,
    "symgen-gl8": 0.8,
    "symgen-fastest": ("gl8", 1e-9, 0.75),
    "heyoka": 5e-13,
    "scipy": 1.5e-8,
    "numpy": 0.026,
    "c-rk4": 0.008,
}


def default_label(scene):
    sch, dt, tol = scene.integration()
    return f"symgen default ({sch}, dt {dt:g}, tol {tol:g})"


def log(*a):
    print(*a, flush=True)


# --- the rays and their exact exits ----------------------------------------------
def rays_with_impact(scene, b, planes):
    """Directions from CAM whose conserved impact parameter L/E is b, in orbit
    planes rotated about the x axis (symgen.tools.bench.impact_rays), with their
    initial states."""
    origins, d, L = bench.impact_rays(scene, b, planes)
    q, p = scene.start(scene, origins, d)
    return origins, d, L, q, p


def _cache_dir():
    d = Path(os.environ.get("SYMGEN_CACHE_DIR") or Path.home() / ".cache" / "symgen")
    d.mkdir(parents=True, exist_ok=True)
    return d


def _sweep_chunk(L):
    return exact.schwarzschild_sweep(L, RG, -CAM[0], R_SKY)


def exact_sweeps(L):
    """schwarzschild_sweep for every ray (mpmath: ~20 ms a ray), cached on disk."""
    key = hashlib.sha256(np.ascontiguousarray(L).tobytes() + repr((RG, CAM[0], R_SKY)).encode()).hexdigest()[:20]
    path = _cache_dir() / f"peers_sweep_{key}.npy"
    if path.exists():
        return np.load(path)
    t0 = time.perf_counter()
    chunks = np.array_split(L, min(len(L), os.cpu_count() or 1))
    if len(chunks) > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(len(chunks)) as pool:
            out = np.concatenate(pool.map(_sweep_chunk, chunks))
    else:
        out = _sweep_chunk(L)
    np.save(path, out)
    log(f"exact sweeps of {len(L)} rays: {time.perf_counter() - t0:.1f} s (cached in {path})")
    return out


class RaySet:
    def __init__(self, scene, n, seed=SEED):
        bc = exact.critical_impact_parameter(RG)
        rng = np.random.default_rng(seed)
        lo, hi = math.log(1.05 * bc), math.log(B_MAX)
        u = rng.uniform(0, 1, n)
        if n >= 2:
            u[0], u[1] = 0.0, 1.0
        b = np.exp(lo + (hi - lo) * u)
        planes = rng.uniform(0, 2 * np.pi, n)
        self.origins, self.directions, self.L, self.q0, self.p0 = rays_with_impact(scene, b, planes)
        self.b = b
        self.n = n
        sweep = exact_sweeps(self.L)
        # exact exit point: angle `sweep` from CAM in the orbit plane (CAM, direction)
        e1 = CAM / np.linalg.norm(CAM)
        perp = self.directions - (self.directions @ e1)[:, None] * e1
        e2 = perp / np.linalg.norm(perp, axis=1, keepdims=True)
        self.exit = np.cos(sweep)[:, None] * e1 + np.sin(sweep)[:, None] * e2

    def errors(self, positions, idx=None):
        """Angle (rad) between each ray's end point and the exact exit point."""
        ex = self.exit if idx is None else self.exit[idx]
        pos = np.asarray(positions, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = pos / np.linalg.norm(pos, axis=1, keepdims=True)
            ang = 2 * np.arcsin(np.clip(np.linalg.norm(u - ex, axis=1) / 2, 0, 1))
        # a ray that did not end on the sky sphere counts as a failure
        ok = np.isfinite(ang) & (np.abs(np.linalg.norm(pos, axis=1) / R_SKY - 1) < 1e-6)
        return np.where(ok, ang, np.inf)


# --- Hamilton's equations of the traced K, from sympy -----------------------------
def hamilton_equations(scene):
    """[dq/ds, dp/ds] = [dK/dp, -dK/dq] of the traced Hamiltonian with its
    parameters substituted; (symbols q+p, list of 6 expressions, K)."""
    ham = scene.traced
    K = ham.expr.subs(dict(ham.params))
    args = list(ham.q) + list(ham.p)
    rhs = [sp.diff(K, pi) for pi in ham.p] + [-sp.diff(K, qi) for qi in ham.q]
    return args, rhs, K


# --- peers -------------------------------------------------------------------------
class SymgenPeer:
    """symgen.trace; scheme, dt, newton_tol None: the scene's defaults."""

    def __init__(self, scene, scheme=None, dt=None, newton_tol=None):
        self.scene, self.dt, self.newton_tol = scene, dt, newton_tol
        self.scheme = scene.integration(scheme)[0]
        self.last = None

    def trace(self, rays, threads=None, idx=None):
        o, d = (rays.origins, rays.directions) if idx is None else (rays.origins[idx], rays.directions[idx])
        r = symgen.trace(self.scene, o, d, scheme=self.scheme, dt=self.dt, threads=threads, newton_tol=self.newton_tol)
        self.last = r
        return np.where((r.status == "sky")[:, None], r.position, np.nan)


class SymgenKernelPeer:
    """The same kernel called directly (Kernel.trace on the shared initial
    states): symgen.trace without its Python set-up and post-processing
    (scene.start, the energy check, the exit directions)."""

    def __init__(self, scene, scheme=None, dt=None, newton_tol=None):
        self.scheme, scene_dt, scene_tol = scene.integration(scheme)
        self.scene = scene
        self.dt = scene_dt if dt is None else dt
        self.newton_tol = scene_tol if newton_tol is None else newton_tol
        self.kernel, _ = tracing.kernel_for(scene, self.scheme, "symbolic")
        self.params = {str(k): v for k, v in scene.traced.params.items()}
        self.last = None

    def trace(self, rays, threads=None, idx=None):
        q, p = (rays.q0, rays.p0) if idx is None else (rays.q0[idx], rays.p0[idx])
        r = self.kernel.trace(
            q,
            p,
            dt=self.dt,
            max_steps=self.scene.max_steps,
            params=self.params,
            threads=threads,
            newton_tol=self.newton_tol,
            solver="fixed_point",
        )
        self.last = r
        sky = (r.status == "event") & (r.info["event"] == 0)
        return np.where(sky[:, None], r.q[:, :3], np.nan)


class CRK4Peer:
    """benchmarks/peer_rk4.c, compiled here with the system cc."""

    CDEF = """
    int peer_rk4_openmp(void);
    int peer_rk4_flops_rhs(void);
    int peer_rk4_flops_step_extra(void);
    long peer_clock_loop(long n);
    void peer_rk4_trace(long n, const double *y0, double rg, double R, double eps, long max_steps,
                        int nthreads, double *y_out, long *steps, long *nrhs, int *status);
    """

    def __init__(self, eps=None):
        import cffi

        src = (HERE / "peer_rk4.c").read_text()
        cc = os.environ.get("CC", "cc")
        flags = ["-O3", "-march=native", "-fopenmp", "-shared", "-fPIC"]
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        key = hashlib.sha256((src + cc + ver + " ".join(flags)).encode()).hexdigest()[:16]
        so = _cache_dir() / f"peer_rk4_{key}.so"
        if not so.exists():
            with tempfile.TemporaryDirectory() as tmp:
                c = Path(tmp) / "peer_rk4.c"
                c.write_text(src)
                out = Path(tmp) / "peer_rk4.so"
                subprocess.run([cc, *flags, str(c), "-o", str(out), "-lm"], check=True)
                os.replace(out, so)
        self.ffi = cffi.FFI()
        self.ffi.cdef(self.CDEF)
        self.lib = self.ffi.dlopen(str(so))
        self.compiler = f"{cc} {' '.join(flags)} ({ver})"
        self.eps = eps
        self.last = None

    def trace(self, rays, threads=2, idx=None, max_steps=1_000_000):
        q, p = (rays.q0, rays.p0) if idx is None else (rays.q0[idx], rays.p0[idx])
        y0 = np.ascontiguousarray(np.hstack([q, p]))
        n = len(y0)
        out = np.empty_like(y0)
        steps = np.zeros(n, dtype=np.int64)
        nrhs = np.zeros(n, dtype=np.int64)
        status = np.zeros(n, dtype=np.int32)
        f = self.ffi.from_buffer
        self.lib.peer_rk4_trace(
            n,
            f("double[]", y0),
            RG,
            R_SKY,
            self.eps,
            max_steps,
            threads or 2,
            f("double[]", out),
            f("long[]", steps),
            f("long[]", nrhs),
            f("int[]", status),
        )
        self.last = {"steps": steps, "rhs": nrhs, "status": status}
        return np.where((status == 1)[:, None], out[:, :3], np.nan)

    def flops_per_ray(self):
        st, ev = self.last["steps"], self.last["rhs"]
        return float(np.mean(ev * self.lib.peer_rk4_flops_rhs() + st * self.lib.peer_rk4_flops_step_extra()))


class NumpyRK4Peer:
    """All rays at once: RK4 with a fixed step dt in the transformed time."""

    def __init__(self, scene, dt=None):
        args, rhs, _ = hamilton_equations(scene)
        self.f = sp.lambdify(args, rhs, modules="numpy", cse=True)
        self.dt = dt
        self.last = None

    def _rhs(self, Y):
        out = self.f(*Y)
        return np.array([np.broadcast_to(o, Y.shape[1:]) for o in out])

    def _step(self, Y, h):
        k1 = self._rhs(Y)
        k2 = self._rhs(Y + 0.5 * h * k1)
        k3 = self._rhs(Y + 0.5 * h * k2)
        k4 = self._rhs(Y + h * k3)
        return Y + h / 6.0 * (k1 + 2 * (k2 + k3) + k4)

    def _locate(self, Y0, h, target):
        """Fraction th of the step with r(th) = target (Illinois regula falsi, all
        the crossing rays at once); returns the states there."""
        r = lambda Y: np.sqrt(Y[0] ** 2 + Y[1] ** 2 + Y[2] ** 2)
        lo, hi = np.zeros(Y0.shape[1]), np.ones(Y0.shape[1])
        glo = r(Y0) - target
        best = self._step(Y0, h)
        ghi = r(best) - target
        gbest = np.abs(ghi)
        side = np.zeros(Y0.shape[1])
        for _ in range(60):
            th = (lo * ghi - hi * glo) / (ghi - glo)
            bad = ~((th > lo) & (th < hi))
            th = np.where(bad, 0.5 * (lo + hi), th)
            Y = self._step(Y0, th * h)
            g = r(Y) - target
            better = np.abs(g) < gbest
            best = np.where(better, Y, best)
            gbest = np.where(better, np.abs(g), gbest)
            if np.all(gbest <= 1e-12 * target):
                break
            same = (g < 0) == (glo < 0)
            ghi = np.where(same & (side == 1), 0.5 * ghi, ghi)
            glo = np.where(~same & (side == -1), 0.5 * glo, glo)
            lo, glo = np.where(same, th, lo), np.where(same, g, glo)
            hi, ghi = np.where(same, hi, th), np.where(same, ghi, g)
            side = np.where(same, 1, -1)
        return best

    def trace(self, rays, threads=None, idx=None, max_steps=100_000):
        q, p = (rays.q0, rays.p0) if idx is None else (rays.q0[idx], rays.p0[idx])
        Y = np.hstack([q, p]).T.copy()  # (6, n)
        n = Y.shape[1]
        alive = np.arange(n)
        out = np.full((n, 6), np.nan)
        steps = np.zeros(n, dtype=np.int64)
        h = self.dt
        for k in range(max_steps):
            if alive.size == 0:
                break
            Y1 = self._step(Y, h)
            r1 = np.sqrt(Y1[0] ** 2 + Y1[1] ** 2 + Y1[2] ** 2)
            sky, hole = r1 >= R_SKY, r1 <= RG
            ended = sky | hole
            if np.any(ended):
                for sel, target in ((sky, R_SKY), (hole, RG)):
                    if np.any(sel):
                        out[alive[sel]] = self._locate(Y[:, sel], h, target).T
                        if target == RG:
                            out[alive[sel], :3] = np.nan  # not on the sky
                steps[alive[ended]] = k + 1
                Y, alive = Y1[:, ~ended], alive[~ended]
            else:
                Y = Y1
        steps[alive] = max_steps
        self.last = {"steps": steps}
        return out[:, :3]


class ScipyPeer:
    """solve_ivp(DOP853) one ray at a time, on the lambdified equations of K."""

    def __init__(self, scene, rtol=None):
        from scipy.integrate import solve_ivp

        self.solve_ivp = solve_ivp
        args, rhs, _ = hamilton_equations(scene)
        f = sp.lambdify(args, rhs, modules="math", cse=True)
        self.fun = lambda s, y: f(*y)

        def sky(s, y):
            return y[0] * y[0] + y[1] * y[1] + y[2] * y[2] - R_SKY * R_SKY

        sky.terminal, sky.direction = True, 1

        def hole(s, y):
            return y[0] * y[0] + y[1] * y[1] + y[2] * y[2] - RG * RG

        hole.terminal, hole.direction = True, -1
        self.events = [sky, hole]
        self.rtol = rtol
        self.last = None

    def trace(self, rays, threads=None, idx=None):
        ids = np.arange(rays.n) if idx is None else np.asarray(idx)
        out = np.full((len(ids), 3), np.nan)
        nfev = np.zeros(len(ids), dtype=np.int64)
        for j, i in enumerate(ids):
            y0 = np.concatenate([rays.q0[i], rays.p0[i]])
            sol = self.solve_ivp(
                self.fun, (0.0, 1e4), y0, method="DOP853", rtol=self.rtol, atol=self.rtol, events=self.events
            )
            nfev[j] = sol.nfev
            if sol.status == 1 and len(sol.y_events[0]):
                out[j] = sol.y_events[0][0][:3]
        self.last = {"nfev": nfev}
        return out


class HeyokaPeer:
    """heyoka.py's Taylor integrator in batch mode, one integrator per thread."""

    def __init__(self, scene, tol=None, batch=None, compact_mode=True):
        import heyoka as hy

        self.hy = hy
        ham = scene.traced
        K = ham.expr.subs(dict(ham.params))
        syms = list(ham.q) + list(ham.p)
        hv = hy.make_vars(*[str(s) for s in syms])
        Kh = hy.from_sympy(K, s_dict=dict(zip(syms, hv)))
        rhs = [hy.diff(Kh, v) for v in hv[3:]] + [-hy.diff(Kh, v) for v in hv[:3]]
        self.sys = list(zip(hv, rhs))
        x, y, z = hv[:3]
        self.r2 = x * x + y * y + z * z
        self.batch = batch or hy.recommended_simd_size()
        self.compact_mode = compact_mode
        self.tol = None
        self.jit_seconds = {}
        self.last = None
        if tol is not None:
            self.set_tol(tol)

    def set_tol(self, tol):
        if tol == self.tol:
            return
        hy = self.hy
        evs = [hy.t_event_batch(self.r2 - R_SKY * R_SKY), hy.t_event_batch(self.r2 - RG * RG)]
        t0 = time.perf_counter()
        self.ta = hy.taylor_adaptive_batch(
            self.sys, state=np.zeros((6, self.batch)), t_events=evs, tol=tol, compact_mode=self.compact_mode
        )
        self.jit_seconds[tol] = time.perf_counter() - t0
        self.tol = tol
        self.order = self.ta.order
        self._copies = [self.ta]

    def _run(self, ta, Y, out, status, T=1e4):
        """Trace the rows of Y; a lane whose ray ends takes the next one."""
        n, B = len(Y), self.batch
        lane = [-1] * B
        nxt = 0
        times = np.array(ta.time, dtype=float)
        tf = times.copy()
        st = ta.state
        while True:
            for l in range(B):
                if lane[l] < 0 and nxt < n:
                    lane[l] = nxt
                    st[:, l] = Y[nxt]
                    times[l], tf[l] = 0.0, T
                    nxt += 1
            if all(v < 0 for v in lane):
                break
            for l in range(B):
                if lane[l] < 0:
                    tf[l] = times[l]
            ta.set_time(times)
            ta.reset_cooldowns()
            ta.propagate_until(tf)
            times = np.array(ta.time, dtype=float)
            for l, res in enumerate(ta.propagate_res):
                if lane[l] < 0:
                    continue
                code = int(res[0])
                if -1000 < code < 0:  # terminal event -(k + 1)
                    status[lane[l]] = -code
                    out[lane[l]] = st[:, l]
                    lane[l] = -1
                elif times[l] >= T:
                    status[lane[l]] = 0
                    out[lane[l]] = st[:, l]
                    lane[l] = -1

    def trace(self, rays, threads=1, idx=None):
        q, p = (rays.q0, rays.p0) if idx is None else (rays.q0[idx], rays.p0[idx])
        Y = np.hstack([q, p])
        out = np.full_like(Y, np.nan)
        status = np.full(len(Y), -1)
        threads = threads or 1
        while len(self._copies) < threads:
            self._copies.append(copy.deepcopy(self.ta))
        if threads == 1:
            self._run(self.ta, Y, out, status)
        else:
            parts = np.array_split(np.arange(len(Y)), threads)
            outs = [np.full((len(pp), 6), np.nan) for pp in parts]
            sts = [np.full(len(pp), -1) for pp in parts]
            ths = [
                threading.Thread(target=self._run, args=(self._copies[k], Y[pp], outs[k], sts[k]))
                for k, pp in enumerate(parts)
            ]
            for t in ths:
                t.start()
            for t in ths:
                t.join()
            for k, pp in enumerate(parts):
                out[pp], status[pp] = outs[k], sts[k]
        self.last = {"status": status}
        return np.where((status == 1)[:, None], out[:, :3], np.nan)


# --- tuning ----------------------------------------------------------------------
def max_error(peer, rays, setter, value, idx=None, threads=None):
    setter(value)
    pos = peer.trace(rays, threads=threads, idx=idx)
    return float(np.max(rays.errors(pos, idx)))


def tune(name, peer, rays, setter, start, iters, idx=None, threads=None, grow=2.0):
    """Largest setting (step or tolerance: larger = faster, less accurate) with
    max error <= TARGET, by bisection in log space from `start`."""
    hist = []

    def err(v):
        e = max_error(peer, rays, setter, v, idx, threads)
        hist.append((v, e))
        log(f"  {name}: {v:.6g} -> max error {e:.3g}")
        return e

    good, bad = None, None
    v = start
    for _ in range(12):  # bracket
        if err(v) <= TARGET:
            good = v
            if bad is not None:
                break
            v *= grow
        else:
            bad = v
            if good is not None:
                break
            v /= grow
    if good is None:
        raise RuntimeError(f"{name}: no setting met the target {TARGET}")
    if bad is not None:
        for _ in range(iters):
            mid = math.sqrt(good * bad)
            if err(mid) <= TARGET:
                good = mid
            else:
                bad = mid
    e = max_error(peer, rays, setter, good, idx, threads)
    log(f"  {name}: tuned setting {good:.6g} (max error {e:.3g})")
    return good, e, hist


# --- timing ----------------------------------------------------------------------
def timed(fn, cpu=None):
    """Wall seconds of fn(); with a list `cpu`, the process's CPU seconds (all
    its threads) are appended to it."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    t = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(time.process_time() - c0)
    return t


def loadavg():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def _simd_width():
    try:
        from symgen import build

        return build.simd_width()
    except Exception:
        return None


# --- flops -----------------------------------------------------------------------
def gauss_stage_flops(S, D):
    """Flops of Gauss-Legendre's stage arithmetic besides the gradients, from
    the loops of templates/sg_packet.h (fixed-point iteration), N = 2D:
    per iteration: stage points y = x + z (S N adds), and per unknown the sum
    h a_ij f_j (2 S), its sign and step factor, the residual, its scaling and
    the NaN sum (4); per step: the b-weighted sums with h (N (2 S + 1)), the
    state update (N), the extrapolated starting guess (S N (2 S + 1)) and the
    two event functions (about 8). The update reuses the last iteration's
    derivatives: no stage points or gradients of its own."""
    N = 2 * D
    per_iter = S * N + S * N * (2 * S + 4)
    per_step = N * (2 * S + 1) + N + S * N * (2 * S + 1) + 8
    return per_iter, per_step


def scalar_gradient_ns(kernel, params, npts=100_000, repeats=5):
    """ns per gradient evaluation of the generated code called one point at a
    time (sg_derivatives, a plain C loop, one thread), at random points with
    1.5 < r < 1000 and |p| ~ 1."""
    rng = np.random.default_rng(2)
    u = rng.normal(size=(npts, 3))
    q = u / np.linalg.norm(u, axis=1, keepdims=True) * np.exp(rng.uniform(np.log(1.5), np.log(1000), (npts, 1)))
    p = rng.normal(size=(npts, 3))
    q, p = np.ascontiguousarray(q), np.ascontiguousarray(p)
    dq, dp = np.empty_like(q), np.empty_like(p)
    par = np.array(kernel.hamiltonian.param_vector(params), dtype=float)
    ffi = kernel._lib and __import__("symgen.runtime.kernel", fromlist=["_ffi"])._ffi
    b = lambda a: ffi.from_buffer("double[]", a)
    args = (b(q), b(p), b(par), b(dq), b(dp), ffi.NULL, ffi.NULL, ffi.NULL)
    ts = [timed(lambda: kernel._lib.sg_derivatives(0, npts, *args)) for _ in range(repeats)]
    return statistics.median(ts) / npts * 1e9


def breakdown(scene, rays, P):
    """Seconds per ray of symgen.trace against Kernel.trace alone (the Python
    around the kernel), and ns per gradient evaluation inside the packet
    kernel (everything included: stage arithmetic, event checks, idle lanes)
    against one scalar call of the generated gradient."""
    out = {}
    params = {str(k): v for k, v in scene.traced.params.items()}
    for full, only in (
        (default_label(scene), "symgen default, Kernel.trace only"),
        ("symgen fastest", "symgen fastest, Kernel.trace only"),
    ):
        if full not in P or only not in P:
            continue
        f, k = P[full], P[only]
        sch = k["scheme"]
        kern = tracing.scene_kernel(scene, sch, "symbolic")
        ns_scalar = scalar_gradient_ns(kern, params)
        g = k["gradient_evaluations_per_ray"]
        entry = {
            "scheme": sch,
            "dt": k["dt"],
            "gradient_evaluations_per_ray": g,
            "steps_per_ray": k["steps_per_ray"],
            "iterations_per_step": k["iterations_per_step"],
            "scalar_gradient_ns": ns_scalar,
            "grad_flops": k["grad_flops"],
        }
        for th in (1, 2):
            tf, tk = 1 / f[f"rays_per_second_{th}t"], 1 / k[f"rays_per_second_{th}t"]
            entry[f"us_per_ray_trace_{th}t"] = tf * 1e6
            entry[f"us_per_ray_kernel_{th}t"] = tk * 1e6
            entry[f"python_share_{th}t"] = max(0.0, 1 - tk / tf)
            entry[f"ns_per_gradient_in_kernel_{th}t"] = tk * th / g * 1e9  # per core
        entry["scalar_gradients_per_ray_us"] = g * ns_scalar / 1e3
        out[full] = entry
        log(
            f"{full}: {g:.0f} gradient evaluations/ray ({k['steps_per_ray']:.0f} steps x "
            f"{g / k['steps_per_ray']:.1f}); kernel {entry['ns_per_gradient_in_kernel_1t']:.1f} ns per "
            f"gradient (1 thread, all included) vs {ns_scalar:.1f} ns for one scalar gradient call; "
            f"Python around the kernel: {100 * entry['python_share_1t']:.0f}% (1t), "
            f"{100 * entry['python_share_2t']:.0f}% (2t) of symgen.trace"
        )
    return out


def peak_flops_per_cycle(given):
    if given:
        return given, "given (--peak-flops-per-cycle)"
    w = _simd_width()
    if platform.machine() in ("aarch64", "arm64"):
        return 16.0, "aarch64: 4 FMA pipes x 2 doubles x 2 flops per cycle (Neoverse V1/V2)"
    if w >= 8:
        return 32.0, "AVX-512: 2 FMA units x 8 doubles x 2 flops per cycle"
    return 4.0 * w, f"2 FMA units x {w} doubles x 2 flops per cycle"


def clock_ghz(info, given):
    """The clock: given, else /proc/cpuinfo's 'cpu MHz' (a VM's nominal clock),
    else measured by peer_clock_loop (one dependent add per cycle), median of 5."""
    if given:
        return given, "given (--peak-ghz)"
    mhz = info.get("cpu MHz (/proc/cpuinfo)")
    if mhz:
        return max(mhz) / 1000.0, "'cpu MHz' of /proc/cpuinfo (a VM's nominal clock; turbo not known)"
    lib = CRK4Peer().lib
    n = 200_000_000
    lib.peer_clock_loop(n // 10)
    ts = [timed(lambda: lib.peer_clock_loop(n)) for _ in range(5)]
    return n / statistics.median(ts) / 1e9, (
        f"measured: a loop of dependent integer adds, one per cycle ({n} adds, median of 5)"
    )


def machine():
    info = {"platform": platform.platform(), "python": sys.version.split()[0]}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in (
                "Model name",
                "CPU(s)",
                "Thread(s) per core",
                "Core(s) per socket",
                "Hypervisor vendor",
                "L2 cache",
                "L3 cache",
                "BogoMIPS",
            ):
                info[k.strip()] = v.strip()
            if k.strip() == "Flags":
                info["avx512f"] = "avx512f" in v.split()
    except OSError:
        pass
    try:
        mhz = [float(l.split(":")[1]) for l in open("/proc/cpuinfo") if l.startswith("cpu MHz")]
        info["cpu MHz (/proc/cpuinfo)"] = mhz
    except OSError:
        pass
    info["cores"] = os.cpu_count()
    return info


# --- main ------------------------------------------------------------------------
def thread_scaling(scene, rays, repeats, reps=10):
    """symgen.trace (the scene's defaults) on the ray set tiled `reps` times, at
    threads=1 and threads=2, alternating, `repeats` times each; with the CPU
    time the process got (a busy machine gives it less than a core per thread)."""
    sym_default = SymgenPeer(scene)
    big = copy.copy(rays)
    big.origins, big.directions = np.tile(rays.origins, (reps, 1)), np.tile(rays.directions, (reps, 1))
    big.q0, big.p0, big.n = np.tile(rays.q0, (reps, 1)), np.tile(rays.p0, (reps, 1)), rays.n * reps
    sym_default.trace(rays)
    sc_times, sc_cpu = {1: [], 2: []}, {1: [], 2: []}
    load0 = loadavg()
    for _ in range(repeats):
        for th in (1, 2):
            sc_times[th].append(timed(lambda: sym_default.trace(big, threads=th), sc_cpu[th]))
    out = {
        "rays": big.n,
        "config": f"{default_label(scene)}, symgen.trace",
        "seconds_1t": sc_times[1],
        "seconds_2t": sc_times[2],
        "cpu_seconds_1t": sc_cpu[1],
        "cpu_seconds_2t": sc_cpu[2],
        "speedup_medians": statistics.median(sc_times[1]) / statistics.median(sc_times[2]),
        "speedup_fastest_runs": min(sc_times[1]) / min(sc_times[2]),
        "rays_per_second_1t": big.n / statistics.median(sc_times[1]),
        "rays_per_second_2t": big.n / statistics.median(sc_times[2]),
        "load_start": load0,
        "load": loadavg(),
        "cpu_utilisation_1t": statistics.median(c / w for c, w in zip(sc_cpu[1], sc_times[1])),
        "cpu_utilisation_2t": statistics.median(c / w for c, w in zip(sc_cpu[2], sc_times[2])),
        # 2 x CPU(1 thread) / CPU(2 threads): the speed-up if each thread had a core to itself
        "speedup_from_cpu_time": 2 * statistics.median(sc_cpu[1]) / statistics.median(sc_cpu[2]),
    }
    log(
        f"symgen default on {big.n} rays: 2 threads / 1 thread = {out['speedup_medians']:.2f}x (medians), "
        f"{out['speedup_fastest_runs']:.2f}x (fastest runs); the process got {out['cpu_utilisation_1t']:.2f} "
        f"and {out['cpu_utilisation_2t']:.2f} cores' worth of CPU; load {load0} -> {out['load']}"
    )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke test: few rays, preset settings, one round")
    ap.add_argument("--out", help="write the results as JSON here")
    ap.add_argument("--rays", type=int, default=None, help="rays in the set (default 2000; --quick 100)")
    ap.add_argument("--repeats", type=int, default=None, help="timing rounds (default 5; --quick 1)")
    ap.add_argument("--scipy-rays", type=int, default=None, help="rays for scipy (default 50; --quick 10)")
    ap.add_argument("--scipy-repeats", type=int, default=3)
    ap.add_argument(
        "--render-sizes",
        default=None,
        help="square render sizes, comma separated (default 100,1000; --quick 40; '' for none)",
    )
    ap.add_argument(
        "--threads-only",
        action="store_true",
        help="only symgen's 1 -> 2 thread speed-up on the set tiled 10x (a short run for a quiet moment)",
    )
    ap.add_argument("--markdown", help="also write the tables as Markdown here")
    ap.add_argument("--no-tune", action="store_true", help="use the preset settings (accuracy still checked)")
    ap.add_argument("--iters", type=int, default=7, help="bisection steps per tuning")
    ap.add_argument("--peers", default="symgen,heyoka,scipy,numpy,c-rk4")
    ap.add_argument(
        "--peak-ghz", type=float, default=None, help="clock for the peak rate (default: /proc/cpuinfo 'cpu MHz')"
    )
    ap.add_argument(
        "--peak-flops-per-cycle",
        type=float,
        default=None,
        help="DP flops per cycle per core (default: 16 on aarch64, i.e. 4 128-bit FMA "
        "pipes as on Neoverse V1/V2; 32 with AVX-512 and 16 with AVX2, 2 FMA units)",
    )
    args = ap.parse_args(argv)
    quick = args.quick
    n = args.rays or (100 if quick else 2000)
    repeats = args.repeats or (1 if quick else 5)
    n_scipy = args.scipy_rays or (10 if quick else 50)
    scipy_repeats = 1 if quick else args.scipy_repeats
    sizes = args.render_sizes if args.render_sizes is not None else ("40" if quick else "100,1000")
    sizes = [int(s) for s in sizes.split(",") if s.strip()]
    tune_on = not (quick or args.no_tune)
    wanted = [p.strip() for p in args.peers.split(",") if p.strip()]
    t_start = time.perf_counter()
    res = {
        "machine": machine(),
        "load_start": loadavg(),
        "rays": n,
        "target_rad": TARGET,
        "quick": quick,
        "tuned": tune_on,
        "peers": {},
        "skipped": {},
    }
    log(f"load average {res['load_start']}")

    scene = scenes.schwarzschild(rg=RG)
    assert scene.info["sky_radius"] == R_SKY and tuple(scene.camera.position) == tuple(CAM)
    t0 = time.perf_counter()
    rays = RaySet(scene, n)
    log(f"{n} rays, b in [{rays.b.min():.4g}, {rays.b.max():.4g}], set up in {time.perf_counter() - t0:.1f} s")
    sub = np.arange(min(n_scipy, n))
    if args.threads_only:
        res["symgen_thread_scaling_big"] = thread_scaling(scene, rays, repeats)
        if args.out:
            Path(args.out).write_text(json.dumps(res, indent=1, default=float))
        return res

    # --- build the peers ---------------------------------------------------------
    peers = {}  # name -> (peer, setter, start value, threads list, idx)
    sym_default = SymgenPeer(scene)
    peers[default_label(scene)] = dict(peer=sym_default, threads=[1, 2], setting=None)
    if "symgen" in wanted:
        for scheme in ("gl4", "gl6", "gl8"):
            pr = SymgenPeer(scene, scheme, newton_tol=1e-14)
            peers[f"symgen {scheme} tuned"] = dict(
                peer=pr,
                threads=[1, 2],
                setter=lambda v, pr=pr: setattr(pr, "dt", v),
                start=PRESET[f"symgen-{scheme}"],
                what="dt",
            )
    if "heyoka" in wanted:
        try:
            import heyoka

            hp = HeyokaPeer(scene)
            peers["heyoka"] = dict(
                peer=hp, threads=[1, 2], setter=hp.set_tol, start=PRESET["heyoka"], what="tol", grow=10.0
            )
            res["heyoka_version"] = heyoka.__version__
        except ImportError as e:
            msg = f"heyoka not installed ({e}): skipped (pip install heyoka)"
            log(msg)
            res["skipped"]["heyoka"] = msg
    if "scipy" in wanted:
        try:
            import scipy

            sc = ScipyPeer(scene)
            peers["scipy DOP853"] = dict(
                peer=sc,
                threads=[1],
                setter=lambda v: setattr(sc, "rtol", v),
                start=PRESET["scipy"],
                what="rtol=atol",
                idx=sub,
                grow=10.0,
            )
            res["scipy_version"] = scipy.__version__
        except ImportError as e:
            msg = f"scipy not installed ({e}): skipped"
            log(msg)
            res["skipped"]["scipy"] = msg
    if "numpy" in wanted:
        npp = NumpyRK4Peer(scene)
        peers["numpy RK4"] = dict(
            peer=npp, threads=[1], setter=lambda v: setattr(npp, "dt", v), start=PRESET["numpy"], what="dt"
        )
    if "c-rk4" in wanted:
        try:
            cp = CRK4Peer()
            peers["C RK4 (hand-written)"] = dict(
                peer=cp,
                threads=[1, 2],
                setter=lambda v: setattr(cp, "eps", v),
                start=PRESET["c-rk4"],
                what="eps (h = eps r)",
            )
            res["c_rk4_compiler"] = cp.compiler
        except (OSError, subprocess.CalledProcessError) as e:
            msg = f"C RK4 not built ({e}): skipped"
            log(msg)
            res["skipped"]["c-rk4"] = msg

    # warm-up: compile/load every kernel once
    for spec in peers.values():
        if "setter" in spec:
            spec["setter"](spec["start"])
        spec["peer"].trace(rays, threads=1, idx=np.arange(min(4, n)))

    # --- tune ------------------------------------------------------------------------
    log("tuning" if tune_on else "preset settings (no tuning)")
    for name, spec in peers.items():
        idx = spec.get("idx")
        if "setter" not in spec:
            e = max_error(spec["peer"], rays, lambda v: None, None, idx, None)
            spec.update(setting=None, max_error=e)
            log(f"  {name}: max error {e:.3g}")
            continue
        if tune_on:
            t0 = time.perf_counter()
            v, e, hist = tune(
                name, spec["peer"], rays, spec["setter"], spec["start"], args.iters, idx=idx, grow=spec.get("grow", 2.0)
            )
            spec.update(setting=v, max_error=e, history=hist, tune_seconds=time.perf_counter() - t0)
        else:
            v = spec["start"]
            e = max_error(spec["peer"], rays, spec["setter"], v, idx, None)
            spec.update(setting=v, max_error=e)
            log(f"  {name}: {spec['what']} {v:.6g} -> max error {e:.3g}")
        spec["setter"](spec["setting"])

    # --- heyoka at its tuned tol: compact_mode off (heyoka's default; slower JIT,
    # faster code) and batch 4 or 8, whichever is faster -------------------------
    if "heyoka" in peers and not quick:
        spec = peers["heyoka"]
        tol = spec["setting"]
        search = []
        log("heyoka: batch size and compact mode at the tuned tol")
        best = None
        rec = spec["peer"].batch  # heyoka.recommended_simd_size(): 2 on aarch64 (NEON), 8 with AVX-512
        for B, cm in [(b, False) for b in sorted({rec, 4, 8})] + [(rec, True)]:
            cand = (
                spec["peer"]
                if (cm and B == spec["peer"].batch)
                else HeyokaPeer(scene, tol=tol, batch=B, compact_mode=cm)
            )
            e = float(np.max(rays.errors(cand.trace(rays))))
            cpu = []
            ts = [timed(lambda: cand.trace(rays, threads=1), cpu) for _ in range(3)]
            c = {
                "batch": B,
                "compact_mode": cm,
                "max_error_rad": e,
                "jit_seconds": cand.jit_seconds[tol],
                "taylor_order": cand.order,
                "rays_per_second_1t": n / statistics.median(ts),
                "rays_per_cpu_second_1t": n / statistics.median(cpu),
            }
            search.append(c)
            log(
                f"  batch {B} compact_mode {cm}: JIT {c['jit_seconds']:.1f} s, max error {e:.3g}, "
                f"{c['rays_per_second_1t']:.0f} rays/s, {c['rays_per_cpu_second_1t']:.0f} rays/CPU-s (1 thread)"
            )
            if e <= TARGET and (best is None or c["rays_per_cpu_second_1t"] > best[0]["rays_per_cpu_second_1t"]):
                best = (c, cand)
        res["heyoka_search"] = search
        if best is not None:
            spec["peer"] = best[1]
            spec["max_error"] = best[0]["max_error_rad"]
            spec["what"] = f"batch {best[0]['batch']}, compact {best[0]['compact_mode']}, tol"

    # --- symgen's fastest configuration: scheme x newton_tol, dt tuned for each --------
    if "symgen" in wanted:
        search = []
        if tune_on:
            grid = [(sch, nt) for sch in ("gl6", "gl8") for nt in (1e-14, 1e-11, 1e-10, 3e-10, 1e-9, 3e-9, 1e-8)]
        else:
            grid = [PRESET["symgen-fastest"][:2]]
        log("symgen: the fastest configuration (scheme, newton_tol; dt tuned for each)")
        for sch, nt in grid:
            base = peers[f"symgen {sch} tuned"]
            pr = SymgenPeer(scene, sch, dt=base["setting"], newton_tol=nt)
            if nt == 1e-14:
                dt, e = base["setting"], base["max_error"]
            elif tune_on:
                dt, e, _ = tune(
                    f"symgen {sch} newton_tol {nt:g}",
                    pr,
                    rays,
                    lambda v, pr=pr: setattr(pr, "dt", v),
                    base["setting"],
                    args.iters,
                    grow=1.25,
                )
            else:
                dt = PRESET["symgen-fastest"][2]
                e = max_error(pr, rays, lambda v, pr=pr: setattr(pr, "dt", v), dt)
            pr.dt = dt
            cpu = []
            ts = [timed(lambda: pr.trace(rays, threads=1), cpu) for _ in range(1 if quick else 3)]
            search.append(
                {
                    "scheme": sch,
                    "newton_tol": nt,
                    "dt": dt,
                    "max_error_rad": e,
                    "rays_per_second_1t": n / statistics.median(ts),
                    "rays_per_cpu_second_1t": n / statistics.median(cpu),
                }
            )
            log(
                f"  {sch} newton_tol {nt:g} dt {dt:.4g}: max error {e:.3g}, {n / statistics.median(ts):.0f} rays/s, "
                f"{n / statistics.median(cpu):.0f} rays/CPU-s (1 thread)"
            )
        res["symgen_search"] = search
        ok = [c for c in search if c["max_error_rad"] <= TARGET] or search
        best = max(ok, key=lambda c: c["rays_per_cpu_second_1t"])
        pr = SymgenPeer(scene, best["scheme"], dt=best["dt"], newton_tol=best["newton_tol"])
        peers["symgen fastest"] = dict(
            peer=pr,
            threads=[1, 2],
            setting=best["dt"],
            max_error=best["max_error_rad"],
            what=f"{best['scheme']} newton_tol {best['newton_tol']:g} dt",
        )
        kp = SymgenKernelPeer(scene, best["scheme"], dt=best["dt"], newton_tol=best["newton_tol"])
        peers["symgen fastest, Kernel.trace only"] = dict(
            peer=kp,
            threads=[1, 2],
            setting=best["dt"],
            what=peers["symgen fastest"]["what"],
            max_error=float(np.max(rays.errors(kp.trace(rays)))),
        )
    kd = SymgenKernelPeer(scene)
    peers["symgen default, Kernel.trace only"] = dict(
        peer=kd, threads=[1, 2], setting=None, max_error=float(np.max(rays.errors(kd.trace(rays))))
    )

    # --- time, interleaved rounds -------------------------------------------------
    log(f"timing: {repeats} rounds")
    times = {(name, th): [] for name, spec in peers.items() for th in spec["threads"]}
    cpus = {k: [] for k in times}
    for rnd in range(repeats):
        for name, spec in peers.items():
            if name.startswith("scipy") and rnd >= scipy_repeats:
                continue
            for th in spec["threads"]:
                times[(name, th)].append(
                    timed(lambda: spec["peer"].trace(rays, threads=th, idx=spec.get("idx")), cpus[(name, th)])
                )
        log(f"  round {rnd + 1}: " + ", ".join(f"{k[0]} x{k[1]} {v[-1]:.3f}s" for k, v in times.items() if v))

    # --- per-ray costs (from the last run of each) ----------------------------------
    S_of = {"gl2": 1, "gl4": 2, "gl6": 3, "gl8": 4}
    for name, spec in peers.items():
        pr = spec["peer"]
        nr = len(spec["idx"]) if spec.get("idx") is not None else n
        label = "default" if spec.get("setting") is None else f"{spec.get('what')} {spec['setting']:.4g}"
        out = {
            "setting": spec.get("setting"),
            "setting_is": spec.get("what", "default"),
            "label": label,
            "max_error_rad": spec["max_error"],
            "rays_timed": nr,
            "tune_history": spec.get("history"),
            "tune_seconds": spec.get("tune_seconds"),
        }
        for th in spec["threads"]:
            ts = times[(name, th)]
            out[f"seconds_{th}t"] = ts
            out[f"median_seconds_{th}t"] = statistics.median(ts)
            out[f"rays_per_second_{th}t"] = nr / statistics.median(ts)
            out[f"cpu_seconds_{th}t"] = cpus[(name, th)]
            out[f"rays_per_cpu_second_{th}t"] = nr / statistics.median(cpus[(name, th)])
            out[f"rays_per_second_best_{th}t"] = nr / min(ts)
            # cores' worth of CPU the process got while timed: ~th on an idle machine
            out[f"cpu_utilisation_{th}t"] = statistics.median(c / w for c, w in zip(cpus[(name, th)], ts))
        if isinstance(pr, (SymgenPeer, SymgenKernelPeer)):
            r = pr.last
            k = tracing.scene_kernel(scene, pr.scheme, "symbolic")
            S, D = S_of[pr.scheme], 3
            per_iter, per_step = gauss_stage_flops(S, D)
            grad = k.flops[0]["grad"]
            g = float(np.mean(r.evaluations))
            out.update(
                scheme=pr.scheme,
                dt=pr.dt or scene.dt,
                steps_per_ray=float(np.mean(r.steps)),
                gradient_evaluations_per_ray=g,
                iterations_per_step=float(np.sum(r.newton_iterations) / np.sum(r.steps)),
                grad_flops=grad,
                flops_per_ray_gradients=g * grad,
                flops_per_ray=g * grad
                + float(np.mean(r.newton_iterations)) * per_iter
                + float(np.mean(r.steps)) * per_step,
                simd_width=_simd_width(),
            )
        elif isinstance(pr, CRK4Peer):
            out.update(
                steps_per_ray=float(np.mean(pr.last["steps"])),
                rhs_evaluations_per_ray=float(np.mean(pr.last["rhs"])),
                flops_per_ray=pr.flops_per_ray(),
                openmp=bool(pr.lib.peer_rk4_openmp()),
            )
        elif isinstance(pr, NumpyRK4Peer):
            out.update(steps_per_ray=float(np.mean(pr.last["steps"])))
        elif isinstance(pr, ScipyPeer):
            out.update(rhs_evaluations_per_ray=float(np.mean(pr.last["nfev"])))
        elif isinstance(pr, HeyokaPeer):
            out.update(
                batch_size=pr.batch,
                taylor_order=pr.order,
                compact_mode=pr.compact_mode,
                jit_seconds=pr.jit_seconds.get(pr.tol),
            )
        res["peers"][name] = out

    # --- ratios, speed-up, peak --------------------------------------------------------
    P = res["peers"]

    def rate(name, th):
        return P[name].get(f"rays_per_second_{th}t")

    def best_rate(name):
        return max(P[name].get(f"rays_per_second_{th}t") or 0 for th in (1, 2))

    sym_names = [k for k in P if k.startswith("symgen")]
    fastest = (
        "symgen fastest" if "symgen fastest" in P else max((k for k in sym_names if "only" not in k), key=best_rate)
    )
    res["symgen_fastest"] = fastest
    res["symgen_default"] = default_label(scene)
    ratios = {}
    for ref in dict.fromkeys((default_label(scene), fastest)):
        ratios[ref] = {}
        for name in P:
            if name.startswith("symgen") and "only" not in name:
                continue
            r = {
                "at_2_threads_each_best": best_rate(ref) / best_rate(name),
                "at_1_thread_each": rate(ref, 1) / rate(name, 1),
                "at_1_thread_each_cpu_time": P[ref]["rays_per_cpu_second_1t"] / P[name]["rays_per_cpu_second_1t"],
                "at_2_threads_each_fastest_run": (
                    P[ref].get("rays_per_second_best_2t") or P[ref]["rays_per_second_best_1t"]
                )
                / (P[name].get("rays_per_second_best_2t") or P[name]["rays_per_second_best_1t"]),
            }
            ratios[ref][name] = r
    res["ratios"] = ratios
    res["symgen_thread_speedup"] = {k: rate(k, 2) / rate(k, 1) for k in sym_names}
    res["symgen_thread_speedup_fastest_runs"] = {
        k: P[k]["rays_per_second_best_2t"] / P[k]["rays_per_second_best_1t"] for k in sym_names
    }
    ghz, clock_from = clock_ghz(res["machine"], args.peak_ghz)
    fpc, fpc_from = peak_flops_per_cycle(args.peak_flops_per_cycle)
    cores = os.cpu_count() or 1
    peak = ghz * 1e9 * fpc * cores
    res["peak"] = {
        "ghz": ghz,
        "flops_per_cycle_per_core": fpc,
        "cores": cores,
        "gflops": peak / 1e9,
        "assumption": f"{fpc_from}; clock: {clock_from}",
    }
    for out in P.values():
        if out.get("flops_per_ray"):
            for th in (1, 2):
                if out.get(f"rays_per_second_{th}t"):
                    rate_f = out["flops_per_ray"] * out[f"rays_per_second_{th}t"]
                    out[f"gflops_{th}t"] = rate_f / 1e9
                    out[f"fraction_of_peak_{th}t"] = rate_f / (ghz * 1e9 * fpc * th)

    # --- symgen's thread scaling on a bigger batch (the set tiled 10x) ----------------
    if not quick:
        res["symgen_thread_scaling_big"] = thread_scaling(scene, rays, repeats)

    # --- where symgen's time goes --------------------------------------------------
    res["breakdown"] = breakdown(scene, rays, P)

    # --- renders ---------------------------------------------------------------------
    res["renders"] = []
    cam0 = scene.camera
    for s in sizes:
        cam = symgen.Camera(
            position=cam0.position, look_at=cam0.look_at, up=cam0.up, fov_deg=cam0.fov_deg, width=s, height=s
        )
        sc_s = scene.with_camera(cam)
        log(f"render {s}x{s} ...")
        t0 = time.perf_counter()
        img = symgen.render(sc_s)
        sec = time.perf_counter() - t0
        st, cnt = np.unique(img.status, return_counts=True)
        entry = {
            "size": f"{s}x{s}",
            "seconds": sec,
            "rays_per_second": s * s / sec,
            "status": {str(a): int(b) for a, b in zip(st, cnt)},
            "mean_evaluations_per_pixel": float(np.mean(img.evaluations)),
            "load": loadavg(),
        }
        res["renders"].append(entry)
        log(f"  {sec:.2f} s ({s * s / sec:.0f} rays/s), {entry['status']}")

    res["load_end"] = loadavg()
    res["seconds_total"] = time.perf_counter() - t_start
    report(res)
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1, default=float))
        log(f"wrote {args.out}")
    if args.markdown:
        Path(args.markdown).write_text(markdown(res))
        log(f"wrote {args.markdown}")
    bad = [k for k, v in P.items() if not v["max_error_rad"] <= TARGET]
    if bad:
        log(f"NOT MEETING THE TARGET {TARGET}: {bad}")
    return res


def _f(x, fmt="{:.0f}"):
    return "-" if x is None else fmt.format(x)


def markdown(res):
    """The measured tables, as Markdown (docs/peers.md is written from these)."""
    P = res["peers"]
    ref_d, ref_f = res["symgen_default"], res["symgen_fastest"]
    L = [
        f"{res['rays']} rays, max error target {res['target_rad']:g} rad; load average at start "
        f"{', '.join(f'{x:.2f}' for x in res['load_start'])}, at end {', '.join(f'{x:.2f}' for x in res['load_end'])}.",
        "",
        "| peer | tuned setting | max error (rad) | rays timed | rays/s, 1 thread | rays/s, 2 threads "
        "| rays per CPU-second, 1 thread | CPU use 1t / 2t | symgen default / peer | symgen fastest / peer |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, o in P.items():
        rd = res["ratios"].get(ref_d, {}).get(name)
        rf = res["ratios"].get(ref_f, {}).get(name)
        ratio = lambda r: (
            "-"
            if r is None
            else (
                f"{r['at_2_threads_each_best']:.2f} (1t: {r['at_1_thread_each']:.2f}, "
                f"CPU: {r['at_1_thread_each_cpu_time']:.2f})"
            )
        )
        L.append(
            f"| {name} | {o['label']} | {o['max_error_rad']:.2e} | {o['rays_timed']} "
            f"| {_f(o.get('rays_per_second_1t'))} | {_f(o.get('rays_per_second_2t'))} "
            f"| {_f(o.get('rays_per_cpu_second_1t'))} "
            f"| {_f(o.get('cpu_utilisation_1t'), '{:.2f}')} / {_f(o.get('cpu_utilisation_2t'), '{:.2f}')} "
            f"| {ratio(rd)} | {ratio(rf)} |"
        )
    L += ["", "| symgen configuration | 2 threads / 1 thread (medians) | (fastest runs) |", "| --- | --- | --- |"]
    for k, v in res["symgen_thread_speedup"].items():
        L.append(f"| {k} | {v:.2f} | {res['symgen_thread_speedup_fastest_runs'][k]:.2f} |")
    big = res.get("symgen_thread_scaling_big")
    if big:
        L.append(
            f"| {big['config']}, {big['rays']} rays | {big['speedup_medians']:.2f} | "
            f"{big['speedup_fastest_runs']:.2f} (CPU use {big['cpu_utilisation_1t']:.2f} / "
            f"{big['cpu_utilisation_2t']:.2f}; 2 CPU(1t)/CPU(2t) = {big['speedup_from_cpu_time']:.2f}) |"
        )
    pk = res["peak"]
    L += [
        "",
        f"Peak assumed: {pk['gflops']:.1f} GFLOP/s = {pk['cores']} cores x {pk['ghz']:.2f} GHz x "
        f"{pk['flops_per_cycle_per_core']:g} DP flops/cycle.",
        "",
        "| peer | flops per ray | GFLOP/s, 1 thread | of 1 core's peak | GFLOP/s, 2 threads | of 2 cores' peak |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, o in P.items():
        if o.get("flops_per_ray"):
            L.append(
                f"| {name} | {o['flops_per_ray']:.0f} | {_f(o.get('gflops_1t'), '{:.2f}')} "
                f"| {_f(100 * o['fraction_of_peak_1t'] if o.get('fraction_of_peak_1t') else None, '{:.1f}%')} "
                f"| {_f(o.get('gflops_2t'), '{:.2f}')} "
                f"| {_f(100 * o['fraction_of_peak_2t'] if o.get('fraction_of_peak_2t') else None, '{:.1f}%')} |"
            )
    L += [
        "",
        "| symgen | gradient evaluations / ray | steps / ray | iterations / step | grad flops "
        "| ns per gradient in the kernel (1t, all included) | ns per scalar gradient call "
        "| Python share of symgen.trace (1t / 2t) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, b in res.get("breakdown", {}).items():
        label = name if "default" in name else f"{name} ({b['scheme']}, dt {b['dt']:.4g})"
        L.append(
            f"| {label} | {b['gradient_evaluations_per_ray']:.0f} "
            f"| {b['steps_per_ray']:.0f} | {b['iterations_per_step']:.2f} | {b['grad_flops']} "
            f"| {b['ns_per_gradient_in_kernel_1t']:.1f} | {b['scalar_gradient_ns']:.1f} "
            f"| {100 * b['python_share_1t']:.0f}% / {100 * b['python_share_2t']:.0f}% |"
        )
    if res.get("renders"):
        L += [
            "",
            f"| render (symgen.render, {res['symgen_default'][16:-1]}, all threads) | seconds | rays/s | load at end |",
            "| --- | --- | --- | --- |",
        ]
        for r in res["renders"]:
            L.append(
                f"| {r['size']} | {r['seconds']:.2f} | {r['rays_per_second']:.0f} "
                f"| {', '.join(f'{x:.2f}' for x in r['load'])} |"
            )
    return "\n".join(L) + "\n"


def report(res):
    P = res["peers"]
    log("")
    log(
        f"machine: {res['machine'].get('Model name')}, {res['machine'].get('cores')} cores; "
        f"load average at start {res['load_start']}, at end {res.get('load_end')}"
    )
    log(
        f"{res['rays']} rays, target max error {res['target_rad']:g} rad "
        f"({'tuned by bisection' if res['tuned'] else 'preset settings'})"
    )
    hdr = (
        f"{'peer':36s} {'setting':>34s} {'max err':>9s} {'rays':>5s} {'rays/s 1t':>11s} {'rays/s 2t':>11s}"
        f" {'rays/CPU-s 1t':>14s} {'CPU use 1t/2t':>14s}"
    )
    log(hdr)
    for name, o in P.items():
        s = o["label"]
        r1 = o.get("rays_per_second_1t")
        r2 = o.get("rays_per_second_2t")
        log(
            f"{name:36s} {s:>34s} {o['max_error_rad']:9.2e} {o['rays_timed']:5d} "
            f"{(f'{r1:11.1f}' if r1 else ' ' * 11)} {(f'{r2:11.1f}' if r2 else ' ' * 11)}"
            f" {o.get('rays_per_cpu_second_1t', float('nan')):14.1f}"
            f" {o.get('cpu_utilisation_1t', float('nan')):7.2f}/{o.get('cpu_utilisation_2t', float('nan')):.2f}"
        )
    for ref, rs in res["ratios"].items():
        log(f"ratio {ref} / peer:")
        for name, r in rs.items():
            log(
                f"  {name:34s} each at its best threads {r['at_2_threads_each_best']:8.2f}  "
                f"1 thread each {r['at_1_thread_each']:8.2f}  (CPU time {r['at_1_thread_each_cpu_time']:8.2f})  "
                f"fastest runs {r['at_2_threads_each_fastest_run']:8.2f}"
            )
    for k, v in res["symgen_thread_speedup"].items():
        log(
            f"{k}: 2 threads / 1 thread = {v:.2f}x (medians), "
            f"{res['symgen_thread_speedup_fastest_runs'][k]:.2f}x (fastest runs)"
        )
    pk = res["peak"]
    log(
        f"peak assumed {pk['gflops']:.1f} GFLOP/s ({pk['cores']} cores x {pk['ghz']:.2f} GHz x "
        f"{pk['flops_per_cycle_per_core']:g} flops/cycle)"
    )
    for name, o in P.items():
        if o.get("flops_per_ray"):
            log(
                f"  {name:32s} {o['flops_per_ray']:10.0f} flops/ray, "
                + ", ".join(
                    f"{th}t {o[f'gflops_{th}t']:.2f} GFLOP/s = {100 * o[f'fraction_of_peak_{th}t']:.2f}% "
                    f"of {th} core(s)"
                    for th in (1, 2)
                    if o.get(f"gflops_{th}t")
                )
            )
    for r in res["renders"]:
        log(f"render {r['size']}: {r['seconds']:.2f} s")
    for k, v in res["skipped"].items():
        log(f"skipped {k}: {v}")
    log(f"total {res['seconds_total']:.0f} s")


if __name__ == "__main__":
    main()
