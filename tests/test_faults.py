"""Faults: hostile names and scene files, a missing or limited toolchain, a
failing build, numerical failures (every trajectory and pixel ends with an
outcome), Ctrl-C during a render, and a huge render in bounded memory."""

import os
import pty
import select
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import BuildError, Camera, CompilerNotFoundError, InputError, models, scenes
from symgen.build import cache as build
from symgen.build import probe
from symgen.tracing.scenefile import load_scene, parse_expression
from symgen.tracing.shading import STATUS_COLOURS

ROOT = Path(__file__).resolve().parent.parent
OUTCOMES = {"ok", "newton_failed", "non_finite", "max_steps", "event"}


def _env(**extra):
    return {**os.environ, "PYTHONPATH": str(ROOT), **extra}


# --- no code injection through names ----------------------------------------------------
EVIL_NAMES = [
    'x"); system("touch PWNED"); double y = ("',
    "q'single'quote",
    "back\\slash\\",
    "new\nline\n#include <stdio.h>",
    "end */ int evil; /* start",
    "#define double int",
    "$(touch PWNED)`touch PWNED`",
    "%s%n%x",
    "θ_ünïcode_☃_\u202e",
    "q[0]",
    "p[0]",
    "par[0]",
    "t0",
    "return_value",
    "sqrt",
    "main",
]


@pytest.mark.parametrize("i", range(0, len(EVIL_NAMES), 3))
def test_symbol_names_with_c_and_shell_syntax_compile_safely(tmp_path, monkeypatch, i):
    monkeypatch.chdir(tmp_path)
    names = [EVIL_NAMES[(i + j) % len(EVIL_NAMES)] for j in range(3)]
    qs, ps, ks = (sp.Symbol(n) for n in names)
    # H = p^2/2 + k q^2/2: with k = 4, omega = 2
    H = symgen.Hamiltonian(ps**2 / 2 + ks * qs**2 / 2, [qs], [ps], params={ks: 4.0}, name=names[0])
    k = symgen.compile(H, "gl4")
    for n in names:
        if n not in ("t0", "sqrt", "main", "q[0]", "p[0]", "par[0]", "return_value"):
            assert n not in k.source
    assert "PWNED" not in k.source and "stdio" not in k.source and "evil" not in k.source
    r = k.integrate([1.0], [0.0], dt=0.001, steps=1000, params={names[2]: 4.0})
    assert r.q == pytest.approx(np.cos(2.0), abs=1e-10)  # the parameter is used as the spring constant
    assert abs(k.energy(r.q, r.p) - 2.0) < 1e-12
    assert not any(tmp_path.iterdir()), "something was written to the working directory"


def test_names_that_look_like_generated_identifiers_do_not_mix_up():
    qn, pn, kn = sp.Symbol("p[0]"), sp.Symbol("q[0]"), sp.Symbol("par[0]")
    H = symgen.Hamiltonian(pn**2 / 2 + kn * qn**2 / 2 + qn**3 / 10, [qn], [pn], params={kn: 3.0})
    k = symgen.compile(H, "gl4")
    dq, dp, hqq, hqp, hpp = k.derivatives([[0.5]], [[0.25]])
    assert dq[0, 0] == pytest.approx(3.0 * 0.5 + 3 * 0.25 / 10) and dp[0, 0] == pytest.approx(0.25)
    assert hqq[0, 0, 0] == pytest.approx(3.0 + 6 * 0.5 / 10) and hpp[0, 0, 0] == 1.0 and hqp[0, 0, 0] == 0.0


def test_hostile_names_survive_tracing(tmp_path, monkeypatch):
    """symgen.trace lambdifies the physical H with the user's names: still no injection."""
    monkeypatch.chdir(tmp_path)
    names = ['x"); __import__("os").system("touch PWNED"); ("', "y\n#define", "z */", "p'x", "pÿ☃", "p z;\nexec('1')"]
    x, y, z, px, py, pz = (sp.Symbol(n) for n in names)
    H = symgen.Hamiltonian((px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz])
    r = sp.sqrt(x**2 + y**2 + z**2)
    sc = scenes.Scene(
        "w",
        "w",
        H,
        H,
        Camera(position=(0, 0, 0), look_at=(1, 0, 0), width=4, height=4),
        [scenes.SceneObject("sky", 1 - r, None)],
        scenes._optical_start(H),
        dt=0.3,
        max_steps=20,
    )
    rays = symgen.trace(sc, np.zeros((2, 3)), np.eye(3)[:2])
    assert list(rays.status) == ["sky", "sky"] and np.all(rays.energy_error < 1e-14)
    assert not (tmp_path / "PWNED").exists()


# --- scene files are parsed, never evaluated ------------------------------------------------
SYMS = {n: sp.Symbol(n) for n in ("x", "y", "z", "px", "py", "pz")}
ATTACKS = [
    "__import__('os').system('touch {marker}')",
    "open('{marker}', 'w').write('x')",
    "exec(\"open('{marker}', 'w')\")",
    "eval('1')",
    "getattr(x, '__class__')",
    "x.__class__.__mro__",
    "sqrt.__globals__",
    "x.__dict__['a']",
    "(lambda: open('{marker}', 'w'))()",
    "[open('{marker}','w') for _ in (1,)]",
    "{{1: 2}}",
    "x[0]",
    "f'{{x}}'",
    "b'bytes'",
    "'string'",
    "(a := 1)",
    "x if x else y",
    "x < y",
    "not x",
    "x and y",
    "x @ y",
    "x // y",
    "x % y",
    "~x",
    "sqrt(x, evaluate=False)",
    "sqrt(*[x])",
    "Symbol('x')",
    "sympify('x')",
    "S('1')",
    "Function('f')(x)",
    "globals()",
    "__builtins__",
    "x; import os",
    "x\nimport os",
    "1j",
    "True",
    "None",
    "...",
]


@pytest.mark.parametrize("attack", ATTACKS)
def test_scene_expression_attacks_are_refused(tmp_path, attack):
    marker = tmp_path / "pwned"
    text = attack.format(marker=marker)
    with pytest.raises(InputError):
        parse_expression(text, SYMS)
    assert not marker.exists()


@pytest.mark.parametrize(
    "bomb",
    [
        "9**9**9",
        "10**10**10",
        "2**2**2**2**2**2",
        "(10**1000)**(10**1000)",
        "-" * 5000 + "x",
        "+".join(["x"] * 9000),
        "(" * 300 + "x" + ")" * 300,
    ],
)
def test_scene_expression_bombs_fail_fast(bomb):
    t0 = time.perf_counter()
    with pytest.raises(InputError):
        parse_expression(bomb, SYMS)
    assert time.perf_counter() - t0 < 2.0


def test_malicious_scene_file_in_every_field(tmp_path):
    marker = tmp_path / "pwned"
    evil = f"\"__import__('os').system('touch {marker}')\""
    fields = {"q0": '"x"', "H": '"(px^2 + py^2 + pz^2) / 2"', "step": '"1"', "g": '"1"'}
    for field in fields:
        v = {**fields, field: evil}
        f = tmp_path / "evil.toml"
        f.write_text(
            f'[hamiltonian]\nq = [{v["q0"]}, "y", "z"]\np = ["px", "py", "pz"]\nH = {v["H"]}\n'
            "[camera]\nposition = [-2, 0, 0]\nlook_at = [0, 0, 0]\n"
            f"[integration]\nstep_function = {v['step']}\n"
            f'[[objects]]\nname = "sky"\ng = {v["g"]}\n'
        )
        with pytest.raises(InputError):
            load_scene(f)
    assert not marker.exists()


def test_oversized_scene_file_is_refused(tmp_path):
    f = tmp_path / "big.toml"
    f.write_text("# padding\n" * 200_000)
    with pytest.raises(InputError, match="larger than"):
        load_scene(f)


# --- the toolchain ------------------------------------------------------------------------
def _reset_toolchain():
    for name in ("toolchain", "compiler", "base_flags", "simd_width"):
        fn = getattr(probe, name)
        if hasattr(fn, "cache_clear"):
            fn.cache_clear()


@pytest.fixture
def private_toolchain(tmp_path, monkeypatch):
    """A private cache and freshly probed compiler; restored afterwards."""
    monkeypatch.setenv("SYMGEN_CACHE_DIR", str(tmp_path / "cache"))
    _reset_toolchain()
    yield tmp_path
    _reset_toolchain()  # monkeypatch restores CC after this; the next call probes afresh


def _wrapper(tmp_path, name, body):
    gcc = shutil.which("gcc") or shutil.which("cc")
    path = tmp_path / name
    path.write_text("#!/bin/sh\n" + body.replace("GCC", gcc))
    path.chmod(0o755)
    return str(path)


def _harmonic(omega=1.0):
    return models.harmonic(dim=2, omega=omega)


def test_no_compiler_says_what_to_install(private_toolchain, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/symgen-test-cc")
    with pytest.raises(CompilerNotFoundError) as info:
        symgen.compile(_harmonic(1.1), "gl4")
    msg = str(info.value)
    assert "no C compiler found" in msg and "/nonexistent/symgen-test-cc" in msg
    assert "apt-get install gcc" in msg and "$CC" in msg
    assert isinstance(info.value, RuntimeError)


def test_compiler_without_openmp_runs_single_threaded_with_one_warning(private_toolchain, monkeypatch):
    cc = _wrapper(
        private_toolchain,
        "cc-no-openmp",
        textwrap.dedent("""\
        for a in "$@"; do
          if [ "$a" = "-fopenmp" ]; then echo "cc-no-openmp: OpenMP is not supported" >&2; exit 1; fi
        done
        exec GCC "$@"
        """),
    )
    monkeypatch.setenv("CC", cc)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k = symgen.compile(_harmonic(1.2), "gl4")
        k2 = symgen.compile(_harmonic(1.2), "rk4")
    omp = [w for w in caught if issubclass(w.category, RuntimeWarning) and "OpenMP" in str(w.message)]
    assert len(omp) == 1, [str(w.message) for w in caught]
    assert "single-threaded" in str(omp[0].message)
    assert "-fopenmp" not in build.base_flags()
    assert k.openmp is False and k2.openmp is False
    rng = np.random.default_rng(0)
    q0, p0 = rng.normal(size=(16, 2)), rng.normal(size=(16, 2))
    r1 = k.integrate(q0, p0, dt=0.01, steps=100, threads=1)
    r2 = k.integrate(q0, p0, dt=0.01, steps=100, threads=2)
    assert np.all(r1.status == "ok")
    np.testing.assert_array_equal(r1.q, r2.q)


def test_failing_compiler_log_is_named_and_kept(private_toolchain, monkeypatch):
    cc = _wrapper(
        private_toolchain,
        "cc-broken",
        textwrap.dedent("""\
        for a in "$@"; do
          case "$a" in *kernel.c) echo "cc-broken: refusing to compile $a (symgen test)" >&2; exit 1;; esac
        done
        exec GCC "$@"
        """),
    )
    monkeypatch.setenv("CC", cc)
    with pytest.raises(BuildError) as info:
        symgen.compile(_harmonic(1.3), "gl4")
    msg = str(info.value)
    assert "full log: " in msg and "refusing to compile" in msg
    log = Path(msg.split("full log: ")[1].split()[0])
    assert log.name == "build.log" and log.is_file()
    text = log.read_text()
    assert "cc-broken: refusing to compile" in text and cc in text  # the command line and the output


def test_source_that_does_not_compile_shows_the_compiler_output(private_toolchain):
    with pytest.raises(BuildError) as info:
        build.build("#error symgen robustness test: deliberately broken\n", ("SG_SCHEME_GL4",))
    msg = str(info.value)
    assert "deliberately broken" in msg  # the tail of the log is in the message
    log = Path(msg.split("full log: ")[1].split()[0])
    assert "#error" in log.read_text() and "deliberately broken" in log.read_text()
    # the failed entry does not poison the cache: a good kernel still builds
    k = symgen.compile(_harmonic(1.4), "gl4")
    assert k.integrate([0.1, 0.0], [0.0, 0.1], dt=0.01, steps=10).status == "ok"


# --- numerical faults: every trajectory ends with an outcome -------------------------------
q, p = sp.symbols("q p")


def test_integrate_outcomes_ok_newton_failed_non_finite():
    kep = symgen.compile(models.kepler(), "gl4")
    q0 = np.array([[1.0, 0.0], [0.05, 0.0]])
    p0 = np.array([[0.0, 1.0], [0.0, 0.3]])
    r = kep.integrate(q0, p0, dt=0.5, steps=20, newton_maxiter=8)  # a huge step near the origin
    assert list(r.status) == ["ok", "newton_failed"]
    assert r.steps[0] == 20 and r.steps[1] < 20 and np.all(np.isfinite(r.q))
    assert list(r.ok) == [True, False]
    r = kep.integrate(q0, p0, dt=0.01, steps=5, newton_maxiter=1)  # one iteration never converges
    assert set(r.status) == {"newton_failed"} and np.all(r.steps == 0)
    np.testing.assert_array_equal(r.q, q0)  # the last good state
    r = kep.integrate(q0, p0, dt=0.01, steps=5, newton_maxiter=1, newton_fixed=1)
    assert set(r.status) == {"ok"}  # fixed count: no convergence test
    # leaving the domain of sqrt: an explicit scheme reports non_finite, and keeps the last finite state
    edge = symgen.Hamiltonian(p**2 / 2 - sp.sqrt(q), [q], [p])
    rk = symgen.compile(edge, "rk4")
    r = rk.integrate([[1.0], [4.0]], [[-3.0], [0.5]], dt=0.01, steps=2000)
    assert list(r.status) == ["non_finite", "ok"]
    assert 0 < r.steps[0] < 2000 and np.isfinite(r.q[0, 0]) and r.q[0, 0] >= 0
    # an implicit scheme stops there too (its iteration sees the NaN)
    r = symgen.compile(edge, "gl4").integrate([1.0], [-3.0], dt=0.01, steps=2000)
    assert r.status in ("newton_failed", "non_finite") and r.steps < 2000 and np.isfinite(r.q[0])


def test_overflow_to_infinity_is_non_finite():
    k = symgen.compile(symgen.Hamiltonian(p**2 / 2 - sp.exp(q**2), [q], [p]), "rk4")
    r = k.integrate([2.0], [0.0], dt=0.01, steps=10_000)
    assert r.status == "non_finite" and r.steps < 10_000 and np.isfinite(r.q[0])


@pytest.fixture(scope="module")
def edge_scene():
    """Flat optics inside n = sqrt(x + 1): rays toward -x leave the medium's domain
    at x = -1 (NaN), rays toward +x reach the sky sphere r = 5."""
    x, y, z, px, py, pz = sp.symbols("x y z p_x p_y p_z")
    H = symgen.Hamiltonian(sp.sqrt(x + 1) * (px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz])
    r = sp.sqrt(x**2 + y**2 + z**2)
    cam = Camera(position=(0, 0, 0), look_at=(1, 0, 0), fov_deg=170, width=12, height=4)
    return scenes.Scene(
        "edge",
        "domain edge",
        H,
        H,
        cam,
        [scenes.SceneObject("sky", 5 - r, scenes.shade_sky)],
        scenes._optical_start(H),
        dt=0.05,
        max_steps=1000,
    )


def test_trace_outcomes_event_max_steps_newton_failed_non_finite(edge_scene):
    o, d = np.zeros((2, 3)), np.array([[1.0, 0, 0], [-1.0, 0.1, 0]])
    assert list(symgen.trace(edge_scene, o, d, scheme="rk4").status) == ["sky", "non_finite"]
    assert list(symgen.trace(edge_scene, o, d, max_steps=2).status) == ["max_steps", "max_steps"]
    failed = symgen.trace(edge_scene, o, d, scheme="gl4", solver="newton", newton_maxiter=1)
    assert list(failed.status) == ["newton_failed", "newton_failed"]
    rays = symgen.trace(edge_scene, o, d, scheme="gl4")
    assert rays.status[0] == "sky" and rays.status[1] in ("newton_failed", "non_finite")
    assert np.all(np.isfinite(rays.q)) and np.all(rays.steps < 1000)


@pytest.mark.parametrize(
    "kw",
    [dict(scheme="rk4"), dict(scheme="gl4"), dict(max_steps=3), dict(scheme="gl4", solver="newton", newton_maxiter=1)],
)
def test_every_pixel_has_an_outcome_and_failures_are_painted(edge_scene, kw):
    from symgen.render.render import render

    solver = kw.pop("solver", "auto")
    maxiter = kw.pop("newton_maxiter", None)
    if maxiter:  # render has no newton_maxiter: trace the image's rays directly
        dirs = edge_scene.camera.directions()
        rays = symgen.trace(
            edge_scene, edge_scene.camera.origins(len(dirs)), dirs, solver=solver, newton_maxiter=maxiter, **kw
        )
        assert set(rays.status) == {"newton_failed"}
        return
    img = render(edge_scene, solver=solver, **kw)
    statuses = set(np.unique(img.status))
    assert statuses <= {"sky", "max_steps", "newton_failed", "non_finite"}, statuses
    assert "" not in statuses and "None" not in statuses
    for st in statuses - {"sky"}:
        assert np.allclose(img.rgb[img.status == st], STATUS_COLOURS[st])
    if kw.get("max_steps"):
        assert statuses == {"max_steps"}
    else:
        assert "sky" in statuses and statuses & {"newton_failed", "non_finite"}


# --- Ctrl-C during a long render ----------------------------------------------------------
def test_ctrl_c_stops_a_render_quickly_and_leaves_no_file(tmp_path):
    env = _env(SYMGEN_CACHE_DIR=os.environ["SYMGEN_CACHE_DIR"])
    cmd = [sys.executable, "-m", "symgen.cli", "render", "schwarzschild", "-q"]
    # pre-compile in the same cache (and check the small render works)
    pre = subprocess.run(
        cmd + ["--size", "8x8", "-o", str(tmp_path / "pre.png")], env=env, capture_output=True, text=True, timeout=300
    )
    assert pre.returncode == 0, pre.stderr
    (tmp_path / "pre.png").unlink()
    work = tmp_path / "out"
    work.mkdir()
    # stderr on a terminal, so that the progress bar shows when tracing has begun: the
    # signal must land mid-render, not during the imports (which a loaded machine slows)
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*cmd[:-1], "--size", "800x800", "-o", "OUT.png"],
        cwd=work,
        env=env,
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
    )
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    while b"rays" not in seen and time.monotonic() < deadline and proc.poll() is None:
        if select.select([master], [], [], 0.5)[0]:
            seen += os.read(master, 4096)
    assert b"rays" in seen and proc.poll() is None, ("the render did not start, or finished first", seen)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=10)
    finally:
        proc.kill()
    elapsed = time.monotonic() - t0
    while select.select([master], [], [], 0.1)[0]:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    err = seen.decode(errors="replace")
    assert proc.returncode == 130, (out, err)
    assert elapsed < 1.0, f"took {elapsed:.2f} s to stop"
    assert "interrupted" in err and "Traceback" not in err
    assert list(work.iterdir()) == [], "a partial or temporary file was left behind"
    # the cache is still valid: a second run in the same cache dir works
    again = subprocess.run(
        cmd + ["--size", "16x16", "-o", "OUT.png"], cwd=work, env=env, capture_output=True, text=True, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert [f.name for f in work.iterdir()] == ["OUT.png"]
    root = Path(os.environ["SYMGEN_CACHE_DIR"])
    assert all(build._valid(e) for e in root.iterdir() if (e / build.LIBNAME).exists())


# --- a huge render in bounded memory -------------------------------------------------------
MEMORY_SCRIPT = r"""
import json, resource, sys, time
import numpy as np, sympy as sp, symgen
from symgen import Camera, scenes
x, y, z, px, py, pz = sp.symbols("x y z p_x p_y p_z")
H = symgen.Hamiltonian((px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz])
r = sp.sqrt(x**2 + y**2 + z**2)
def scene(n):   # straight rays that reach the unit sky sphere in three steps
    cam = Camera(position=(0, 0, 0), look_at=(1, 0, 0), fov_deg=90, width=n, height=n)
    return scenes.Scene("flat", "flat", H, H, cam, [scenes.SceneObject("sky", 1 - r, None)],
                        scenes._optical_start(H), dt=0.45, max_steps=10)
rss = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
symgen.render(scene(8), scheme="rk4")                       # compile and warm up
base = rss()
small = 1024
img = symgen.render(scene(small), scheme="rk4", tile_rows=small)   # every ray at once
one_tile = rss() - base
del img
t0 = time.time()
n = int(sys.argv[1])
img = symgen.render(scene(n), scheme="rk4")                   # default tiles
seconds = time.time() - t0
print(json.dumps({"per_ray_all_at_once": one_tile / small**2, "tiled_growth": rss() - base,
                  "seconds": seconds, "counts": img.counts(), "shape": list(img.status.shape)}))
"""


def test_a_huge_render_in_bounded_memory():
    """A 2048 x 2048 render (4.2 million rays) in the default tiles of at most 500,000
    rays grows the peak memory by less than half of what every ray's arrays at once
    take (measured 0.37). The tile does not grow with the image, so at 4096 x 4096 the
    share is smaller still (0.29 measured): what remains is the per-pixel result."""
    import json

    n = 2048
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT, str(n)], env=_env(), capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["shape"] == [n, n] and res["counts"] == {"sky": n * n}
    all_at_once = res["per_ray_all_at_once"] * n * n
    assert res["tiled_growth"] < 0.5 * all_at_once, res


def test_forked_children_run_kernels_instead_of_hanging():
    """libgomp cannot start a thread team in a process forked after OpenMP ran
    in its parent: a parallel kernel there hung forever (multiprocessing's
    default start method on Linux). symgen notices the fork and runs such
    children single-threaded, with a warning; results are unchanged."""
    code = textwrap.dedent("""
        import json, multiprocessing as mp, warnings, sympy as sp, symgen
        q, p = sp.symbols("q p")
        k = symgen.compile(symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p]), "gl4")
        def run(_):
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                x = float(k.integrate([1.0], [0.0], dt=0.1, steps=10, threads=2).q[0])
            return x, [str(m.message) for m in w]
        parent = run(0)
        with mp.get_context("fork").Pool(2) as pool:
            kids = pool.map_async(run, range(2)).get(timeout=60)
        print(json.dumps({"parent": parent, "kids": kids}))
    """)
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, out.stderr
    import json

    res = json.loads(out.stdout)
    x, warned = res["parent"]
    assert abs(x - np.cos(1.0)) < 1e-6 and warned == []
    for y, w in res["kids"]:
        assert y == x
        assert len(w) == 1 and "forked after OpenMP" in w[0]
