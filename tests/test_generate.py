"""symgen.generate: the code-generation stages, their intermediates, and a kernel
built from the artifact."""

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen.outcomes import Outcome, c_enum


def test_stages_keep_their_results_and_use_c_names_only():
    x, px, k = sp.symbols("x px k")
    ham = symgen.Hamiltonian(px**2 / 2 + k * sp.cos(x), [x], [px], params={k: 2.0})
    gen = symgen.generate(ham, "gl4")
    assert gen.parts == (0,) and gen.mode == "symbolic"
    e = gen.expressions[0]
    assert {str(s) for s in e.free_symbols} == {"q[0]", "p[0]", "par[0]"}
    assert "sg_grad_0" in gen.routines[0] and "sg_hess_0" in gen.routines[0]
    assert gen.routines[0] in gen.source and c_enum() in gen.source
    assert gen.flops[0]["grad"] > 0


def test_split_schemes_generate_all_three_parts():
    gen = symgen.generate(symgen.models.BUILTIN["mirage"](), "s2")
    assert gen.parts == (0, 1, 2) and set(gen.routines) == {0, 1, 2}


def test_kernel_from_the_artifact_runs_that_source():
    ham = symgen.models.harmonic()
    gen = symgen.generate(ham, (0,), hessian=True)
    k = symgen.compile(gen, "gl4")
    assert k.source == gen.source
    r = k.integrate([1.0], [0.0], dt=0.01, steps=100)
    assert r.q == pytest.approx(np.cos(1.0), abs=1e-9)


def test_artifact_without_the_parts_a_scheme_needs_is_refused():
    gen = symgen.generate(symgen.models.harmonic(), (0,))
    with pytest.raises(symgen.InputError, match="needs parts"):
        symgen.compile(gen, "s2")


def test_outcome_codes_are_the_c_enum():
    assert c_enum() == (
        "enum { SG_OK = 0, SG_NEWTON_FAILED = 1, SG_NON_FINITE = 2, SG_MAX_STEPS = 3, SG_EVENT = 4 };\n"
    )
    assert [o.label for o in Outcome] == ["ok", "newton_failed", "non_finite", "max_steps", "event"]
