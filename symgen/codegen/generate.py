"""generate(): the code-generation stages of a kernel, each with its result kept.

    Hamiltonian --expressions()--> the parts of H a scheme needs, in symgen's C names
                --routines()-----> one C routine set per part (value, gradient, Hessian)
                --source()-------> the generated header the kernel templates include

``generate(ham, scheme, ...)`` runs all three and returns a :class:`Generated`
artifact; ``symgen.compile`` builds a kernel from it (or from its cached copy), and a
user can read every intermediate."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from symgen.codegen import budget, cprint
from symgen.errors import InputError
from symgen.model.events import as_event
from symgen.model.events import resolve as resolve_events
from symgen.model.hamiltonian import Hamiltonian
from symgen.model.validate import tree_operations
from symgen.outcomes import c_enum

MODES = ("symbolic", "autodiff")
PART_NAMES = {0: "H", 1: "HA", 2: "HB"}


@dataclass
class Generated:
    """The result of every stage of code generation for one kernel."""

    hamiltonian: Hamiltonian
    parts: tuple[int, ...]  #: 0 = H, 1 = HA, 2 = HB (split schemes)
    mode: str  #: "symbolic" or "autodiff"
    hessian: bool  #: whether Hessian routines were generated
    expressions: dict[int, sp.Expr]  #: part -> expression in the C names q[i], p[i], par[k]
    routines: dict[int, str]  #: part -> C source of its routines
    source: str  #: the whole generated header
    flops: dict[int, dict[str, int]]  #: part -> {"H", "grad", "hess"}: operation counts
    events: tuple = field(default_factory=tuple)  #: the symgen.Event objects compiled in


def expressions(ham: Hamiltonian, parts=(0,)) -> dict[int, sp.Expr]:
    """Stage 1: each needed part of H, checked for printable functions and renamed
    to symgen's C identifiers (the user's names never reach C)."""
    names = cprint.c_names(ham)
    exprs = {0: ham.expr}
    if 1 in parts or 2 in parts:
        exprs[1], exprs[2] = ham.parts()
    out = {}
    for tag in sorted(parts):
        cprint.check_supported(exprs[tag], PART_NAMES[tag])
        out[tag] = sp.sympify(exprs[tag], strict=True).xreplace(names)
    return out


def routines(ham: Hamiltonian, exprs: dict[int, sp.Expr], mode="symbolic", hessian=True):
    """Stage 2: the C routines of each part, and their operation counts."""
    names = cprint.c_names(ham)
    q = [names[s] for s in ham.q]
    p = [names[s] for s in ham.p]
    par = [names[s] for s in ham.param_symbols()]
    out, flops = {}, {}
    for tag, e in exprs.items():
        if mode == "symbolic":
            src, fl = cprint.part_functions(e, q, p, tag, hessian=hessian, par=par)
        else:  # dual numbers take plain expressions: implicit functions written out
            from symgen.codegen import autodiff
            from symgen.model.implicit import explicit

            budget.check(tree_operations(e), PART_NAMES[tag])  # dual code is all unrolled
            src, fl = autodiff.part_functions(explicit(e), q, p, tag, hessian=hessian, full=autodiff.full_layout(ham))
        note = f", Hessian {fl['hess']}" if hessian else ""
        if mode == "autodiff":
            note += f" (dual numbers, SG_NV = {2 * ham.dim})"
        out[tag] = f"/* part {tag}: flops H {fl['H']}, gradient {fl['grad']}{note} */\n" + src
        flops[tag] = fl
    return out, flops


def source(ham: Hamiltonian, routine_src: dict[int, str], mode="symbolic", hessian=True, events=()):
    """Stage 3: the generated header: preamble, outcome codes, routines, the
    part dispatchers and the objects' event functions."""
    parts = tuple(sorted(routine_src))
    head = cprint.header_preamble(ham, mode, parts) + c_enum()
    if mode == "autodiff":
        from symgen.codegen import autodiff

        head += autodiff.layout_define(ham) + '#include "sg_dual.h"\n'
    chunks = [head, *(routine_src[t] for t in parts), cprint.dispatchers(list(parts), hessian=hessian)]
    if mode == "symbolic":
        chunks.append(cprint.lanes_dispatcher(list(parts)))
    from symgen.codegen.domain import domain_function

    chunks.append(domain_function(ham))
    if events:
        chunks.append(cprint.events_function(ham, events))
    return "\n".join(chunks)


def generate(
    ham: Hamiltonian,
    parts: tuple[int, ...] | str = (0,),
    mode: str = "symbolic",
    hessian: bool = True,
    events: tuple[sp.Expr, ...] = (),
) -> Generated:
    """Run every stage for the given parts of H. ``parts`` may also be a scheme name
    (its parts are used). Returns the :class:`Generated` artifact."""
    if isinstance(parts, str):
        from symgen.integrators.registry import get

        parts = get(parts).parts
    if mode not in MODES:
        raise InputError(f"unknown mode {mode!r}; available: {', '.join(MODES)}")
    parts = tuple(sorted(parts))
    exprs = expressions(ham, parts)
    rout, flops = routines(ham, exprs, mode, hessian)
    # events: symgen.Event or bare expressions (trace's objects); compiled as (g, mask) pairs
    specs = tuple(as_event(e, object_default=True) for e in (events or ()))
    src = source(ham, rout, mode, hessian, resolve_events(ham, specs))
    return Generated(ham, parts, mode, bool(hessian), exprs, rout, src, flops, specs)
