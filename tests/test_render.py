"""Ray tracing and rendering: the black hole against its exact solution, the
fish-eye's circles, the mirage band, outcomes, threads and the API."""

import dataclasses

import numpy as np
import pytest
import sympy as sp
from helpers import LENS_SCENE

import symgen
from symgen import models, scenes
from symgen.codegen.generate import generate
from symgen.model.hamiltonian import reduce_cyclic
from symgen.tools import bench, exact

RG = 1.0
CAM = np.array([-30.0, 0.0, 0.0])
BC = exact.critical_impact_parameter(RG)


@pytest.fixture(scope="module")
def bh():
    return scenes.schwarzschild(rg=RG)


def _rays_with_impact(scene, b, planes):
    """Directions from CAM whose (exact, conserved) impact parameter L/E is b,
    in orbit planes rotated about the x axis by the given angles."""
    return bench.impact_rays(scene, b, planes)


@pytest.mark.parametrize("scheme", [None, "gl4"], ids=["default-gl8", "gl4"])
def test_exit_directions_match_the_exact_deflection(bh, scheme):
    """The scene's own integrator (gl8, dt 0.75, fixed point to 1e-9) and gl4 at
    its dt 0.04: exit within 1e-8 rad of the exact orbit for b = 1.05 .. 9 b_c
    (measured max 2.3e-9 and 5.7e-9), on the sky sphere to round-off, and the
    default's cost (measured 594 evaluations per ray, 16 steps, the located
    crossing included: a regression of the locator or the iteration shows here)."""
    b = BC * np.array([1.05, 1.1, 1.3, 1.6, 2.0, 3.0, 5.0, 9.0])
    planes = np.linspace(0, 2 * np.pi, len(b), endpoint=False)
    origins, d, L = _rays_with_impact(bh, b, planes)
    rays = symgen.trace(bh, origins, d, scheme=scheme)
    assert np.all(rays.status == "sky")
    if scheme is None:
        assert rays.evaluations.mean() < 650 and rays.steps.mean() < 18, (rays.evaluations, rays.steps)
    R = bh.info["sky_radius"]
    # ends on the sky sphere itself, not at the end of a step
    np.testing.assert_allclose(np.linalg.norm(rays.position, axis=1), R, rtol=1e-13)
    for i in range(len(b)):
        swept = exact.schwarzschild_sweep(L[i], RG, 30.0, R)
        cosang = np.dot(rays.position[i], CAM) / (R * 30.0)
        got = np.arccos(np.clip(cosang, -1, 1))  # angle in [0, pi]
        want = np.arccos(np.cos(swept))  # the same, from the exact sweep
        # near pi the arccos is ill-conditioned: compare sines and cosines instead
        err = np.hypot(np.cos(got) - np.cos(want), np.sin(got) - np.sin(want))
        assert err < 1e-8, (b[i] / BC, err)


def test_capture_against_the_critical_impact_parameter(bh):
    b = BC * np.array([0.1, 0.5, 0.9, 0.99, 0.999, 1.001, 1.01, 1.1, 2.0])
    origins, d, _ = _rays_with_impact(bh, b, np.zeros(len(b)))
    rays = symgen.trace(bh, origins, d)
    assert list(rays.status) == ["captured"] * 5 + ["sky"] * 4
    # captured rays end on the horizon at bounded cost
    cap = rays.status == "captured"
    np.testing.assert_allclose(np.linalg.norm(rays.position[cap], axis=1), RG, rtol=1e-12)
    assert rays.steps[cap].max() < 1500


def test_shadow_edge_to_1e_8_relative(bh):
    rel = np.array([-1e-7, -3e-8, -1.2e-8, 1.2e-8, 3e-8, 1e-7])
    origins, d, L = _rays_with_impact(bh, BC * (1 + rel), np.zeros(len(rel)))
    assert np.allclose(L / BC - 1, rel, atol=2e-10)
    rays = symgen.trace(bh, origins, d, max_steps=20000)
    assert list(rays.status) == ["captured"] * 3 + ["sky"] * 3


def test_past_directed_rays_cross_the_horizon_future_directed_do_not():
    """Eq. 11 is regular on the past horizon: rays traced into the past (as a
    camera sees) cross r = rg with momenta of order one; traced into the future
    their momenta blow up as r -> rg (the coordinates are singular there) and
    the step that 'crosses' is garbage."""
    full = models.schwarzschild(RG)
    origins = CAM[None]
    d = np.array([[1.0, 0.02, 0.0]])
    out = {}
    for orient in (-1, 1):
        start = scenes._null_start_quadratic(full, 3, orient)
        reduced, _ = reduce_cyclic(full, {3: float(-orient)})
        sc = scenes.schwarzschild(rg=RG)
        x, y, z = reduced.q
        r = sp.sqrt(x**2 + y**2 + z**2)
        sc = dataclasses.replace(
            sc,
            traced=scenes.time_transformed(reduced, r**2 / (r + 5)),
            start=lambda s, o, dd, st=start: tuple(a[:, :3] for a in st(s, o, dd)),
        )
        out[orient] = symgen.trace(sc, origins, d, max_steps=3000)
    assert out[-1].status[0] == "captured" and out[-1].steps[0] < 1000
    assert np.max(np.abs(out[-1].p[0])) < 1.1
    assert out[-1].energy_error[0] < 1e-10
    future = out[1]
    assert future.status[0] != "captured" or np.max(np.abs(future.p[0])) > 5


def test_fisheye_rays_are_the_exact_circles():
    sc = scenes.fisheye()
    H = sc.traced
    k = symgen.compile(H, "gl4")
    x0 = np.array(sc.camera.position)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(6, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q0, p0 = sc.start(sc, np.repeat(x0[None], 6, 0), d)
    res = k.integrate(q0, p0, dt=0.01, steps=600, save_every=10)
    for i in range(6):
        c, rad, nrm = exact.fisheye_circle(x0, d[i], 1.0)
        dist = exact.fisheye_distance_to_circle(res.q_traj[i], c, rad, nrm)
        assert np.max(dist) < 1e-9
    rays = symgen.trace(sc, np.repeat(x0[None], 6, 0), d)
    assert set(rays.status) <= {"ball", "sky"} and "ball" in set(rays.status)


def _mirage_critical_angle(temperature, ground):
    """Without the ripple term (c = 0), p_x and H are conserved, so a ray
    leaving at angle theta below the horizon turns at n(z) = n(0)/cos^2(theta):
    it reaches the ground iff cos^2(theta) < n(0)/n(ground)."""
    n0, ng = 0.85, 0.85 - temperature * ground**3
    return np.arccos(np.sqrt(n0 / ng))


@pytest.mark.parametrize("temperature", [0.3, 0.6])
def test_mirage_band_and_its_temperature(temperature):
    ground = -0.3
    sc = scenes.mirage(ground=ground, temperature=temperature, ripple=0.0)
    tc = _mirage_critical_angle(temperature, ground)
    angles = tc + np.array([-3e-3, -1e-3, 1e-3, 3e-3])  # just steeper than critical .. shallower
    d = np.stack([np.cos(angles), 0 * angles, -np.sin(angles)], 1)
    rays = symgen.trace(sc, np.zeros((4, 3)), d)
    # steeper than critical: the pavement; shallower: bent up into the sky (the mirage)
    assert list(rays.status[angles > tc]) == ["ground", "ground"]
    assert list(rays.status[angles < tc]) == ["sky", "sky"]
    # those in the band did go below the camera and come back up
    assert np.all(rays.direction[angles < tc, 2] > 0)


def test_mirage_band_moves_with_temperature():
    assert _mirage_critical_angle(0.6, -0.3) > _mirage_critical_angle(0.3, -0.3)
    cam = symgen.Camera(position=(0, 0, 0), look_at=(10, 0, -0.6), fov_deg=40, width=60, height=60)
    sky_rows = []
    for t in (0.3, 0.6):
        img = symgen.render(scenes.mirage(temperature=t, camera=cam))
        col = img.status[:, 30]
        below = np.array([cam.pixel_direction(r, 30)[2] < 0 for r in range(60)])
        sky_rows.append(int(np.sum((col == "sky") & below)))
    assert sky_rows[1] > sky_rows[0] > 0


def test_render_api_and_outcomes(tmp_path):
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=30, width=24, height=16)
    sc = scenes.schwarzschild(rg=RG, camera=cam)
    img = symgen.render(sc, scheme="gl4")
    assert img.rgb.shape == (16, 24, 3) and img.status.shape == (16, 24)
    assert img.exit.shape == (16, 24, 3) and img.evaluations.shape == (16, 24)
    assert set(np.unique(img.status)) == {"sky", "captured"}
    assert np.all(img.rgb[img.status == "captured"] == 0)
    assert np.all(img.energy_error < 1e-8) and np.all(img.evaluations > 0)
    img.save(tmp_path / "bh.png")
    img.save_error_map(tmp_path / "err.png")
    img.save_cost_map(tmp_path / "cost.png")
    assert all((tmp_path / f).stat().st_size > 100 for f in ("bh.png", "err.png", "cost.png"))
    # a step budget too small: every pixel says so, and is painted magenta
    short = symgen.render(sc, max_steps=5)
    assert set(np.unique(short.status)) == {"max_steps"}
    assert np.allclose(short.rgb, (1.0, 0.0, 1.0))


def test_identical_images_with_one_and_two_threads():
    cam = symgen.Camera(position=(-20, 0, 2), look_at=(0, 0, 0), fov_deg=40, width=16, height=16)
    sc = scenes.schwarzschild(rg=RG, camera=cam)
    a = symgen.render(sc, threads=1)
    b = symgen.render(sc, threads=2)
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.exit, b.exit)
    np.testing.assert_array_equal(a.evaluations, b.evaluations)


def test_supersampling_averages_samples():
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=20, width=6, height=6)
    sc = scenes.schwarzschild(rg=RG, camera=cam)
    one = symgen.render(sc)
    three = symgen.render(sc, supersample=3)
    assert three.rgb.shape == one.rgb.shape
    assert np.all(three.evaluations > 5 * one.evaluations)  # nine rays a pixel


def test_all_schemes_render_the_same_picture():
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=30, width=10, height=10)
    sc = scenes.schwarzschild(rg=RG, camera=cam)
    ref = symgen.render(sc, scheme="gl6")
    for scheme in ("s4-sym", "rk4", "gl4"):  # at dt = 0.02 the exits differ by 2.6e-6 R at most (s4-sym)
        img = symgen.render(sc, scheme=scheme, dt=0.02)
        assert np.array_equal(img.status, ref.status)
        assert np.max(np.abs(img.exit - ref.exit)) < 1e-3 * sc.info["sky_radius"]


def test_scene_file_without_eval(tmp_path):
    f = tmp_path / "lens.toml"
    f.write_text(
        'name = "lens"\n'
        + LENS_SCENE
        + """width = 4
height = 4
fov_deg = 60
[integration]
dt = 0.01
[[objects]]
name = "ball"
g = "sqrt((x - 0.5)^2 + y^2 + z^2) - 0.15"
shade = "checker"
checker_size = 0.05
[[objects]]
name = "sky"
g = "6 - sqrt(x^2 + y^2 + z^2)"
shade = "sky"
"""
    )
    from symgen.tracing.scenefile import load_scene

    sc = load_scene(f)
    assert sc.integration() == ("gl4", 0.01, 1e-14)  # the file's defaults
    img = symgen.render(sc)
    ref = symgen.render(scenes.fisheye(camera=sc.camera))
    np.testing.assert_allclose(img.exit, ref.exit, atol=1e-12)
    # a file may choose its integrator: the render then uses it
    f.write_text(f.read_text().replace("dt = 0.01", 'dt = 0.02\nscheme = "gl6"\nnewton_tol = 1e-12'))
    sc6 = load_scene(f)
    assert sc6.integration() == ("gl6", 0.02, 1e-12)
    img6 = symgen.render(sc6)
    assert img6.meta["scheme"] == "gl6"
    np.testing.assert_allclose(img6.exit, ref.exit, atol=1e-9)


def test_malicious_scene_file_runs_nothing(tmp_path):
    from symgen.tracing.scenefile import load_scene

    marker = tmp_path / "pwned"
    attacks = [
        f"__import__('os').system('touch {marker}')",
        f"open('{marker}', 'w')",
        "().__class__.__bases__[0].__subclasses__()",
        "x.__class__",
        "lambda: 1",
        "[x for x in ()]",
        "x if x else y",
    ]
    for attack in attacks:
        f = tmp_path / "evil.toml"
        f.write_text(
            f'[hamiltonian]\nq = ["x","y","z"]\np = ["px","py","pz"]\nH = "{attack}"\n'
            "[camera]\nposition = [-2,0,0]\nlook_at = [0,0,0]\n"
            '[[objects]]\nname = "sky"\ng = "1"\n'
        )
        with pytest.raises(symgen.InputError):
            load_scene(f)
    assert not marker.exists()


def test_black_hole_start_with_several_origins_matches_one_at_a_time():
    """The start rule computes the metric once per distinct origin (a pinhole
    camera has one): rays from mixed origins get the states they get alone."""
    sc = scenes.schwarzschild(rg=1.0)
    o = np.array([[-30.0, 0, 0], [0, 12.0, 3.0], [-30.0, 0, 0], [5.0, -7.0, 9.0]])
    d = np.array([[1.0, 0.1, 0], [0.3, -1.0, 0.2], [1.0, -0.2, 0.05], [-0.5, 0.5, -1.0]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q, p = sc.start(sc, o, d)
    for i in range(len(o)):
        qi, pi = sc.start(sc, o[i : i + 1], d[i : i + 1])
        np.testing.assert_allclose(q[i], qi[0], rtol=0, atol=0)
        np.testing.assert_allclose(p[i], pi[0], rtol=1e-15, atol=1e-15)


def test_scene_traces_eq11_written_compactly():
    """The black hole traces eq. 11 written as 1/2 (|p|^2 - pt^2) - rg/(2r) (pt +
    x.p/r)^2: the same function as the paper's printed form (their difference
    simplifies to 0), and its generated gradient has half the operations
    (measured: 94 flops against 187 for the time-transformed K)."""
    paper, compact = models.schwarzschild(RG), models.schwarzschild(RG, form="compact")
    assert paper.q == compact.q and paper.p == compact.p
    assert sp.simplify(sp.expand(paper.expr - compact.expr)) == 0
    sc = scenes.schwarzschild(rg=RG)
    assert sc.hamiltonian.expr == compact.expr
    x, y, z = sc.traced.q
    r = sp.sqrt(x**2 + y**2 + z**2)
    g = sc.time_transform
    rg = next(s for s in g.free_symbols if s.name == "r_g")
    assert sp.simplify(g - r**2 / (r + 3 * rg)) == 0  # the step control of the docs
    reduced_paper, _ = reduce_cyclic(paper, {3: 1.0})
    k_paper = scenes.time_transformed(reduced_paper, g)
    fl_compact = generate(sc.traced, hessian=False).flops
    fl_paper = generate(k_paper, hessian=False).flops
    assert fl_compact[0]["grad"] <= 0.55 * fl_paper[0]["grad"], (fl_compact, fl_paper)
    assert sp.simplify(sp.expand(k_paper.expr - sc.traced.expr)) == 0
    with pytest.raises(symgen.InputError, match="form"):
        models.schwarzschild(RG, form="expanded")
