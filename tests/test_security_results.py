"""No silent wrong results: a trajectory that leaves H's domain (and stays finite)
ends non_finite, not ok with H NaN; a step function that is not positive where
rays go ends them non_finite (the rays were reversed: the sky behind the camera);
a ray that starts inside an object's stop region ends on it at step 0; dt = 0 is
refused, not taken for the default."""

import numpy as np
import pytest
import sympy as sp
from helpers import straight_rays_scene

import symgen
from symgen import InputError
from symgen.tracing.scenefile import load_scene

q, p = sp.symbols("q p")


@pytest.mark.parametrize("mode", ["symbolic", "autodiff"])
@pytest.mark.parametrize("scheme", ["s2", "rk4", "gl4"])
def test_leaving_the_domain_of_log_ends_non_finite(scheme, mode):
    """H = p^2/2 + log(q): the force -1/q pulls q through 0, where it stays finite
    (and the state too) but H = NaN."""
    k = symgen.compile(symgen.Hamiltonian(p**2 / 2 + sp.log(q), [q], [p]), scheme=scheme, mode=mode)
    r = k.integrate([1.0], [-1.0], dt=0.05, steps=2000)
    # gl4's implicit solve may fail first, close to q = 0: reported too, never "ok"
    assert r.status == "non_finite" or (scheme == "gl4" and r.status == "newton_failed"), (
        r.status,
        r.q,
        k.energy(r.q, r.p),
    )
    assert 0 < r.steps < 2000
    assert r.q[0] > 0 and np.isfinite(k.energy(r.q, r.p))  # the last state inside the domain
    inside = k.integrate([1.0], [-1.0], dt=0.05, steps=5)  # the first steps stay inside: ok
    assert inside.status == "ok"


def test_a_state_outside_the_domain_is_refused_at_the_start_of_a_ray():
    x, y, z, px, py, pz = sp.symbols("x y z px py pz")
    H = symgen.Hamiltonian((px**2 + py**2 + pz**2) / 2 + sp.log(x + 5) / 1000, [x, y, z], [px, py, pz])
    k = symgen.compile(H, scheme="gl4", events=[20 - x])
    r = k.trace([[-6.0, 0, 0], [0.0, 0, 0]], [[1.0, 0, 0], [1.0, 0, 0]], dt=0.5, max_steps=200, solver="fixed_point")
    assert list(r.status) == ["non_finite", "event"] and r.steps[0] == 0


SCENE = straight_rays_scene(
    "position = [1, 0, 0]\nlook_at = [-1, 0, 0]\nfov_deg = 10", "dt = 0.05\nmax_steps = 5000\n{extra}", 5
)


def test_a_step_function_negative_where_rays_go_is_reported(tmp_path):
    """g = x - 2 < 0 at the camera (x = 1): K = g H flows backwards, the rays went
    out behind the camera and were shown the sky there."""
    f = tmp_path / "scene.toml"
    f.write_text(SCENE.format(extra='step_function = "x - 2"'))
    img = symgen.render(load_scene(f))
    assert img.counts() == {"non_finite": 16}, img.counts()
    f.write_text(SCENE.format(extra='step_function = "x + 10"'))  # positive everywhere the rays go
    assert symgen.render(load_scene(f)).counts() == {"sky": 16}


@pytest.mark.parametrize("solver", ["fixed_point", "newton"], ids=["packets", "one-ray-at-a-time"])
def test_a_ray_that_starts_outside_the_sky_sphere_is_sky_at_step_0(solver):
    sc = symgen.scenes.schwarzschild()
    rays = symgen.trace(sc, [[-2000.0, 0, 0], [-30.0, 0, 0]], [[1.0, 0, 0], [1.0, 0, 0]], solver=solver, scheme="gl4")
    assert list(rays.status) == ["sky", "captured"], rays.status
    assert rays.steps[0] == 0 and rays.steps[1] > 0
    assert np.array_equal(rays.position[0], [-2000.0, 0, 0])


def test_a_ray_that_starts_inside_an_object_ends_on_it_at_step_0():
    x, y, z, px, py, pz = sp.symbols("x y z px py pz")
    H = symgen.Hamiltonian((px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz])
    ball = 1 - sp.sqrt((x - 3) ** 2 + y**2 + z**2)  # > 0 outside? no: a stop region is g <= 0
    k = symgen.compile(H, scheme="gl4", events=[10 - sp.sqrt(x**2 + y**2 + z**2), -ball])
    r = k.trace(
        [[3.0, 0.2, 0], [0.0, 0, 0], [0.0, 0, 0]],
        [[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]],
        dt=0.1,
        max_steps=1000,
        solver="fixed_point",
    )
    ev = r.info["event"]
    assert list(r.status) == ["event"] * 3
    assert list(ev) == [1, 1, 0] and r.steps[0] == 0 and r.steps[1] > 0 and r.steps[2] > 0


def test_dt_zero_is_refused_not_the_default():
    with pytest.raises(InputError, match=r"dt must be finite and > 0, got 0"):
        symgen.cost_report("pendulum", dt=0, steps=10, schemes=["s2"], repeats=1)


def test_a_collision_of_two_of_nine_bodies_ends_non_finite():
    """Nine bodies: the 36 pair terms are a family printed as a loop, and so is
    the domain check |q_i - q_j|^2 > 0 (one loop over the pairs, not 36 lines;
    at 40 bodies 780). A state with bodies 3 and 7 at one place ends
    non_finite at its first step; the others go on."""
    k = symgen.compile(symgen.models.nbody([1.0] * 9), scheme="sv")
    assert "36 conditions, 36 of them in loops over repeated terms" in k.source
    assert k.source.count("> 0") < 10  # not one line per pair
    rng = np.random.default_rng(3)
    q0 = rng.normal(size=(3, 27))
    q0[1, 21:24] = q0[1, 9:12]  # body 7 on body 3 (distinct floats elsewhere)
    r = k.integrate(q0, np.zeros((3, 27)), dt=1e-3, steps=5)
    assert list(r.status) == ["ok", "non_finite", "ok"]
    assert list(r.steps) == [5, 0, 5]
