"""The SIMD packet loop (every render's default: Gauss-Legendre with fixed-point
iteration) against the one-ray-at-a-time loop, on the same kernel and rays.

Both run the same iteration per ray (a converged lane is frozen), so they agree
to round-off; the generated lane code may contract other multiply-adds than the
scalar code, so the last bits differ. Where that round-off decides a stopping
test it can change a count: the event locator stops when |g| <= 1e-14 (1 + |g0|),
and a ray whose re-taken step lands that close to the tolerance may need one
re-taken step more in one loop than in the other. Such a ray then differs by
exactly that step: its fixed-point iterations (S gradients each) and the one
gradient of the locator's Newton rate. Nothing else may differ."""

import numpy as np
import pytest
from helpers import black_hole_rays

from symgen import scenes
from symgen.tracing.trace import kernel_for


@pytest.fixture(scope="module")
def both_loops():
    sc = scenes.schwarzschild(rg=1.0)
    origins, directions = black_hole_rays(sc, 64)
    scheme, dt, tol = sc.integration(None)
    k, solver = kernel_for(sc, scheme, "symbolic", "auto")
    assert scheme.startswith("gl") and solver == "fixed_point"  # the packet path's case
    q0, p0 = sc.start(sc, origins, directions)
    kw = dict(
        dt=dt,
        max_steps=sc.max_steps,
        newton_tol=tol,
        solver=solver,
        threads=1,
        params={str(s): v for s, v in sc.traced.params.items()},
    )
    stages = int(scheme[2:]) // 2
    return k.trace(q0, p0, packets=True, **kw), k.trace(q0, p0, packets=False, **kw), stages


def test_same_outcomes_and_states_to_round_off(both_loops):
    pk, one, _ = both_loops
    assert list(pk.status) == list(one.status) == ["event"] * 64
    np.testing.assert_array_equal(pk.info["event"], one.info["event"])
    np.testing.assert_array_equal(pk.steps, one.steps)
    scale = np.maximum(1.0, np.abs(one.q))
    assert np.max(np.abs(pk.q - one.q) / scale) < 1e-13  # measured 4e-14 (on r = 1000)
    assert np.max(np.abs(pk.p - one.p)) < 1e-13  # measured 8e-15


def test_counts_equal_or_one_relocation_step_apart(both_loops):
    pk, one, s = both_loops
    # fixed point: S gradients an iteration, no Hessian; plus one gradient for the
    # locator's Newton rate per re-taken step that did not end the location
    for r in (pk, one):
        assert np.all(r.hessian_evaluations == 0)
        rate = r.gradient_evaluations - s * r.newton_iterations
        assert np.all((rate >= 1) & (rate <= 6)), np.unique(rate)
    d_rate = (one.gradient_evaluations - s * one.newton_iterations) - (
        pk.gradient_evaluations - s * pk.newton_iterations
    )
    d_iter = one.newton_iterations - pk.newton_iterations
    differ = np.nonzero((d_rate != 0) | (d_iter != 0))[0]
    assert len(differ) <= 2, differ  # measured: 1 ray of 64 (AVX2, 4 lanes)
    for i in differ:
        # one re-taken step more (or fewer), which costs at least one iteration
        assert abs(d_rate[i]) == 1 and np.sign(d_iter[i]) == d_rate[i] and 1 <= abs(d_iter[i]) <= 30, (
            i,
            d_rate[i],
            d_iter[i],
        )
    same = np.setdiff1d(np.arange(64), differ)
    np.testing.assert_array_equal(pk.evaluations[same], one.evaluations[same])


def test_scene_kernel_is_trace_only_and_integrates_through_the_full_kernel():
    """A scene's kernel is compiled without integrate and, tracing in packets, without the
    one-ray-at-a-time loop (SG_TRACE_ONLY, SG_PACKETS_ONLY: a third of gcc's time);
    integrate() compiles the full kernel once and takes the same steps as trace(), and
    packets=False (test_same_outcomes_and_states_to_round_off) runs on that kernel."""
    sc = scenes.schwarzschild(rg=1.0)
    scheme, dt, tol = sc.integration(None)
    k, solver = kernel_for(sc, scheme, "symbolic", "auto")
    # a Gauss-Legendre kernel for fixed-point iteration: packets only, no one-ray loop either
    assert k.trace_only and k.packets_only and k.defines == ("SG_TRACE_ONLY", "SG_PACKETS_ONLY")
    for entry in ("sg_integrate", "sg_trace"):  # not compiled in
        with pytest.raises(AttributeError):
            getattr(k._lib, entry)
    origins, directions = black_hole_rays(sc, 4)
    q0, p0 = sc.start(sc, origins, directions)
    params = {str(s): v for s, v in sc.traced.params.items()}
    traced = k.trace(q0, p0, dt=dt, max_steps=5, newton_tol=tol, solver=solver, threads=1, params=params)
    assert list(traced.status) == ["max_steps"] * 4  # 5 steps from r = 30 meet nothing
    run = k.integrate(q0, p0, dt, 5, newton_tol=tol, solver=solver, threads=1, params=params)
    full = k._full_kernel()  # the kernel integrate() compiled, kept
    assert list(k._siblings.values()) == [full] and not full.trace_only and full.defines == ()
    np.testing.assert_allclose(run.q, traced.q, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(run.p, traced.p, rtol=1e-13, atol=1e-13)


def test_first_roots_are_the_square_roots_no_other_root_feeds():
    """symgen.codegen.latency: the lanes loop computes these temporaries first (with
    their cheap inputs); a root that depends on another root stays in the main loop."""
    import sympy as sp

    from symgen.codegen.latency import first_roots
    from symgen.model.implicit import KerrSchildR

    x, y, z = sp.symbols("x y z", real=True)
    t = sp.symbols("t0:7", real=True)
    temps = [
        (t[0], x**2 + y**2),
        (t[1], sp.sqrt(t[0])),  # a first root, needs t0
        (t[2], 1 / (t[1] + 1)),  # depends on a root: not first
        (t[3], sp.sqrt(t[2]) + z),  # a root below a root: not first
        (t[4], 1 / sp.sqrt(z**2 + 1)),  # a first root with no temporary input
        (t[5], KerrSchildR(x, y, z, t[6])),  # an implicit function is printed as roots
        (t[6], z**3),
    ]
    assert first_roots(temps) == ([1, 4, 5], [0, 6])
    assert first_roots([(t[0], x * y), (t[1], t[0] / z)]) == ([], [])


def test_kerr_lane_gradient_computes_its_radius_first_and_agrees_with_one_ray_at_a_time():
    """The Kerr scene's lanes gradient: the Kerr-Schild r (two nested roots) in a loop of
    its own, read by the rest; packets (lanes gradient) and one ray at a time (the
    one-point gradient) take the same steps, bit for bit (gl2: the cheapest build)."""
    import symgen

    sc = scenes.kerr(a=0.9)
    k = symgen.compile(sc.traced, scheme="gl2", solver="fixed_point", events=[sc.objects[0].expr])  # the sky
    lanes = k.source[k.source.index("static inline void sg_grad_lanes_0") :]
    first, main = lanes.split("#pragma omp simd", 2)[1:]
    assert "sg_root0[l] = sqrt(" in first and "sqrt(" not in first.split("sg_root0[l] = ")[0]
    assert "const double t0 = sg_root0[l];" in main
    origins, directions = black_hole_rays(sc, 12)
    q0, p0 = sc.start(sc, origins, directions)
    kw = dict(newton_tol=1e-13, threads=1, params=sc.parameters())
    pk, one = k.trace(q0, p0, 0.05, 400, packets=True, **kw), k.trace(q0, p0, 0.05, 400, packets=False, **kw)
    assert list(pk.status) == list(one.status) and set(one.status) == {"event", "max_steps"}
    np.testing.assert_array_equal(pk.steps, one.steps)
    # the same operations in the same order (-ffp-contract=off): bit for bit
    np.testing.assert_array_equal(pk.q, one.q)
    np.testing.assert_array_equal(pk.p, one.p)
