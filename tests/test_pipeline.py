"""The public API of the compile pipeline: the README example, derivatives
against sympy, parameters, trajectories, threads, the cache and generated/."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import models

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def readme_ham():
    x, y, px, py, lam = sp.symbols("x y px py lam")
    return symgen.Hamiltonian(
        (px**2 + py**2) / 2 + (x**2 + y**2) / 2 + lam * x**2 * y, q=[x, y], p=[px, py], params={lam: 0.1}
    ), lam


def test_readme_example(readme_ham):
    H, lam = readme_ham
    k = symgen.compile(H, scheme="gl4")
    q0 = np.array([[0.1, 0.2], [0.3, -0.1], [0.0, 0.5]])
    p0 = np.array([[0.0, 0.1], [0.2, 0.0], [0.1, 0.1]])
    res = k.integrate(q0, p0, dt=0.01, steps=1000)
    assert res.q.shape == (3, 2) and res.p.shape == (3, 2)
    assert res.evaluations.shape == (3,) and np.all(res.evaluations > 0)
    assert np.all(res.status == "ok")
    assert np.all(res.newton_iterations >= 1000)
    drift = np.abs(k.energy(res.q, res.p) - k.energy(q0, p0))
    assert np.all(drift < 1e-12)
    res2 = k.integrate(q0, p0, dt=0.01, steps=1000, params={lam: 0.2})
    res3 = k.integrate(q0, p0, dt=0.01, steps=1000, params={"lam": 0.2})
    assert not np.allclose(res.q, res2.q)
    np.testing.assert_array_equal(res2.q, res3.q)
    # energy with the new parameter is conserved too, and differs from lam=0.1
    e2 = k.energy(q0, p0, params={"lam": 0.2})
    assert np.all(np.abs(k.energy(res2.q, res2.p, params={"lam": 0.2}) - e2) < 1e-12)
    assert not np.allclose(e2, k.energy(q0, p0))


def test_single_state_gives_scalars(readme_ham):
    k = symgen.compile(readme_ham[0], scheme="gl4")
    r = k.integrate([0.1, 0.2], [0.0, 0.1], dt=0.01, steps=10)
    assert r.q.shape == (2,) and r.p.shape == (2,) and r.status == "ok"
    # gl4 with Newton to convergence: 4n + 2 evaluations a step, n >= 1 iterations a solve
    assert r.evaluations.shape == () and int(r.evaluations) >= 10 * 6
    assert int(r.evaluations) == 4 * int(r.newton_iterations) + 2 * 10
    assert isinstance(k.energy([0.1, 0.2], [0.0, 0.1]), float)


def test_trajectory_saving(readme_ham):
    k = symgen.compile(readme_ham[0], scheme="gl4")
    q0, p0 = np.array([[0.1, 0.2], [0.3, -0.1]]), np.array([[0.0, 0.1], [0.2, 0.0]])
    r = k.integrate(q0, p0, dt=0.01, steps=100, save_every=10)
    assert r.q_traj.shape == (2, 11, 2) and r.t.shape == (11,)
    np.testing.assert_array_equal(r.q_traj[:, 0], q0)
    np.testing.assert_array_equal(r.q_traj[:, -1], r.q)
    # the saved state at step 50 is the state of a 50-step run
    r50 = k.integrate(q0, p0, dt=0.01, steps=50)
    np.testing.assert_array_equal(r.q_traj[:, 5], r50.q)


def _mp_eval(expr, subs):
    return float(sp.N(expr.subs(subs), 30))


@pytest.mark.parametrize("name", ["schwarzschild", "mirage", "henon_heiles", "kepler", "fisheye", "optical"])
def test_generated_derivatives_equal_sympy(get_kernel, get_ham, name):
    H = get_ham(name)
    k = get_kernel(name, "gl4")
    rng = np.random.default_rng(3)
    d = H.dim
    q = rng.uniform(2.0, 6.0, (3, d)) * rng.choice([-1, 1], (3, d))
    p = rng.uniform(-1.0, 1.0, (3, d))
    dq, dp, hqq, hqp, hpp = k.derivatives(q, p)
    for n in range(3):
        subs = {
            **{s: sp.Float(v, 30) for s, v in zip(H.q, q[n])},
            **{s: sp.Float(v, 30) for s, v in zip(H.p, p[n])},
            **{s: sp.Float(v, 30) for s, v in H.params.items()},
        }
        ref_g = [_mp_eval(sp.diff(H.expr, s), subs) for s in H.q + H.p]
        got_g = np.r_[dq[n], dp[n]]
        scale = max(1e-300, np.max(np.abs(ref_g)))
        assert np.max(np.abs(got_g - ref_g)) <= 1e-13 * scale
        allv = H.q + H.p
        ref_h = np.array([[_mp_eval(sp.diff(H.expr, a, b), subs) for b in allv] for a in allv])
        got_h = np.block([[hqq[n], hqp[n]], [hqp[n].T, hpp[n]]])
        assert np.max(np.abs(got_h - ref_h)) <= 1e-13 * max(1e-300, np.max(np.abs(ref_h)))
        assert abs(k.energy(q[n], p[n]) - _mp_eval(H.expr, subs)) <= 1e-13 * abs(_mp_eval(H.expr, subs))


@pytest.mark.parametrize("dim", [1, 3, 8])
def test_any_dimension_harmonic_exact(dim):
    from symgen.tools import exact

    k = symgen.compile(models.harmonic(dim=dim, omega=1.3), scheme="gl6")
    rng = np.random.default_rng(dim)
    q0, p0 = rng.normal(size=(4, dim)), rng.normal(size=(4, dim))
    r = k.integrate(q0, p0, dt=0.01, steps=500)
    qe, pe = exact.harmonic(q0, p0, 5.0, omega=1.3)
    assert np.max(np.abs(r.q - qe)) < 1e-12 and np.max(np.abs(r.p - pe)) < 1e-12


@pytest.mark.parametrize("scheme", ["gl4", "s4-sym", "euler"])
def test_one_and_two_threads_identical(get_kernel, scheme):
    k = get_kernel("henon_heiles", scheme)
    rng = np.random.default_rng(0)
    q0, p0 = rng.uniform(-0.3, 0.3, (64, 2)), rng.uniform(-0.3, 0.3, (64, 2))
    r1 = k.integrate(q0, p0, dt=0.05, steps=500, threads=1)
    r2 = k.integrate(q0, p0, dt=0.05, steps=500, threads=2)
    np.testing.assert_array_equal(r1.q, r2.q)
    np.testing.assert_array_equal(r1.p, r2.p)
    np.testing.assert_array_equal(r1.evaluations, r2.evaluations)
    assert k.openmp


def test_newton_failure_is_reported_not_hidden(get_kernel):
    """A step far too large for Newton: the trajectory is marked and stops at its
    last good state, the others go on."""
    k = get_kernel("kepler", "gl4")
    q0 = np.array([[1.0, 0.0], [0.05, 0.0]])
    p0 = np.array([[0.0, 1.0], [0.0, 0.3]])
    r = k.integrate(q0, p0, dt=0.5, steps=20, newton_maxiter=8)
    assert r.status[0] == "ok"
    assert r.status[1] in ("newton_failed", "non_finite")
    assert r.steps[1] < 20 and np.all(np.isfinite(r.q[1]))


def test_second_process_loads_from_cache(readme_ham):
    symgen.compile(readme_ham[0], scheme="gl4")  # make sure it is built
    code = (
        "import sympy as sp, symgen\n"
        "x, y, px, py, lam = sp.symbols('x y px py lam')\n"
        "H = symgen.Hamiltonian((px**2 + py**2) / 2 + (x**2 + y**2) / 2 + lam * x**2 * y,"
        " q=[x, y], p=[px, py], params={lam: 0.1})\n"
        "k = symgen.compile(H, scheme='gl4')\n"
        "print(k.build_info['cached'], k.build_info['seconds'])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        check=True,
    ).stdout.split()
    assert out[0] == "True" and float(out[1]) < 0.1


def test_generated_directory_is_up_to_date():
    from symgen.tools import examples

    for path, text in examples.generated_files().items():
        assert (ROOT / "generated" / path).read_text() == text, f"generated/{path} is stale: run `symgen generate`"


def test_user_symbol_names_never_reach_c():
    evil = sp.Symbol('x); system("rm -rf /"); double y = (1')
    mom = sp.Symbol("p_evil */ #include <stdio.h>")
    par = sp.Symbol("k$(reboot)")
    H = symgen.Hamiltonian(mom**2 / 2 + par * evil**2 / 2, [evil], [mom], params={par: 2.0})
    k = symgen.compile(H, "gl4")
    assert "rm -rf" not in k.source and "reboot" not in k.source and "stdio" not in k.source
    r = k.integrate([1.0], [0.0], dt=0.01, steps=100)
    assert abs(k.energy(r.q, r.p) - 1.0) < 1e-12


def test_folded_parameters_give_the_same_numbers(readme_ham):
    H, lam = readme_ham
    runtime = symgen.compile(H, scheme="gl4")
    folded = symgen.compile(H, scheme="gl4", fold_params=True)
    assert "par[0]" in runtime.source and "par[0]" not in folded.source
    q0, p0 = np.array([[0.1, 0.2]]), np.array([[0.0, 0.1]])
    a = runtime.integrate(q0, p0, dt=0.01, steps=200)
    b = folded.integrate(q0, p0, dt=0.01, steps=200)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-14)


def test_kernel_without_hessians_refuses_newton(readme_ham):
    k = symgen.compile(readme_ham[0], scheme="gl4", hessian=False)
    assert "sg_hess_0" not in k.source
    r = k.integrate([0.1, 0.2], [0.0, 0.1], dt=0.01, steps=100, solver="fixed_point")
    ref = symgen.compile(readme_ham[0], scheme="gl4").integrate([0.1, 0.2], [0.0, 0.1], dt=0.01, steps=100)
    np.testing.assert_allclose(r.q, ref.q, atol=1e-14)
    with pytest.raises(symgen.InputError, match="without Hessians"):
        k.integrate([0.1, 0.2], [0.0, 0.1], dt=0.01, steps=10)


def test_a_derivatives_only_kernel(readme_ham):
    """trace_only without objects compiles energy() and derivatives() alone: the same
    numbers as the full kernel, and integrate() builds the full kernel on first use."""
    full = symgen.compile(readme_ham[0], scheme="gl4")
    alone = symgen.Kernel(readme_ham[0], scheme="gl4", trace_only=True)
    assert alone.defines == ("SG_TRACE_ONLY",) and alone.source == full.source
    q, p = np.array([[0.1, 0.2], [0.3, -0.1]]), np.array([[0.0, 0.1], [0.2, 0.05]])
    for a, b in zip(alone.derivatives(q, p), full.derivatives(q, p)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(alone.energy(q, p), full.energy(q, p))
    with pytest.raises(symgen.InputError, match="compiled without objects"):
        alone.trace(q, p, 0.1, 10)
    r, s = (k.integrate(q, p, dt=0.01, steps=50) for k in (alone, full))
    np.testing.assert_array_equal(r.q, s.q)
    assert list(alone._siblings.values()) == [alone._full_kernel()] and alone._full_kernel().library == full.library
