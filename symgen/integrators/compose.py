"""Splitting and composition schemes of semi-implicit Euler substeps (the
paper's eq. 3-9), for any split H = HA + HB: a base sequence of substeps
(adjoint?, part, fraction of the step), repeated for each outer coefficient
gamma. Every substep is one implicit solve (Newton: a gradient and a Hessian
per iteration, 2n evaluations for n iterations)."""

from __future__ import annotations

import mpmath

from symgen.integrators.scheme import Scheme

DIGITS = 50


def _fmt(v):
    return mpmath.nstr(mpmath.mpf(v), DIGITS, min_fixed=-1, max_fixed=1)


def _scheme(name, order, order_separable, base, gammas, description, citation, paper_order=None, paper_formula=None):
    k = len(base) * len(gammas)
    return Scheme(
        name=name,
        family="compose",
        order=order,
        order_separable=order_separable,
        stages=k,
        symplectic=True,
        description=description,
        citation=citation,
        coefficients={
            "base": [(adj, part, _fmt(frac)) for adj, part, frac in base],
            "gamma": [_fmt(g) for g in gammas],
        },
        cost=lambda n, k=k: 2 * k * n,
        cost_formula=f"{2 * k}n",
        paper_formula=f"{2 * k}n" if paper_formula is None else paper_formula,
        paper_order=paper_order,
        parts=(0,) if name == "euler" else (0, 1, 2),
        newton_solves=k,
    )


_PAPER = "the paper, eq. "
with mpmath.workdps(DIGITS + 10):
    _half = mpmath.mpf(1) / 2
    _d1 = 1 / (2 - mpmath.cbrt(2))
    _d2 = 1 - 2 * _d1
    _S2 = [(0, 1, _half), (0, 2, 1), (0, 1, _half)]  # SA(h/2) SB(h) SA(h/2)
    _SYM = [(0, 1, _half), (0, 2, _half), (1, 2, _half), (1, 1, _half)]  # Psi*(h/2) Psi(h/2)
    _NINE = [mpmath.mpf(1) / 6] * 4 + [-mpmath.mpf(1) / 3] + [mpmath.mpf(1) / 6] * 4
    SCHEMES = [
        _scheme(
            "euler",
            1,
            1,
            [(0, 0, 1)],
            [1],
            "semi-implicit symplectic Euler, eq. 3 (implicit in p)",
            _PAPER + "3",
            paper_order=1,
        ),
        _scheme(
            "s2",
            1,
            2,
            _S2,
            [1],
            "splitting SA(h/2) SB(h) SA(h/2) of Euler substeps, eq. 5 as written",
            _PAPER + "5",
            paper_order=2,
        ),
        _scheme(
            "s4",
            1,
            4,
            _S2,
            [_d1, _d2, _d1],
            "triple jump S2(d1 h) S2(d2 h) S2(d1 h) over s2, eq. 6-7",
            _PAPER + "6-7",
            paper_order=4,
        ),
        _scheme(
            "s4-9",
            1,
            4,
            _S2,
            _NINE,
            "nine-stage S2(h/6)^4 S2(-h/3) S2(h/6)^4, eq. 8-9",
            _PAPER + "8-9",
            paper_order=4,
            paper_formula="54n (9 x 6n)",
        ),
        _scheme(
            "s2-sym",
            2,
            2,
            _SYM,
            [1],
            "symmetric splitting Psi*(h/2) Psi(h/2), Psi = Euler_B o Euler_A: order 2 for any split",
            "Hairer, Lubich & Wanner (2006), Sec. II.4 (adjoint composition)",
            paper_formula="",
        ),
        _scheme(
            "s4-sym",
            4,
            4,
            _SYM,
            [_d1, _d2, _d1],
            "triple jump over s2-sym: order 4 for any split",
            "Yoshida (1990); Hairer, Lubich & Wanner (2006), Sec. II.4",
            paper_formula="",
        ),
    ]
