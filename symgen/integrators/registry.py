"""The scheme registry: every scheme declared once, in its family's module
(gauss.py, splitting.py, erk.py, compose.py); this module only collects them.

Counting convention (the kernels count, per trajectory): one Hamiltonian
evaluation is one evaluation at one point of the gradient of H (or of a split
part HA, HB), or of its Hessian. A Newton iteration of a semi-implicit Euler
step costs 2 (both lines of eq. 3 are solved by the same linearisation), so
the paper's 2n, 6n, 18n and 54n are reproduced exactly. Gauss-Legendre with s
stages costs 2s per iteration plus s gradients for the final update (eq. 10's
last two lines): 4n + 2 for gl4, where the paper writes 8n + 4 because it
counts dH/dq and dH/dp at a stage point as two evaluations. With fixed-point
iteration (solver="fixed_point") an iteration costs s gradients and the final
update reuses the last iteration's: s n per step.
"""

from __future__ import annotations

import importlib

from symgen.errors import InputError
from symgen.integrators.scheme import Scheme

# the families' modules, in the order in which tables and reports list their schemes;
# get() imports them one at a time (the cheap ones first: a Gauss-Legendre or rk4 kernel
# from the cache loads no multiprecision tables), REGISTRY all of them
_FAMILIES = ("compose", "gauss", "erk", "splitting")
_SEARCH = ("erk", "gauss", "compose", "splitting")
_loaded = {}


def _family(name: str) -> list[Scheme]:
    if name not in _loaded:
        _loaded[name] = importlib.import_module(f"symgen.integrators.{name}").SCHEMES
    return _loaded[name]


def __getattr__(name: str):
    if name in ("REGISTRY", "_SCHEMES"):
        every = [s for family in _FAMILIES for s in _family(family)]
        globals().update(_SCHEMES=every, REGISTRY={s.name: s for s in every})
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def get(name: str) -> Scheme:
    if isinstance(name, str):
        for family in _SEARCH:
            found = next((s for s in _family(family) if s.name == name), None)
            if found is not None:
                return found
    raise InputError(f"unknown scheme {name!r}; available: {', '.join(__getattr__('REGISTRY'))}") from None


def schemes() -> list[dict]:
    """One dict per scheme: name, order, stages, implicit, symplectic, cost
    formula, capabilities and citation."""
    return [
        dict(
            name=s.name,
            family=s.family,
            order=s.order,
            order_separable=s.order_separable,
            paper_order=s.paper_order,
            stages=s.stages,
            implicit=s.implicit,
            symplectic=s.symplectic,
            cost_formula=s.cost_formula,
            paper_formula=s.paper_formula,
            description=s.description,
            has_dense_output=s.has_dense_output,
            fixed_point=s.fixed_point,
            separable_only=s.separable_only,
            needs_hessian=s.needs_hessian("newton"),
            citation=s.citation,
        )
        for s in __getattr__("_SCHEMES")
    ]
