"""Built-in Hamiltonians: the paper's two scenes and the test problems with
exact solutions. Each function returns a fresh symgen.Hamiltonian."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from symgen.errors import InputError
from symgen.model.hamiltonian import Hamiltonian
from symgen.model.implicit import KerrSchildR


def harmonic(dim: int = 1, omega: float = 1.0) -> Hamiltonian:
    q = sp.symbols(f"q0:{dim}")
    p = sp.symbols(f"p0:{dim}")
    w = sp.Symbol("omega")
    H = sum(pi**2 for pi in p) / 2 + w**2 * sum(qi**2 for qi in q) / 2
    return Hamiltonian(H, q, p, params={w: omega}, name="harmonic")


def kepler(mu: float = 1.0) -> Hamiltonian:
    x, y, px, py, m = sp.symbols("x y px py mu")
    return Hamiltonian((px**2 + py**2) / 2 - m / sp.sqrt(x**2 + y**2), [x, y], [px, py], params={m: mu}, name="kepler")


def pendulum() -> Hamiltonian:
    q, p = sp.symbols("q p")
    return Hamiltonian(p**2 / 2 - sp.cos(q), [q], [p], name="pendulum")


def henon_heiles(lam: float = 1.0) -> Hamiltonian:
    x, y, px, py, l = sp.symbols("x y px py lam")
    H = (px**2 + py**2) / 2 + (x**2 + y**2) / 2 + l * (x**2 * y - y**3 / 3)
    return Hamiltonian(H, [x, y], [px, py], params={l: lam}, name="henon_heiles")


def nonseparable_product() -> Hamiltonian:
    """H = (q^2 + 1)(p^2 + 1)/2: non-separable, integrable (H is conserved)."""
    q, p = sp.symbols("q p")
    return Hamiltonian((q**2 + 1) * (p**2 + 1) / 2, [q], [p], name="nonseparable_product")


def optical(dim: int = 2) -> Hamiltonian:
    """H = 1/2 n(q) |p|^2 with a non-constant n: neither part of any split is
    exactly solvable, the test case for the orders of the splitting schemes."""
    q = sp.symbols(f"x0:{dim}")
    p = sp.symbols(f"k0:{dim}")
    n = 1 + sp.Rational(1, 5) * sp.sin(q[0]) * sp.cos(q[-1]) + q[0] ** 2 / 10
    return Hamiltonian(n * sum(pi**2 for pi in p) / 2, q, p, name="optical")


def schwarzschild(rg: float = 1.0, form: str = "paper") -> Hamiltonian:
    """Paper eq. 11: Schwarzschild in Kerr-Schild coordinates, q = (x, y, z, t).
    H = 1/2 g^{mu nu} p_mu p_nu; light rays have H = 0. form "paper": eq. 11 as
    printed; "compact": the same function written as
    1/2 (|p|^2 - pt^2) - rg/(2 r) (pt + x.p / r)^2 (g^{mu nu} = eta - (rg/r) l l),
    whose generated gradient has half the operations (tests/test_render.py
    checks that the two are one expression)."""
    x, y, z, t = sp.symbols("x y z t")
    px, py, pz, pt = sp.symbols("p_x p_y p_z p_t")
    r_g = sp.Symbol("r_g")
    r = sp.sqrt(x**2 + y**2 + z**2)
    if form == "compact":
        H = (px**2 + py**2 + pz**2 - pt**2) / 2 - r_g / (2 * r) * (pt + (x * px + y * py + z * pz) / r) ** 2
    elif form == "paper":
        H = (
            -(1 + r_g / r) * pt**2 / 2
            + ((1 - r_g * x**2 / r**3) * px**2 + (1 - r_g * y**2 / r**3) * py**2 + (1 - r_g * z**2 / r**3) * pz**2) / 2
            - r_g * pt / r**2 * (x * px + y * py + z * pz)
            - r_g / r**3 * (x * y * px * py + x * z * px * pz + y * z * py * pz)
        )
    else:
        raise InputError(f"form must be 'paper' or 'compact', got {form!r}")
    return Hamiltonian(H, [x, y, z, t], [px, py, pz, pt], params={r_g: rg}, name="schwarzschild")


def kerr_schild(M: float = 1.0, a: float = 0.9) -> Hamiltonian:
    """Kerr in Cartesian Kerr-Schild coordinates, q = (x, y, z, t), outgoing form
    (regular on the past horizon, like eq. 11; at a = 0 it is eq. 11 with
    r_g = 2M), spin along +z: the hole turns counter-clockwise seen from +z.

    H = 1/2 g^{mu nu} p_mu p_nu with g^{mu nu} = eta^{mu nu} - f l^mu l^nu,
    f = 2 M r^3 / (r^4 + a^2 z^2), l^mu = ((r x - a y)/(r^2 + a^2),
    (r y + a x)/(r^2 + a^2), z/r, 1), and r the Kerr-Schild radius
    (`symgen.model.implicit.KerrSchildR`, its derivatives by implicit
    differentiation). Written as
    1/2 (|p|^2 - p_t^2) - M r / (r^4 + a^2 z^2) (r l.p)^2, whose r l.p has
    no division by r."""
    x, y, z, t = sp.symbols("x y z t")
    px, py, pz, pt = sp.symbols("p_x p_y p_z p_t")
    m, s = sp.symbols("M a")
    r = KerrSchildR(x, y, z, s)
    r_lp = r * pt + r * (r * (x * px + y * py) + s * (x * py - y * px)) / (r**2 + s**2) + z * pz
    H = (px**2 + py**2 + pz**2 - pt**2) / 2 - m * r / (r**4 + s**2 * z**2) * r_lp**2
    return Hamiltonian(H, [x, y, z, t], [px, py, pz, pt], params={m: M, s: a}, name="kerr_schild")


def nbody(masses: Sequence[float] = (1.0, 1.0, 1.0), G: float = 1.0) -> Hamiltonian:
    """Newtonian N bodies in 3 dimensions, Cartesian (inertial, e.g. barycentric)
    coordinates: q = (x_0, y_0, z_0, x_1, ...), p the momenta,

        H = sum_i |p_i|^2 / (2 m_i) - sum_{i<j} G m_i m_j / |q_i - q_j|.

    The masses m_0, m_1, ... and G are runtime parameters. Its pair sum is a
    family of repeated terms: symgen generates it as a loop (docs/codegen.md)."""
    n = len(masses)
    if n < 2:
        raise InputError(f"nbody needs at least 2 masses, got {n}")
    q = sp.symbols(f"x0:{n}, y0:{n}, z0:{n}")
    p = sp.symbols(f"px0:{n}, py0:{n}, pz0:{n}")
    q = [q[k * n + i] for i in range(n) for k in range(3)]  # x0 y0 z0 x1 ...
    p = [p[k * n + i] for i in range(n) for k in range(3)]
    m = sp.symbols(f"m0:{n}")
    g = sp.Symbol("G")
    kinetic = [p[3 * i + k] ** 2 / (2 * m[i]) for i in range(n) for k in range(3)]
    pairs = [
        -g * m[i] * m[j] / sp.sqrt(sp.Add(*[(q[3 * i + k] - q[3 * j + k]) ** 2 for k in range(3)]))
        for i in range(n)
        for j in range(i + 1, n)
    ]
    params = {**{m[i]: float(v) for i, v in enumerate(masses)}, g: float(G)}
    return Hamiltonian(sp.Add(*kinetic, *pairs), q, p, params=params, name=f"nbody{n}")


def mirage(a: float = 0.85, b: float = 0.3, c: float = 0.03) -> Hamiltonian:
    """Paper eq. 12-13: H = 1/2 n(x,y,z) |p|^2, n = a - b z^3 + c cos(3 pi x).
    b is the temperature term: the larger b, the stronger the mirage."""
    x, y, z, px, py, pz = sp.symbols("x y z p_x p_y p_z")
    A, B, C = sp.symbols("a b c")
    n = A - B * z**3 + C * sp.cos(3 * sp.pi * x)
    return Hamiltonian(
        n * (px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz], params={A: a, B: b, C: c}, name="mirage"
    )


def fisheye(radius: float = 1.0) -> Hamiltonian:
    """Maxwell's fish-eye lens n(r) = 1/(1 + r^2/R^2): H = |p|^2 / (2 n^2).
    Every ray is a circle."""
    x, y, z, px, py, pz = sp.symbols("x y z p_x p_y p_z")
    R = sp.Symbol("R")
    m = (1 + (x**2 + y**2 + z**2) / R**2) ** 2
    return Hamiltonian(m * (px**2 + py**2 + pz**2) / 2, [x, y, z], [px, py, pz], params={R: radius}, name="fisheye")


BUILTIN = {
    f.__name__: f
    for f in (
        harmonic,
        kepler,
        pendulum,
        henon_heiles,
        nonseparable_product,
        optical,
        schwarzschild,
        kerr_schild,
        nbody,
        mirage,
        fisheye,
    )
}
