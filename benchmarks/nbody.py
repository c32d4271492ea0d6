"""symgen and heyoka.py side by side on the outer solar system, and the code
generation of N-body Hamiltonians.

    python benchmarks/nbody.py [--quick] [--out FILE.json] [--markdown FILE.md]
                               [--repeats R] [--ensemble N] [--days T] [--levels 1e-6,1e-9,1e-12]
                               [--scaling 6,10,20,40] [--no-scaling] [--no-integration]

The problem: the Sun (with the inner planets' masses) and Jupiter, Saturn, Uranus,
Neptune, Pluto (Hairer, Lubich, Wanner, Geometric Numerical Integration, sec.
I.2.4: their initial data of 5 Sept 1994, masses in solar masses, AU, days,
G = 2.95912208286e-4), moved to barycentric coordinates: 6 bodies, 18 degrees of
freedom, integrated over T = 2e5 days (548 years). The ensemble: 1024 copies with
every position and velocity multiplied by (1 + 1e-9 u), u uniform in [-1, 1]
(seed 1).

The reference: heyoka.py's Taylor integrator in extended precision (x86 long
double, 64-bit mantissa) at tol 1e-18, for every trajectory whose error is
measured. The error of a run: ||q - q_ref|| / ||q_ref|| over the 18 final
barycentric coordinates (the outer planets dominate the norm), the maximum over
the trajectories it is measured on (the single trajectory, or the first 8 copies
of the ensemble).

The tools, each tuned to the largest step (symgen) or tolerance (heyoka) whose
error is at most the level (1e-6, 1e-9, 1e-12 relative), then timed:
  symgen kl6   explicit Kahan-Li order-6 splitting (models.nbody H, its pair sum
               unrolled below repeated.MIN_TERMS terms), fixed step
  symgen kl8   explicit Kahan-Li order-8 splitting (s17odr8a), fixed step
  symgen ss10  explicit Sofroniou-Spaletta order-10 splitting (35 stages), fixed step
  symgen gl8   4-stage Gauss-Legendre, fixed-point iteration at the engine's
               default tolerance, fixed step
  heyoka       taylor_adaptive (one trajectory) and taylor_adaptive_batch
               (batch = heyoka.recommended_simd_size(), the ensemble in batches)
               on heyoka.model.nbody of the same masses and G, its default
               compact_mode=False; JIT compilation not timed (reported apart)
The fastest symgen scheme at each level is compared with heyoka. Timing: wall
time of the integration call, medians of R rounds (default 3), the tools
interleaved within a round. Per core: 1 thread each; whole machine: symgen with
threads = os.cpu_count() (OpenMP), heyoka with one integrator (batch) per thread
(Python threads: heyoka's C++ runs without the GIL).

The code-generation table: for N bodies of equal mass (N = 6, 10, 20, 40) the
cold build of a gl8 fixed-point kernel in a fresh process and an empty cache
(Hamiltonian(): the object from a ready expression and its structure analysis;
codegen: compile() without the C compiler's time;
cc: the C compiler; the generated source's size; a cached load: compile() in a
new process once the cache holds the kernel), kl6 with hessian=True (the old
default) against hessian="auto" (N = 6), and heyoka's JIT of heyoka.model.nbody (N)
(taylor_adaptive construction, compact_mode True; False up to N = 10, or with
--full-jit).

--quick (CI smoke test): T = 2000 days, 16 copies, level 1e-6, one round, the
scaling table for N = 4 only; heyoka is skipped with a message when it is not
installed.
"""

from __future__ import annotations

import argparse
import json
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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the checkout's symgen

G_AU_DAY = 2.95912208286e-4
# Hairer-Lubich-Wanner, GNI sec. I.2.4 (Sun with the inner planets' masses)
MASSES = [1.00000597682, 0.000954786104043, 0.000285583733151, 0.0000437273164546, 0.0000517759138449, 1 / 1.3e8]
POS = [
    [0.0, 0.0, 0.0],
    [-3.5023653, -3.8169847, -1.5507963],
    [9.0755314, -3.0458353, -1.6483708],
    [8.3101420, -16.2901086, -7.2521278],
    [11.4707666, -25.7294829, -10.8169456],
    [-15.5387357, -25.2225594, -3.1902382],
]
VEL = [
    [0.0, 0.0, 0.0],
    [0.00565429, -0.00412490, -0.00190589],
    [0.00168318, 0.00483525, 0.00192462],
    [0.00354178, 0.00137102, 0.00055029],
    [0.00288930, 0.00114527, 0.00039677],
    [0.00276725, -0.00170702, -0.00136504],
]
N_ERR = 8  # ensemble copies whose error is measured against their own reference


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def initial_states(n_copies, seed=1):
    """(q, v) of shape (n, 18), barycentric; copy 0 is the nominal system."""
    m = np.array(MASSES)
    x, v = np.array(POS), np.array(VEL)
    x = x - (m[:, None] * x).sum(0) / m.sum()
    v = v - (m[:, None] * v).sum(0) / m.sum()
    rng = np.random.default_rng(seed)
    q = np.repeat(x.reshape(1, -1), n_copies, 0)
    w = np.repeat(v.reshape(1, -1), n_copies, 0)
    if n_copies > 1:
        q[1:] *= 1 + 1e-9 * rng.uniform(-1, 1, q[1:].shape)
        w[1:] *= 1 + 1e-9 * rng.uniform(-1, 1, w[1:].shape)
    return q, w


def momenta(v):
    return v * np.repeat(MASSES, 3)[None, :]


def rel_error(q, ref):
    return float(np.max(np.linalg.norm(q - ref, axis=1) / np.linalg.norm(ref, axis=1)))


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


# --- heyoka -------------------------------------------------------------------------------
class Heyoka:
    def __init__(self):
        import heyoka as hy

        self.hy = hy
        self.sys = hy.model.nbody(len(MASSES), masses=MASSES, Gconst=G_AU_DAY)
        self.batch = hy.recommended_simd_size()
        self._ta = {}
        self.jit = {}

    @staticmethod
    def _interleave(q, v):
        """heyoka's state order: x, y, z, vx, vy, vz per body."""
        n = q.shape[0]
        return np.concatenate([q.reshape(n, -1, 3), v.reshape(n, -1, 3)], axis=2).reshape(n, -1)

    def reference(self, q, v, T):
        """Final positions at T in long double at tol 1e-18."""
        hy = self.hy
        out = []
        ta = None
        for s in self._interleave(q, v):
            st = [np.longdouble(x) for x in s]
            if ta is None:
                ta = hy.taylor_adaptive(self.sys, state=st, tol=np.longdouble(1e-18), fp_type=np.longdouble)
            else:
                ta.state[:] = np.array(st, dtype=np.longdouble)
                ta.time = np.longdouble(0)
            ta.propagate_until(np.longdouble(T))
            out.append(np.asarray(ta.state, dtype=float).reshape(-1, 6)[:, :3].ravel())
        return np.array(out)

    def _scalar(self, tol):
        key = ("scalar", tol)
        if key not in self._ta:
            t0 = time.perf_counter()
            self._ta[key] = self.hy.taylor_adaptive(self.sys, state=np.zeros(6 * len(MASSES)), tol=tol)
            self.jit[key] = time.perf_counter() - t0
        return self._ta[key]

    def _batched(self, tol, copies=1):
        key = ("batch", tol)
        if key not in self._ta:
            t0 = time.perf_counter()
            self._ta[key] = [
                self.hy.taylor_adaptive_batch(self.sys, state=np.zeros((6 * len(MASSES), self.batch)), tol=tol)
            ]
            self.jit[key] = time.perf_counter() - t0
        import copy

        while len(self._ta[key]) < copies:
            self._ta[key].append(copy.deepcopy(self._ta[key][0]))
        return self._ta[key]

    def single(self, q, v, T, tol):
        ta = self._scalar(tol)
        ta.state[:] = self._interleave(q[:1], v[:1])[0]
        ta.time = 0.0
        ta.propagate_until(T)
        return ta.state.reshape(-1, 6)[:, :3].ravel()[None, :]

    def ensemble(self, q, v, T, tol, threads=1):
        Y = self._interleave(q, v)
        n, B = len(Y), self.batch
        out = np.empty((n, 3 * len(MASSES)))
        tas = self._batched(tol, threads)
        chunks = [list(range(k, (n + B - 1) // B, threads)) for k in range(threads)]

        def run(ta, idx):
            for b in idx:
                rows = np.arange(b * B, min(n, (b + 1) * B))
                st = np.repeat(Y[rows[-1]][:, None], B, 1)
                st[:, : len(rows)] = Y[rows].T
                ta.state[:] = st
                ta.set_time(np.zeros(B))
                ta.propagate_until(np.full(B, T))
                out[rows] = ta.state[:, : len(rows)].T.reshape(len(rows), -1, 6)[:, :, :3].reshape(len(rows), -1)

        ths = [threading.Thread(target=run, args=(tas[k], chunks[k])) for k in range(threads)]
        for t in ths:
            t.start()
        for t in ths:
            t.join()
        return out


# --- symgen -------------------------------------------------------------------------------
class Symgen:
    def __init__(self, scheme):
        import symgen
        from symgen.integrators import registry

        self.scheme = scheme
        ham = symgen.models.nbody(MASSES, G=G_AU_DAY)
        solver = "fixed_point" if scheme.startswith("gl") else None
        self.solver = solver
        t0 = time.perf_counter()
        self.k = symgen.compile(ham, scheme=scheme, solver=solver)
        self.jit = time.perf_counter() - t0
        self.order = registry.get(scheme).order

    def run(self, q, v, T, dt, threads=1):
        steps = max(1, int(round(T / dt)))
        r = self.k.integrate(q, momenta(v), T / steps, steps, threads=threads)
        if not np.all(np.asarray(r.status) == "ok"):
            raise RuntimeError(f"symgen {self.scheme} at dt {T / steps}: {set(np.asarray(r.status).ravel())}")
        return np.atleast_2d(r.q)


# --- tuning -------------------------------------------------------------------------------
def tune(err_of, start, target, order, grow, lo_ok=1e-3, tries=12):
    """The largest setting (a step dt or a tolerance) with err_of(setting) <= target:
    model err ~ setting^order from each trial, 0.8 x the model's answer until it holds."""
    x, best = start, None
    for _ in range(tries):
        e = err_of(x)
        if e <= target:
            best = (x, e) if best is None or x > best[0] else best
            if e > 0.5 * target:
                break
            x = x * min(grow, max(1.05, 0.8 * (target / max(e, 1e-300)) ** (1 / order)))
        else:
            x = x * max(lo_ok, 0.8 * (target / e) ** (1 / order))
    if best is None:
        raise RuntimeError(f"no setting reached {target} (last {x}: {e})")
    return best


def integration(args, res):
    T = args.days
    q, v = initial_states(args.ensemble)
    try:
        hy = Heyoka()
        res["heyoka_version"] = hy.hy.__version__
    except ImportError as e:
        hy = None
        msg = f"heyoka not installed ({e}): heyoka skipped (pip install heyoka, or '.[peers]')"
        log(msg)
        res["skipped"] = msg
    if hy is None:
        ref = None
    else:
        log(f"reference: heyoka long double tol 1e-18 over {T:g} days for {min(N_ERR, len(q))} trajectories")
        t0 = time.perf_counter()
        ref = hy.reference(q[:N_ERR], v[:N_ERR], T)
        res["reference_seconds"] = time.perf_counter() - t0
    if ref is None:  # no reference: symgen gl8 at a tiny step (quick mode only)
        g = Symgen("gl8")
        ref = g.run(q[:N_ERR], v[:N_ERR], T, T / 20000)
        res["reference"] = "symgen gl8 fixed point, T/20000 step"
    else:
        res["reference"] = "heyoka taylor_adaptive, long double, tol 1e-18"
    tools = {s: Symgen(s) for s in args.schemes}
    res["symgen_jit_seconds"] = {s: t.jit for s, t in tools.items()}
    threads = os.cpu_count() or 1
    rows = []
    for level in args.levels:
        row = {"level": level}
        log(f"--- level {level:g}")
        # symgen: tune dt on the single trajectory, check it on the measured copies
        best = None
        for name, t in tools.items():
            dt0 = {"kl6": 8.0, "kl8": 80.0, "ss10": 150.0, "gl8": 40.0}.get(name, 10.0) * (level / 1e-9) ** (
                1 / t.order
            )
            try:
                dt, e1 = tune(lambda dt, t=t: rel_error(t.run(q[:1], v[:1], T, dt), ref[:1]), dt0, level, t.order, 1.6)
            except RuntimeError as err:  # round-off of many steps: an error floor above the level
                row[f"symgen_{name}"] = {"not_reached": str(err)}
                log(f"symgen {name}: {err}")
                continue
            eN = rel_error(t.run(q[:N_ERR], v[:N_ERR], T, dt), ref[:N_ERR])
            while eN > level:  # a copy is harder than the nominal system: shrink
                dt *= 0.9
                eN = rel_error(t.run(q[:N_ERR], v[:N_ERR], T, dt), ref[:N_ERR])
            s1, _ = median_time(lambda t=t, dt=dt: t.run(q[:1], v[:1], T, dt), args.repeats)
            row[f"symgen_{name}"] = {
                "dt": dt,
                "steps": int(round(T / dt)),
                "error_single": e1,
                "error_copies": eN,
                "single_s": s1,
            }
            log(
                f"symgen {name}: dt {dt:.4g} d ({int(round(T / dt))} steps), error {e1:.2e} / copies {eN:.2e}, "
                f"single {s1 * 1e3:.1f} ms"
            )
            if best is None or s1 < row[f"symgen_{best}"]["single_s"]:
                best = name
        if best is None:
            rows.append(row)
            continue
        row["symgen_best"] = best
        if hy is not None:
            tol, e1 = tune(lambda tol: rel_error(hy.single(q, v, T, tol), ref[:1]), level / 100, level, 1.0, 30.0)
            eN = rel_error(hy.ensemble(q[:N_ERR], v[:N_ERR], T, tol), ref[:N_ERR])
            while eN > level:
                tol *= 0.5
                eN = rel_error(hy.ensemble(q[:N_ERR], v[:N_ERR], T, tol), ref[:N_ERR])
            s1, _ = median_time(lambda tol=tol: hy.single(q, v, T, tol), args.repeats)
            row["heyoka"] = {"tol": tol, "error_single": e1, "error_copies": eN, "single_s": s1}
            log(f"heyoka: tol {tol:.3g}, error {e1:.2e} / copies {eN:.2e}, single {s1 * 1e3:.1f} ms")
        # the ensemble, interleaved rounds: symgen's best scheme and heyoka, 1 and all threads
        t = tools[best]
        dt = row[f"symgen_{best}"]["dt"]
        calls = {f"symgen_{th}": (lambda th=th: t.run(q, v, T, dt, threads=th)) for th in sorted({1, threads})}
        if hy is not None:
            tol = row["heyoka"]["tol"]
            calls.update(
                {f"heyoka_{th}": (lambda th=th: hy.ensemble(q, v, T, tol, threads=th)) for th in sorted({1, threads})}
            )
        times = {k: [] for k in calls}
        for _ in range(args.repeats):
            for k, fn in calls.items():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
        row["ensemble_s"] = {k: statistics.median(v_) for k, v_ in times.items()}
        row["ensemble_runs_s"] = times
        log("ensemble of", len(q), {k: f"{v_:.2f} s" for k, v_ in row["ensemble_s"].items()})
        if hy is not None:
            e = row["ensemble_s"]
            row["ratio_single"] = row["heyoka"]["single_s"] / row[f"symgen_{best}"]["single_s"]
            row["ratio_ensemble_per_core"] = e["heyoka_1"] / e["symgen_1"]
            row["ratio_ensemble_machine"] = e[f"heyoka_{threads}"] / e[f"symgen_{threads}"]
            log(
                f"symgen / heyoka speed: single {row['ratio_single']:.2f}x, ensemble per core "
                f"{row['ratio_ensemble_per_core']:.2f}x, whole machine {row['ratio_ensemble_machine']:.2f}x"
            )
        rows.append(row)
    res["levels"] = rows
    if hy is not None:
        res["heyoka_jit_seconds"] = {f"{k[0]} tol {k[1]:.3g}": s for k, s in hy.jit.items()}


# --- code generation --------------------------------------------------------------------------
_COLD = r"""
import json, sys, time
t0 = time.perf_counter()
import symgen
from symgen.build import cache
n, scheme, hessian = int(sys.argv[1]), sys.argv[2], sys.argv[3]
hessian = hessian if hessian == "auto" else hessian == "True"
solver = "fixed_point" if scheme.startswith("gl") else None
ham0 = symgen.models.nbody([1.0] * n)
t1 = time.perf_counter()
ham = symgen.Hamiltonian(ham0.expr, ham0.q, ham0.p, params=ham0.params)
ham.structure
t2 = time.perf_counter()
k = symgen.compile(ham, scheme=scheme, solver=solver, hessian=hessian)
t3 = time.perf_counter()
print(json.dumps({"import_and_model": t1 - t0, "hamiltonian": t2 - t1, "compile": t3 - t2,
                  "cc": k.build_info["seconds"], "cached": k.build_info["cached"], "bytes": len(k.source)}))
"""


def _cold(n, scheme, hessian, cache_dir):
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, SYMGEN_CACHE_DIR=cache_dir, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run(
        [sys.executable, "-c", _COLD, str(n), scheme, str(hessian)],
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def scaling(args, res):
    rows = []
    try:
        import heyoka as hy

        hy.llvm_state.set_diskcache_enabled(False)
        res["heyoka_version"] = hy.__version__
    except ImportError:
        hy = None
    for n in args.scaling:
        with tempfile.TemporaryDirectory(prefix="symgen-nbody-") as d:
            os.chmod(d, 0o700)
            cold = _cold(n, "gl8", "auto", d)
            warm = _cold(n, "gl8", "auto", d)
        row = {
            "N": n,
            "dof": 3 * n,
            "hamiltonian_s": cold["hamiltonian"],
            "codegen_s": cold["compile"] - cold["cc"],
            "cc_s": cold["cc"],
            "bytes": cold["bytes"],
            "cached_load_s": warm["compile"],
            "cached": warm["cached"],
        }
        if n <= 6:  # the old default against auto for an explicit scheme (True takes minutes above)
            for h in ("True", "auto"):
                with tempfile.TemporaryDirectory(prefix="symgen-nbody-") as d:
                    os.chmod(d, 0o700)
                    c = _cold(n, "kl6", h, d)
                row[f"kl6_hessian_{h}_s"] = c["compile"]
        if hy is not None and not args.no_jit:
            for cm in (False, True):
                if n > 10 and not cm and not args.full_jit:
                    continue  # minutes of LLVM: reported with --full-jit
                sys_ = hy.model.nbody(n, masses=[1.0] * n)
                hy.llvm_state.clear_memcache()  # a cold JIT (the disk cache is off for this process)
                t0 = time.perf_counter()
                hy.taylor_adaptive(sys_, state=np.zeros(6 * n), tol=1e-9, compact_mode=cm)
                row[f"heyoka_jit_compact_{cm}_s"] = time.perf_counter() - t0
        log("scaling", row)
        rows.append(row)
    res["scaling"] = rows


def markdown(res):
    out = [
        f"Machine: {res['machine']}; date {res['date']}; commit {res['commit']}; "
        f"heyoka {res.get('heyoka_version', 'not installed')}.",
        "",
    ]
    if "levels" in res:
        out += [
            f"Outer solar system, {res['days']:g} days, reference: {res['reference']}.",
            "",
            "| level | symgen scheme, step | heyoka tol | one trajectory: symgen, heyoka (ms) | ratio |"
            f" ensemble of {res['ensemble']}, 1 thread: symgen, heyoka (s) | ratio per core |"
            " all threads: symgen, heyoka (s) | ratio whole machine |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        th = res["threads"]
        for r in res["levels"]:
            if "symgen_best" not in r:
                out.append(f"| {r['level']:g} | no symgen scheme reached it | - | - | - | - | - | - | - |")
                continue
            b = r["symgen_best"]
            s = r[f"symgen_{b}"]
            h = r.get("heyoka")
            e = r["ensemble_s"]
            if h:
                out.append(
                    f"| {r['level']:g} | {b}, {s['dt']:.3g} d | {h['tol']:.2g} | {s['single_s'] * 1e3:.1f}, "
                    f"{h['single_s'] * 1e3:.1f} | {r['ratio_single']:.2f} | {e['symgen_1']:.2f}, "
                    f"{e['heyoka_1']:.2f} | {r['ratio_ensemble_per_core']:.2f} | {e[f'symgen_{th}']:.2f}, "
                    f"{e[f'heyoka_{th}']:.2f} | {r['ratio_ensemble_machine']:.2f} |"
                )
            else:
                out.append(
                    f"| {r['level']:g} | {b}, {s['dt']:.3g} d | - | {s['single_s'] * 1e3:.1f}, - | - | "
                    f"{e['symgen_1']:.2f}, - | - | {e[f'symgen_{th}']:.2f}, - | - |"
                )
        out += ["", "Ratios are heyoka's time over symgen's (above 1: symgen faster)."]
    if "scaling" in res:
        out += [
            "",
            "| N | dof | Hamiltonian() s | codegen s | cc s | source bytes | cached load s |"
            " kl6 cold, hessian=True / auto s | heyoka JIT s (compact_mode False / True) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in res["scaling"]:
            kl = f"{r['kl6_hessian_True_s']:.1f} / {r['kl6_hessian_auto_s']:.1f}" if "kl6_hessian_True_s" in r else "-"
            hj = " / ".join(
                f"{r[k]:.1f}" if k in r else "-" for k in ("heyoka_jit_compact_False_s", "heyoka_jit_compact_True_s")
            )
            out.append(
                f"| {r['N']} | {r['dof']} | {r['hamiltonian_s']:.2f} | {r['codegen_s']:.1f} | {r['cc_s']:.1f} | "
                f"{r['bytes']} | {r['cached_load_s']:.2f} | {kl} | {hj} |"
            )
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ensemble", type=int, default=1024)
    ap.add_argument("--days", type=float, default=2e5)
    ap.add_argument("--levels", default="1e-6,1e-9,1e-12")
    ap.add_argument("--schemes", default="kl6,kl8,ss10,gl8")
    ap.add_argument("--scaling", default="6,10,20,40")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-integration", action="store_true")
    ap.add_argument("--full-jit", action="store_true", help="also heyoka's non-compact JIT above N = 10")
    ap.add_argument("--no-jit", action="store_true", help="skip heyoka's JIT in the scaling table")
    args = ap.parse_args(argv)
    if args.quick:
        args.days, args.ensemble, args.levels, args.repeats, args.scaling = 2000.0, 16, "1e-6", 1, "4"
    args.levels = [float(x) for x in args.levels.split(",")]
    args.schemes = args.schemes.split(",")
    args.scaling = [int(x) for x in args.scaling.split(",")]
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent
    ).stdout.strip()
    cpu = (
        next(
            (
                line.split(":", 1)[1].strip()
                for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")
            ),
            platform.machine(),
        )
        if Path("/proc/cpuinfo").exists()
        else platform.machine()
    )
    res = {
        "machine": f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commit": commit or "unknown",
        "days": args.days,
        "ensemble": args.ensemble,
        "threads": os.cpu_count() or 1,
    }
    res["load_average_start"] = os.getloadavg()
    if not args.no_integration:
        integration(args, res)
    if not args.no_scaling:
        scaling(args, res)
    res["load_average_end"] = os.getloadavg()
    text = markdown(res)
    print(text)
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))
    if args.markdown:
        args.markdown.write_text(text)


if __name__ == "__main__":
    main()
