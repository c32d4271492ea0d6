"""Gauss-Legendre collocation (s stages, order 2s): the tableau computed from
the Gauss nodes to 50 digits. Hairer, Lubich & Wanner, Geometric Numerical
Integration (2006), Sec. II.1.3; Butcher (1964)."""

from __future__ import annotations

from symgen.integrators.scheme import Computed, Scheme

DIGITS = 50


def tableau(s: int) -> dict:
    """c, b, A and the extrapolation weights e_ij = L_j(1 + c_i) (the basis on
    the nodes {0, c_1..c_s} used for the next step's starting guess), as
    50-digit strings. The integrals of the Lagrange polynomials are exact
    (polynomial antiderivatives)."""
    import mpmath  # on first use of a tableau (Computed)

    with mpmath.workdps(DIGITS + 10):
        x = sorted(mpmath.polyroots(_legendre(s), maxsteps=200, extraprec=200))
        c = [(1 + xi) / 2 for xi in x]
        basis = [_lagrange(c, j) for j in range(s)]  # coefficients, lowest first
        anti = [[mpmath.mpf(0)] + [a / (k + 1) for k, a in enumerate(L)] for L in basis]
        b = [_poly(P, 1) for P in anti]
        a = [[_poly(anti[j], c[i]) for j in range(s)] for i in range(s)]
        e = [[_basis0(c, j, 1 + c[i]) for j in range(s)] for i in range(s)]
        fmt = lambda v: mpmath.nstr(v, DIGITS, min_fixed=-1, max_fixed=1)
        return {
            "c": [fmt(v) for v in c],
            "b": [fmt(v) for v in b],
            "a": [[fmt(v) for v in row] for row in a],
            "e": [[fmt(v) for v in row] for row in e],
        }


def _legendre(s):
    """Coefficients (highest first) of the Legendre polynomial P_s, by Bonnet's
    recurrence (n + 1) P_{n+1} = (2n + 1) x P_n - n P_{n-1}."""
    import mpmath  # on first use of a tableau (Computed)

    p0, p1 = [mpmath.mpf(1)], [mpmath.mpf(0), mpmath.mpf(1)]  # lowest first
    for n in range(1, s):
        xp = [mpmath.mpf(0)] + p1
        p0, p1 = p1, [((2 * n + 1) * xp[k] - n * (p0[k] if k < len(p0) else 0)) / (n + 1) for k in range(len(xp))]
    return list(reversed(p1 if s >= 1 else p0))


def _lagrange(c, j):
    """Coefficients (lowest first) of the Lagrange polynomial of node j on c."""
    import mpmath  # on first use of a tableau (Computed)

    P = [mpmath.mpf(1)]
    for m, cm in enumerate(c):
        if m != j:
            P = [(P[k - 1] if k > 0 else 0) - cm * (P[k] if k < len(P) else 0) for k in range(len(P) + 1)]
            P = [v / (c[j] - cm) for v in P]
    return P


def _poly(P, t):
    return sum(a * t**k for k, a in enumerate(P))


def _basis0(c, j, t):
    """The Lagrange basis on {0, c_1..c_s} (zero at 0) of node c_j, at t."""
    v = t / c[j]
    for m, cm in enumerate(c):
        if m != j:
            v *= (t - cm) / (c[j] - cm)
    return v


def _gl(s: int, name: str, description: str, paper_order=None, paper_formula="") -> Scheme:
    return Scheme(
        name=name,
        family="gauss",
        order=2 * s,
        order_separable=2 * s,
        stages=s,
        symplectic=True,
        description=description,
        citation="Hairer, Lubich & Wanner, Geometric Numerical Integration (2006), Sec. II.1.3",
        coefficients=Computed(lambda s=s: tableau(s)),
        cost=lambda n, s=s: 2 * s * n + s,
        cost_formula=f"{2 * s}n+{s}",
        paper_formula=paper_formula,
        paper_order=paper_order,
        newton_solves=1,
        has_dense_output=True,
        fixed_point=True,
    )


SCHEMES = [
    _gl(1, "gl2", "implicit midpoint rule (1-stage Gauss-Legendre)"),
    _gl(2, "gl4", "2-stage Gauss-Legendre, eq. 10", paper_order=4, paper_formula="8n+4"),
    _gl(3, "gl6", "3-stage Gauss-Legendre"),
    _gl(4, "gl8", "4-stage Gauss-Legendre (the black hole's default)"),
]
