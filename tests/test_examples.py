"""Every file in examples/ runs: the scene files load and render (small), the
scripts run with a small image size; the Kerr scene file agrees with the
built-in Kerr scene; the ensemble example equals separate calls."""

import importlib.util
import pathlib
import runpy
import sys

import numpy as np
import pytest

import symgen
from symgen.tracing.scenefile import load_scene

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_scene_file_renders(path):
    sc = load_scene(path)
    c = sc.camera
    img = symgen.render(sc.with_camera(symgen.Camera(c.position, c.look_at, c.up, c.fov_deg, 12, 8)))
    assert not set(img.counts()) & {"max_steps", "newton_failed", "non_finite"}, img.counts()


SIZED = [p for p in sorted(EXAMPLES.glob("*.py")) if "[SIZE] [OUTDIR]" in p.read_text()]


@pytest.mark.parametrize("path", SIZED, ids=lambda p: p.name)
def test_script_runs(path, tmp_path, monkeypatch):
    """The image scripts (usage: script [SIZE] [OUTDIR]) at 16 pixels."""
    monkeypatch.setattr(sys, "argv", [str(path), "16", str(tmp_path)])
    runpy.run_path(str(path), run_name="__main__")
    assert list(tmp_path.iterdir()), "the script wrote nothing"


def test_kerr_scene_file_is_the_builtin_kerr_scene():
    sc = load_scene(EXAMPLES / "kerr.toml")
    cam = symgen.Camera(sc.camera.position, sc.camera.look_at, sc.camera.up, sc.camera.fov_deg, 10, 8)
    f = symgen.render(sc.with_camera(cam).with_params(a=0.7))
    b = symgen.render(symgen.scenes.kerr(a=0.7, camera=cam))
    assert np.array_equal(f.status, b.status)
    sky = f.status == "sky"
    assert np.max(np.abs(f.exit[sky] - b.exit[sky])) < 1e-6


def test_kerr_disk_scene_file_is_the_disk_of_the_script():
    """examples/kerr_disk.toml declares the scene of examples/kerr_disk.py: same maps."""
    from symgen.tracing.disk import ThinDisk

    sc = load_scene(EXAMPLES / "kerr_disk.toml")
    inc = np.radians(80)
    cam = symgen.Camera((-45 * np.sin(inc), 0, 45 * np.cos(inc)), (0, 0, 0), (0, 0, 1), 50, 16, 10)
    f = symgen.render(sc.with_camera(cam))
    b = symgen.render(symgen.scenes.kerr(a=0.9, camera=cam, disk=ThinDisk(inner="isco", outer=15.0)))
    assert np.array_equal(f.status, b.status) and f.counts()["disk"] > 20  # 37 of 160
    for name in ("intensity", "redshift", "hit_radius", "image_order"):
        np.testing.assert_array_equal(f.maps[name], b.maps[name])


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ensemble_over_a_parameter():
    """examples/ensemble_params.py: one call over 16 values of lam equals the
    16 separate calls, and the energy of every member is kept to round-off."""
    ex = _load("ensemble_params")
    r, lam, e0, e1 = ex.main(n=16, steps=400, verbose=False)
    assert np.all(r.status == "ok") and r.info["packets"]
    assert np.max(np.abs(e1 / e0 - 1)) < 1e-13
    k = symgen.compile(symgen.models.henon_heiles(), scheme="gl8", hessian=False)
    for i in (0, 7, 15):
        one = k.integrate(
            [0.1, -0.05], [0.25, 0.15], 0.05, 400, params={"lam": lam[i]}, solver="fixed_point", t_eval=r.t
        )
        np.testing.assert_allclose(r.q_traj[i], one.q_traj, rtol=1e-14, atol=1e-15)
    assert np.ptp(r.q[:, 0]) > 1e-3  # lam changes the orbits
