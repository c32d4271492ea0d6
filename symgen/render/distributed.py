"""Rendering on a Dask cluster: the tiles of one image, or many frames, as tasks.

``symgen.render(scene, ..., client=client)`` splits the image into bands of rows
("tiles"), runs each band as one Dask task and assembles the image;
``render_many(scenes, client=client, ...)`` renders each frame of a batch as one
task. Without a client both run locally and nothing changes. See docs/dask.md.

How a worker gets the scene and the compiled kernel
---------------------------------------------------
The scene is pickled once per render (cloudpickle: its sympy expressions,
closures and the procedural sky's star table, about 0.5 MB) into a payload
task; each worker fetches it once and keeps the unpickled scene for the next
tiles (a small per-process cache keyed by a hash of the payload). A Kernel in
the scene (the traced kernel, and the start rule's kernel that the client has
just used) is not pickled as a loaded library: it travels as its *generated C
source* and the worker builds it with ``symgen.build.build`` -- a lookup in the
worker's own symgen cache, a compilation only the first time the worker's
machine sees that source. So a worker neither repeats the sympy code
generation (the slow part, seconds) nor recompiles per task, and the C is the
very text the client compiled. The built ``.so`` itself is not shipped: it is
compiled with ``-march=native`` (``$SYMGEN_MARCH``) and a SIMD width detected
on the building machine, so it may not even load on another CPU, and the
cache key already includes the compiler and flags of the worker's machine.
On one machine (a LocalCluster) the cache directory is shared and the
library built by the client is found at once.

A scene that does not pickle (it holds an open file, a lock, ...) can be
given as a ``SceneRecipe("schwarzschild", rg=1.0, camera=...)``: a built-in
scene name (or a .toml scene file path visible to the workers) and keyword
arguments; every worker then builds the scene itself.

Dask is optional (``pip install symgen[dask]``): it is imported inside the
functions here, never when symgen is imported.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import os
import pickle
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from symgen.errors import InputError
from symgen.render.tiles import check_supersample, render_rows

if TYPE_CHECKING:
    from symgen.render.image import RenderImage
    from symgen.tracing.scenes import Scene

__all__ = [
    "render_distributed",
    "render_many",
    "SceneRecipe",
    "client_for",
    "connect",
    "measure_tile_sizes",
    "worker_info",
]

_DASK_HINT = "install the optional extra: pip install 'symgen[dask]' (dask[distributed])"


def _require_distributed():
    try:
        import distributed
    except ImportError as e:  # pragma: no cover - exercised only without dask
        raise InputError(f"distributed rendering needs dask: {_DASK_HINT}") from e
    return distributed


# --- scenes that do not pickle: a recipe --------------------------------------------
class SceneRecipe:
    """How to build a scene on a worker instead of pickling it: a built-in scene
    name (symgen.scenes.BUILTIN) with keyword arguments, or the path of a .toml
    scene file (which every worker must be able to read)."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        self.name = str(name)
        self.kwargs = kwargs

    def build(self) -> Scene:
        from symgen.tracing import scenes

        if self.name in scenes.BUILTIN:
            return scenes.BUILTIN[self.name](**self.kwargs)
        if self.name.endswith(".toml"):
            if self.kwargs:
                raise InputError("a scene file recipe takes no keyword arguments")
            from symgen.tracing.scenefile import load_scene

            return load_scene(self.name)
        raise InputError(
            f"unknown scene {self.name!r}: a recipe names one of {', '.join(scenes.BUILTIN)} or a .toml scene file"
        )

    def __repr__(self):
        args = "".join(f", {k}={v!r}" for k, v in self.kwargs.items())
        return f"SceneRecipe({self.name!r}{args})"


# --- shipping kernels as source ------------------------------------------------------
_libraries = {}  # (source hash, defines) -> (path, build info, loaded library), per process
_rebuilt = []  # descriptions of the kernels rebuilt here (worker_info)
_libraries_lock = threading.Lock()


def _kernel_defines(kern):
    return tuple(getattr(kern, "defines", ()))


def _reduce_kernel(kern):
    """Pickle a Kernel as its generated source (+ the attributes that are not the
    loaded library); the worker compiles or finds it in its own cache. If the
    source/defines do not reproduce the kernel's cache key (build.py changed in a
    way this module does not know), fall back to regenerating it on the worker."""
    from symgen.build import cache as build

    defines = _kernel_defines(kern)
    try:
        same = build.cache_key(kern.built_source, defines) == kern.build_info.get("key")
    except Exception:
        same = False
    if not same:
        return _regenerate_kernel, (kern.hamiltonian, kern.scheme.name, kern.mode, tuple(kern.events))
    state = {k: v for k, v in vars(kern).items() if k not in ("_lib", "library", "build_info")}
    state["_siblings"] = {}  # a worker compiles a sibling (the full kernel, ...) if it needs one
    state["scheme"] = kern.scheme.name  # Scheme holds lambdas; the name is enough
    return _rebuild_kernel, (state, defines)


def _regenerate_kernel(ham, scheme, mode, events):
    from symgen.runtime.kernel import Kernel

    return Kernel(ham, scheme=scheme, mode=mode, events=list(events) or None)


def _rebuild_kernel(state, defines):
    """A Kernel from shipped source, without sympy: build (a cache lookup after the
    first time on this machine) and load the library once per process. Each
    unpickled Kernel is its own object: kernels with the same source may belong
    to Hamiltonians with different default parameters (a sweep over rg)."""
    from symgen.build import cache as build
    from symgen.integrators.registry import get as get_scheme  # (symgen.schemes is also a function's name)
    from symgen.runtime import ffi as ffi_mod
    from symgen.runtime import kernel as kmod

    key = (hashlib.sha256(state["built_source"].encode()).hexdigest(), tuple(defines))
    with _libraries_lock:
        if key not in _libraries:
            path, info = build.build(state["built_source"], tuple(defines))
            _libraries[key] = (path, dict(info, shipped=True), ffi_mod.open_library(path))
            _rebuilt.append(
                {
                    "library": str(path),
                    "cached": info.get("cached"),
                    "key": info.get("key"),
                    "scheme": state["scheme"],
                    "seconds": info.get("seconds"),
                }
            )
        path, info, lib = _libraries[key]
    k = kmod.Kernel.__new__(kmod.Kernel)
    k.__dict__.update(state)
    k.scheme = get_scheme(state["scheme"])
    k._lib, k.library, k.build_info = lib, path, dict(info)
    return k


_pickler_class = []


def _dumps(obj):
    """cloudpickle, with Kernel objects reduced to their source (see above)."""
    if not _pickler_class:
        from collections import ChainMap

        import cloudpickle

        from symgen.runtime.kernel import Kernel

        class Pickler(cloudpickle.Pickler):
            # the C pickler reads dispatch_table when it is created: a class attribute
            dispatch_table = ChainMap({Kernel: _reduce_kernel}, cloudpickle.Pickler.dispatch_table)

        _pickler_class.append(Pickler)
    buf = io.BytesIO()
    _pickler_class[0](buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def _tracing_key(kern):
    """The key under which symgen.tracing caches this kernel, so that a worker can
    put the shipped kernel there (None if tracing's cache is not a dict)."""
    from symgen.tracing import trace as tracing

    cache = getattr(tracing, "_kernels", None)
    if not isinstance(cache, dict):
        return None
    return next((k for k, v in cache.items() if v is kern), None)


def _pack(scene, scheme, mode, solver="auto", warm=True):
    """(token, payload bytes, scene on the client). Builds the traced kernel here
    (it is needed to ship its source) and, with warm, runs the start rule on one
    ray so that its kernel is built too and errors show up before any task runs."""
    from symgen.tracing import trace as tracing

    if isinstance(scene, SceneRecipe):
        recipe, scene = scene, scene.build()
        blob = _dumps(("recipe", recipe, None, None))
    else:
        recipe = None
    kern, _ = tracing.kernel_for(scene, scheme, mode, solver)  # the one trace() will use
    if warm:
        cam = scene.camera
        scene.start(scene, cam.origins(1), cam.directions(rows=[0])[:1])
    if recipe is None:
        try:
            blob = _dumps(("scene", scene, kern, _tracing_key(kern)))
        except Exception as e:
            raise InputError(
                f"scene {scene.name!r} does not pickle ({type(e).__name__}: {e}); "
                "render a symgen.SceneRecipe(name, **kwargs) instead, "
                "which every worker builds itself"
            ) from e
    return hashlib.sha256(blob).hexdigest()[:20], blob, scene


_scenes = OrderedDict()  # token -> Scene, per worker process (a few recent ones)
_scenes_lock = threading.Lock()
_MAX_SCENES = 16


def _worker_scene(token, blob):
    """The scene of a payload, unpickled once per worker process."""
    with _scenes_lock:
        if token in _scenes:
            _scenes.move_to_end(token)
            return _scenes[token]
        kind, obj, kern, key = pickle.loads(blob)
        scene = obj.build() if kind == "recipe" else obj
        if kern is not None and key is not None:
            from symgen.tracing import trace as tracing

            cache = getattr(tracing, "_kernels", None)
            if isinstance(cache, dict):
                cache.setdefault(key, kern)
        _scenes[token] = scene
        while len(_scenes) > _MAX_SCENES:
            _scenes.popitem(last=False)
        return scene


def _payload(blob):
    return blob


def worker_info():
    """What this process holds (run it on the workers: client.run(worker_info)):
    its pid, the scenes it keeps, and each library it built or found in its cache
    for shipped source (whether it was a cache hit, its key, the seconds it took)."""
    return {"pid": os.getpid(), "scenes": list(_scenes), "kernels": list(_rebuilt)}


# --- one tile -----------------------------------------------------------------------
def _tile_task(blob, token, r0, r1, opts):
    t0 = time.perf_counter()
    scene = _worker_scene(token, blob)
    t1 = time.perf_counter()
    out = render_rows(scene, r0, r1, **opts)  # exactly as symgen.render computes one tile
    out["seconds"] = time.perf_counter() - t0
    out["setup_seconds"] = t1 - t0  # > 0 on a worker's first tile of a scene: unpickle, load kernels
    out["pid"] = os.getpid()
    return out


def _frame_task(blob, token, kwargs):
    from symgen.render.tiles import render_local as render

    scene = _worker_scene(token, blob)
    return render(scene, **kwargs)


# --- the client side ------------------------------------------------------------------
def _default_tile_rows(h, w, s2, nthreads):
    """About 4 tiles per worker thread, so that a worker that drew the tiles across
    the hole is not left running while the others idle, but at least 4096 rays per
    tile: each tile pays a fixed cost (25-50 ms here, most of it trace()'s
    lambdify of the energy) that swamps small tiles (measured in docs/dask.md)."""
    rows = -(-h // (4 * max(1, nthreads)))
    rows = max(rows, -(-4096 // (w * s2)))
    return max(1, min(h, rows, 2_000_000 // (w * s2)))


def _address_or_client(fn):
    """fn(first, client, ...) also takes a scheduler address for client: a client is
    opened for the call and closed after it (client_for)."""

    @functools.wraps(fn)
    def call(first, client=None, *args, **kwargs):
        if isinstance(client, str):
            with client_for(client) as c:
                return fn(first, c, *args, **kwargs)
        return fn(first, client, *args, **kwargs)

    return call


@_address_or_client
def render_distributed(
    scene,
    client,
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
    """symgen.render(scene, ..., client=client): the same image, bit for bit, traced
    in bands of tile_rows rows, one Dask task per band (default: about 4 bands per
    worker thread, each of at least 4096 rays). client: a distributed.Client or a
    scheduler address. threads: kernel threads per task (default 1: the
    parallelism is Dask's worker threads).
    progress(done_rays, total_rays) is called as tiles arrive. A worker that dies
    loses nothing: Dask reruns its tiles elsewhere (at most
    distributed.scheduler.allowed-failures times per tile)."""
    distributed = _require_distributed()
    check_supersample(supersample)
    if tile_rows is not None and (isinstance(tile_rows, bool) or not isinstance(tile_rows, int) or tile_rows < 1):
        raise InputError(f"tile_rows must be a positive integer, got {tile_rows!r}")
    t0 = time.perf_counter()
    token, blob, scene = _pack(scene, scheme, mode, solver)
    cam = scene.camera
    h, w, s2 = cam.height, cam.width, supersample * supersample
    nthreads = sum(client.nthreads().values()) or 1
    if tile_rows is None:
        tile_rows = _default_tile_rows(h, w, s2, nthreads)
    opts = {
        "scheme": scheme,
        "mode": mode,
        "supersample": supersample,
        "threads": 1 if threads is None else threads,
        "dt": dt,
        "max_steps": max_steps,
        "solver": solver,
        "newton_tol": newton_tol,
    }
    job = hashlib.sha256((token + repr(sorted(opts.items())) + str(tile_rows)).encode()).hexdigest()[:12]
    payload = client.submit(_payload, blob, key=f"symgen-scene-{token}", pure=False)
    # a copy on every worker before the tiles are placed: a task goes where its inputs
    # are, and with few tiles (not queued by the scheduler) all would go to one worker
    client.replicate([payload])
    bands = [(r0, min(h, r0 + tile_rows)) for r0 in range(0, h, tile_rows)]
    futures = {
        client.submit(_tile_task, payload, token, r0, r1, opts, key=f"symgen-tile-{job}-{r0}"): (r0, r1)
        for r0, r1 in bands
    }
    from symgen.render.assemble import Assembler, provenance

    image = Assembler(h, w)
    total, done = h * w * s2, 0
    tile_seconds, pids = [], set()
    try:
        for fut in distributed.as_completed(list(futures)):
            r0, r1 = futures[fut]
            out = fut.result()
            image.put(r0, r1, out)
            tile_seconds.append((r0, r1, out["seconds"], out["pid"]))
            pids.add(out["pid"])
            fut.release()
            done += (r1 - r0) * w * s2
            if progress:
                progress(done, total)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        payload.release()
    meta = {
        "scene": scene.name,
        "scheme": scene.integration(scheme)[0],
        "mode": mode,
        "seconds": time.perf_counter() - t0,
        "width": w,
        "height": h,
        "supersample": supersample,
        "scheduler": getattr(getattr(client, "scheduler", None), "address", None),
        "tiles": len(bands),
        "tile_rows": tile_rows,
        "worker_processes": len(pids),
        "tile_seconds": sorted(tile_seconds),
        "provenance": provenance(scene, scheme, mode, dt, max_steps, newton_tol),
    }
    return image.image(meta)


@_address_or_client
def render_many(
    scenes: Sequence[Scene | SceneRecipe],
    client: Any = None,
    progress: Callable[[int, int], None] | None = None,
    **render_kwargs: Any,
) -> list[RenderImage]:
    """Render every scene (frames of an animation, values of a parameter sweep):
    a list of RenderImage in the order given. With a Dask client (or scheduler
    address) each frame is one task, rendered on a worker by symgen.render with
    render_kwargs (threads defaults to 1 per task there); without one, frame after
    frame here. Items may be Scenes or SceneRecipes. progress(done_frames,
    total_frames) is called as frames arrive."""
    from symgen.render.tiles import render_local as render

    scenes = list(scenes)
    if "client" in render_kwargs:
        raise InputError("render_many takes client= itself, not inside render_kwargs")
    if client is None:
        out = []
        for i, s in enumerate(scenes):
            out.append(render(s.build() if isinstance(s, SceneRecipe) else s, **render_kwargs))
            if progress:
                progress(i + 1, len(scenes))
        return out
    distributed = _require_distributed()
    if callable(render_kwargs.get("progress")):
        raise InputError("a per-frame progress callback cannot run on the workers")
    kwargs = dict(render_kwargs)
    kwargs.setdefault("threads", 1)
    check_supersample(kwargs.get("supersample", 1))
    scheme, mode = kwargs.get("scheme"), kwargs.get("mode", "symbolic")
    futures = {}
    for i, s in enumerate(scenes):
        # the payload rides in the task itself: each is used once, and tasks without
        # inputs are handed to whichever worker is free (no pull towards a data holder)
        token, blob, _ = _pack(s, scheme, mode, kwargs.get("solver", "auto"))
        job = hashlib.sha256((token + repr(sorted(kwargs.items()))).encode()).hexdigest()[:12]
        futures[client.submit(_frame_task, blob, token, kwargs, key=f"symgen-frame-{job}-{i}")] = i
    images = [None] * len(scenes)
    try:
        for n, fut in enumerate(distributed.as_completed(list(futures)), 1):
            images[futures[fut]] = fut.result()
            fut.release()
            if progress:
                progress(n, len(scenes))
    except BaseException:
        client.cancel(list(futures))
        raise
    return images


# --- connecting (the CLI's --scheduler) -----------------------------------------------
CONNECT_TIMEOUT = 10.0  # seconds to reach a scheduler (a local cluster gets at least LOCAL_START_TIMEOUT)
LOCAL_START_TIMEOUT = 120.0


def _within(timeout, what, fn):
    """fn() in a helper thread, given up after timeout seconds: a server that accepts
    the connection and never answers made distributed.Client wait forever, whatever
    its own timeout said."""
    box = {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as e:
            box["error"] = e

    t = threading.Thread(target=run, daemon=True, name="symgen-connect")
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise InputError(
            f"{what}: no answer within {timeout:g} s (is a Dask scheduler running there? "
            "--scheduler-timeout / connect(timeout=) sets how long to wait)"
        )
    if "error" in box:
        raise box["error"]
    return box["value"]


def _scheduler_file_address(path):
    import json

    from symgen.files import read_limited

    data = read_limited(path, 1 << 20, "Dask scheduler file")
    try:
        address = json.loads(data)["address"]
        if not isinstance(address, str):
            raise TypeError
    except (ValueError, KeyError, TypeError):
        raise InputError(f"Dask scheduler file {path!r} is not a scheduler file (JSON with an 'address')") from None
    return address


def connect(address, timeout: float = CONNECT_TIMEOUT):
    """A distributed.Client for a scheduler address ("tcp://host:8786", a scheduler
    file *.json), or "local" / "local:N" for a LocalCluster of N single-threaded
    worker processes on this machine (default: one per core). Every step is bounded
    in time: InputError after `timeout` seconds without an answer."""
    from symgen.runtime.checks import _as_positive_float, thread_limit

    timeout = _as_positive_float(timeout, "timeout")
    distributed = _require_distributed()
    address = str(address)
    if address == "local" or address.startswith("local:"):
        n = address.partition(":")[2]
        limit = thread_limit()
        try:
            n = int(n) if n else (os.cpu_count() or 1)
        except ValueError:
            n = None
        if n is None or not 1 <= n <= limit:
            raise InputError(f"--scheduler local:N needs an integer N from 1 to {limit}, got {address!r}")

        def start():
            cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = distributed.Client(cluster)
            client._symgen_cluster = cluster  # closed with the client by client_for
            return client

        return _within(max(timeout, LOCAL_START_TIMEOUT), f"starting {n} local Dask workers", start)
    if address.endswith(".json"):
        where = f"the Dask scheduler of {address}"
        address = _scheduler_file_address(address)
    else:
        where = f"the Dask scheduler at {address}"
    try:
        return _within(timeout, f"cannot reach {where}", lambda: distributed.Client(address, timeout=f"{timeout}s"))
    except (OSError, TimeoutError, ValueError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"cannot reach {where}: {' '.join(str(e).split())}") from e


@contextlib.contextmanager
def client_for(address, timeout: float = CONNECT_TIMEOUT):
    """with client_for(args.scheduler) as client: None (and no dask import) for a
    None address, else connect(address, timeout), closed on exit."""
    if address is None:
        yield None
        return
    client = connect(address, timeout=timeout)
    try:
        yield client
    finally:
        cluster = getattr(client, "_symgen_cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()


# --- measuring tile sizes -------------------------------------------------------------
def measure_tile_sizes(
    size=128,
    tile_rows=(1, 2, 4, 8, 16, 32, 64, 128),
    n_workers=2,
    repeat=5,
    fov_deg=20.0,
    look_at=(0.0, 0.0, 0.0),
    scheme=None,
    out=print,
):
    """Wall time of a size x size schwarzschild render on a LocalCluster of
    n_workers single-threaded worker processes for each tile size, against one
    local process with threads=1 (and, for reference, with OpenMP on every core).
    The configurations take turns `repeat` times and the best time of each is
    kept, so that load from other processes hits them alike; every image is
    checked to be identical to the local one. Prints a markdown table and the
    load average; returns the rows."""
    distributed = _require_distributed()
    from symgen.render.tiles import render_local as render
    from symgen.tracing import scenes
    from symgen.tracing.camera import Camera

    tile_rows = [t for t in tile_rows if t <= size]
    cam = Camera(position=(-30, 0, 0), look_at=look_at, up=(0, 0, 1), fov_deg=fov_deg, width=size, height=size)
    scene = scenes.schwarzschild(rg=1.0, camera=cam)
    load0 = os.getloadavg()
    ref = render(scene, scheme=scheme, threads=1)  # warm: kernels built
    row_cost = ref.evaluations.sum(axis=1)
    best = {}

    def keep(name, seconds, img=None):
        if name not in best or seconds < best[name][0]:
            best[name] = (seconds, img)

    with (
        distributed.LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        render_distributed(scene, client, scheme=scheme, tile_rows=1)  # warm the workers
        for _ in range(repeat):
            keep("threads=1", render(scene, scheme=scheme, threads=1).meta["seconds"])
            keep("openmp", render(scene, scheme=scheme).meta["seconds"])
            for tr in tile_rows + [None]:
                img = render_distributed(scene, client, scheme=scheme, tile_rows=tr)
                if not all(
                    np.array_equal(getattr(img, f), getattr(ref, f))
                    for f in ("rgb", "status", "exit", "energy_error", "evaluations")
                ):
                    raise AssertionError(f"tile_rows={tr}: image differs from the local render")
                keep(tr, img.meta["seconds"], img)
    load1 = os.getloadavg()
    t_local = best["threads=1"][0]
    out(
        f"{size}x{size} schwarzschild, camera (-30, 0, 0) looking at {tuple(look_at)}, "
        f"fov {fov_deg:g} deg, {scheme}: {int(ref.evaluations.sum()):,} evaluations, {ref.counts()}; "
        f"evaluations per row {int(row_cost.min()):,} to {int(row_cost.max()):,}, "
        f"per pixel {int(ref.evaluations.min()):,} to {int(ref.evaluations.max()):,}"
    )
    half = row_cost[: size // 2].sum() / row_cost.sum()
    out(f"the top half of the rows holds {100 * half:.0f}% of the evaluations")
    out(
        f"one process, threads=1: {t_local:.2f} s; one process, OpenMP on {os.cpu_count()} cores: "
        f"{best['openmp'][0]:.2f} s (best of {repeat}, taking turns with the rows below)"
    )
    out("")
    out("| tile rows | tiles | wall (s) | speed-up vs threads=1 | slowest tile (s) | busy per worker (s) |")
    out("|---:|---:|---:|---:|---:|---|")
    rows = []
    for tr in tile_rows + [None]:
        wall, img = best[tr]
        per_worker = {}
        for _, _, s, pid in img.meta["tile_seconds"]:
            per_worker[pid] = per_worker.get(pid, 0.0) + s
        row = {
            "tile_rows": img.meta["tile_rows"],
            "default": tr is None,
            "tiles": img.meta["tiles"],
            "seconds": wall,
            "speedup": t_local / wall,
            "slowest_tile": max(s for _, _, s, _ in img.meta["tile_seconds"]),
            "busy": sorted(per_worker.values(), reverse=True),
        }
        rows.append(row)
        label = f"{row['tile_rows']} (default)" if tr is None else str(tr)
        out(
            f"| {label} | {row['tiles']} | {wall:.2f} | {row['speedup']:.2f} | {row['slowest_tile']:.2f} | "
            + " / ".join(f"{b:.2f}" for b in row["busy"])
            + " |"
        )
    out("")
    out(f"load average (1 min) {load0[0]:.2f} before, {load1[0]:.2f} after, on {os.cpu_count()} cores")
    return rows


if __name__ == "__main__":  # python -m symgen.render.distributed [SIZE] [REPEAT]
    import sys

    # the functions of the imported module, not of __main__ (which cloudpickle ships by value)
    from symgen.render.distributed import measure_tile_sizes as _measure

    # python -m symgen.render.distributed SIZE REPEAT FOV LOOK_AT_Z
    _measure(
        size=int(sys.argv[1]) if len(sys.argv) > 1 else 128,
        repeat=int(sys.argv[2]) if len(sys.argv) > 2 else 5,
        fov_deg=float(sys.argv[3]) if len(sys.argv) > 3 else 20.0,
        look_at=(0.0, 0.0, float(sys.argv[4]) if len(sys.argv) > 4 else 0.0),
    )
