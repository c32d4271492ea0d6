"""Helpers shared by the tests (kept here, not in the package)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import symgen
from symgen.tools.bench import impact_rays
from symgen.tools.exact import critical_impact_parameter

RG = 1.0
BC = critical_impact_parameter(RG)  # rays with b < BC are captured
ROOT = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"  # the first bytes of every PNG file


# --- child processes ----------------------------------------------------------------------
def child_env(**extra):
    """The environment of a child process that imports this checkout's symgen."""
    return {**os.environ, "PYTHONPATH": str(ROOT), **extra}


def memory_limit(gib):
    """A preexec_fn capping the child's address space at gib GiB: a regression that
    allocates without bound fails its test instead of taking the machine."""

    def limit():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (gib << 30, gib << 30))

    return limit


def run_python(*args, env=None, timeout=300, text=True, **kw):
    """python ARGS in a child process (child_env() unless env is given), output captured."""
    return subprocess.run(
        [sys.executable, *map(str, args)], env=env or child_env(), capture_output=True, text=text, timeout=timeout, **kw
    )


def run_cli(*args, timeout=120, **kw):
    """The command line, symgen ARGS, in a child process (see run_python)."""
    return run_python("-m", "symgen.cli", *args, timeout=timeout, **kw)


def run_example(path, *args, timeout=300):
    """An examples/ script with ARGS; it must exit 0. Returns its standard output."""
    out = run_python(ROOT / "examples" / path, *args, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def one_line_error(out, *needles):
    """The child exited 2 with a single line on standard error (no traceback) that
    contains every needle. Returns that line."""
    err = out.stderr.decode(errors="replace") if isinstance(out.stderr, bytes) else out.stderr
    assert out.returncode == 2, (out.returncode, err[-2000:])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err[-2000:]
    for n in needles:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


def with_size(scene, n):
    """The scene seen by its own camera at n x n pixels."""
    c = scene.camera
    return scene.with_camera(symgen.Camera(c.position, c.look_at, c.up, c.fov_deg, n, n))


def black_hole_rays(scene, n, seed=7, b_max=20.0):
    """n rays from the camera with impact parameters log-uniform in [1.05 BC, b_max],
    in random orbit planes: (origins, directions)."""
    rng = np.random.default_rng(seed)
    b = BC * np.exp(rng.uniform(np.log(1.05), np.log(b_max / BC), n))
    origins, directions, _ = impact_rays(scene, b, rng.uniform(0, np.pi, n))
    return origins, directions


# --- scene files --------------------------------------------------------------------------
def straight_rays_scene(camera, integration, sky_radius):
    """The text of a 4 x 4 pixel scene file of free light rays (H = |p|^2 / 2: straight
    lines) from a camera (the body of its [camera] table) out to a sky sphere."""
    return f"""
[hamiltonian]
q = ["x", "y", "z"]
p = ["px", "py", "pz"]
H = "(px^2 + py^2 + pz^2) / 2"
[camera]
{camera}
width = 4
height = 4
[integration]
{integration}
[[objects]]
name = "sky"
g = "{sky_radius} - sqrt(x^2 + y^2 + z^2)"
shade = "sky"
"""


# --- a kernel built in a child process, in a cache of its own -------------------------------
# (one process per case: dlopen caches libraries by path, and the cache is read once a process)
# argv: the quartic coefficient's divisor (another value: another kernel), and optionally a file
# to wait for after printing "ready" (so that several children compile at the same moment)
CACHE_CHILD = r"""
import json, os, sys, time, warnings
warnings.simplefilter("always")
import sympy as sp, symgen
x, px, w = sp.symbols("x px w")
H = symgen.Hamiltonian(px**2 / 2 + w**2 * x**2 / 2 + x**4 / float(sys.argv[1]), [x], [px], params={w: 1.3})
go = sys.argv[2] if len(sys.argv) > 2 else None
if go:
    print("ready", flush=True)
    while not os.path.exists(go):
        time.sleep(0.002)
with warnings.catch_warnings(record=True) as caught:
    try:
        k = symgen.compile(H, scheme="rk4")  # the cheapest to compile whose energy drift is < 1e-10 here
    except symgen.SymgenError as e:
        print(json.dumps({"error": str(e)}))
        sys.exit(0)
r = k.integrate([0.5], [0.0], dt=0.01, steps=200)
print(json.dumps({"cached": k.build_info["cached"], "library": str(k.library), "q": float(r.q[0]),
                  "status": str(r.status), "drift": abs(k.energy(r.q, r.p) - k.energy([0.5], [0.0])),
                  "warnings": [f"{w.category.__name__}: {w.message}" for w in caught]}))
"""


def cache_env(cache, **extra):
    return child_env(SYMGEN_CACHE_DIR=str(cache), **extra)


def cache_child(cache, quartic=7.0, **extra):
    """CACHE_CHILD's report (a dict) with $SYMGEN_CACHE_DIR = cache (and extra variables)."""
    out = run_python("-c", CACHE_CHILD, quartic, env=cache_env(cache, **extra))
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def copy_cache(built, tmp_path):
    """A private copy of the cache of the built_cache fixture, and the report with its library path."""
    cache = tmp_path / "cache"
    shutil.copytree(built[0], cache)
    os.chmod(cache, 0o700)
    return cache, {**built[1], "library": str(cache / Path(built[1]["library"]).relative_to(built[0]))}


# Maxwell's fish-eye lens (n = 2 / (1 + r^2 / R^2)) seen from x = -2: the tables a scene file
# of it starts with (its camera table open, so that a file may add width, height, ...)
LENS_SCENE = """
[hamiltonian]
q = ["x", "y", "z"]
p = ["px", "py", "pz"]
H = "(1 + (x^2 + y^2 + z^2) / R^2)^2 * (px^2 + py^2 + pz^2) / 2"
params = { R = 1.0 }
[camera]
position = [-2, 0, 0]
look_at = [0, 0, 0]
"""
