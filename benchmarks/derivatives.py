"""Cost of one derivative evaluation, symbolic mode against autodiff mode.

    python benchmarks/derivatives.py [--quick] [--points N] [--repeats R]

For the paper's Schwarzschild (eq. 11) and mirage (eq. 12-13) Hamiltonians and
two of higher dimension (the optical test problem with 6 degrees of freedom and
an 8-particle FPU-beta chain), both modes are compiled in this process and
Kernel.derivatives is timed on a batch of N random points (default 10^5):

    gradient      derivatives(q, p, hessian=False): sg_grad at every point
    grad+Hessian  derivatives(q, p): sg_grad and then sg_hess (the Newton
                  Jacobian) at every point, as an implicit step needs them

Reported is wall time per point: the median over R repeats of the whole call
divided by N, nothing subtracted. Kernel.derivatives includes its argument
checks, the copies of q and p and the allocation (first touch) of fresh output
arrays; the "C loop" columns call the same C entry point, sg_derivatives,
through cffi on buffers allocated once, so they time the loop over the points
(and the stores of the results) alone. One thread: sg_derivatives is a plain
loop. Without --quick a last table gives the seconds to generate each header
(sympy) and to compile it, with an empty cache. Flops per point are the
counts of the generated code (Kernel.flops, see symgen/codegen/autodiff.py for the
counting rule of the dual code and symgen/codegen/cprint.py for the symbolic one).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import symgen
from symgen import build, models
from symgen.codegen.generate import generate
from symgen.integrators.registry import get as get_scheme
from symgen.runtime import kernel as kernel_mod


def fpu_chain(n=8, beta=1.0):
    """FPU-beta chain with fixed ends: H = |p|^2/2 + sum V(q_{i+1} - q_i),
    V(x) = x^2/2 + beta x^4/4, q_0 = q_{n+1} = 0."""
    q = sp.symbols(f"q0:{n}")
    p = sp.symbols(f"p0:{n}")
    b = sp.Symbol("beta")
    ext = (0,) + q + (0,)
    V = sum((ext[i + 1] - ext[i]) ** 2 / 2 + b * (ext[i + 1] - ext[i]) ** 4 / 4 for i in range(n + 1))
    return symgen.Hamiltonian(sum(pi**2 for pi in p) / 2 + V, q, p, params={b: beta}, name="fpu8")


def cases():
    return [
        ("schwarzschild (eq. 11)", models.schwarzschild(rg=1.0)),
        ("mirage (eq. 12-13)", models.mirage()),
        ("optical, 6 dof", models.optical(dim=6)),
        ("FPU-beta chain, 8 dof", fpu_chain(8)),
    ]


def points(ham, n, rng):
    q = rng.uniform(-1, 1, (n, ham.dim))
    p = rng.uniform(-1, 1, (n, ham.dim))
    if ham.name == "schwarzschild":  # r in [3, 30]
        u = rng.normal(size=(n, 3))
        q[:, :3] = u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(3, 30, (n, 1))
    return q, p


def time_call(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _calls(k, q, p):
    """The four timed calls of one kernel. grad, hess: Kernel.derivatives as a
    user calls it (argument checks, copies of q and p, fresh output arrays).
    grad_c, hess_c: the same C entry point, sg_derivatives, on output buffers
    allocated once, so that only the loop over the points is timed."""
    n, d = q.shape
    qc, pc = np.ascontiguousarray(q), np.ascontiguousarray(p)
    out = [np.zeros((n, d)), np.zeros((n, d))] + [np.zeros((n, d, d)) for _ in range(3)]
    buf = kernel_mod._buf
    par = k._params(None)
    args = [buf(qc), buf(pc), buf(par)]
    outs = [buf(o) for o in out]
    null = kernel_mod._ffi.NULL
    return {
        "grad": lambda: k.derivatives(q, p, hessian=False),
        "hess": lambda: k.derivatives(q, p),
        "grad_c": lambda: k._lib.sg_derivatives(0, n, *args, outs[0], outs[1], null, null, null),
        "hess_c": lambda: k._lib.sg_derivatives(0, n, *args, *outs),
    }


def cpu_model():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2*10^4 points, 3 repeats")
    ap.add_argument("--points", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--scheme", default="gl4", help="scheme compiled into the kernels (default gl4)")
    ap.add_argument(
        "--build-scheme", default="s2", help="scheme for the generation/compile time table (default s2: H, HA, HB)"
    )
    args = ap.parse_args(argv)
    n = args.points or (20000 if args.quick else 100000)
    repeats = args.repeats or (3 if args.quick else 11)
    rng = np.random.default_rng(2024)

    cc, ccver = build.compiler()
    print("# derivative evaluation cost, symbolic vs autodiff mode")
    print(f"# CPU: {cpu_model()}, {os.cpu_count()} cores (one thread used)")
    print(f"# compiler: {ccver}; flags: {' '.join(build.base_flags())}")
    print(
        f"# {n} points per call, median of {repeats} calls, wall time per point, "
        f"nothing subtracted; scheme {args.scheme}"
    )
    print()
    header = (
        "| Hamiltonian | d | mode | gradient ns | grad+Hessian ns | gradient ns, C loop "
        "| grad+Hessian ns, C loop | flops gradient | flops grad+Hessian |"
    )
    print(header)
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    ratios = []
    for label, ham in cases():
        q, p = points(ham, n, rng)
        kernels = {mode: symgen.compile(ham, scheme=args.scheme, mode=mode) for mode in ("symbolic", "autodiff")}
        calls = {mode: _calls(k, q, p) for mode, k in kernels.items()}
        for fns in calls.values():
            for fn in fns.values():
                fn()  # warm up: page in library and buffers
        # interleave the modes so that a change of machine load hits both alike
        times = {mode: {key: [] for key in fns} for mode, fns in calls.items()}
        for _ in range(repeats):
            for mode, fns in calls.items():
                for key, fn in fns.items():
                    times[mode][key].append(time_call(fn, 1))
        res = {}
        for mode, k in kernels.items():
            fl = k.flops[0]
            t = {key: statistics.median(v) / n * 1e9 for key, v in times[mode].items()}
            res[mode] = (t["grad"], t["hess"], fl["grad"], fl["grad"] + fl["hess"], t["grad_c"], t["hess_c"])
            print(
                f"| {label} | {ham.dim} | {mode} | {t['grad']:.1f} | {t['hess']:.1f} "
                f"| {t['grad_c']:.1f} | {t['hess_c']:.1f} | {fl['grad']} | {fl['grad'] + fl['hess']} |"
            )
        s, a = res["symbolic"], res["autodiff"]
        ratios.append((label, a[0] / s[0], a[1] / s[1], a[4] / s[4], a[5] / s[5], a[2] / s[2], a[3] / s[3]))
    print()
    print(
        "| Hamiltonian | time gradient | time grad+Hessian | time gradient, C loop "
        "| time grad+Hessian, C loop | flops gradient | flops grad+Hessian |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for label, *r in ratios:
        print(f"| {label} | " + " | ".join(f"{x:.2f}" for x in r) + " |")
    print()
    print("ratios are autodiff / symbolic: above 1, autodiff is slower or does more flops")
    if not args.quick:
        print()
        build_times(args.build_scheme)


def build_times(scheme_name):
    """Seconds to generate the header (sympy) and to compile it (cold cache)."""
    sch = get_scheme(scheme_name)
    print(f"# time to a kernel for scheme {scheme_name} (parts {list(sch.parts)}), one run each, empty cache")
    print("| Hamiltonian | mode | generate s | compile s |")
    print("| --- | --- | ---: | ---: |")
    old = os.environ.get("SYMGEN_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="sg-bench-") as tmp:
        os.environ["SYMGEN_CACHE_DIR"] = tmp
        try:
            for label, ham in cases():
                for mode in ("symbolic", "autodiff"):
                    t0 = time.perf_counter()
                    src = generate(ham, sch.parts, mode).source
                    from symgen.integrators.ctables import c_tables

                    t1 = time.perf_counter()
                    build.build(src + "\n" + c_tables(sch), ())
                    t2 = time.perf_counter()
                    print(f"| {label} | {mode} | {t1 - t0:.2f} | {t2 - t1:.2f} |")
        finally:
            if old is None:
                os.environ.pop("SYMGEN_CACHE_DIR", None)
            else:
                os.environ["SYMGEN_CACHE_DIR"] = old


if __name__ == "__main__":
    main()
