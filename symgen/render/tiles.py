"""The image of a scene in this process, tile by tile: one ray per pixel (or
supersample^2), traced through the generated kernel, shaded by what it met."""

from __future__ import annotations

import numbers
import time

import numpy as np

from symgen.errors import InputError
from symgen.outcomes import FAILED
from symgen.render import samples
from symgen.render.assemble import Assembler, provenance
from symgen.tracing.camera import average_samples
from symgen.tracing.shading import apply_status_colours


def check_supersample(supersample):
    if isinstance(supersample, bool) or not isinstance(supersample, int) or not 1 <= supersample <= 8:
        raise InputError(f"supersample must be an integer from 1 to 8, got {supersample!r}")


def shade(scene, rays):
    """Linear RGB (N, 3) per ray from the object it ended on; failures get the
    outcome colours of STATUS_COLOURS, never a plausible-looking sky colour.
    A shade function with ``wants_rays = True`` is called as shade(scene, rays, sel)
    (the whole ray records and the selection), others as shade(scene, positions,
    directions) of the selected rays."""
    rgb = np.zeros((len(rays.status), 3))
    names = rays.object if getattr(rays, "object", None) is not None else rays.status
    for obj in scene.objects:
        sel = names == obj.name
        if np.any(sel) and obj.shade is not None:
            if getattr(obj.shade, "wants_rays", False):
                rgb[sel] = obj.shade(scene, rays, sel)
            else:
                rgb[sel] = obj.shade(scene, rays.position[sel], rays.direction[sel])
    light = scene.info.get("light")  # emission along the way (a transparent disk)
    if light is not None:
        rgb = light(scene, rays, rgb)
    failed = np.isin(rays.status, FAILED)
    return np.where(failed[:, None], apply_status_colours(rgb, rays.status), rgb)


def render_rows(
    scene,
    r0,
    r1,
    scheme=None,
    mode="symbolic",
    supersample=1,
    threads=None,
    dt=None,
    max_steps=None,
    solver="auto",
    progress=None,
    newton_tol=None,
):
    """Pixel rows r0..r1-1 of the image: {rgb, status, exit, energy_error,
    evaluations} arrays of those rows. One tile of render(), local or on Dask."""
    from symgen.tracing.trace import trace

    cam = scene.camera
    w, s2, nr = cam.width, supersample * supersample, r1 - r0
    dirs = cam.directions(supersample=supersample, rows=range(r0, r1))
    rays = trace(
        scene,
        cam.origins(len(dirs)),
        dirs,
        scheme=scheme,
        mode=mode,
        threads=threads,
        progress=progress,
        dt=dt,
        max_steps=max_steps,
        newton_tol=newton_tol,
        solver=solver,
    )
    # a pixel's values from its s x s samples: the rules of symgen.render.samples
    px = np.arange(nr * w)
    rep = samples.representative(rays.status.reshape(nr * w, s2), supersample)
    maps = scene.info.get("maps")
    extra = maps(scene, rays) if maps is not None else {}
    rule = samples.rules(scene)
    return {
        "maps": {
            k: samples.reduce_map(
                np.asarray(v, dtype=float).reshape(nr * w, s2), rule.get(k, samples.DEFAULT_RULE), supersample
            ).reshape(nr, w)
            for k, v in extra.items()
        },
        "rgb": average_samples(shade(scene, rays), supersample).reshape(nr, w, 3),
        "status": rays.status.reshape(nr * w, s2)[px, rep].reshape(nr, w),
        "exit": rays.position.reshape(nr * w, s2, 3)[px, rep].reshape(nr, w, 3),
        "energy_error": rays.energy_error.reshape(nr * w, s2).max(axis=1).reshape(nr, w),
        "evaluations": rays.evaluations.reshape(nr * w, s2).sum(axis=1).reshape(nr, w),
    }


def render_local(
    scene,
    scheme=None,
    mode="symbolic",
    supersample=1,
    threads=None,
    progress=None,
    tile_rows=None,
    dt=None,
    max_steps=None,
    solver="auto",
    newton_tol=None,
):
    """render() in this process: the image in tiles of tile_rows rows."""
    check_supersample(supersample)
    cam = scene.camera
    h, w, s2 = cam.height, cam.width, supersample * supersample
    if tile_rows is None:
        tile_rows = max(1, min(h, 500_000 // (w * s2)))  # ~200 MB of per-ray arrays a tile
    elif isinstance(tile_rows, bool) or not isinstance(tile_rows, numbers.Integral) or tile_rows < 1:
        raise InputError(f"tile_rows must be a positive integer, got {tile_rows!r}")
    # what every tile is traced with (render_rows' options)
    options = dict(scheme=scheme, mode=mode, supersample=supersample, threads=threads, dt=dt, max_steps=max_steps,
                   newton_tol=newton_tol, solver=solver)  # fmt: skip
    image = Assembler(h, w)
    total = h * w * s2
    done_before = 0
    t0 = time.perf_counter()
    for r0 in range(0, h, tile_rows):
        r1 = min(h, r0 + tile_rows)
        cb = (lambda d, n, base=done_before: progress(base + d, total)) if progress else None
        out = render_rows(scene, r0, r1, progress=cb, **options)
        image.put(r0, r1, out)
        done_before += (r1 - r0) * w * s2
    seconds = time.perf_counter() - t0
    meta = {
        "scene": scene.name,
        "scheme": scene.integration(scheme)[0],
        "mode": mode,
        "seconds": seconds,
        "width": w,
        "height": h,
        "supersample": supersample,
    }
    meta["provenance"] = provenance(scene, scheme, mode, dt, max_steps, newton_tol)
    return image.image(meta)
