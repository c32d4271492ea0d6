"""Every file in examples/ runs: the scene files load and render (small), the
scripts run with a small image size; the Kerr scene file agrees with the
built-in Kerr scene."""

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
