"""What a scheme is: one declaration per scheme (symgen/integrators/*.py)
holds its coefficients (exact, or as published, to 50 digits), its order,
stages, capabilities, cost and citation. The C tables of the kernel
(ctables.py), the registry, the cost report, the docs table and the tests
all read it."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mpmath

FAMILIES = ("gauss", "split", "erk", "compose")


def value(v) -> mpmath.mpf:
    """A declared coefficient ("0.5", "1/6", "-1.70...") at the working precision."""
    import mpmath  # here: a process that loads its kernels from the cache needs no tables

    text = str(v)
    if "/" in text:
        num, den = text.split("/")
        return mpmath.mpf(num) / mpmath.mpf(den)
    return mpmath.mpf(text)


class Computed(Mapping):
    """A scheme's coefficient tables computed on first use by make() (a Gauss-Legendre
    tableau from its nodes, to 50 digits): the tables are read by code generation and
    the tests, not by a process whose kernels come from the cache."""

    def __init__(self, make: Callable[[], dict]) -> None:
        self._make = make

    @functools.cached_property
    def _tables(self) -> dict:
        return self._make()

    def __getitem__(self, key):
        return self._tables[key]

    def __iter__(self):
        return iter(self._tables)

    def __len__(self):
        return len(self._tables)

    def __repr__(self):
        return repr(self._tables)


@dataclass(frozen=True)
class Scheme:
    name: str
    family: str  # "gauss", "split" (explicit drift/kick), "erk", "compose"
    order: int  # order measured for a general (non-separable) H
    order_separable: int  # order measured for H = T(p) + V(q)
    stages: int  # Runge-Kutta stages, Euler substeps, or kicks per step
    symplectic: bool
    description: str
    citation: str
    coefficients: Mapping  # the family's tables, as 50-digit strings (see ctables.py)
    cost: Callable[[int], int]  # evaluations per step with newton_fixed = n
    cost_formula: str  # the same, as text
    paper_formula: str = ""  # what the paper's section 4.3 says ("" if absent)
    paper_order: int | None = None  # the order the paper claims, where it claims one
    parts: tuple = (0,)  # parts of H the kernel needs: 0 = H, 1 = HA, 2 = HB
    newton_solves: int = 0  # implicit solves per step (0: explicit)
    separable_only: bool = False  # explicit splitting: only for H = T(p) + V(q)
    has_dense_output: bool = False  # a continuous solution inside each step (collocation polynomial)
    fixed_point: bool = False  # the implicit equations can be solved by fixed-point iteration
    notes: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ValueError(f"scheme {self.name}: unknown family {self.family!r}")

    @property
    def implicit(self) -> bool:
        return self.newton_solves > 0

    @property
    def requires_separable(self) -> bool:  # the name used before the declarations had capabilities
        return self.separable_only

    def needs_hessian(self, solver: str = "newton") -> bool:
        """Whether a kernel integrating with `solver` calls the Hessian."""
        return self.implicit and not (solver == "fixed_point" and self.fixed_point)

    def lanes(self, solver: str = "newton") -> bool:
        """Whether the step has a lane version with `solver`, so that
        Kernel.integrate can run SIMD packets of trajectories (packets=True):
        every family but the Euler compositions."""
        return self.family != "compose"

    def packets(self, solver: str = "newton") -> bool:
        """Whether Kernel.integrate runs SIMD packets by default with `solver`:
        where they pay (Gauss-Legendre with Newton's method: see docs/engine.md)."""
        return self.lanes(solver) and not (self.family == "gauss" and solver == "newton")

    def fixed_point_cost(self, n: int) -> int:
        """Evaluations per step with n fixed-point iterations (Gauss-Legendre)."""
        return self.stages * n
