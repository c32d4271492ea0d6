"""Surface colours: the checkered ground plane and colours for failed rays."""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["checker", "STATUS_COLOURS", "apply_status_colours"]

# Distinctive flat colours for rays that did not reach the sky or the ground, so that
# failures are visible in the image rather than silently painted as sky.
STATUS_COLOURS: dict[str, tuple[float, float, float]] = {
    "captured": (0.0, 0.0, 0.0),  # fell into the black hole
    "max_steps": (1.0, 0.0, 1.0),  # magenta: step budget exhausted
    "newton_failed": (1.0, 0.0, 0.0),  # red: implicit-step iteration did not converge
    "non_finite": (1.0, 1.0, 0.0),  # yellow: NaN/inf appeared
}


def checker(points, size: float = 1.0, colours=((0.85, 0.8, 0.7), (0.25, 0.22, 0.2))) -> np.ndarray:
    """Colours (N, 3) of a checkered ground plane at ``points`` (N, 3) (uses x and y).

    Square ``(floor(x/size), floor(y/size))`` gets ``colours[0]`` when the sum of the
    two indices is even and ``colours[1]`` when it is odd, so the square
    ``[0, size) x [0, size)`` has the first colour.  Non-finite points give black.
    """
    if isinstance(size, bool) or not isinstance(size, numbers.Real) or not (np.isfinite(size) and size > 0):
        raise ValueError(f"checker size must be a positive finite number, got {size!r}")
    pal = np.asarray(colours, dtype=np.float64)
    if pal.shape != (2, 3):
        raise ValueError(f"checker colours must be two RGB triples, got shape {pal.shape}")
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (N, 3), got {p.shape}")
    xy = p[:, :2] / float(size)
    ok = np.all(np.isfinite(xy), axis=1) & np.all(np.abs(xy) < 2.0**62, axis=1)
    cells = np.zeros(xy.shape, dtype=np.int64)
    cells[ok] = np.floor(xy[ok]).astype(np.int64)
    parity = (cells[:, 0] + cells[:, 1]) & 1
    out = pal[parity]
    out[~ok] = 0.0
    return out


def apply_status_colours(rgb, status, colours: dict | None = None) -> np.ndarray:
    """Copy of ``rgb`` (..., 3) with pixels whose ``status`` (...) is in ``colours``
    (default :data:`STATUS_COLOURS`) painted in that status's colour."""
    table = STATUS_COLOURS if colours is None else colours
    out = np.array(rgb, dtype=np.float64, copy=True)
    st = np.asarray(status)
    if out.shape[:-1] != st.shape or out.shape[-1] != 3:
        raise ValueError(f"rgb shape {out.shape} does not match status shape {st.shape} + (3,)")
    for name, col in table.items():
        mask = st == name
        if mask.any():
            out[mask] = col
    return out
