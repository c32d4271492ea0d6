"""What a kernel's library contains (symgen/runtime/contents.py, docs/guide/kernels.md):
code it can never run is left out, and the rarely used parts it could run (the
variational equations, Newton's method in packets) are compiled once, on the first
call that needs them, with the same numbers as a kernel that had them from the start."""

import numpy as np
import pytest

import symgen
from symgen.errors import InputError
from symgen.runtime import contents as contents_mod


def _has(kernel, entry):
    try:
        getattr(kernel._lib, entry)
    except AttributeError:
        return False
    return True


def test_a_kernel_without_hessians_has_no_newton_or_variational_code(get_ham):
    """Fixed point only: Newton's method and the variational equations are not compiled
    (the header has no SG_HAVE_HESS), and asking for them is a clear error."""
    k = symgen.compile(get_ham("harmonic"), "gl4", hessian=False)
    assert "SG_HAVE_HESS" not in k.source and k.defines == ()
    assert not _has(k, "sg_variational") and _has(k, "sg_integrate")
    with pytest.raises(InputError, match="solver='fixed_point'"):
        k.integrate([1.0], [0.0], 0.1, 10, solver="newton")
    with pytest.raises(InputError, match="hessian=False"):
        k.variational([1.0], [0.0], 0.1, 10, solver="fixed_point")
    assert k._siblings == {}  # refused before anything was compiled


def test_variational_code_is_compiled_on_the_first_call_once(get_kernel):
    """The default kernel (variational="auto") has Hessians but no variational code; the
    first variational() compiles a kernel with it, kept for later calls, whose library
    is the one compile(..., variational=True) builds: one cache entry, the same numbers."""
    k = get_kernel("harmonic", "gl4")
    assert k.hessian and "SG_HAVE_HESS" in k.source
    assert "SG_VARIATIONAL" not in k.defines and not _has(k, "sg_variational")
    T, n = 10.0, 1000
    v = k.variational([1.0], [0.0], T / n, n, solver="fixed_point")
    sib = k._variational_kernel()
    assert sib.defines == ("SG_VARIATIONAL",) and _has(sib, "sg_variational")
    assert k._variational_kernel() is sib and list(k._siblings.values()).count(sib) == 1
    eager = get_kernel("harmonic", "gl4", variational=True)
    assert eager._variational_kernel() is eager and eager.build_info["key"] == sib.build_info["key"]
    assert k.build_info["key"] != sib.build_info["key"]  # the defines are part of the library's key
    w = eager.variational([1.0], [0.0], T / n, n, solver="fixed_point")
    assert np.array_equal(v.stm, w.stm) and np.array_equal(v.q, w.q)
    R = np.array([[np.cos(T), np.sin(T)], [-np.sin(T), np.cos(T)]])  # q'' = -q: the exact STM
    assert np.max(np.abs(v.stm - R)) < 1e-9


def test_arguments_are_checked_before_the_variational_code_is_compiled(get_ham):
    k = symgen.compile(get_ham("harmonic"), "gl4")
    with pytest.raises(InputError, match="tangent"):
        k.variational([1.0], [0.0], 0.1, 10, tangent=[0.0, 0.0])
    with pytest.raises(InputError, match="dt"):
        k.variational([1.0], [0.0], float("nan"), 10)
    assert k._siblings == {}


def test_without_hessians_the_first_call_compiles_one_kernel_with_both(get_ham):
    """rk4 needs no Hessians to integrate: its variational() compiles a single kernel
    with the Hessians and the variational code (not one for each)."""
    k = symgen.compile(get_ham("harmonic"), "rk4")
    assert not k.hessian
    v = k.variational([1.0], [0.0], 0.01, 100)
    (sib,) = k._siblings.values()
    assert sib.hessian and sib.defines == ("SG_VARIATIONAL",)
    assert v.status == "ok" and np.max(np.abs(v.stm - [[np.cos(1.0), np.sin(1.0)], [-np.sin(1.0), np.cos(1.0)]])) < 1e-9


def test_variational_option_values(get_ham):
    ham = get_ham("harmonic")
    k = symgen.compile(ham, "gl4", variational=False)
    with pytest.raises(InputError, match="variational=False"):
        k.variational([1.0], [0.0], 0.1, 10)
    assert k._siblings == {}
    with pytest.raises(InputError, match="variational must be 'auto', True or False, got 'yes'"):
        symgen.compile(ham, "gl4", variational="yes")
    with pytest.raises(InputError, match="variational=True needs the Hessian"):
        symgen.compile(ham, "gl4", hessian=False, variational=True)
    # variational=True with hessian="auto" generates the Hessians it needs
    assert symgen.compile(ham, "rk4", variational=True).hessian


def test_newton_packets_are_compiled_on_first_use(get_kernel):
    """Newton's method in packets is not the default, and not in the kernel: the first
    integrate(packets=True, solver="newton") compiles a kernel with it, kept; its
    numbers and counts are those of one trajectory at a time."""
    k = get_kernel("henon_heiles", "gl4")
    assert "SG_NEWTON_PACKETS" not in k.defines
    q = np.array([[0.0, 0.1], [0.05, 0.1], [0.0, 0.2], [0.02, -0.1], [0.0, 0.0]])
    p = np.array([[0.39, 0.0], [0.3, 0.0], [0.35, 0.0], [0.3, 0.1], [0.2, 0.2]])
    kw = dict(solver="newton", threads=1, t_eval=np.linspace(0.0, 5.0, 11))
    a = k.integrate(q, p, 0.05, 100, packets=True, **kw)
    before = len(k._siblings)
    sib = k._sibling("Newton's method in packets", newton_packets=True)
    assert len(k._siblings) == before and sib.defines == ("SG_NEWTON_PACKETS",)
    k.integrate(q, p, 0.05, 100, packets=True, **kw)
    assert len(k._siblings) == before  # compiled once
    b = k.integrate(q, p, 0.05, 100, packets=False, **kw)
    assert a.info["packets"] and not b.info["packets"]
    for f in ("q", "p", "q_traj", "p_traj", "newton_iterations", "hessian_evaluations", "gradient_evaluations"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    # fixed-point packets need no second kernel: they are in every Gauss-Legendre kernel
    assert not contents_mod.needs_newton_packets(k, newton=False)


def test_a_kernel_asked_for_newton_packets_it_lacks_runs_one_at_a_time(get_kernel, monkeypatch):
    """The C side's guard: a library without Newton's packets given packets=1 and Newton
    (which Kernel.integrate never does) runs one trajectory at a time: the same numbers."""
    k = get_kernel("henon_heiles", "gl4")
    q = np.array([[0.0, 0.1], [0.05, 0.1], [0.0, 0.2]])
    p = np.array([[0.39, 0.0], [0.3, 0.0], [0.35, 0.0]])
    b = k.integrate(q, p, 0.05, 50, packets=False, threads=1)
    monkeypatch.setattr(contents_mod, "needs_newton_packets", lambda kernel, newton: False)
    a = k.integrate(q, p, 0.05, 50, packets=True, threads=1)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.newton_iterations, b.newton_iterations)


def test_contents_defines_follow_what_the_kernel_can_run():
    from symgen.integrators import registry

    gl4, rk4 = registry.get("gl4"), registry.get("rk4")
    c = contents_mod.contents
    assert c(gl4, True, False, "auto", False).defines == ()
    assert c(gl4, True, False, True, True).defines == ("SG_VARIATIONAL", "SG_NEWTON_PACKETS")
    assert c(gl4, False, True, "auto", False).defines == ("SG_TRACE_ONLY", "SG_PACKETS_ONLY")
    # Newton's packets exist only for Gauss-Legendre with Hessians, in an integrate kernel
    assert c(rk4, True, False, "auto", True).defines == ()
    assert c(gl4, False, False, "auto", True).defines == ()
    assert c(gl4, True, True, "auto", True).defines == ("SG_TRACE_ONLY",)
    with pytest.raises(InputError, match="trace-only"):
        c(gl4, True, True, True, False)
