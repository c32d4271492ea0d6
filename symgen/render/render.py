"""render(): the image of a scene's camera view, in this process or on Dask."""

from __future__ import annotations

from symgen.render.distributed import render_distributed
from symgen.render.tiles import render_local


def render(
    scene,
    scheme=None,
    mode="symbolic",
    supersample=1,
    threads=None,
    progress=None,
    tile_rows=None,
    dt=None,
    max_steps=None,
    client=None,
    solver="auto",
    newton_tol=None,
):
    """Render scene's camera view. Returns a RenderImage with per-pixel rgb,
    status, exit (where the centre sample ended), energy_error and evaluations
    (summed over a pixel's samples). tile_rows: rows per kernel call (bounds
    memory for huge images). progress(done_rays, total_rays) is called while
    rendering. client: a Dask client or scheduler address (symgen[dask]): the
    rows are traced in tiles of tile_rows rows, one task per tile. scheme, dt,
    newton_tol: None takes the scene's (Scene.integration)."""
    if client is not None:  # tiles on a Dask cluster (the optional extra symgen[dask])
        return render_distributed(
            scene,
            client,
            scheme=scheme,
            mode=mode,
            supersample=supersample,
            threads=threads,
            progress=progress,
            tile_rows=tile_rows,
            dt=dt,
            max_steps=max_steps,
            newton_tol=newton_tol,
            solver=solver,
        )
    return render_local(
        scene,
        scheme=scheme,
        mode=mode,
        supersample=supersample,
        threads=threads,
        progress=progress,
        tile_rows=tile_rows,
        dt=dt,
        max_steps=max_steps,
        newton_tol=newton_tol,
        solver=solver,
    )
