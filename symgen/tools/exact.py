"""Exact / high-accuracy reference solutions for tests and benchmarks.

Everything here is independent of the generated integrators: closed forms
(harmonic oscillator, Kepler, pendulum, Maxwell fish-eye) or quadratures done
with mpmath at raised precision (Schwarzschild light rays).  Results are plain
floats / numpy arrays.

Conventions
-----------
* harmonic:      H = p^2/2 + omega^2 q^2/2
* Kepler (2-D):  H = |p|^2/2 - mu/|q|
* pendulum:      H = p^2/2 - cos(q)          (librating: H < 1)
* Schwarzschild: rg = 2M, u = 1/r, (du/dphi)^2 = 1/b^2 - u^2 + rg u^3
* fish-eye:      n(r) = n0 / (1 + (r/R)^2)
"""

from __future__ import annotations

import math

import mpmath
import numpy as np

__all__ = [
    "harmonic",
    "kepler_initial",
    "kepler_state",
    "solve_kepler",
    "pendulum_initial",
    "pendulum_period",
    "pendulum_state",
    "critical_impact_parameter",
    "schwarzschild_captured",
    "schwarzschild_periapsis",
    "schwarzschild_deflection",
    "schwarzschild_sweep",
    "fisheye_circle",
    "fisheye_distance_to_circle",
]

# Working precision for the mpmath parts.  30 digits leaves ~14 digits of
# headroom over float64, enough for k -> 1 pendulums and b -> b_c rays.
_DPS = 30


# --------------------------------------------------------------------------
# input validation helpers
# --------------------------------------------------------------------------


def _finite_array(x, name):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return a


def _finite_scalar(x, name):
    a = _finite_array(x, name)
    if a.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got shape {a.shape}")
    return float(a)


def _positive_scalar(x, name):
    v = _finite_scalar(x, name)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    return v


def _vector(x, name, n):
    a = _finite_array(x, name)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def _times(t):
    """Scalar or 1-D array of finite times; returns (1-D array, was_scalar)."""
    a = _finite_array(t, "t")
    if a.ndim > 1:
        raise ValueError(f"t must be a scalar or 1-D array, got shape {a.shape}")
    return np.atleast_1d(a), a.ndim == 0


# --------------------------------------------------------------------------
# 1. harmonic oscillator
# --------------------------------------------------------------------------


def harmonic(q0, p0, t, omega=1.0):
    """Exact flow of H = p^2/2 + omega^2 q^2/2, componentwise, broadcasting.

    omega = 0 is allowed (free particle): sin(w t)/w is written as
    t*sinc(w t/pi), which has the right limit.
    """
    q0 = _finite_array(q0, "q0")
    p0 = _finite_array(p0, "p0")
    t = _finite_array(t, "t")
    w = _finite_array(omega, "omega")
    if np.any(w < 0):
        raise ValueError(f"omega must be >= 0, got {omega!r}")
    try:
        np.broadcast_shapes(q0.shape, p0.shape, t.shape, w.shape)
    except ValueError:
        raise ValueError(
            f"shapes do not broadcast: q0 {q0.shape}, p0 {p0.shape}, t {t.shape}, omega {w.shape}"
        ) from None
    c = np.cos(w * t)
    s = np.sin(w * t)
    s_over_w = t * np.sinc(w * t / np.pi)  # = sin(w t)/w, finite at w = 0
    q = q0 * c + p0 * s_over_w
    p = -w * q0 * s + p0 * c
    return q, p


# --------------------------------------------------------------------------
# 2. Kepler problem
# --------------------------------------------------------------------------


def kepler_initial(e, mu=1.0):
    """Pericentre start of the orbit with eccentricity e and semi-major axis 1.

    q0 = (1-e, 0), p0 = (0, sqrt(mu (1+e)/(1-e))); period 2 pi / sqrt(mu),
    energy -mu/2.
    """
    e = _finite_scalar(e, "e")
    mu = _positive_scalar(mu, "mu")
    if not 0.0 <= e < 1.0:
        raise ValueError(f"eccentricity must satisfy 0 <= e < 1, got {e}")
    q0 = np.array([1.0 - e, 0.0])
    p0 = np.array([0.0, math.sqrt(mu * (1.0 + e) / (1.0 - e))])
    return q0, p0


def solve_kepler(M, e, max_iter=100):
    """Solve E - e sin E = M for E (vectorised Newton), 0 <= e < 1.

    M is first reduced to [-pi, pi]; by odd symmetry we solve for |M| in
    [0, pi] where f(E) = E - e sin E - M is increasing and convex.  The start
    E = min(M + e, pi) lies right of the root (the root obeys E <= M + e), so
    Newton converges monotonically for every e < 1 — no overshoot even at
    e = 0.999, where f'(0) = 1 - e is tiny.
    """
    M = _finite_array(M, "M")
    e = _finite_scalar(e, "e")
    if not 0.0 <= e < 1.0:
        raise ValueError(f"eccentricity must satisfy 0 <= e < 1, got {e}")
    turns = np.round(M / (2 * np.pi))
    Mr = M - 2 * np.pi * turns  # in [-pi, pi]
    sign = np.where(Mr < 0, -1.0, 1.0)
    Ma = np.abs(Mr)
    E = np.minimum(Ma + e, np.pi)
    # Newton converges quadratically, so once every step is below 1e-10 two
    # more steps reach machine precision (a fixed "step < eps" test can
    # fail forever on rounding-level jitter).
    polish = 2
    for _ in range(max_iter):
        dE = (E - e * np.sin(E) - Ma) / (1.0 - e * np.cos(E))
        E = E - dE
        if np.all(np.abs(dE) <= 1e-10):
            if polish == 0:
                break
            polish -= 1
    else:
        raise RuntimeError(f"Kepler solver did not converge (e={e})")
    # Convergence check on the residual.  Near E = 0 with e -> 1 the
    # equation is ill-conditioned in E, but the residual must still be tiny.
    resid = np.abs(E - e * np.sin(E) - Ma)
    if np.any(resid > 1e-14 * (1.0 + Ma)):
        raise RuntimeError(f"Kepler solver residual {resid.max():.3e} too large (e={e})")
    return sign * E + 2 * np.pi * turns


def kepler_state(q0, p0, t, mu=1.0):
    """Exact state at time(s) t of H = |p|^2/2 - mu/|q| from a bound (q0, p0).

    Uses Lagrange's f and g functions written in the eccentric anomaly
    difference dE = E - E0.  They only need e*cos(E0) and e*sin(E0), so the
    circular limit e -> 0 (undefined pericentre direction) is harmless.
    Returns arrays of shape (2,) for scalar t, (len(t), 2) for 1-D t.
    """
    q0 = _vector(q0, "q0", 2)
    p0 = _vector(p0, "p0", 2)
    mu = _positive_scalar(mu, "mu")
    t, scalar = _times(t)

    # Orbital elements in extended precision: at high e the energy
    # |p|^2/2 - mu/r is a cancellation of two large terms, and its rounding
    # error would become a period error that grows with t.
    with mpmath.workdps(_DPS):
        x, y = (mpmath.mpf(v) for v in q0)
        px, py = (mpmath.mpf(v) for v in p0)
        mu_ = mpmath.mpf(mu)
        r0 = mpmath.sqrt(x * x + y * y)
        if r0 == 0:
            raise ValueError("q0 must not be the origin (singularity)")
        h = x * py - y * px  # angular momentum
        energy = (px * px + py * py) / 2 - mu_ / r0
        if not energy < 0:
            raise ValueError(f"orbit is not bound: energy {float(energy)} >= 0")
        if h == 0:
            raise ValueError("zero angular momentum: radial (collision) orbit")
        a = -mu_ / (2 * energy)  # semi-major axis
        n = mpmath.sqrt(mu_ / a**3)  # mean motion
        ecosE0 = 1 - r0 / a
        esinE0 = (x * px + y * py) / mpmath.sqrt(mu_ * a)  # r dr/dt / sqrt(mu a)
        e = mpmath.sqrt(ecosE0**2 + esinE0**2)
        if not e < 1:
            raise ValueError(f"eccentricity {float(e)} >= 1 (orbit too close to radial)")
        E0 = mpmath.atan2(esinE0, ecosE0)
        M0 = float(E0 - esinE0)
        period = float(2 * mpmath.pi / n)
        sqrt_mu_a = float(mpmath.sqrt(mu_ * a))
        a, n, r0, e, E0 = float(a), float(n), float(r0), float(e), float(E0)

    # Reduce t by whole periods first (the flow is exactly periodic) so the
    # f, g formulas below never see large dE with cancelling terms.
    tr = t - period * np.round(t / period)
    E = solve_kepler(M0 + n * tr, e)
    dE = E - E0
    s = np.sin(dE)
    omc = 2.0 * np.sin(0.5 * dE) ** 2  # 1 - cos(dE) without cancellation
    r = a * (1.0 - e * np.cos(E))

    f = 1.0 - (a / r0) * omc
    g = tr + (s - dE) / n
    fdot = -sqrt_mu_a * s / (r * r0)
    gdot = 1.0 - (a / r) * omc

    q = f[:, None] * q0 + g[:, None] * p0
    p = fdot[:, None] * q0 + gdot[:, None] * p0
    if scalar:
        return q[0], p[0]
    return q, p


# --------------------------------------------------------------------------
# 3. pendulum
# --------------------------------------------------------------------------


def _check_modulus(k):
    k = _finite_scalar(k, "k")
    if not 0.0 <= k < 1.0:
        raise ValueError(f"modulus k must satisfy 0 <= k < 1 (libration), got {k}")
    return k


def pendulum_initial(k):
    """Start at the bottom, q0 = 0, p0 = 2k: energy 2k^2 - 1, amplitude 2 asin k."""
    k = _check_modulus(k)
    return 0.0, 2.0 * k


def pendulum_period(k):
    """Period 4 K(k).  mpmath.ellipk takes the PARAMETER m = k^2."""
    k = _check_modulus(k)
    with mpmath.workdps(_DPS):
        kk = mpmath.mpf(k)
        return float(4 * mpmath.ellipk(kk * kk))


def pendulum_state(q0, p0, t):
    """Exact state of H = p^2/2 - cos(q) in the librating regime (H < 1).

    With k = sin(amplitude/2) and u = t + u0:
        sin(q/2) = k sn(u|k^2),  cos(q/2) = dn(u|k^2),  p = 2k cn(u|k^2).
    q = 2 atan2(k sn, dn) stays well conditioned near the turning points,
    where 2 asin(k sn) would lose digits as k -> 1.
    Returns floats for scalar t, arrays of shape (len(t),) for 1-D t.
    """
    q0 = _finite_scalar(q0, "q0")
    p0 = _finite_scalar(p0, "p0")
    t, scalar = _times(t)

    # librate about the nearest 2 pi j; shift back at the end
    shift = 2.0 * math.pi * round(q0 / (2.0 * math.pi))
    with mpmath.workdps(_DPS):
        qr = mpmath.mpf(q0) - mpmath.mpf(shift)
        # k^2 = (1 + H)/2 = sin^2(q0/2) + p0^2/4
        s0 = mpmath.sin(qr / 2)
        c0 = mpmath.mpf(p0) / 2
        m = s0 * s0 + c0 * c0
        if not m < 1:
            raise ValueError(f"not librating: energy {p0 * p0 / 2 - math.cos(q0)} >= 1")
        if m == 0:  # resting at the bottom
            qs = np.full(t.shape, q0)
            ps = np.zeros(t.shape)
            return (qs[0], ps[0]) if scalar else (qs, ps)
        k = mpmath.sqrt(m)
        # am(u0) = phi0 with sn = sin phi0 = s0/k, cn = cos phi0 = c0/k;
        # ellipf handles any real phi (quasi-periodic continuation).
        phi0 = mpmath.atan2(s0, c0)
        u0 = mpmath.ellipf(phi0, m)
        K4 = 4 * mpmath.ellipk(m)
        qs = np.empty(t.shape)
        ps = np.empty(t.shape)
        for i, ti in enumerate(t):
            u = mpmath.fmod(mpmath.mpf(ti) + u0, K4)  # reduce: sn, cn, dn 4K-periodic
            sn = mpmath.ellipfun("sn", u, m=m)
            cn = mpmath.ellipfun("cn", u, m=m)
            dn = mpmath.ellipfun("dn", u, m=m)
            qs[i] = float(2 * mpmath.atan2(k * sn, dn)) + shift
            ps[i] = float(2 * k * cn)
    if scalar:
        return qs[0], ps[0]
    return qs, ps


# --------------------------------------------------------------------------
# 4. Schwarzschild light rays
# --------------------------------------------------------------------------


def _rg(rg):
    rg = _finite_scalar(rg, "rg")
    if rg < 0.0:
        raise ValueError(f"rg must be >= 0, got {rg}")
    return rg


def _impact(b):
    b = _finite_array(b, "b")
    if np.any(b <= 0):
        raise ValueError(f"impact parameter b must be > 0, got {b}")
    return b


def critical_impact_parameter(rg):
    """b_c = 3 sqrt(3)/2 rg: rays with b < b_c fall into the hole."""
    return 1.5 * math.sqrt(3.0) * _rg(rg)


def schwarzschild_captured(b, rg):
    """Boolean array: True where the ray from infinity is captured (b < b_c)."""
    return _impact(b) < critical_impact_parameter(rg)


def _periapsis_mp(b, rg):
    """Periapsis radius (mpf) as the largest root of r^3 - b^2 r + b^2 rg = 0.

    Trigonometric solution of the depressed cubic:
        r_p = (2b/sqrt 3) cos(arccos(-b_c/b)/3),
    giving r_p = b for rg = 0 and r_p = 1.5 rg at b = b_c.
    """
    b = mpmath.mpf(b)
    bc = 3 * mpmath.sqrt(3) / 2 * mpmath.mpf(rg)
    return 2 * b / mpmath.sqrt(3) * mpmath.cos(mpmath.acos(-bc / b) / 3)


def _check_not_captured(b, rg):
    bc = critical_impact_parameter(rg)
    if np.any(b <= bc):
        raise ValueError(
            f"b must exceed the critical impact parameter b_c = {bc} "
            f"(ray is captured or orbits the photon sphere), got {b}"
        )


def schwarzschild_periapsis(b, rg):
    """Periapsis radius r_p(b) of a ray with impact parameter b > b_c."""
    rg = _rg(rg)
    b = _impact(b)
    _check_not_captured(b, rg)
    with mpmath.workdps(_DPS):
        out = np.vectorize(lambda bi: float(_periapsis_mp(bi, rg)))(b)
    return out[()]


def _half_sweep_mp(b, rg, r):
    """phi swept from radius r (>= r_p; may be inf) to periapsis, as mpf.

    With u0 = 1/r_p and P(u) = 1/b^2 - u^2 + rg u^3 = (u0 - u) G(u),
        G(u) = (u + u0) - rg (u^2 + u u0 + u0^2),
    the substitution u = u0 (1 - s^2) removes the 1/sqrt turning-point
    singularity:  int_{1/r}^{u0} du/sqrt(P) = int_0^{s1} 2 sqrt(u0)/sqrt(G) ds,
    s1 = sqrt(1 - 1/(r u0)).  Near b_c, G(u0) -> 0 and the integrand peaks
    at s = 0; tanh-sinh quadrature clusters nodes there, and the extra split
    point keeps the peak resolved.
    """
    rg = mpmath.mpf(rg)
    u0 = 1 / _periapsis_mp(b, rg)
    # max(0, .): r may undershoot r_p by rounding (callers pass r_p itself)
    s1 = mpmath.sqrt(max(0, 1 - (0 if r == math.inf else 1 / (mpmath.mpf(r) * u0))))
    if s1 == 0:
        return mpmath.mpf(0)

    def integrand(s):
        u = u0 * (1 - s * s)
        return 2 * mpmath.sqrt(u0) / mpmath.sqrt((u + u0) - rg * (u * u + u * u0 + u0 * u0))

    g0 = (2 - 3 * rg * u0) * u0  # G(u0): small near the photon sphere
    w = mpmath.sqrt(g0 / (2 * u0))  # width of the peak in s
    pts = [0, s1] if w >= s1 / 4 else [0, w, s1]
    return mpmath.quad(integrand, pts)


def schwarzschild_deflection(b, rg):
    """Total deflection 2 int_0^{u0} du/sqrt(1/b^2 - u^2 + rg u^3) - pi.

    Weak field: 2 rg/b + (15 pi/16)(rg/b)^2 + ...; diverges like
    -log(b/b_c - 1) as b -> b_c.  Raises ValueError for b <= b_c.
    """
    rg = _rg(rg)
    b = _impact(b)
    _check_not_captured(b, rg)
    with mpmath.workdps(_DPS):
        out = np.vectorize(lambda bi: float(2 * _half_sweep_mp(bi, rg, math.inf) - mpmath.pi))(b)
    return out[()]


def schwarzschild_sweep(b, rg, r_start, r_end):
    """Azimuth swept by a ray going in from r_start, through periapsis, out to r_end.

    r_start, r_end must be >= the periapsis radius (math.inf allowed).  For
    rg = 0 this is pi - asin(b/r_start) - asin(b/r_end); for r_start, r_end
    -> inf it tends to deflection + pi.  The angle between the start and end
    position vectors is this value mod 2 pi.  Raises ValueError for b <= b_c.
    """
    rg = _rg(rg)
    b = _impact(b)
    _check_not_captured(b, rg)
    rs = np.asarray(r_start, dtype=float)
    re = np.asarray(r_end, dtype=float)
    if np.any(np.isnan(rs)) or np.any(np.isnan(re)) or np.any(rs <= 0) or np.any(re <= 0):
        raise ValueError("r_start and r_end must be positive (inf allowed)")
    try:
        b, rs, re = np.broadcast_arrays(b, rs, re)
    except ValueError:
        raise ValueError("b, r_start, r_end do not broadcast") from None
    rp = schwarzschild_periapsis(b, rg)
    # allow rounding-level undershoot so callers can pass r = r_p itself
    if np.any(rs < rp * (1 - 1e-14)) or np.any(re < rp * (1 - 1e-14)):
        raise ValueError(f"r_start and r_end must be >= periapsis radius {rp}, got {rs}, {re}")

    def one(bi, r0, r1):
        return float(_half_sweep_mp(bi, rg, r0) + _half_sweep_mp(bi, rg, r1))

    with mpmath.workdps(_DPS):
        out = np.vectorize(one)(b, rs, re)
    return out[()]


# --------------------------------------------------------------------------
# 5. Maxwell's fish-eye
# --------------------------------------------------------------------------


def fisheye_circle(x0, d, R):
    """Ray circle of the fish-eye n = n0/(1 + (r/R)^2) through x0 with tangent d.

    The circle lies in the plane through the origin spanned by x0 and d, and
    passes through the conjugate point x* = -R^2 x0/|x0|^2.  Its centre is
    x0 + rho*nu with nu the in-plane unit normal to d pointing towards x*;
    |c - x*| = rho gives rho = |x* - x0|^2 / (2 nu.(x* - x0)).
    Returns (centre (3,), radius, unit normal (3,)); the normal is
    (x0 x d)/|x0 x d|, so the ray runs counter-clockwise about it.

    Raises ValueError if x0 = 0 or d is parallel to x0: the ray then passes
    through the origin and is a straight line (a circle of infinite radius).
    """
    x0 = _vector(x0, "x0", 3)
    d = _vector(d, "d", 3)
    R = _positive_scalar(R, "R")
    nd = np.linalg.norm(d)
    if nd == 0.0:
        raise ValueError("direction d must be non-zero")
    d = d / nd
    r2 = x0 @ x0
    cross = np.cross(x0, d)
    if r2 == 0.0 or np.linalg.norm(cross) <= 1e-12 * math.sqrt(r2):
        raise ValueError(
            "x0 is the origin or d is parallel to x0: the ray is a straight "
            "line through the origin, not a finite circle"
        )
    normal = cross / np.linalg.norm(cross)
    w = -(R * R / r2) * x0 - x0  # from x0 to the conjugate point
    nu = w - (w @ d) * d  # in-plane, perpendicular to d
    nu /= np.linalg.norm(nu)
    rho = (w @ w) / (2.0 * (nu @ w))
    return x0 + rho * nu, float(rho), normal


def fisheye_distance_to_circle(points, centre, radius, normal):
    """Euclidean distance of each point (N, 3) (or a single (3,)) from a circle."""
    pts = _finite_array(points, "points")
    if pts.shape[-1:] != (3,) or pts.ndim > 2:
        raise ValueError(f"points must have shape (N, 3) or (3,), got {pts.shape}")
    c = _vector(centre, "centre", 3)
    rho = _positive_scalar(radius, "radius")
    n = _vector(normal, "normal", 3)
    nn = np.linalg.norm(n)
    if nn == 0.0:
        raise ValueError("normal must be non-zero")
    n = n / nn
    v = pts - c
    h = v @ n  # out-of-plane offset
    in_plane = np.linalg.norm(v - h[..., None] * n, axis=-1)
    return np.hypot(h, in_plane - rho)


def nonseparable_product_state(q0, p0, t):
    """Exact flow of H = (q^2 + 1)(p^2 + 1)/2 (symgen.models.nonseparable_product).

    With q = tan(theta/2) and c = 1/sqrt((q^2 + 1)(p^2 + 1)) = 1/sqrt(2H), a
    constant, theta and P = 2 c p satisfy d theta/d tau = P, dP/d tau = -sin theta
    in the time tau = t/c: a pendulum with energy 1 - 2c^2 < 1, always librating
    (theta stays in (-pi, pi), q finite). So q(t) = tan(theta(t/c)/2), p(t) =
    P(t/c)/(2c), with theta, P from pendulum_state."""
    c = 1.0 / math.sqrt((q0 * q0 + 1.0) * (p0 * p0 + 1.0))
    th, P = pendulum_state(2.0 * math.atan(q0), 2.0 * c * p0, np.asarray(t, dtype=float) / c)
    return np.tan(np.asarray(th) / 2.0), np.asarray(P) / (2.0 * c)


def nonseparable_product_period(q0, p0):
    """Period in t: c times the pendulum period 4 K(k), k^2 = (1 + E_pendulum)/2 = 1 - c^2."""
    c2 = 1.0 / ((q0 * q0 + 1.0) * (p0 * p0 + 1.0))
    return math.sqrt(c2) * pendulum_period(math.sqrt(1.0 - c2))
