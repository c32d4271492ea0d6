"""A thin equatorial accretion disk around a Kerr hole: where rays meet it, the
redshift of its emitters and the light they send.

Geometry: the annulus z = 0, r_in < r < r_out (r the Kerr-Schild radius): the
plane z = 0 with the mask (r - r_in)(r_out - r) > 0, so a ray that crosses the
plane inside r_in or beyond r_out goes on.

Emitters move on circular equatorial geodesics (prograde or retrograde), and
for a photon the disk sends to the camera

    g = nu_obs / nu_em = (p.u)_obs / (p.u)_em = u^t_obs / (u^t_em (1 + Omega l_z))

(l_z = x p_y - y p_x of the traced ray, p_t = +1; the observer at rest at the
camera). The observed bolometric intensity is I_obs = g^4 I_em (I_nu / nu^3 is
invariant; integrated over frequency this gives g^4; at a fixed observed
frequency it is I_nu,obs = g^3 I_nu,em(nu_obs / g)). I_em is the Novikov-Thorne
flux (`kerr.novikov_thorne_flux`, zero at the ISCO) or a power law r^-q.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from symgen.errors import InputError
from symgen.tracing import kerr


@dataclass(frozen=True)
class ThinDisk:
    """inner: "isco" (of the disk's sense of rotation at the scene's spin) or a
    radius; outer: a radius; prograde: orbiting with the hole; emissivity:
    "novikov-thorne" or a power law index q (I_em proportional to r^-q);
    opaque: True, rays end on the disk (they see its nearer face); False, an
    optically thin disk: every crossing adds g^4 I_em and the ray goes on."""

    inner: object = "isco"
    outer: float = 20.0
    prograde: bool = True
    emissivity: object = "novikov-thorne"
    opaque: bool = True

    def __post_init__(self):
        if self.inner != "isco" and not (
            isinstance(self.inner, numbers.Real)
            and not isinstance(self.inner, bool)
            and math.isfinite(self.inner)
            and self.inner > 0
        ):
            raise InputError(f"disk inner must be 'isco' or a radius > 0, got {self.inner!r}")
        if not (
            isinstance(self.outer, numbers.Real)
            and not isinstance(self.outer, bool)
            and math.isfinite(self.outer)
            and self.outer > 0
        ):
            raise InputError(f"disk outer must be a radius > 0, got {self.outer!r}")
        for name in ("prograde", "opaque"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"disk {name} must be True or False, got {getattr(self, name)!r}")
        e = self.emissivity
        if e != "novikov-thorne" and not (isinstance(e, numbers.Real) and not isinstance(e, bool) and math.isfinite(e)):
            raise InputError(f"disk emissivity must be 'novikov-thorne' or a power-law index, got {e!r}")

    def radii(self, M, a):
        """(r_in, r_out) at the given mass and spin; InputError if the disk is empty
        or reaches inside the photon orbit (no circular orbits there)."""
        r_in = kerr.isco(M, a, self.prograde) if self.inner == "isco" else float(self.inner)
        r_out = float(self.outer)
        if not r_out > r_in:
            raise InputError(f"disk outer radius {r_out} must exceed its inner radius {r_in:.6g}")
        r_ph = kerr.photon_orbit(M, a, self.prograde)
        if not r_in > r_ph:
            raise InputError(
                f"disk inner radius {r_in:.6g} is inside the photon orbit r = {r_ph:.6g}, where no emitter can orbit"
            )
        return r_in, r_out

    def mask(self, r, r_in, r_out):
        """> 0 on the annulus r_in < r < r_out (sympy or numbers)."""
        return (r - r_in) * (r_out - r)

    def emitted(self, r, M, a):
        """I_em at radii r (arbitrary units: mdot = 1 for Novikov-Thorne)."""
        r = np.asarray(r, dtype=float)
        if self.emissivity == "novikov-thorne":
            return kerr.novikov_thorne_flux(r, M, a, prograde=self.prograde)
        return r ** (-float(self.emissivity))

    def peak(self, M, a):
        """The largest I_em on the disk (the colour scale's reference)."""
        r_in, r_out = self.radii(M, a)
        r = np.geomspace(r_in, r_out, 4001)
        return float(np.max(self.emitted(r, M, a)))

    def observe(self, q, p, M, a, observer_ut):
        """Per hit at traced states (q, p): {"hit_radius", "redshift", "intensity"}:
        r, g and I_obs = g^4 I_em."""
        q = np.atleast_2d(q)
        p = np.atleast_2d(p)
        r = kerr.radius(q[:, 0], q[:, 1], q[:, 2], a)
        lz = q[:, 0] * p[:, 1] - q[:, 1] * p[:, 0]
        g = kerr.redshift(r, lz, M, a, observer_ut=observer_ut, prograde=self.prograde)
        return {"hit_radius": r, "redshift": g, "intensity": g**4 * self.emitted(r, M, a)}


def colour(intensity, reference, decades=3.0):
    """Linear RGB of intensities on a perceptual colour map (matplotlib's inferno),
    logarithmic over `decades` below `reference` (the scenes pass 4 times the peak
    emitted flux: Doppler boosting g^4 lifts the approaching side above it)."""
    import matplotlib

    x = np.log10(np.maximum(np.asarray(intensity, dtype=float), 1e-300) / reference) / decades + 1
    rgb = matplotlib.colormaps["inferno"](np.clip(x, 0, 1))[:, :3]
    from symgen.tracing.colour import srgb_to_linear

    return srgb_to_linear(rgb)  # the colour map's values are sRGB; images store linear RGB
