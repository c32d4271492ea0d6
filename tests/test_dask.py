"""Rendering on Dask (the optional extra symgen[dask]) on a LocalCluster of two
single-threaded worker processes: tiles and frames give the local render bit for
bit, kernels travel as source and are built once per worker, a worker killed
mid-render loses no tile, and the core never imports dask."""

import os
import signal
import subprocess
import sys
import textwrap
import threading

# dask is part of the test extra: without it these tests fail (an ImportError), they do not skip
import dask
import distributed
import numpy as np
import pytest

import symgen
from symgen.errors import InputError
from symgen.render import distributed as sgd

FIELDS = ("rgb", "status", "exit", "energy_error", "evaluations")


def camera(size=32, fov=20.0):
    # narrow: the shadow of the hole (radius ~5 deg seen from r = 30) fills the middle
    return symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=fov, width=size, height=size)


def assert_identical(a, b):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f
        assert np.array_equal(x, y), f"{f} differs"


@pytest.fixture(scope="module")
def scene():
    return symgen.scenes.schwarzschild(rg=1.0, camera=camera())


@pytest.fixture(scope="module")
def reference(scene):
    img = symgen.render(scene, threads=1)
    counts = img.counts()
    assert counts.get("captured", 0) > 50 and counts.get("sky", 0) > 50  # both kinds of pixel
    return img


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    # the workers inherit $SYMGEN_CACHE_DIR (set by conftest.py): they find the client's builds;
    # their scratch space is the test's own directory (removed after the run), not $TMPDIR
    scratch = str(tmp_path_factory.mktemp("dask"))
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 3, "temporary-directory": scratch}),
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
    ):
        yield cluster


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as c:
        yield c


def test_tiles_give_the_local_render_bit_for_bit(client, scene, reference):
    done = []
    img = symgen.render(scene, client=client, tile_rows=3, progress=lambda d, n: done.append((d, n)))
    assert_identical(img, reference)
    assert img.meta["tiles"] == 11 and img.meta["worker_processes"] == 2  # 32 = 10 x 3 + 2
    assert done[-1] == (32 * 32, 32 * 32) and len(done) == 11
    # the default tile size, and a scheduler address instead of a client
    assert_identical(symgen.render(scene, client=client.scheduler.address), reference)


def test_supersampled_tiles(client):
    sc = symgen.scenes.schwarzschild(rg=1.0, camera=camera(size=12))
    ref = symgen.render(sc, supersample=2, threads=1)
    assert_identical(symgen.render(sc, supersample=2, client=client, tile_rows=5), ref)
    with pytest.raises(InputError, match="supersample"):
        symgen.render(sc, supersample=0, client=client)


def test_kernels_travel_as_source_and_are_built_once_per_worker(client, scene, reference):
    symgen.render(scene, client=client, tile_rows=2)
    info = client.run(sgd.worker_info)
    assert len(info) == 2
    for w in info.values():
        # one traced kernel (the scene's gl8; its start rule is numpy), loaded from the
        # shipped source: a cache hit here (one machine, one cache), never a sympy run or a compile
        assert sorted(k["scheme"] for k in w["kernels"]) == ["gl8"]
        assert all(k["cached"] for k in w["kernels"])
    from symgen.tracing import trace as tracing

    local, _ = tracing.kernel_for(scene, None, "symbolic")  # the kernel trace() uses
    assert {k["key"] for w in info.values() for k in w["kernels"] if k["scheme"] == "gl8"} == {local.build_info["key"]}


def test_render_many_frames_and_a_parameter_sweep(client):
    cam = camera(size=12)
    frames = [symgen.scenes.schwarzschild(rg=rg, camera=cam) for rg in (0.5, 1.0, 1.5)]
    frames.append(sgd.SceneRecipe("schwarzschild", rg=1.0, camera=camera(size=12, fov=30)))
    local = sgd.render_many(frames)  # no client: frame after frame, here
    got = []
    remote = sgd.render_many(frames, client=client, progress=lambda d, n: got.append(d))
    assert len(remote) == 4 and sorted(got) == [1, 2, 3, 4]
    for a, b in zip(remote, local):
        assert_identical(a, b)
    assert [img.counts().get("captured", 0) for img in remote[:3]] == sorted(
        img.counts().get("captured", 0) for img in remote[:3]
    )  # a bigger hole each
    assert_identical(local[1], symgen.render(frames[1]))


def test_a_scene_that_does_not_pickle_asks_for_a_recipe(client, reference):
    sc = symgen.scenes.schwarzschild(rg=1.0, camera=camera())
    sc.info["lock"] = threading.Lock()
    with pytest.raises(InputError, match="SceneRecipe"):
        symgen.render(sc, client=client)
    recipe = sgd.SceneRecipe("schwarzschild", rg=1.0, camera=camera())
    assert_identical(symgen.render(recipe, client=client, tile_rows=8), reference)


def test_cli_scheduler(client, tmp_path):
    with sgd.client_for(None) as none:
        assert none is None
    from symgen import cli

    out = tmp_path / "bh.png"
    assert (
        cli.main(
            [
                "render",
                "schwarzschild",
                "--size",
                "16x16",
                "-q",
                "-o",
                str(out),
                "--scheduler",
                client.scheduler.address,
            ]
        )
        == 0
    )
    assert out.stat().st_size > 0


def test_a_worker_killed_mid_render_loses_no_tile(cluster, client, scene, reference):
    client.wait_for_workers(2, timeout=120)
    symgen.render(scene, client=client, tile_rows=8)  # both workers warm
    before = client.run(os.getpid)
    victim = sorted(before.values())[0]
    killed = []

    def progress(done, total):  # after the first tile has arrived
        if not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(done)

    img = symgen.render(scene, client=client, tile_rows=1, progress=progress)
    assert killed and killed[0] < 32 * 32
    assert_identical(img, reference)  # complete and identical
    log = getattr(cluster.scheduler, "transition_log", None)
    if log is not None:  # the tiles the victim held went back to the scheduler
        lost = [
            t
            for t in log
            if str(t[0]).startswith("symgen-tile-")
            and t[1] == "processing"
            and t[2] != "memory"
            and "worker" in str(t[4])
        ]
        assert lost
    client.wait_for_workers(2, timeout=120)  # the nanny restarted it
    after = client.run(os.getpid)
    assert victim not in after.values() and len(after) == 2


def test_the_core_does_not_import_dask():
    code = textwrap.dedent("""
        import sys
        import symgen, symgen.render.distributed
        cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), fov_deg=20, width=4, height=4)
        img = symgen.render(symgen.scenes.schwarzschild(rg=1.0, camera=cam), threads=1)
        assert img.counts(), img
        mods = [m for m in sys.modules if m.split(".")[0] in ("dask", "distributed")]
        print("LOADED", mods)
        sys.exit(1 if mods else 0)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert r.returncode == 0, r.stdout + r.stderr
