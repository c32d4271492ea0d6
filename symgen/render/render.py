"""render(): the image of a scene's camera view, in this process or on Dask."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from symgen.render.distributed import render_distributed
from symgen.render.tiles import render_local

if TYPE_CHECKING:
    from symgen.render.distributed import SceneRecipe
    from symgen.render.image import RenderImage
    from symgen.tracing.scenes import Scene


def render(
    scene: Scene | SceneRecipe,
    scheme: str | None = None,
    mode: str = "symbolic",
    supersample: int = 1,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    tile_rows: int | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    client: Any = None,
    solver: str = "auto",
    newton_tol: float | None = None,
) -> RenderImage:
    """Render scene's camera view. Returns a RenderImage with per-pixel rgb,
    status, exit, energy_error, evaluations and the scene's maps; with
    supersample = s each pixel traces s x s rays and combines them by the rules
    of symgen.render.samples (rgb and intensity averaged, status and exit of the
    representative sample, evaluations summed). tile_rows: rows per kernel call (bounds
    memory for huge images). progress(done_rays, total_rays) is called while
    rendering. client: a Dask client or scheduler address (symgen[dask]): the
    rows are traced in tiles of tile_rows rows, one task per tile. scheme, dt,
    newton_tol: None takes the scene's (Scene.integration)."""
    from symgen.runtime.checks import check_render_memory, check_threads

    check_threads(threads)
    cam = getattr(scene, "camera", None)  # not a Scene: the renderers say what is wrong
    if cam is not None:
        check_render_memory(cam.height, cam.width, supersample, tile_rows)  # before any work
    options = dict(scheme=scheme, mode=mode, supersample=supersample, threads=threads, progress=progress,
                   tile_rows=tile_rows, dt=dt, max_steps=max_steps, newton_tol=newton_tol, solver=solver)  # fmt: skip
    if client is not None:  # tiles on a Dask cluster (the optional extra symgen[dask])
        return render_distributed(scene, client, **options)
    return render_local(scene, **options)
