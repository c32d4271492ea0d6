"""Skies: map ray exit directions to linear RGB colours.

A sky is a callable ``sky(directions) -> rgb``: ``directions`` has shape ``(N, 3)``
(world coordinates, z up; they are normalised here, so any non-zero vector works) and
the result is ``(N, 3)`` float64 linear RGB in ``[0, 1]``.  Rows that are zero or
non-finite give black.  ``sky.colour(directions)`` is the same call.

Longitude is ``atan2(y, x)`` (0 towards +x, +90 deg towards +y), latitude is
``asin(z)``.
"""

from __future__ import annotations

import math
import numbers
import os
import threading

import numpy as np

from symgen.tracing.colour import srgb_to_linear

_TABLES_LOCK = threading.RLock()

__all__ = ["ProceduralSky", "ImageSky", "sky_from_spec", "AXIS_COLOURS"]

# Colours marking the six axis directions (rings around them, and the meridians
# through +-x and +-y), so that one can tell directions apart in a lensed image.
AXIS_COLOURS = {
    "+x": (1.00, 0.18, 0.12),  # red
    "-x": (0.10, 0.85, 1.00),  # cyan
    "+y": (0.20, 1.00, 0.25),  # green
    "-y": (0.85, 0.30, 1.00),  # violet
    "+z": (1.00, 1.00, 1.00),  # white (north pole)
    "-z": (1.00, 0.80, 0.10),  # amber (south pole)
}
_AXES = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def _unit_directions(directions) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Flatten to (N, 3) unit vectors; also return a validity mask and the leading shape."""
    d = np.asarray(directions, dtype=np.float64)
    if d.ndim == 0 or d.shape[-1] != 3:
        raise ValueError(f"directions must have shape (N, 3), got {d.shape}")
    lead = d.shape[:-1]
    d = d.reshape(-1, 3)
    with np.errstate(invalid="ignore", over="ignore"):
        norm = np.linalg.norm(d, axis=1)
    ok = np.isfinite(norm) & (norm > 0)
    u = np.zeros_like(d)
    u[ok] = d[ok] / norm[ok, None]
    u[~ok] = (1.0, 0.0, 0.0)  # placeholder, painted black at the end
    return u, ok, lead


def _finish(rgb: np.ndarray, ok: np.ndarray, lead: tuple) -> np.ndarray:
    rgb = np.clip(rgb, 0.0, 1.0)
    rgb[~ok] = 0.0
    return rgb.reshape(lead + (3,))


def _smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class ProceduralSky:
    """Coordinate grid + stars + a faint galaxy band; deterministic and vectorised.

    * Background: dark blue in the northern (z > 0) hemisphere, dark maroon in the
      southern one.
    * Thin lines every ``grid_deg`` degrees of longitude and latitude: light blue in
      the north, orange in the south, the equator brighter (pale gold).  The meridians
      through +x, +y, -x, -y are drawn wider in the axis colours of
      :data:`AXIS_COLOURS` (red, green, cyan, violet), and each of the six axis
      directions carries a ring-and-dot marker in its colour (+z white, -z amber).
    * ``stars`` stars, placed by a generator seeded with ``seed``: at most one per
      cell of an equi-angular cube map, kept away from the cell edges so each pixel
      only has to test one star (cost O(N), independent of ``stars``).
    * A faint, mottled band along a tilted great circle with a brighter core, like the
      Milky Way.
    """

    def __init__(
        self,
        grid_deg: float = 15,
        stars: int = 4000,
        seed: int = 1,
        *,
        line_width_deg: float = 0.12,
        star_radius_deg: float = 0.22,
    ):
        if (
            isinstance(grid_deg, bool)
            or not isinstance(grid_deg, numbers.Real)
            or not (math.isfinite(grid_deg) and 0 < grid_deg <= 90)
        ):
            raise ValueError(f"grid_deg must be a number in (0, 90], got {grid_deg!r}")
        if isinstance(stars, bool) or not isinstance(stars, numbers.Integral) or not 0 <= stars <= 10_000_000:
            raise ValueError(f"stars must be an int in 0..10000000, got {stars!r}")
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        for name, v in (("line_width_deg", line_width_deg), ("star_radius_deg", star_radius_deg)):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and 0 < v < 10):
                raise ValueError(f"{name} must be a number in (0, 10), got {v!r}")
        self.grid_deg = float(grid_deg)
        self.stars = int(stars)
        self.seed = int(seed)
        self.line_width_deg = float(line_width_deg)
        self.star_radius_deg = float(star_radius_deg)

    def __getattr__(self, name):
        # the star and band tables, made when first read: numpy.random's import alone is
        # 20 ms of a new process, and tracing without shading needs no sky
        if name.startswith("_") and not name.startswith("__") and "seed" in self.__dict__:
            with _TABLES_LOCK:  # threads that shade at once wait for one build
                if "_made" not in self.__dict__:
                    self.__dict__["_made"] = True
                    # independent streams, so the band does not change with the number of stars
                    star_seq, band_seq = np.random.SeedSequence(self.seed).spawn(2)
                    self._init_stars(np.random.default_rng(star_seq))
                    self._init_band(np.random.default_rng(band_seq))
            if name in self.__dict__:
                return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __repr__(self) -> str:
        return f"ProceduralSky(grid_deg={self.grid_deg:g}, stars={self.stars}, seed={self.seed})"

    @property
    def star_directions(self) -> np.ndarray:
        """(stars, 3) unit vectors of the star centres."""
        return self._star_dir[self._occupied].copy()

    # -- construction -----------------------------------------------------------------
    def _init_stars(self, rng: np.random.Generator) -> None:
        n = self.stars
        k = max(1, math.ceil(math.sqrt(n / (6 * 0.5)))) if n else 1  # <= 50 % of cells occupied
        self._k = k
        ncell = 6 * k * k
        cell = (math.pi / 2) / k  # cell size in equi-angular coordinates
        margin = 0.2 * cell
        # Angular distance on the sphere is at least ~0.57x the equi-angular distance
        # (at the cube corners), so a star of radius R stays inside its cell if
        # R <= 0.57 * margin.
        self._star_r_max = min(math.radians(self.star_radius_deg), 0.55 * margin)
        occupied = np.zeros(ncell, dtype=bool)
        if n:
            occupied[rng.choice(ncell, size=n, replace=False)] = True
        ij = rng.random((ncell, 2))
        idx = np.arange(ncell)
        face, rem = np.divmod(idx, k * k)
        ci, cj = np.divmod(rem, k)
        alpha = -math.pi / 4 + (ci + 0.2 + 0.6 * ij[:, 0]) * cell
        beta = -math.pi / 4 + (cj + 0.2 + 0.6 * ij[:, 1]) * cell
        pos = self._face_to_dir(face, np.tan(alpha), np.tan(beta))
        u = rng.random(ncell)
        brightness = 0.06 + 0.94 * u**5  # many faint stars, few bright ones
        radius = self._star_r_max * (0.45 + 0.55 * brightness)
        t = rng.random(ncell)
        blue = np.array([0.70, 0.80, 1.00])
        warm = np.array([1.00, 0.82, 0.60])
        colour = (1 - t)[:, None] * blue + t[:, None] * warm
        colour = colour / colour.max(axis=1, keepdims=True)
        self._star_dir = pos
        self._occupied = occupied
        self._star_rgb = np.where(occupied[:, None], colour * brightness[:, None], 0.0)
        self._star_radius = radius

    @staticmethod
    def _face_to_dir(face: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        axis, neg = np.divmod(face, 2)
        sign = np.where(neg == 1, -1.0, 1.0)
        out = np.empty(face.shape + (3,))
        rows = np.arange(face.size)
        out[rows, axis] = sign
        out[rows, (axis + 1) % 3] = a
        out[rows, (axis + 2) % 3] = b
        return out / np.linalg.norm(out, axis=1, keepdims=True)

    def _init_band(self, rng: np.random.Generator) -> None:
        n = np.array([0.35, -0.45, 1.0])  # band tilted ~30 deg against the equator
        n /= np.linalg.norm(n)
        e1 = np.cross(n, [0.0, 0.0, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        self._band_basis = np.stack([e1, e2, n])
        self._band_phase = rng.uniform(0, 2 * math.pi, size=6)
        self._band_core = float(rng.uniform(-math.pi, math.pi))
        waves = rng.normal(size=(8, 3))
        waves /= np.linalg.norm(waves, axis=1, keepdims=True)
        self._mottle_k = waves * rng.uniform(8.0, 30.0, size=(8, 1))
        self._mottle_phase = rng.uniform(0, 2 * math.pi, size=8)

    # -- evaluation -------------------------------------------------------------------
    def __call__(self, directions) -> np.ndarray:
        d, ok, lead = _unit_directions(directions)
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        lat = np.arcsin(np.clip(z, -1.0, 1.0))
        lon = np.arctan2(y, x)
        coslat = np.cos(lat)
        north = z >= 0

        # background, with a faint band of light between grid and markers
        rgb = np.where(north[:, None], np.array([0.008, 0.013, 0.045]), np.array([0.036, 0.012, 0.010]))
        rgb = rgb + self._band(d)[:, None] * np.array([1.0, 0.9, 0.75])

        # grid lines (distances are true angles on the sphere)
        g = math.radians(self.grid_deg)
        w = math.radians(self.line_width_deg)
        dlat = np.abs(lat - np.round(lat / g) * g)
        dlon = lon - np.round(lon / g) * g
        dmer = np.arcsin(np.clip(coslat * np.abs(np.sin(dlon)), 0.0, 1.0))
        line = np.exp(-0.5 * (np.minimum(dlat, dmer) / w) ** 2)
        line_rgb = np.where(north[:, None], np.array([0.45, 0.70, 1.00]), np.array([1.00, 0.60, 0.25]))
        rgb = rgb * (1 - 0.85 * line[:, None]) + 0.85 * line[:, None] * line_rgb
        eq = np.exp(-0.5 * (np.abs(lat) / (1.5 * w)) ** 2)
        rgb = rgb * (1 - eq[:, None]) + eq[:, None] * np.array([1.0, 0.92, 0.6])

        # coloured meridians through +x, +y, -x, -y (the half great circles pole to pole)
        for name in ("+x", "+y", "-x", "-y"):
            a = np.asarray(_AXES[name])
            side = d @ a  # > 0 on the half containing the axis
            perp = np.abs(d @ np.cross([0.0, 0.0, 1.0], a))
            m = np.exp(-0.5 * (np.arcsin(np.clip(perp, 0, 1)) / (2.0 * w)) ** 2) * (side > 0)
            rgb = rgb * (1 - m[:, None]) + m[:, None] * np.asarray(AXIS_COLOURS[name])

        rgb = rgb + self._star_light(d)

        # ring-and-dot markers at the six axis directions
        for name, a in _AXES.items():
            ang = np.arccos(np.clip(d @ np.asarray(a), -1.0, 1.0))
            ring = _smoothstep(math.radians(1.6), math.radians(1.9), ang) * (
                1 - _smoothstep(math.radians(2.8), math.radians(3.1), ang)
            )
            dot = 1 - _smoothstep(math.radians(0.6), math.radians(0.9), ang)
            halo = 1 - _smoothstep(math.radians(3.1), math.radians(3.6), ang)
            rgb = rgb * (1 - 0.7 * halo[:, None])  # dark rim so the marker stands out
            mk = np.maximum(ring, dot)
            rgb = rgb * (1 - mk[:, None]) + mk[:, None] * np.asarray(AXIS_COLOURS[name])

        return _finish(rgb, ok, lead)

    colour = __call__

    def _band(self, d: np.ndarray) -> np.ndarray:
        c = d @ self._band_basis.T  # coordinates in the band frame
        s = c[:, 2]  # sin(band latitude)
        phi = np.arctan2(c[:, 1], c[:, 0])
        p = self._band_phase
        width = 0.10 + 0.03 * np.sin(2 * phi + p[0]) + 0.015 * np.sin(5 * phi + p[1])
        amp = 0.55 + 0.25 * np.sin(3 * phi + p[2]) + 0.15 * np.sin(7 * phi + p[3])
        dcore = np.angle(np.exp(1j * (phi - self._band_core)))
        core = np.exp(-0.5 * (dcore / 0.45) ** 2)
        amp = amp + 1.3 * core
        width = width * (1 + 0.6 * core)
        mottle = np.cos(d @ self._mottle_k.T + self._mottle_phase).mean(axis=1)
        dust = 1 - 0.65 * core * np.exp(-0.5 * ((s - 0.012 * np.sin(9 * phi + p[4])) / 0.018) ** 2)
        glow = np.exp(-0.5 * (s / width) ** 2)
        return 0.075 * amp * glow * (0.75 + 0.5 * mottle) * dust

    def _star_light(self, d: np.ndarray) -> np.ndarray:
        if self.stars == 0:
            return np.zeros_like(d)
        k = self._k
        ad = np.abs(d)
        axis = np.argmax(ad, axis=1)
        rows = np.arange(d.shape[0])
        major = d[rows, axis]
        neg = (major < 0).astype(np.int64)
        inv = 1.0 / ad[rows, axis]
        a = d[rows, (axis + 1) % 3] * inv
        b = d[rows, (axis + 2) % 3] * inv
        cell = (math.pi / 2) / k
        ci = np.clip(np.floor((np.arctan(a) + math.pi / 4) / cell), 0, k - 1).astype(np.int64)
        cj = np.clip(np.floor((np.arctan(b) + math.pi / 4) / cell), 0, k - 1).astype(np.int64)
        idx = ((2 * axis + neg) * k + ci) * k + cj
        sd = self._star_dir[idx]
        chord = np.linalg.norm(d - sd, axis=1)  # = 2 sin(angle/2) ~ angle
        r = self._star_radius[idx]
        t = np.clip(1.0 - (chord / r) ** 2, 0.0, None)
        return (t**3)[:, None] * self._star_rgb[idx]


MAX_SKY_FILE_BYTES = 512 << 20  # bytes of an image file read into memory
SKY_BYTES_PER_PIXEL = 135  # peak while decoding 8-bit RGB to linear float64 (130 measured, docs/security.md)


class ImageSky:
    """Equirectangular sky image.

    Column coordinate ``u = (pi - lon) / (2 pi)`` (longitude +180 deg at the left edge,
    0 deg = +x in the middle, decreasing to the right, so the panorama seen from inside
    is not mirrored), row coordinate ``v = (pi/2 - lat) / pi`` (north pole at the top).
    Texel ``(r, c)`` has its centre at ``((c + 1/2)/W, (r + 1/2)/H)``.  Lookup is
    bilinear, wrapping around in longitude and clamped at the poles.

    8-bit images are assumed sRGB-encoded and are converted to linear RGB
    (``srgb=False`` to take the values as linear).  16-bit grey images are supported;
    alpha is dropped.
    """

    def __init__(self, path: str | os.PathLike, *, srgb: bool = True):
        import io

        from PIL import Image, UnidentifiedImageError

        from symgen.files import read_limited
        from symgen.runtime.checks import check_memory_estimate as check_memory

        self.path = os.fspath(path)
        data = read_limited(self.path, MAX_SKY_FILE_BYTES, "sky image")  # regular files only
        try:
            with Image.open(io.BytesIO(data)) as img:
                w, h = img.size
                # before decoding: a small compressed file can decode to gigabytes
                check_memory(
                    w * h * SKY_BYTES_PER_PIXEL,
                    f"decoding the sky image {self.path!r} ({w}x{h})",
                    "use a smaller image (e.g. scaled down to 4096x2048)",
                )
                img.load()
                arr = self._to_float(img)
        except UnidentifiedImageError as exc:
            raise ValueError(f"{self.path!r} is not an image Pillow can read") from exc
        except Image.DecompressionBombError as exc:
            raise ValueError(f"sky image {self.path!r}: {exc}") from exc
        except (OSError, SyntaxError) as exc:  # truncated / corrupt files
            raise ValueError(f"cannot read sky image {self.path!r}: {exc}") from exc
        if arr.shape[0] < 1 or arr.shape[1] < 1:
            raise ValueError(f"sky image {self.path!r} is empty")
        self.texture = srgb_to_linear(arr) if srgb else np.clip(arr, 0.0, 1.0)
        self.height, self.width = self.texture.shape[:2]

    def __repr__(self) -> str:
        return f"ImageSky({self.path!r})  # {self.width}x{self.height}"

    @staticmethod
    def _to_float(img) -> np.ndarray:
        if img.mode in ("I;16", "I;16B", "I;16L", "I"):
            a = np.asarray(img, dtype=np.float64)
            scale = 65535.0 if img.mode.startswith("I;16") or a.max(initial=0) > 255 else 255.0
            a = np.clip(a / scale, 0.0, 1.0)
            return np.repeat(a[:, :, None], 3, axis=2)
        if img.mode == "F":
            a = np.clip(np.asarray(img, dtype=np.float64), 0.0, 1.0)
            return np.repeat(a[:, :, None], 3, axis=2)
        if img.mode != "RGB":
            img = img.convert("RGB")
        return np.asarray(img, dtype=np.float64) / 255.0

    def __call__(self, directions) -> np.ndarray:
        d, ok, lead = _unit_directions(directions)
        lon = np.arctan2(d[:, 1], d[:, 0])
        lat = np.arcsin(np.clip(d[:, 2], -1.0, 1.0))
        w, h = self.width, self.height
        fx = (math.pi - lon) / (2 * math.pi) * w - 0.5
        fy = (math.pi / 2 - lat) / math.pi * h - 0.5
        x0 = np.floor(fx)
        y0 = np.floor(fy)
        tx = (fx - x0)[:, None]
        ty = (fy - y0)[:, None]
        x0 = x0.astype(np.int64)
        y0 = y0.astype(np.int64)
        xa, xb = np.mod(x0, w), np.mod(x0 + 1, w)
        ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
        t = self.texture
        top = t[ya, xa] * (1 - tx) + t[ya, xb] * tx
        bottom = t[yb, xa] * (1 - tx) + t[yb, xb] * tx
        return _finish(top * (1 - ty) + bottom * ty, ok, lead)

    colour = __call__


def sky_from_spec(spec=None):
    """Build a sky from a scene's ``sky`` entry.

    * ``None`` or ``"procedural"`` -> ``ProceduralSky()``
    * a dict ``{"type": "procedural", "grid_deg": 10, "stars": 2000, "seed": 3}`` ->
      ``ProceduralSky(**options)``; ``{"type": "image", "path": ...}`` -> ``ImageSky``
    * any other string or path -> ``ImageSky(path)``
    * an existing sky (anything callable) is returned unchanged.
    """
    if spec is None:
        return ProceduralSky()
    if isinstance(spec, (ProceduralSky, ImageSky)):
        return spec
    if isinstance(spec, str) and spec.strip().lower() == "procedural":
        return ProceduralSky()
    if isinstance(spec, (str, os.PathLike)):
        return ImageSky(spec)
    if isinstance(spec, dict):
        opts = dict(spec)
        kind = str(opts.pop("type", "procedural")).lower()
        if kind == "procedural":
            try:
                return ProceduralSky(**opts)
            except TypeError as exc:
                raise ValueError(f"bad procedural sky options {spec!r}: {exc}") from exc
        if kind == "image":
            if "path" not in opts:
                raise ValueError(f"image sky spec needs a 'path': {spec!r}")
            path = opts.pop("path")
            try:
                return ImageSky(path, **opts)
            except TypeError as exc:
                raise ValueError(f"bad image sky options {spec!r}: {exc}") from exc
        raise ValueError(f"unknown sky type {kind!r} (expected 'procedural' or 'image')")
    if callable(spec):
        return spec
    raise TypeError(f"sky spec must be None, 'procedural', a path, a dict or a sky, got {type(spec).__name__}")
