"""The rendered image: per-pixel colour and diagnostics, and writing them to PNG files.

All writes are atomic (see :mod:`symgen.files`).  Pillow and matplotlib are
imported lazily, so importing this module is cheap; matplotlib is used only through
``matplotlib.figure.Figure`` and the Agg canvas, never through pyplot's global state.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from symgen.files import atomic_write
from symgen.tracing.colour import linear_to_srgb, srgb_to_linear

__all__ = ["RenderImage", "linear_to_srgb", "srgb_to_linear", "ERROR_FLOOR"]

ERROR_FLOOR = 1e-17  # energy errors below this (including exact zeros) are drawn at this value


def _as_array(name: str, value, shape: tuple, dtype) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != shape:
        raise ValueError(f"RenderImage.{name} must have shape {shape}, got {arr.shape}")
    if dtype is str:
        if arr.dtype.kind not in "US" and arr.dtype != object:
            raise ValueError(f"RenderImage.{name} must hold strings, got dtype {arr.dtype}")
        return arr.astype(str, copy=False)
    if dtype is np.int64:
        if arr.dtype.kind == "f":
            if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
                raise ValueError(f"RenderImage.{name} must hold integers")
        elif arr.dtype.kind not in "iub":
            raise ValueError(f"RenderImage.{name} must hold integers, got dtype {arr.dtype}")
        return arr.astype(np.int64, copy=False)
    if arr.dtype.kind not in "fiub":
        raise ValueError(f"RenderImage.{name} must be numeric, got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


def _new_figure(height: int, width: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    aspect = height / width
    fig_w = 6.4
    fig_h = min(max(fig_w * aspect * 0.85 + 0.9, 2.5), 12.0)
    fig = Figure(figsize=(fig_w, fig_h), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _title(kind: str, meta: dict) -> str:
    parts = [str(meta[k]) for k in ("scene", "scheme") if meta.get(k) not in (None, "")]
    return kind + (f" ({', '.join(parts)})" if parts else "")


@dataclass
class RenderImage:
    """Per-pixel results of a render (all arrays indexed ``[row, col]``, row 0 at the top).

    * ``rgb``          (H, W, 3) float64, linear RGB in [0, 1]
    * ``status``       (H, W) str: "sky", "captured", "ground", "max_steps", "newton_failed", "non_finite", ...
    * ``exit``         (H, W, 3) float64, spatial position where the ray ended
    * ``energy_error`` (H, W) float64, |H_end - H_start| along the ray
    * ``evaluations``  (H, W) int64, Hamiltonian evaluations spent on the pixel
    * ``meta``         dict: scene, scheme, timings, ``provenance`` (what made the image)
    * ``maps``         dict name -> (H, W) float64: the scene's own per-pixel maps (a disk's
                       "intensity", "redshift", "hit_radius"; NaN where a ray did not hit it)
    """

    rgb: np.ndarray
    status: np.ndarray
    exit: np.ndarray
    energy_error: np.ndarray
    evaluations: np.ndarray
    meta: dict = field(default_factory=dict)
    maps: dict = field(default_factory=dict)

    def __post_init__(self):
        rgb = np.asarray(self.rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
            raise ValueError(f"RenderImage.rgb must have shape (H, W, 3) with H, W >= 1, got {rgb.shape}")
        h, w = rgb.shape[:2]
        self.rgb = _as_array("rgb", rgb, (h, w, 3), np.float64)
        self.status = _as_array("status", self.status, (h, w), str)
        self.exit = _as_array("exit", self.exit, (h, w, 3), np.float64)
        self.energy_error = _as_array("energy_error", self.energy_error, (h, w), np.float64)
        self.evaluations = _as_array("evaluations", self.evaluations, (h, w), np.int64)
        if not isinstance(self.maps, dict):
            raise ValueError(f"RenderImage.maps must be a dict, got {type(self.maps).__name__}")
        self.maps = {str(k): _as_array(f"maps[{k!r}]", v, (h, w), np.float64) for k, v in self.maps.items()}
        if self.meta is None:
            self.meta = {}
        elif not isinstance(self.meta, dict):
            raise ValueError(f"RenderImage.meta must be a dict, got {type(self.meta).__name__}")

    # -- construction helpers ---------------------------------------------------------
    @classmethod
    def empty(cls, height: int, width: int, meta: dict | None = None) -> RenderImage:
        """Black image, status "" everywhere, exit/energy_error NaN, zero evaluations."""
        return cls(
            rgb=np.zeros((height, width, 3)),
            status=np.full((height, width), "", dtype="<U16"),
            exit=np.full((height, width, 3), np.nan),
            energy_error=np.full((height, width), np.nan),
            evaluations=np.zeros((height, width), dtype=np.int64),
            meta=dict(meta or {}),
        )

    @classmethod
    def from_flat(
        cls,
        height: int,
        width: int,
        rgb: np.ndarray,
        status: np.ndarray,
        exit: np.ndarray,
        energy_error: np.ndarray,
        evaluations: np.ndarray,
        meta: dict | None = None,
    ) -> RenderImage:
        """Build from per-pixel arrays in row-major order (``(H*W, 3)`` / ``(H*W,)``)."""
        n = height * width

        def reshape(name, a, tail):
            a = np.asarray(a)
            if a.shape != (n,) + tail:
                raise ValueError(f"{name} must have shape {(n,) + tail} for a {height}x{width} image, got {a.shape}")
            return a.reshape((height, width) + tail)

        return cls(
            rgb=reshape("rgb", rgb, (3,)),
            status=reshape("status", status, ()),
            exit=reshape("exit", exit, (3,)),
            energy_error=reshape("energy_error", energy_error, ()),
            evaluations=reshape("evaluations", evaluations, ()),
            meta=dict(meta or {}),
        )

    # -- properties ------------------------------------------------------------------
    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    def counts(self) -> dict[str, int]:
        """Number of pixels per status, e.g. ``{"sky": 9000, "captured": 1000}``."""
        values, n = np.unique(self.status, return_counts=True)
        return {str(v): int(c) for v, c in zip(values, n)}

    def to_srgb8(self) -> np.ndarray:
        """(H, W, 3) uint8, sRGB-encoded (clipped to [0, 1], non-finite -> 0)."""
        return np.round(linear_to_srgb(self.rgb) * 255.0).astype(np.uint8)

    # -- output ----------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> str:
        """Write the colour image as an 8-bit sRGB PNG, atomically.  Returns the path."""
        from PIL import Image

        img = Image.fromarray(np.ascontiguousarray(self.to_srgb8()))  # (H, W, 3) uint8 -> mode "RGB"
        return atomic_write(path, lambda tmp: img.save(tmp, format="PNG"))

    def save_fits(self, path: str | os.PathLike) -> str:
        """Every per-pixel map with the image's provenance as a FITS file (astropy,
        the optional extra symgen[fits]); see symgen.render.output."""
        from symgen.render.output import save_fits

        return save_fits(self, path)

    def save_npz(self, path: str | os.PathLike) -> str:
        """Every per-pixel map with the image's provenance as a numpy .npz file."""
        from symgen.render.output import save_npz

        return save_npz(self, path)

    def save_map(
        self,
        name: str,
        path: str | os.PathLike,
        cmap: str = "magma",
        log: bool = False,
        label: str | None = None,
        center: float | None = None,
    ) -> str:
        """A PNG of one of ``maps`` with a colour bar (NaN pixels grey), atomically.
        center: the value at the middle of the colour map (e.g. 1 for a redshift)."""
        from matplotlib.colors import LogNorm, Normalize, TwoSlopeNorm

        if name not in self.maps:
            raise KeyError(f"no map {name!r}; this image has: {', '.join(self.maps) or 'none'}")
        data = self.maps[name]
        finite = data[np.isfinite(data) & ((data > 0) if log else True)]
        fig = _new_figure(self.height, self.width)
        ax = fig.add_subplot(1, 1, 1)
        import matplotlib

        cm = matplotlib.colormaps[cmap].with_extremes(bad=(0.6, 0.6, 0.6))
        if finite.size:
            lo, hi = float(finite.min()), float(finite.max())
        else:
            lo, hi = (1.0, 10.0) if log else (0.0, 1.0)
        hi = hi if hi > lo else lo * 10 if log else lo + 1
        norm = LogNorm(vmin=lo, vmax=hi) if log else Normalize(vmin=lo, vmax=hi)
        if center is not None and not log and lo < center < hi:
            norm = TwoSlopeNorm(vmin=lo, vcenter=center, vmax=hi)
        im = ax.imshow(np.ma.masked_invalid(data), cmap=cm, norm=norm, interpolation="nearest", origin="upper")
        fig.colorbar(im, ax=ax).set_label(label or name)
        ax.set_title(_title(label or name, self.meta), fontsize=10)
        ax.set_xlabel("column")
        ax.set_ylabel("row")
        fig.tight_layout()
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))

    def save_error_map(self, path: str | os.PathLike, floor: float = ERROR_FLOOR) -> str:
        """Fig. 6 style map of ``energy_error`` on a log colour scale, atomically.

        The colour scale runs from the smallest positive error (or ``floor`` if that is
        smaller) to the largest; zeros and values below the scale are drawn at its
        bottom; NaN/inf
        pixels (rays whose energy could not be evaluated) are drawn grey and counted
        in the title.
        """
        from matplotlib.colors import LogNorm

        if not floor > 0:
            raise ValueError(f"floor must be > 0, got {floor}")
        err = np.abs(self.energy_error)
        bad = ~np.isfinite(err)
        positive = err[~bad & (err > 0)]
        # the scale starts at the smallest positive error (but never below ``floor``);
        # zeros and smaller values are drawn at the bottom of the scale
        vmin = max(floor, float(positive.min())) if positive.size else floor
        shown = np.where(bad, vmin, np.maximum(err, vmin))
        vmax = float(shown.max())
        if not vmax > vmin:
            vmax = vmin * 10.0
        data = np.ma.masked_array(shown, mask=bad)

        fig = _new_figure(self.height, self.width)
        ax = fig.add_subplot(1, 1, 1)
        import matplotlib

        cmap = matplotlib.colormaps["inferno"].with_extremes(bad=(0.6, 0.6, 0.6))
        im = ax.imshow(data, cmap=cmap, norm=LogNorm(vmin=vmin, vmax=vmax), interpolation="nearest", origin="upper")
        cbar = fig.colorbar(im, ax=ax)
        cbar.set_label("|H_end - H_start| per pixel (log scale)")
        title = _title("Energy error map", self.meta)
        finite = err[~bad]
        if finite.size:
            title += f"\nmax {finite.max():.3g}, median {np.median(finite):.3g}"
        if bad.any():
            title += f", {int(bad.sum())} non-finite (grey)"
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("column")
        ax.set_ylabel("row")
        fig.tight_layout()
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))

    def save_cost_map(self, path: str | os.PathLike, log: bool = False) -> str:
        """Map of Hamiltonian evaluations per pixel (linear, or log with ``log=True``), atomically."""
        from matplotlib.colors import LogNorm, Normalize

        ev = self.evaluations.astype(np.float64)
        fig = _new_figure(self.height, self.width)
        ax = fig.add_subplot(1, 1, 1)
        if log:
            shown = np.maximum(ev, 1.0)
            vmax = float(shown.max())
            norm = LogNorm(vmin=1.0, vmax=vmax if vmax > 1.0 else 10.0)
        else:
            shown = ev
            vmin, vmax = float(ev.min()), float(ev.max())
            norm = Normalize(vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1.0)
        im = ax.imshow(shown, cmap="viridis", norm=norm, interpolation="nearest", origin="upper")
        cbar = fig.colorbar(im, ax=ax)
        cbar.set_label("Hamiltonian evaluations per pixel" + (" (log scale)" if log else ""))
        total = int(self.evaluations.sum())
        mean = total / self.evaluations.size
        ax.set_title(
            _title("Cost map", self.meta) + f"\ntotal {total:,}, mean {mean:.3g}, max {int(ev.max()):,}", fontsize=10
        )
        ax.set_xlabel("column")
        ax.set_ylabel("row")
        fig.tight_layout()
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
