"""The built-in Kerr scene against facts: Bardeen's critical curve, the ISCO of
Bardeen, Press & Teukolsky, frame dragging's sense, the Schwarzschild scene at
a = 0, the step control near fast-spinning horizons, runtime parameters."""

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import models
from symgen.errors import InputError
from symgen.tracing import kerr, scenes
from symgen.tracing import trace as tracing

M = 1.0


def _scene(a, **kw):
    return scenes.kerr(a=a, M=M, **kw)


def test_hamiltonian_is_the_metric_and_schwarzschild_at_zero_spin():
    """d2H/dp2 of the compiled H is the inverse of kerr.metric (two independent
    writings of g), and at a = 0 H is eq. 11 with r_g = 2M."""
    k = symgen.compile(models.kerr_schild(M, 0.7), scheme="rk4", hessian=True)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-6, 6, (20, 3)), np.zeros(20)])
    p = rng.normal(size=(20, 4))
    _, _, _, _, hpp = k.derivatives(q, p)
    g = kerr.metric(q, M, 0.7)
    assert np.max(np.abs(np.einsum("nij,njk->nik", hpp, g) - np.eye(4))) < 1e-12
    ks = symgen.compile(models.schwarzschild(2 * M, form="compact"), scheme="rk4", hessian=True)
    e0 = k.energy(q, p, params={"a": 0.0})
    assert np.max(np.abs(e0 - ks.energy(q, p))) < 1e-12 * np.max(np.abs(e0))


def test_spin_along_plus_z():
    """Frame dragging: the angular velocity of zero-angular-momentum observers,
    -g_t phi / g_phi phi with d_phi = x d_y - y d_x, is positive (counter-clockwise
    seen from +z) for a > 0 and negative for a < 0."""
    for a, sign in ((0.9, 1), (-0.9, -1)):
        q = np.array([[4.0, 1.0, 0.5, 0.0]])
        g = kerr.metric(q, M, a)[0]
        phi = np.array([-q[0, 1], q[0, 0], 0.0, 0.0])
        t = np.array([0.0, 0.0, 0.0, 1.0])
        omega = -(t @ g @ phi) / (phi @ g @ phi)
        assert np.sign(omega) == sign


def _circular_from_metric(r, a, prograde):
    """(Omega, u^t, E) of the circular equatorial geodesic at r, from kerr.metric by
    finite differences (independent of the closed forms in symgen.tracing.kerr)."""

    def parts(rr):
        R = np.sqrt(rr * rr + a * a)
        g = kerr.metric(np.array([[R, 0.0, 0.0, 0.0]]), M, a)[0]
        return g[3, 3], g[3, 1] * R, g[1, 1] * R * R  # g_tt, g_t phi, g_phi phi

    h = 1e-4 * r
    d = [(np.array(parts(r + h)) - np.array(parts(r - h))) / (2 * h)]
    A, B, C = d[0][2], 2 * d[0][1], d[0][0]  # C + B Omega + A Omega^2 = 0
    roots = (-B + np.array([1, -1]) * np.sqrt(B * B - 4 * A * C)) / (2 * A)
    om = roots.max() if prograde == (a >= 0) else roots.min()
    tt, tp, pp = parts(r)
    ut = 1 / np.sqrt(-(tt + 2 * om * tp + om * om * pp))
    return om, ut, -(tt + om * tp) * ut


@pytest.mark.parametrize("a", [0.0, 0.5, 0.9, 0.998])
@pytest.mark.parametrize("prograde", [True, False])
def test_isco_and_circular_orbits_against_the_metric(a, prograde):
    """BPT's ISCO is where the energy of circular orbits, computed from the metric,
    is smallest; Omega and u^t of kerr.circular_orbit are those of the metric."""
    r_isco = kerr.isco(M, a, prograde)
    if a == 0:
        assert r_isco == pytest.approx(6.0, rel=1e-14)
    grid = r_isco * np.linspace(0.98, 1.02, 81)
    energies = np.array([_circular_from_metric(r, a, prograde)[2] for r in grid])
    i = int(np.argmin(energies))
    c = np.polyfit(grid[i - 3 : i + 4] - grid[i], energies[i - 3 : i + 4], 2)  # the parabola's vertex
    assert grid[i] - c[1] / (2 * c[0]) == pytest.approx(r_isco, rel=2e-4)
    for r in (r_isco, 2 * r_isco, 40.0):
        om, ut, _ = _circular_from_metric(r, a, prograde)
        om2, ut2 = kerr.circular_orbit(r, M, a, prograde)
        assert om2 == pytest.approx(om, rel=1e-7) and ut2 == pytest.approx(ut, rel=1e-7)
    # the photon orbit is where circular orbits become null
    assert np.isnan(kerr.circular_orbit(0.999 * kerr.photon_orbit(M, a, prograde), M, a, prograde)[1])


def _edge_rays(scene, psi, iterations=46):
    """Initial states of the rays on the shadow's edge in the screen directions psi
    (0: image right, pi/2: up), by bisection on the image radius between a captured
    and an escaping ray; the scene's default integrator."""
    f, right, up = scene.camera.basis
    lo, hi = np.full(psi.shape, 0.02), np.full(psi.shape, 0.4)

    def directions(rho):
        return f + rho[:, None] * (np.cos(psi)[:, None] * right + np.sin(psi)[:, None] * up)

    origins = scene.camera.origins(len(psi))
    assert np.all(symgen.trace(scene, origins, directions(lo)).status == "captured")
    assert np.all(symgen.trace(scene, origins, directions(hi)).status == "sky")
    for _ in range(iterations):
        mid = (lo + hi) / 2
        st = symgen.trace(scene, origins, directions(mid)).status
        assert set(st) <= {"captured", "sky"}
        lo, hi = np.where(st == "captured", mid, lo), np.where(st == "captured", hi, mid)
    d = directions((lo + hi) / 2)
    return scene.start(scene, origins, d / np.linalg.norm(d, axis=1, keepdims=True))


@pytest.mark.parametrize("a", [0.5, 0.9])
def test_shadow_edge_is_bardeens_curve(a):
    """The edge rays' constants of motion (xi, eta), mapped to a distant observer's
    screen at the camera's inclination, lie on Bardeen's critical curve to 1e-8
    relative at the scene's defaults (the constants remove the camera's finite
    distance). The flattened, prograde side (xi > 0) is on the image's left, where
    the hole's surface comes toward a camera on the -x axis."""
    scene = _scene(a)
    psi = np.linspace(0.05, np.pi - 0.05, 12)
    q, p = _edge_rays(scene, psi)
    xi, eta = kerr.ray_constants(q, p, a)
    err = kerr.shadow_edge_error(xi, eta, M, a, np.pi / 2)
    assert np.max(np.abs(err)) <= 1e-8
    assert np.all(xi[psi > 2.5] > 0) and np.all(xi[psi < 0.6] < 0)


def test_shadow_edge_at_zero_spin_is_the_photon_sphere():
    scene = _scene(0.0)
    q, p = _edge_rays(scene, np.array([0.3, 1.6]))
    xi, eta = kerr.ray_constants(q, p, 0.0)
    assert np.max(np.abs(kerr.shadow_edge_error(xi, eta, M, 0.0, np.pi / 2))) <= 1e-8


def test_zero_spin_reproduces_the_schwarzschild_scene():
    cam = symgen.Camera(position=(-30, 2, 3), look_at=(0, 0, 0), fov_deg=40, width=24, height=24)
    k = symgen.render(scenes.kerr(a=0.0, M=0.5, camera=cam))
    s = symgen.render(scenes.schwarzschild(rg=1.0, camera=cam))
    assert np.array_equal(k.status, s.status) and set(k.counts()) == {"sky", "captured"}
    sky = k.status == "sky"
    assert np.max(np.abs(k.exit[sky] - s.exit[sky])) < 1e-8 * 1000
    assert np.array_equal(k.evaluations, s.evaluations)


@pytest.mark.parametrize("a, fov", [(0.0, 60), (0.5, 60), (0.9, 60), (0.998, 60), (0.998, 25)])
def test_step_control_holds_up_to_a_0998(a, fov):
    """No ray fails anywhere on the image at the defaults, also zoomed in on the
    prograde photon orbit of a = 0.998 (r = 1.07M, where g in the Euclidean R and
    a step function without the (r - r_-) factor both left newton_failed rays)."""
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=fov, width=100, height=100)
    counts = symgen.render(_scene(a, camera=cam)).counts()
    assert set(counts) == {"sky", "captured"}, counts


def test_spin_sweep_with_one_kernel_and_render_many():
    """M and a are runtime parameters: with_params changes them for the kernel and
    the start rule alike, with the kernel of the first scene."""
    cam = symgen.Camera(position=(-20, 0, 5), look_at=(0, 0, 0), fov_deg=50, width=12, height=12)
    base = _scene(0.9, camera=cam)
    n_kernels = None
    images = []
    for a in (0.0, 0.6, 0.95):
        swept = symgen.render(base.with_params(a=a))
        if n_kernels is None:
            n_kernels = len(tracing._kernels)
        own = symgen.render(_scene(a, camera=cam))
        assert np.array_equal(swept.status, own.status) and np.array_equal(swept.exit, own.exit)
        images.append(swept)
    assert len(tracing._kernels) == n_kernels
    assert not np.array_equal(images[0].exit, images[2].exit)
    many = symgen.render_many([base.with_params(a=a) for a in (0.0, 0.6, 0.95)])
    for m, img in zip(many, images):
        assert np.array_equal(m.exit, img.exit)
    q, p = base.with_params(a=0.6).start(base.with_params(a=0.6), cam.origins(3), cam.directions()[:3])
    q2, p2 = _scene(0.6, camera=cam).start(_scene(0.6, camera=cam), cam.origins(3), cam.directions()[:3])
    assert np.array_equal(p, p2)


def test_bad_spin_and_parameters_are_refused():
    for a in (1.0, -1.0, 1.5, float("nan")):
        with pytest.raises(InputError, match="a must satisfy"):
            scenes.kerr(a=a)
    with pytest.raises(InputError, match="M must be"):
        scenes.kerr(M=0.0)
    sc = _scene(0.5, camera=symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), width=4, height=4))
    with pytest.raises(InputError, match="a must satisfy"):
        sc.with_params(a=1.2)
    with pytest.raises(InputError, match="unknown scene parameter 'spin'.*M, a"):
        sc.with_params(spin=0.3)
    with pytest.raises(InputError, match="inside the horizon"):
        scenes.kerr(a=0.5, camera=symgen.Camera(position=(-1.5, 0, 0), look_at=(0, 0, 0)))


def test_novikov_thorne_flux():
    """Zero at the ISCO; equal to Page & Thorne's integral form
    F = -mdot/(4 pi r) Omega' / (E - Omega L)^2 int_isco^r (E - Omega L) L' dr
    (evaluated by quadrature of the circular-orbit E, L, Omega in closed form);
    3 M mdot / (8 pi r^3) far out."""
    for a, prograde in ((0.0, True), (0.9, True), (0.9, False), (0.998, True)):
        r0 = kerr.isco(M, a, prograde)
        assert kerr.novikov_thorne_flux(r0, M, a, prograde=prograde) == 0.0
        assert kerr.novikov_thorne_flux(0.9 * r0, M, a, prograde=prograde) == 0.0

        s = (1 if prograde else -1) * a

        def ELO(r, s=s):
            den = r**0.75 * np.sqrt(r**1.5 - 3 * np.sqrt(r) + 2 * s)
            E = (r**1.5 - 2 * np.sqrt(r) + s) / den
            L = (r * r - 2 * s * np.sqrt(r) + s * s) / den
            return E, L, 1 / (r**1.5 + s)

        for r in (1.3 * r0, 3 * r0, 20.0):
            rr = np.linspace(r0, r, 20001)
            E, L, O = ELO(rr)
            dL = np.gradient(L, rr)
            integrand = (E - O * L) * dL
            integral = np.sum((integrand[1:] + integrand[:-1]) / 2 * np.diff(rr))
            E1, L1, O1 = ELO(r)
            h = 1e-6 * r
            dO = (ELO(r + h)[2] - ELO(r - h)[2]) / (2 * h)
            F = -1 / (4 * np.pi * r) * dO / (E1 - O1 * L1) ** 2 * integral
            assert kerr.novikov_thorne_flux(r, M, a, prograde=prograde) == pytest.approx(F, rel=1e-6)
    r = 1e5
    assert kerr.novikov_thorne_flux(r, M, 0.5) == pytest.approx(3 / (8 * np.pi * r**3), rel=1e-2)


def test_implicit_radius_derivatives_are_the_explicit_ones():
    """The chain rule through KerrSchildR (implicit differentiation) gives the
    derivatives of the written-out nested square roots: the gradient against
    sympy's derivative of the explicit form, a Hessian row against central
    differences of that gradient."""
    from symgen.codegen import derivatives
    from symgen.model.implicit import explicit

    H = models.kerr_schild(M, 0.8)
    syms = list(H.q) + list(H.p) + list(H.param_symbols())
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-5, 5, (4, 4)), rng.normal(size=(4, 4)), np.ones(4), np.full(4, 0.8)])
    f = lambda e: sp.lambdify(syms, explicit(e), "numpy")
    dq, _ = derivatives.gradient(H.expr, H.q, H.p)
    ex = explicit(H.expr)
    for i in range(3):
        a, b = f(dq[i])(*pts.T), sp.lambdify(syms, sp.diff(ex, H.q[i]), "numpy")(*pts.T)
        assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(b))
    hqq, _, _ = derivatives.hessian_blocks(H.expr, H.q, H.p)
    grad0 = f(dq[0])
    for j in range(3):
        h = 1e-5
        up, dn = pts.copy(), pts.copy()
        up[:, j] += h
        dn[:, j] -= h
        fd = (grad0(*up.T) - grad0(*dn.T)) / (2 * h)
        assert np.max(np.abs(f(hqq[0][j])(*pts.T) - fd)) < 1e-6 * (1 + np.max(np.abs(fd)))
