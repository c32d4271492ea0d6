"""Variational equations against facts: the exact state-transition matrix of a
linear system, symplecticity of the discrete map's Jacobian to round-off,
finite differences of the flow map, MEGNO -> 2 and a vanishing Lyapunov
exponent on a regular orbit, growth on a chaotic one."""

import numpy as np
import pytest
from helpers import PNG, run_example

import symgen
from symgen.errors import InputError


def J(d):
    z, i = np.zeros((d, d)), np.eye(d)
    return np.block([[z, i], [-i, z]])


def hh_start(E, y):
    px = np.sqrt(2 * (E - (y**2 / 2 - y**3 / 3)))
    return np.array([0.0, y]), np.array([px, 0.0])


def solver_of(scheme):
    return "fixed_point" if scheme.startswith("gl") else "newton"


@pytest.mark.parametrize("scheme", ["gl8", "gl4", "kl6", "s4-sym", "euler"])
def test_harmonic_stm_is_the_rotation(get_kernel, scheme):
    """q'' = -q: the exact STM over t is [[cos t, sin t], [-sin t, cos t]]; the
    discrete map is linear, so its STM is the map itself (to round-off) and
    differs from the rotation by the scheme's error."""
    k = get_kernel("harmonic", scheme, variational=True)
    T, n = 10.0, 1000
    v = k.variational([1.0], [0.0], T / n, n, solver=solver_of(scheme))
    R = np.array([[np.cos(T), np.sin(T)], [-np.sin(T), np.cos(T)]])
    assert v.status == "ok"
    assert np.max(np.abs(v.stm - R)) < {"gl8": 1e-12, "gl4": 1e-9, "kl6": 1e-11, "s4-sym": 1e-7, "euler": 0.06}[scheme]
    # the map applied to the unit vectors
    cols = [k.integrate(e[:1], e[1:], T / n, n, solver=solver_of(scheme)) for e in np.eye(2)]
    Mmap = np.array([[c.q[0], c.p[0]] for c in cols]).T
    np.testing.assert_allclose(v.stm, Mmap, rtol=0, atol=1e-13)


@pytest.mark.parametrize("scheme", ["gl8", "gl6", "kl6", "yoshida4", "euler", "s2", "s4", "s4-9", "s2-sym", "s4-sym"])
def test_stm_is_symplectic_to_round_off(get_kernel, scheme):
    k = get_kernel("henon_heiles", scheme, variational=True)
    q0, p0 = hh_start(1 / 8, 0.1)
    v = k.variational(q0, p0, 0.05, 2000, solver=solver_of(scheme))
    M = v.stm
    assert v.status == "ok" and np.max(np.abs(M)) > 3  # the tangent map does shear
    assert np.max(np.abs(M.T @ J(2) @ M - J(2))) < 1e-12


def test_rk4_stm_is_not_symplectic(get_kernel):
    """The same check fails for a non-symplectic scheme: the test can fail."""
    k = get_kernel("henon_heiles", "rk4", variational=True)
    q0, p0 = hh_start(1 / 8, 0.1)
    v = k.variational(q0, p0, 0.2, 500)
    M = v.stm
    assert np.max(np.abs(M.T @ J(2) @ M - J(2))) > 1e-6


@pytest.mark.parametrize("scheme", ["gl8", "sv", "rk4", "s4-sym", "euler"])
def test_stm_agrees_with_finite_differences_of_the_flow_map(get_kernel, scheme):
    k = get_kernel("henon_heiles", scheme, variational=True)
    q0, p0 = hh_start(1 / 8, -0.15)
    dt, n, eps = 0.05, 400, 1e-6
    v = k.variational(q0, p0, dt, n, solver=solver_of(scheme))
    y0 = np.concatenate([q0, p0])
    fd = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        a = k.integrate((y0 + e)[:2], (y0 + e)[2:], dt, n, solver=solver_of(scheme))
        b = k.integrate((y0 - e)[:2], (y0 - e)[2:], dt, n, solver=solver_of(scheme))
        fd[:, j] = (np.concatenate([a.q, a.p]) - np.concatenate([b.q, b.p])) / (2 * eps)
    assert np.max(np.abs(v.stm - fd)) < 1e-7 * max(1.0, np.max(np.abs(fd)))
    # the state itself is integrate's
    r = k.integrate(q0, p0, dt, n, solver=solver_of(scheme))
    np.testing.assert_allclose(v.q, r.q, rtol=0, atol=1e-13)


@pytest.mark.parametrize("scheme", ["euler", "s2", "s4-9", "s2-sym", "s4-sym"])
def test_compositions_on_a_non_separable_h(get_kernel, scheme):
    """H = n(q) |p|^2 / 2 (no part exactly solvable): the Euler substeps are
    implicit in both parts; the STM of the compositions is symplectic relative
    to its size (|M| grows to ~1e3 here) and agrees with finite differences."""
    k = get_kernel("optical", scheme, variational=True)
    q0, p0 = np.array([0.3, -0.2]), np.array([0.6, 0.8])
    dt, n, eps = 0.05, 2000, 1e-6
    v = k.variational(q0, p0, dt, n)
    M = v.stm
    assert v.status == "ok" and np.max(np.abs(M)) > 100
    assert np.max(np.abs(M.T @ J(2) @ M - J(2))) < 1e-14 * np.max(np.abs(M)) ** 2
    np.testing.assert_array_equal(v.q, k.integrate(q0, p0, dt, n).q)  # the same substeps
    n = 400  # finite differences: a shorter run, where their own error O(eps^2) stays small
    M = k.variational(q0, p0, dt, n).stm
    y0 = np.concatenate([q0, p0])
    fd = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        a, b = (k.integrate((y0 + s * e)[:2], (y0 + s * e)[2:], dt, n) for s in (1, -1))
        fd[:, j] = (np.concatenate([a.q, a.p]) - np.concatenate([b.q, b.p])) / (2 * eps)
    assert np.max(np.abs(fd)) > 10 and np.max(np.abs(M - fd)) < 1e-8 * np.max(np.abs(fd))


def test_regular_orbit_megno_tends_to_2_and_lyapunov_to_0(get_kernel):
    k = get_kernel("henon_heiles", "gl8", variational=True)
    q0, p0 = hh_start(1 / 12, 0.1)
    v = k.variational(q0, p0, 0.1, 100000, save_every=10000, solver="fixed_point", stm=False)
    assert v.stm is None
    dev = np.abs(v.megno_traj[1:] - 2)  # t = 1000, 2000, ..., 10000
    assert dev[-1] < 0.05 and np.all(np.diff(dev) < 0) and dev[-1] < dev[0] / 4
    lam = v.lyapunov_traj[1:]
    assert lam[-1] < 1e-3 and np.all(np.diff(lam) < 0) and lam[-1] < lam[0] / 4  # ~ log(t) / t
    assert v.lyapunov == lam[-1] and v.megno == v.megno_traj[-1]


def test_chaotic_orbit_megno_grows_with_the_lyapunov_exponent(get_kernel):
    """Chaotic: <Y> ~ lambda t / 2."""
    k = get_kernel("henon_heiles", "gl8", variational=True)
    q0, p0 = hh_start(1 / 6, -0.1)
    v = k.variational(q0, p0, 0.1, 20000, save_every=5000, solver="fixed_point", stm=False)
    assert v.megno > 20 and np.all(np.diff(v.megno_traj) > 0)
    assert v.lyapunov > 0.03
    assert 0.5 < v.megno / (v.lyapunov * 2000 / 2) < 2


def test_tangent_is_a_unit_vector_and_ensembles_work(get_kernel):
    k = get_kernel("henon_heiles", "gl8", variational=True)
    qa, pa = hh_start(1 / 12, 0.1)
    qb, pb = hh_start(1 / 6, -0.1)
    v = k.variational(
        np.array([qa, qb]), np.array([pa, pb]), 0.1, 5000, solver="fixed_point", tangent=[1.0, 0.0, 0.0, 0.0]
    )
    np.testing.assert_allclose(np.linalg.norm(v.tangent, axis=1), 1.0, atol=1e-14)
    assert v.megno[0] < 3 < v.megno[1]
    one = k.variational(qb, pb, 0.1, 5000, solver="fixed_point", tangent=[1.0, 0.0, 0.0, 0.0])
    assert one.megno == pytest.approx(v.megno[1], rel=1e-12)


def test_variational_needs_hessians_and_a_supported_scheme(get_ham):
    ham = get_ham("harmonic")
    k = symgen.compile(ham, "gl4", hessian=False)
    with pytest.raises(InputError, match="hessian=True"):
        k.variational([1.0], [0.0], 0.1, 10, solver="fixed_point")
    k = symgen.compile(ham, "gl4")
    with pytest.raises(InputError, match="tangent"):
        k.variational([1.0], [0.0], 0.1, 10, tangent=[0.0, 0.0])
    with pytest.raises(InputError, match="dt"):
        k.variational([1.0], [0.0], float("nan"), 10)


def test_lyapunov_megno_example_runs(tmp_path):
    out = tmp_path / "megno.png"
    stdout = run_example("lyapunov_megno.py", "--quick", "--out", out)
    assert out.read_bytes()[:8] == PNG
    assert "with |<Y> - 2| < 0.2" in stdout


def test_autodiff_kernels_give_the_same_tangent_map(get_kernel):
    """The Hessians of the dual-number code give the symbolic code's STM."""
    q0, p0 = hh_start(1 / 8, 0.1)
    a = get_kernel("henon_heiles", "gl8", variational=True).variational(q0, p0, 0.1, 500, solver="fixed_point")
    b = get_kernel("henon_heiles", "gl8", mode="autodiff", variational=True).variational(
        q0, p0, 0.1, 500, solver="fixed_point"
    )
    np.testing.assert_allclose(b.stm, a.stm, rtol=0, atol=1e-10 * np.max(np.abs(a.stm)))
    assert b.megno == pytest.approx(a.megno, rel=1e-10)


@pytest.mark.parametrize("scheme", ["kl8", "ss10"])
def test_high_order_splittings_tangent_and_state(get_kernel, scheme):
    """kl8 and ss10 (35 and 71 drifts and kicks per step): the tangent map is
    symplectic to round-off after 2000 steps, and the state along it is
    integrate's bit for bit (both add the updates with the same compensation)."""
    k = get_kernel("henon_heiles", scheme, variational=True)
    q0, p0 = [0.1, 0.2], [0.3, -0.1]
    v = k.variational(q0, p0, 0.05, 2000)
    assert v.status == "ok"
    assert np.max(np.abs(v.stm.T @ J(2) @ v.stm - J(2))) < 1e-12
    r = k.integrate(q0, p0, 0.05, 2000)
    assert np.array_equal(v.q, r.q) and np.array_equal(v.p, r.p)
