"""Explicit Runge-Kutta methods: the classical rk4, the non-symplectic
reference of the paper's Fig. 2 (Kutta, 1901)."""

from __future__ import annotations

from symgen.integrators.scheme import Scheme

SCHEMES = [
    Scheme(
        name="rk4",
        family="erk",
        order=4,
        order_separable=4,
        stages=4,
        symplectic=False,
        description="classical Runge-Kutta, the non-symplectic reference of Fig. 2",
        citation="Kutta, Z. Math. Phys. 46 (1901) 435; Hairer, Norsett & Wanner, Solving ODEs I, Table II.1.2",
        coefficients={"a": [[], ["0.5"], ["0", "0.5"], ["0", "0", "1"]], "b": ["1/6", "1/3", "1/3", "1/6"]},
        cost=lambda n: 4,
        cost_formula="4",
    ),
]
