"""Rendering a scene: one ray per pixel (or supersample^2), traced through the
generated kernel, shaded by what it met."""
from __future__ import annotations

import numbers
import time

import numpy as np

from ..errors import InputError
from .camera import average_samples
from .image import RenderImage
from .shading import apply_status_colours


def shade(scene, rays):
    """Linear RGB (N, 3) per ray from the object it ended on; failures get the
    outcome colours of STATUS_COLOURS, never a plausible-looking sky colour."""
    rgb = np.zeros((len(rays.status), 3))
    for obj in scene.objects:
        sel = rays.status == obj.name
        if np.any(sel) and obj.shade is not None:
            rgb[sel] = obj.shade(scene, rays.position[sel], rays.direction[sel])
    failed = np.isin(rays.status, ["max_steps", "newton_failed", "non_finite", "cancelled"])
    return np.where(failed[:, None], apply_status_colours(rgb, rays.status), rgb)


def render(scene, scheme="gl4", mode="symbolic", supersample=1, threads=None, progress=None,
           tile_rows=None, dt=None, max_steps=None, client=None, solver="auto"):
    """Render scene's camera view. Returns a RenderImage with per-pixel rgb,
    status, exit (where the centre sample ended), energy_error and evaluations
    (summed over a pixel's samples). tile_rows: rows per kernel call (bounds
    memory for huge images). progress(done_rays, total_rays) is called while
    rendering."""
    from ..tracing import trace
    if client is not None:   # tiles on a Dask cluster (the optional extra symgen[dask])
        from ..distributed import render_distributed
        return render_distributed(scene, client, scheme=scheme, mode=mode, supersample=supersample,
                                  threads=threads, progress=progress, tile_rows=tile_rows, dt=dt,
                                  max_steps=max_steps, solver=solver)
    if isinstance(supersample, bool) or not isinstance(supersample, int) or not 1 <= supersample <= 8:
        raise InputError(f"supersample must be an integer from 1 to 8, got {supersample!r}")
    cam = scene.camera
    h, w, s2 = cam.height, cam.width, supersample * supersample
    if tile_rows is None:
        tile_rows = max(1, min(h, 2_000_000 // (w * s2)))
    elif isinstance(tile_rows, bool) or not isinstance(tile_rows, numbers.Integral) or tile_rows < 1:
        raise InputError(f"tile_rows must be a positive integer, got {tile_rows!r}")
    rgb = np.zeros((h, w, 3))
    names = [o.name for o in scene.objects] + ["max_steps", "newton_failed", "non_finite", "cancelled"]
    status = np.empty((h, w), dtype=f"<U{max(map(len, names))}")
    exit_ = np.zeros((h, w, 3))
    energy = np.zeros((h, w))
    evals = np.zeros((h, w), dtype=np.int64)
    total = h * w * s2
    done_before = 0
    t0 = time.perf_counter()
    for r0 in range(0, h, tile_rows):
        rows = range(r0, min(h, r0 + tile_rows))
        dirs = cam.directions(supersample=supersample, rows=rows)
        cb = (lambda d, n, base=done_before: progress(base + d, total)) if progress else None
        rays = trace(scene, cam.origins(len(dirs)), dirs, scheme=scheme, mode=mode, threads=threads,
                     progress=cb, dt=dt, max_steps=max_steps, solver=solver)
        nr = len(rows)
        colours = average_samples(shade(scene, rays), supersample)
        rgb[r0:r0 + nr] = colours.reshape(nr, w, 3)
        centre = s2 // 2   # the sample nearest the pixel centre (exact for odd supersample)
        status[r0:r0 + nr] = rays.status.reshape(nr * w, s2)[:, centre].reshape(nr, w)
        exit_[r0:r0 + nr] = rays.position.reshape(nr * w, s2, 3)[:, centre].reshape(nr, w, 3)
        energy[r0:r0 + nr] = rays.energy_error.reshape(nr * w, s2).max(axis=1).reshape(nr, w)
        evals[r0:r0 + nr] = rays.evaluations.reshape(nr * w, s2).sum(axis=1).reshape(nr, w)
        done_before += len(dirs)
    seconds = time.perf_counter() - t0
    meta = {"scene": scene.name, "scheme": scheme, "mode": mode, "seconds": seconds,
            "width": w, "height": h, "supersample": supersample}
    return RenderImage(rgb=rgb, status=status, exit=exit_, energy_error=energy,
                       evaluations=evals, meta=meta)
