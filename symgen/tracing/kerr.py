"""Kerr black holes: closed-form facts used by the Kerr scene, its disk and its tests.

Coordinates are those of `symgen.models.kerr_schild`: Cartesian Kerr-Schild
(x, y, z, t), outgoing form, spin along +z (the hole turns counter-clockwise
seen from +z), mass M, spin parameter a (|a| < M; a < 0 turns the other way).
r is the Kerr-Schild radius, r^4 - (R^2 - a^2) r^2 - a^2 z^2 = 0, which is the
Boyer-Lindquist r; t and phi differ from Boyer-Lindquist's by functions of r
only, so the Killing vectors d/dt, d/dphi and the constants E = -p_t,
L = p_phi = x p_y - y p_x and Carter's Q are the same in both.

Formulas (G = c = 1):
- horizons r_+- = M +- sqrt(M^2 - a^2);
- ISCO: Bardeen, Press & Teukolsky (1972), eq. 2.21;
- circular equatorial orbits: Omega = +-sqrt(M) / (r^(3/2) +- a sqrt(M)) (BPT eq. 2.16),
  u^t = (r^(3/2) +- a sqrt(M)) / (r^(3/4) sqrt(r^(3/2) - 3 M sqrt(r) +- 2 a sqrt(M)))
  (upper sign prograde);
- spherical photon orbits and the shadow's edge: Bardeen (1973),
  xi = L/E, eta = Q/E^2 as functions of the orbit's radius;
- Novikov-Thorne flux: Page & Thorne (1974), in the closed form of their eq. 15n.
"""

from __future__ import annotations

import numpy as np

from symgen.errors import InputError


def check_spin(M, a):
    """(M, a) as floats, or InputError: M > 0 finite, |a| < M."""
    try:
        M, a = float(M), float(a)
    except (TypeError, ValueError):
        raise InputError(f"M and a must be numbers, got M={M!r}, a={a!r}") from None
    if not (np.isfinite(M) and M > 0):
        raise InputError(f"M must be finite and > 0, got {M}")
    if not (np.isfinite(a) and abs(a) < M):
        raise InputError(
            f"a must satisfy |a| < M = {M} (the extremal hole a = M has no step control "
            f"that crosses its horizon), got {a}"
        )
    return M, a


def radius(x, y, z, a):
    """Kerr-Schild r at points (numpy), the root r >= 0 of r^4 - (R^2 - a^2) r^2 - a^2 z^2."""
    w = x * x + y * y + z * z - a * a
    return np.sqrt((w + np.sqrt(w * w + 4 * a * a * z * z)) / 2)


def horizon(M, a, inner=False):
    """Outer (or inner) horizon radius r_+ = M + sqrt(M^2 - a^2) (r_- with inner=True)."""
    return M - np.sqrt(M * M - a * a) if inner else M + np.sqrt(M * M - a * a)


def metric(q, M, a):
    """Covariant metric g_{mu nu}, shape (N, 4, 4), at points q (N, 4) = (x, y, z, t):
    g = eta + f l l with l_mu = ((r x - a y)/(r^2 + a^2), (r y + a x)/(r^2 + a^2), z/r, -1)."""
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    r = radius(x, y, z, a)
    f = 2 * M * r**3 / (r**4 + a * a * z * z)
    s = r * r + a * a
    l = np.stack([(r * x - a * y) / s, (r * y + a * x) / s, z / r, -np.ones_like(r)], axis=1)
    return np.diag([1.0, 1.0, 1.0, -1.0])[None] + f[:, None, None] * l[:, :, None] * l[:, None, :]


def hamiltonian(q, p, M, a, p_t=1.0):
    """H = 1/2 g^{mu nu} p_mu p_nu of `symgen.models.kerr_schild` at states q = (x, y, z),
    p = (p_x, p_y, p_z) (N, 3) with the given p_t, written as that model writes it:
    1/2 (|p|^2 - p_t^2) - M r / (r^4 + a^2 z^2) (r l.p)^2 (a light ray has H = 0)."""
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    r = radius(x, y, z, a)
    r_lp = r * p_t + r * (r * (x * px + y * py) + a * (x * py - y * px)) / (r * r + a * a) + z * pz
    return (px * px + py * py + pz * pz - p_t * p_t) / 2 - M * r / (r**4 + a * a * z * z) * r_lp * r_lp


def isco(M, a, prograde=True):
    """Radius of the innermost stable circular orbit (Bardeen, Press & Teukolsky 1972).
    prograde: orbiting with the hole's rotation (for a < 0 that is clockwise seen from +z)."""
    s = abs(a) / M
    z1 = 1 + np.cbrt(1 - s * s) * (np.cbrt(1 + s) + np.cbrt(1 - s))
    z2 = np.sqrt(3 * s * s + z1 * z1)
    return M * (3 + z2 + (-1 if prograde else 1) * np.sqrt((3 - z1) * (3 + z1 + 2 * z2)))


def photon_orbit(M, a, prograde=True):
    """Radius of the circular equatorial photon orbit, 2M (1 + cos(2/3 acos(-+|a|/M)))."""
    return 2 * M * (1 + np.cos(2 / 3 * np.arccos((-1 if prograde else 1) * abs(a) / M)))


def circular_orbit(r, M, a, prograde=True):
    """(Omega, u^t) of the circular equatorial geodesic at radius r: angular velocity
    d phi / dt (> 0 counter-clockwise seen from +z) and u^t, with u = u^t (d_t + Omega d_phi).
    Timelike only for r beyond the photon orbit; NaN inside it."""
    r = np.asarray(r, dtype=float)
    sgn = 1.0 if prograde else -1.0
    s = np.sign(a) if a != 0 else 1.0  # the hole's sense of rotation
    sq = np.sqrt(M)
    with np.errstate(invalid="ignore", divide="ignore"):
        om = sgn * s * sq / (r**1.5 + sgn * abs(a) * sq)
        den = r**0.75 * np.sqrt(r**1.5 - 3 * M * np.sqrt(r) + sgn * 2 * abs(a) * sq)
        ut = (r**1.5 + sgn * abs(a) * sq) / den
    return om, ut


def static_ut(q, M, a):
    """u^t of an observer at rest in these coordinates, 1/sqrt(-g_tt) (outside the ergosphere)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    full = np.zeros((q.shape[0], 4))
    full[:, :3] = q[:, :3]
    gtt = metric(full, M, a)[:, 3, 3]
    if np.any(gtt >= 0):
        raise InputError("the observer is inside the ergosphere: no observer is at rest there")
    return 1 / np.sqrt(-gtt)


def redshift(r, lz, M, a, observer_ut=1.0, prograde=True):
    """g = nu_obs / nu_em = (p.u)_obs / (p.u)_em for a photon from an emitter on the
    circular equatorial orbit at r to a static observer (observer_ut = its u^t).
    lz: the photon's x p_y - y p_x in symgen's normalisation (traced into the past,
    p_t = +1), i.e. minus L/E of the photon."""
    om, ut = circular_orbit(r, M, a, prograde)
    return observer_ut / (ut * (1 + om * np.asarray(lz)))


def ray_constants(q, p, a):
    """(xi, eta) = (L/E, Q/E^2) of photons with Kerr-Schild state q = (x, y, z),
    p = (p_x, p_y, p_z) traced into the past with p_t = +1 (E = 1, L = -(x p_y - y p_x))."""
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    r = radius(x, y, z, a)
    cos = z / r
    sin2 = 1 - cos * cos
    sin = np.sqrt(sin2)
    lz = x * p[:, 1] - y * p[:, 0]
    # p_theta: d/dtheta at fixed r, phi is x cot(theta) d_x + y cot(theta) d_y - r sin(theta) d_z
    pth = cos / sin * (x * p[:, 0] + y * p[:, 1]) - r * sin * p[:, 2]
    return -lz, pth**2 + cos * cos * (lz * lz / sin2 - a * a)


def bardeen_constants(r, M, a):
    """(xi, eta) of the spherical photon orbit at radius r (Bardeen 1973), a != 0."""
    xi = (r * r * (3 * M - r) - a * a * (r + M)) / (a * (r - M))
    eta = r**3 * (4 * a * a * M - r * (r - 3 * M) ** 2) / (a * a * (r - M) ** 2)
    return xi, eta


def screen(xi, eta, a, inclination):
    """Celestial coordinates (alpha, |beta|) of a distant observer at the given
    inclination (rad, from +z) for photons with constants (xi, eta)."""
    alpha = -xi / np.sin(inclination)
    beta2 = eta + a * a * np.cos(inclination) ** 2 - xi * xi / np.tan(inclination) ** 2
    return alpha, np.sqrt(np.maximum(beta2, 0))


def shadow_edge_error(xi, eta, M, a, inclination):
    """Relative difference between the screen radius of photons with constants
    (xi, eta) and the radius of Bardeen's critical curve in the same screen
    direction (upper half, beta >= 0). At a = 0 the curve is xi^2 + eta = 27 M^2."""
    alpha, beta = screen(xi, eta, a, inclination)
    if a == 0:
        return np.sqrt(xi * xi + eta) / np.sqrt(27 * M * M) - 1
    target = np.arctan2(beta, alpha)
    lo = np.full(target.shape, photon_orbit(M, a, a > 0))
    hi = np.full(target.shape, photon_orbit(M, a, a < 0))

    def curve(r):
        u, v = screen(*bardeen_constants(r, M, a), a, inclination)
        return np.arctan2(v, u), np.hypot(u, v)

    # along the curve from lo to hi the screen angle falls monotonically from pi to 0
    for _ in range(200):
        mid = (lo + hi) / 2
        above = curve(mid)[0] > target
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return np.hypot(alpha, beta) / curve((lo + hi) / 2)[1] - 1


def novikov_thorne_flux(r, M, a, mdot=1.0, prograde=True):
    """Flux emitted per unit area from one face of a Novikov-Thorne disk at radius r
    (Page & Thorne 1974, eq. 15n), in units G = c = 1 with accretion rate mdot:

        F = 3 mdot / (8 pi M^2) / (x^4 (x^3 - 3 x + 2 s)) [x - x0 - 3/2 s ln(x/x0) - sum_i ...]

    x = sqrt(r/M), x0 = sqrt(r_isco/M), s = a/M (negative for retrograde disks).
    Zero at the ISCO and inside it; F -> 3 M mdot / (8 pi r^3) far out."""
    r = np.asarray(r, dtype=float)
    s = (1.0 if prograde else -1.0) * abs(a) / M
    x = np.sqrt(r / M)
    x0 = np.sqrt(isco(M, a, prograde) / M)
    roots = [
        2 * np.cos((np.arccos(s) - np.pi) / 3),
        2 * np.cos((np.arccos(s) + np.pi) / 3),
        -2 * np.cos(np.arccos(s) / 3),
    ]
    with np.errstate(invalid="ignore", divide="ignore"):
        bracket = x - x0 - 1.5 * s * np.log(x / x0)
        for i, xi in enumerate(roots):
            xj, xk = [roots[k] for k in range(3) if k != i]
            bracket = bracket - 3 * (xi - s) ** 2 / (xi * (xi - xj) * (xi - xk)) * np.log((x - xi) / (x0 - xi))
        f = 3 * mdot / (8 * np.pi * M * M) * bracket / (x**4 * (x**3 - 3 * x + 2 * s))
    return np.where(x > x0, f, 0.0)
