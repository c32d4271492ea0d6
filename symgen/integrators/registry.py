"""The scheme registry: order, stages, cost formulas, and the C macro that selects
each integrator in templates/sg_scheme.h.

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

from collections.abc import Callable
from dataclasses import dataclass

from symgen.errors import InputError


@dataclass(frozen=True)
class Scheme:
    name: str
    order: int  # order measured for a general (non-separable) H
    order_separable: int  # order measured for H = T(p) + V(q)
    stages: int  # Euler substeps or Runge-Kutta stages per step
    newton_solves: int  # implicit solves per step (0: explicit)
    symplectic: bool
    cost: Callable[[int], int]  # evaluations per step with newton_fixed = n
    cost_formula: str  # the same, as text
    paper_formula: str  # what the paper's section 4.3 says ("" if absent)
    parts: tuple  # parts of H the kernel needs: 0 = H, 1 = HA, 2 = HB
    macro: str
    description: str
    paper_order: int | None = None  # the order the paper claims, where it claims one
    requires_separable: bool = False  # explicit splitting: only for H = T(p) + V(q)

    @property
    def implicit(self):
        return self.newton_solves > 0


_SCHEMES = [
    Scheme(
        "euler",
        1,
        1,
        1,
        1,
        True,
        lambda n: 2 * n,
        "2n",
        "2n",
        (0,),
        "EULER",
        "semi-implicit symplectic Euler, eq. 3 (implicit in p)",
        1,
    ),
    Scheme(
        "s2",
        1,
        2,
        3,
        3,
        True,
        lambda n: 6 * n,
        "6n",
        "6n",
        (0, 1, 2),
        "S2",
        "splitting SA(h/2) SB(h) SA(h/2) of Euler substeps, eq. 5 as written",
        2,
    ),
    Scheme(
        "s4",
        1,
        4,
        9,
        9,
        True,
        lambda n: 18 * n,
        "18n",
        "18n",
        (0, 1, 2),
        "S4",
        "triple jump S2(d1 h) S2(d2 h) S2(d1 h) over s2, eq. 6-7",
        4,
    ),
    Scheme(
        "s4-9",
        1,
        4,
        27,
        27,
        True,
        lambda n: 54 * n,
        "54n",
        "54n (9 x 6n)",
        (0, 1, 2),
        "S4_9",
        "nine-stage S2(h/6)^4 S2(-h/3) S2(h/6)^4, eq. 8-9",
        4,
    ),
    Scheme(
        "s2-sym",
        2,
        2,
        4,
        4,
        True,
        lambda n: 8 * n,
        "8n",
        "",
        (0, 1, 2),
        "S2_SYM",
        "symmetric splitting Psi*(h/2) Psi(h/2), Psi = Euler_B o Euler_A: order 2 for any split",
    ),
    Scheme(
        "s4-sym",
        4,
        4,
        12,
        12,
        True,
        lambda n: 24 * n,
        "24n",
        "",
        (0, 1, 2),
        "S4_SYM",
        "triple jump over s2-sym: order 4 for any split",
    ),
    Scheme(
        "gl2",
        2,
        2,
        1,
        1,
        True,
        lambda n: 2 * n + 1,
        "2n+1",
        "",
        (0,),
        "GL2",
        "implicit midpoint rule (1-stage Gauss-Legendre)",
    ),
    Scheme(
        "gl4", 4, 4, 2, 1, True, lambda n: 4 * n + 2, "4n+2", "8n+4", (0,), "GL4", "2-stage Gauss-Legendre, eq. 10", 4
    ),
    Scheme("gl6", 6, 6, 3, 1, True, lambda n: 6 * n + 3, "6n+3", "", (0,), "GL6", "3-stage Gauss-Legendre"),
    Scheme(
        "gl8",
        8,
        8,
        4,
        1,
        True,
        lambda n: 8 * n + 4,
        "8n+4",
        "",
        (0,),
        "GL8",
        "4-stage Gauss-Legendre (the black hole's default)",
    ),
    Scheme(
        "rk4",
        4,
        4,
        4,
        0,
        False,
        lambda n: 4,
        "4",
        "",
        (0,),
        "RK4",
        "classical Runge-Kutta, the non-symplectic reference of Fig. 2",
    ),
    # Explicit splitting methods for H = T(p) + V(q) only (templates/sg_explicit.h):
    # one evaluation per drift and per kick, nothing merged; stages = kicks per step.
    Scheme(
        "sv",
        2,
        2,
        1,
        0,
        True,
        lambda n: 3,
        "3",
        "",
        (0, 1, 2),
        "SV",
        "Stormer-Verlet (leapfrog) drift-kick-drift; explicit, needs H = T(p) + V(q)",
        requires_separable=True,
    ),
    Scheme(
        "yoshida4",
        4,
        4,
        3,
        0,
        True,
        lambda n: 7,
        "7",
        "",
        (0, 1, 2),
        "YOSHIDA4",
        "Forest-Ruth/Yoshida (1990) triple jump of Stormer-Verlet; explicit, needs H = T(p) + V(q)",
        requires_separable=True,
    ),
    Scheme(
        "bm4",
        4,
        4,
        6,
        0,
        True,
        lambda n: 13,
        "13",
        "",
        (0, 1, 2),
        "BM4",
        "Blanes-Moan (2002) 6-stage order-4 PRK S6; explicit, needs H = T(p) + V(q)",
        requires_separable=True,
    ),
    Scheme(
        "yoshida6",
        6,
        6,
        7,
        0,
        True,
        lambda n: 15,
        "15",
        "",
        (0, 1, 2),
        "YOSHIDA6",
        "Yoshida (1990) 7-stage order-6 solution A over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
        requires_separable=True,
    ),
    Scheme(
        "kl6",
        6,
        6,
        9,
        0,
        True,
        lambda n: 19,
        "19",
        "",
        (0, 1, 2),
        "KL6",
        "Kahan-Li (1997) s9odr6a, 9-stage order 6 over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
        requires_separable=True,
    ),
]
REGISTRY = {s.name: s for s in _SCHEMES}


def get(name) -> Scheme:
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown scheme {name!r}; available: {', '.join(REGISTRY)}") from None


def schemes() -> list[dict]:
    """One dict per scheme: name, order, stages, implicit, symplectic, cost formula."""
    return [
        dict(
            name=s.name,
            order=s.order,
            order_separable=s.order_separable,
            paper_order=s.paper_order,
            stages=s.stages,
            implicit=s.implicit,
            symplectic=s.symplectic,
            cost_formula=s.cost_formula,
            paper_formula=s.paper_formula,
            description=s.description,
        )
        for s in _SCHEMES
    ]
