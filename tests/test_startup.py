"""A new process that finds its kernels in the cache: `import symgen` loads no sympy,
and the built-in black-hole scenes trace from the cache without it (their kernels'
manifests, symgen/tracing/recipes.py)."""

import json
import shutil

import numpy as np
import pytest
from helpers import cache_env, run_python

import symgen
from symgen.build import manifest as manifests
from symgen.tracing import recipes
from symgen.tracing import trace as tracing


def test_import_symgen_loads_no_sympy():
    """The names that need sympy resolve on first use, to the same objects as their modules'."""
    code = """if True:
        import sys, symgen
        print('sympy' in sys.modules)
        from symgen import Hamiltonian, models, scenes
        import symgen.model.hamiltonian as h, symgen.tracing.scenes as s
        print(Hamiltonian is h.Hamiltonian, scenes is s, symgen.Event.__module__, models.kerr_schild.__module__)
        print('sympy' in sys.modules, sorted({'Hamiltonian', 'models', 'Event', 'scenes'} - set(dir(symgen))))
    """
    out = run_python("-c", code)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split("\n")[:3] == [
        "False",
        "True True symgen.model.events symgen.model.builtin",
        "True []",
    ], out.stdout


# --- the built-in black holes from the cache --------------------------------------------
FIELDS = ("status", "q", "p", "evaluations", "energy_error")
CAMERA = "symgen.Camera((-30, 0, 0), (0, 0, 0), width=4, height=4)"
# the scenes a child traces, as Python source (also evaluated here): a spin sweep on one kernel
SCENES = {
    "kerr": f"symgen.scenes.kerr(a=0.9, camera={CAMERA})",
    "kerr_swept": f"symgen.scenes.kerr(a=0.9, camera={CAMERA}).with_params(a=0.3)",
    "kerr_a03": f"symgen.scenes.kerr(a=0.3, camera={CAMERA})",
    "schwarzschild": f"symgen.scenes.schwarzschild(camera={CAMERA})",
}
# the child: trace every scene, report its rays and whether sympy was imported
CHILD = """if True:
    import json, sys
    import numpy as np
    import symgen
    rays = np.load(sys.argv[1])
    out = {}
    for name, expr in json.loads(sys.argv[2]).items():
        r = symgen.trace(eval(expr), rays["origins"], rays["directions"])
        out.update({f"{name}.{f}": getattr(r, f) for f in sys.argv[4].split(",")})
    np.savez(sys.argv[3], **out)
    print(json.dumps({m: m in sys.modules for m in ("sympy", "mpmath")}))
"""


def rays16():
    """16 rays from the camera with impact parameters 0.5..12 (captured and escaping)."""
    b = np.linspace(0.5, 12.0, 16)
    phi = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    directions = np.stack([np.full(16, 30.0), b * np.cos(phi), b * np.sin(phi)], axis=1)
    return np.tile([-30.0, 0.0, 0.0], (16, 1)), directions


def sympy_traces(monkeypatch):
    """The rays of every scene in SCENES traced here with kernels built the sympy way
    (no manifest read), which stores their manifests in the session's cache."""
    monkeypatch.setattr(tracing, "_kernels", {})
    monkeypatch.setattr(manifests, "load_manifest", lambda key: None)
    origins, directions = rays16()
    out, keys = {}, {}
    for name, expr in SCENES.items():
        scene = eval(expr)
        r = symgen.trace(scene, origins, directions)
        out.update({f"{name}.{f}": getattr(r, f) for f in FIELDS})
        kernel, _ = tracing.kernel_for(scene, None, "symbolic")
        keys[name] = (scene.parts.key("gl8", "symbolic", False), kernel.build_info["key"])
    monkeypatch.undo()
    return out, keys


def private_cache(tmp_path, keys):
    """A cache directory holding only what the scenes' kernels need: the secret key,
    the toolchain record, the libraries and the manifests (no generated sources)."""
    from symgen.build.directory import cache_root

    root, cache = cache_root(), tmp_path / "cache"
    (cache / "manifests").mkdir(parents=True)
    cache.chmod(0o700)
    for f in [root / "secret.key", *root.glob("toolchain-*.json")]:
        shutil.copy2(f, cache / f.name)
    for recipe, library in keys.values():
        shutil.copy2(root / "manifests" / f"{recipe}.json", cache / "manifests")
        if not (cache / library).exists():
            shutil.copytree(root / library, cache / library)
    return cache


def child_traces(cache, tmp_path, scenes=SCENES):
    rays = tmp_path / "rays.npz"
    origins, directions = rays16()
    np.savez(rays, origins=origins, directions=directions)
    out = run_python(
        "-c", CHILD, rays, json.dumps(scenes), tmp_path / "out.npz", ",".join(FIELDS), env=cache_env(cache)
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1]), dict(np.load(tmp_path / "out.npz"))


@pytest.fixture(scope="module")
def traced():
    """(the sympy-built kernels' rays, their (recipe key, library key) by scene)."""
    with pytest.MonkeyPatch.context() as mp:
        return sympy_traces(mp)


def test_black_holes_trace_from_the_cache_without_sympy(traced, tmp_path):
    """A new process with the kernels in its cache traces Kerr (also a spin sweep
    through with_params) and Schwarzschild without importing sympy, and every ray is
    bit for bit that of the sympy-built kernels: status, state, evaluations and
    energy error."""
    ref, keys = traced
    report, got = child_traces(private_cache(tmp_path, keys), tmp_path)
    assert report == {"sympy": False, "mpmath": False}  # nor the schemes' multiprecision tables
    assert sorted(got) == sorted(ref)
    for name, value in ref.items():
        assert np.array_equal(got[name], value), name
    # the sweep moved the rays: a = 0.3 through with_params is the scene built at a = 0.3
    assert not np.array_equal(ref["kerr.p"], ref["kerr_swept.p"])
    assert np.array_equal(ref["kerr_swept.p"], ref["kerr_a03.p"])
    assert set(ref["kerr.status"]) == {"sky", "captured"} == set(ref["schwarzschild.status"])


def test_a_tampered_manifest_is_rebuilt(traced, tmp_path):
    """A manifest whose content was changed (its HMAC no longer verifies) is not used:
    the kernel is rebuilt with sympy (same rays), and the manifest written again, so
    that the next process is sympy-free again."""
    ref, keys = traced
    cache = private_cache(tmp_path, {"kerr": keys["kerr"]})
    path = cache / "manifests" / f"{keys['kerr'][0]}.json"
    data = json.loads(path.read_text())
    data["manifest"]["packets_only"] = not data["manifest"]["packets_only"]
    path.write_text(json.dumps(data))
    scenes = {"kerr": SCENES["kerr"]}
    report, got = child_traces(cache, tmp_path, scenes)
    assert report["sympy"]
    assert all(np.array_equal(got[f"kerr.{f}"], ref[f"kerr.{f}"]) for f in FIELDS)
    assert json.loads(path.read_text())["manifest"]["packets_only"] != data["manifest"]["packets_only"]
    assert not child_traces(cache, tmp_path, scenes)[0]["sympy"]


def test_a_manifest_under_another_key_is_not_used(traced, monkeypatch):
    """A manifest copied under another recipe key (its HMAC covers the key) is not read."""
    _, keys = traced
    from symgen.build.directory import cache_root

    folder = cache_root() / "manifests"
    other = "0" * 24
    shutil.copy2(folder / f"{keys['kerr'][0]}.json", folder / f"{other}.json")
    try:
        assert manifests.load_manifest(keys["kerr"][0]) is not None
        assert manifests.load_manifest(other) is None
    finally:
        (folder / f"{other}.json").unlink()


def test_the_recipe_key_follows_what_reaches_the_kernel():
    """Arguments that change the generated C (the sky's radius, the disk, the horizon,
    the scheme) change the recipe key; runtime parameters and the camera do not."""
    cam = symgen.Camera((-20, 0, 1), (0, 0, 0), width=3, height=3)
    key = lambda scene, scheme="gl8": scene.parts.key(scheme, "symbolic", False)
    kerr = symgen.scenes.kerr
    base = key(kerr(a=0.9))
    assert key(kerr(a=0.5, M=1.2, camera=cam)) == base == key(kerr(a=0.9).with_params(a=0.1))
    thin = symgen.tracing.disk.ThinDisk(opaque=False)
    others = [
        key(kerr(a=0.9, sky_radius=500.0)),
        key(kerr(a=0.9, disk=True)),
        key(kerr(a=0.9, disk=thin)),
        key(kerr(a=0.9, disk=symgen.tracing.disk.ThinDisk(outer=30.0))),
        key(kerr(a=0.9), "gl4"),
        kerr(a=0.9).parts.key("gl8", "autodiff", False),
        kerr(a=0.9).parts.key("gl8", "symbolic", True),
    ]
    assert len({base, *others}) == 1 + len(others)
    bh = symgen.scenes.schwarzschild
    assert key(bh(rg=1.0)) == key(bh(rg=2.0, camera=cam)) != key(bh(rg=0.0))
    assert key(bh(rg=1.0)) not in {base, *others}


def test_the_recipe_covers_the_builders_and_the_generator():
    """The recipe's source digest reads the scene builders, the code generator, the
    schemes, the build and the kernel: an edit to any of them makes a new key."""
    files = {str(f.relative_to(recipes.PACKAGE)) for f in recipes.recipe_files()}
    assert {
        "tracing/scenes.py",
        "tracing/kerr.py",
        "tracing/disk.py",
        "tracing/recipes.py",
        "codegen/generate.py",
        "model/hamiltonian.py",
        "integrators/gauss.py",
        "build/cache.py",
        "runtime/kernel.py",
    } <= files


def test_the_ffi_tables_are_those_of_the_declarations():
    """The kernels' C declarations load from generated tables (no C parsing at start-up);
    the tables must be what cffi generates for the declarations as they are now."""
    from symgen.runtime import ffi
    from symgen.runtime import kernel as kernel_mod

    assert ffi.TABLES.read_text() == ffi.tables_text(), (
        'stale: run python -c "from symgen.runtime import ffi; ffi.write()"'
    )
    assert kernel_mod._ffi is __import__("symgen.runtime._ffi_tables", fromlist=["ffi"]).ffi
    # the engine's argument struct, field by field (name, type, offset), as parsed
    fields = lambda f: [(n, str(x.type), x.offset) for n, x in f.typeof("sg_run").fields]
    assert fields(ffi.load()) == fields(ffi.parsed()) and len(fields(ffi.parsed())) > 30


# --- the scenes' numpy parts against their sympy parts ------------------------------------
def test_a_builtin_scene_builds_its_sympy_parts_on_first_use():
    """Setting up a scene (parameters, with_params, with_camera, the start rule) builds
    none of its sympy parts; reading one builds them once for every copy, with the
    parameters (names, order, values) the scene announced."""
    scene = symgen.scenes.kerr(a=0.7, disk=True, camera=symgen.Camera((-25, 0, 3), (0, 0, 0), width=3, height=3))
    swept = scene.with_params(a=0.2).with_camera(scene.camera)
    origins, directions = scene.camera.origins(9), scene.camera.directions()
    scene.start(scene, origins, directions)
    assert not scene.parts.built and swept.parts is scene.parts
    assert list(scene.parameters().items()) == list(scene.parts.defaults.items())
    assert swept.parameters()["a"] == 0.2 and swept.parameters()["r_in"] != scene.parameters()["r_in"]
    assert [str(s) for s in swept.traced.params] == list(scene.parts.defaults)
    assert scene.parts.built and swept.traced is scene.traced
    assert {str(s): v for s, v in scene.traced.params.items()} == scene.parts.defaults
    assert scene.objects[2].mask.has(*scene.traced.q) and scene.objects[3].mask is None
    assert scene.time_transform.free_symbols <= set(scene.traced.q) | set(scene.traced.params)


@pytest.mark.parametrize(
    "make",
    [lambda: symgen.scenes.kerr(a=0.9), lambda: symgen.scenes.kerr(a=-0.5, M=1.3), symgen.scenes.schwarzschild],
)
def test_numpy_energy_and_start_are_those_of_the_hamiltonian(make):
    """The scenes' numpy energy is H of their sympy Hamiltonian (lambdified) to round-off,
    and their numpy-metric start rule gives the rays that the start rule from H's
    compiled Hessian gives; the started rays are null (H = 0)."""
    from symgen.tracing.start import null_start

    scene = make()
    rng = np.random.default_rng(3)
    q = rng.uniform(-8, 8, (50, 3))
    p = rng.normal(size=(50, 3))
    sympy_energy = tracing._make_energy_function(scene)
    pars = [scene.parameters()[str(s)] for s in scene.traced.params]
    expected = sympy_energy(q, p, pars)
    assert np.allclose(scene.energy(scene, q, p), expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())
    cam = symgen.Camera((-30, 2, 5), (0, 0, 0), width=5, height=5)
    origins, directions = cam.origins(25), cam.directions()
    q0, p0 = scene.start(scene, origins, directions)
    q1, p1 = null_start(scene.hamiltonian, time=3, orientation=-1)(scene, origins, directions)
    assert np.array_equal(q0, q1) and np.allclose(p0, p1, rtol=1e-13, atol=1e-14)
    assert np.abs(scene.energy(scene, q0, p0)).max() < 1e-13


def test_the_command_line_renders_kerr_from_the_cache_without_sympy(traced, tmp_path):
    """`symgen render kerr` in a new process with the kernel cached imports no sympy, and
    the image's provenance (Hamiltonians, time transformation, objects as text, from the
    manifest) is what the sympy parts print."""
    _, keys = traced
    cache = private_cache(tmp_path, {"kerr": keys["kerr"]})
    code = """if True:
        import runpy, sys
        sys.argv = ["symgen", "render", "kerr", "--size", "8x8", "-o", sys.argv[1] + ".png", "--npz", sys.argv[1]]
        try:
            runpy.run_module("symgen.cli", run_name="__main__")
        except SystemExit as e:
            assert not e.code, e.code
        print("sympy" in sys.modules)
    """
    out = run_python("-c", code, tmp_path / "kerr.npz", env=cache_env(cache))
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split()[-1] == "False"
    prov = json.loads(str(np.load(tmp_path / "kerr.npz")["provenance"]))
    text = symgen.scenes.kerr().texts()
    assert {k: prov[k] for k in text} == text and "KerrSchildR(x, y, z, a)" in text["hamiltonian"]
    assert prov["parameters"] == {"M": 1.0, "a": 0.9, "p_t": 1.0}


def test_a_manifest_kernel_builds_its_hamiltonian_for_what_needs_it(traced):
    """A kernel loaded from a manifest traces with no Hamiltonian; integrate() (the full
    kernel) gets it from the scene's builder on first use, and takes the steps trace()
    took and that the kernel built the sympy way takes."""
    _, keys = traced
    scene = eval(SCENES["schwarzschild"])
    made = lambda: symgen.Kernel(
        scene.traced, "gl8", events=tracing.object_events(scene), hessian=False, trace_only=True
    )
    k = symgen.Kernel.from_manifest(manifests.load_manifest(keys["schwarzschild"][0]), scene.parts.defaults, made)
    assert k is not None and "hamiltonian" not in vars(k) and not scene.parts.built
    q0, p0 = scene.start(scene, *rays16())
    opts = dict(params=scene.parameters(), newton_tol=1e-9, solver="fixed_point", threads=1)
    traced_rays = k.trace(q0, p0, 0.75, 5, **opts)
    assert list(traced_rays.status) == ["max_steps"] * 16 and "hamiltonian" not in vars(k)
    run = k.integrate(q0, p0, 0.75, 5, **opts)
    assert k.hamiltonian is scene.traced and list(k._siblings.values()) == [k._full_kernel()]
    np.testing.assert_allclose(run.q, traced_rays.q, rtol=1e-13, atol=1e-13)
    ref = made().integrate(q0, p0, 0.75, 5, **opts)
    assert np.array_equal(run.q, ref.q) and np.array_equal(run.p, ref.p)
