"""Start-up of a new process: `import symgen`, a built-in black hole from the kernel
cache (scene set-up, kernel, 16 rays traced), `symgen render kerr --size 32x32`, and
the cold set-up (code generation and compilation).

    python benchmarks/startup.py           # the figures of docs/guide/kerr.md
    python benchmarks/startup.py --quick   # CI smoke test

Each figure is the wall time of a whole new process, timed from outside (interpreter
start-up and exit included), run by this interpreter itself (sys.executable: a
version manager's shim adds its own start-up), the median of --repeat runs (the
rows interleaved, so that a change of load hits all of them). Reference rows: Python
alone, numpy, and numpy with cffi's backend (what any process that calls a kernel
loads). The CPU time (user + system) of each process is given too: on a shared
machine it stretches less than the wall time. The first runs write symgen's bytecode (__pycache__), as an installation
does. The cached rows also say whether the process imported sympy. Cold: a cache
that knows the toolchain (its probe runs once per cache) but holds no kernel, so the
process generates the Kerr kernel's C with sympy and compiles it.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = r"""
import sys, time
t0 = time.perf_counter()
import symgen
t1 = time.perf_counter()
cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), width=4, height=4)
sc = symgen.scenes.{name}(camera=cam)
r = symgen.trace(sc, cam.origins(16), cam.directions())
t2 = time.perf_counter()
assert len(r.status) == 16
print("SYMPY" if "sympy" in sys.modules else "NOSYMPY", t1 - t0, t2 - t1)
"""
CLI = r"""
import runpy, sys
sys.argv = ["symgen", "render", "kerr", "--size", "32x32", "--quiet", "-o", sys.argv[1]]
try:
    runpy.run_module("symgen.cli", run_name="__main__")
except SystemExit as e:
    assert not e.code, e.code
print("SYMPY" if "sympy" in sys.modules else "NOSYMPY")
"""


def run(code, env, *args):
    """(wall seconds of the whole process, its CPU seconds (user + system), its last line of output)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"benchmark child failed:\n{out.stderr[-3000:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return seconds, cpu, (out.stdout.strip().splitlines() or [""])[-1]


def toolchain_only(cache, empty):
    """A copy of `cache` holding its key and toolchain record but no kernel."""
    empty.mkdir(mode=0o700)
    for f in [cache / "secret.key", *cache.glob("toolchain-*.json")]:
        shutil.copy2(f, empty / f.name)
    return empty


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one run of each row")
    ap.add_argument("--repeat", type=int, default=9, help="runs per row (median; default 9)")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else max(args.repeat, 1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = tmp / "cache"
        env = {**os.environ, "SYMGEN_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
        env.pop("PYTHONDONTWRITEBYTECODE", None)  # bytecode as an installed package has it
        load0 = os.getloadavg()[0]
        # fill the cache: both scenes' kernels and manifests, the CLI's too
        for name in ("kerr", "schwarzschild"):
            run(SCENE.replace("{name}", name), env)
        run(CLI, env, tmp / "warm.png")
        rows = {
            "python -c pass": ("pass", ()),
            "import numpy": ("import numpy", ()),
            "import numpy, _cffi_backend": ("import numpy, _cffi_backend", ()),
            "import symgen": ("import symgen", ()),
            "kerr(a=0.9) + 16 rays, cached": (SCENE.replace("{name}", "kerr"), ()),
            "schwarzschild() + 16 rays, cached": (SCENE.replace("{name}", "schwarzschild"), ()),
            "symgen render kerr --size 32x32, cached": (CLI, (tmp / "cli.png",)),
        }
        times = {k: [] for k in rows}
        cpus = {k: [] for k in rows}
        notes = {}
        for _ in range(repeat):
            for label, (code, extra) in rows.items():
                seconds, cpu, last = run(code, env, *extra)
                times[label].append(seconds)
                cpus[label].append(cpu)
                if last.startswith(("SYMPY", "NOSYMPY")):
                    notes[label] = "imports sympy" if last.startswith("SYMPY") else "no sympy"
        colds = []
        for i in range(1 if args.quick else 3):
            cold_env = {**env, "SYMGEN_CACHE_DIR": str(toolchain_only(cache, tmp / f"cold{i}"))}
            colds.append(run(SCENE.replace("{name}", "kerr"), cold_env)[:2])
        load1 = os.getloadavg()[0]
    print(f"load average {load0:.1f} before, {load1:.1f} after; {sys.executable}; medians of {repeat}")
    print(f"{'':44s} wall s   (min)     CPU s")
    for label, t in times.items():
        print(f"{label:44s} {np.median(t):6.3f} ({min(t):6.3f})  {np.median(cpus[label]):6.3f}  {notes.get(label, '')}")
    wall, cpu = np.median([c[0] for c in colds]), np.median([c[1] for c in colds])
    print(
        f"{'kerr(a=0.9) + 16 rays, cold (codegen + gcc)':44s} {wall:6.3f}           {cpu:6.3f}  (median of {len(colds)})"
    )


if __name__ == "__main__":
    main()
