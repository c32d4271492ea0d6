"""The `symgen` command behaves as a Python user expects: `python -m symgen`,
`--version`, `--dt` and `--newton-tol`, a non-zero exit and a one-line summary when
pixels fail, unknown scenes answered with the built-in ones, a word on stderr while
a kernel is generated and compiled, an honest first time estimate, scene
descriptions in full, and scene files on Python 3.10 (tomli)."""

import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import LENS_SCENE, with_size

import symgen
from symgen import cli, models
from symgen.tracing import scenes

ROOT = Path(__file__).resolve().parent.parent


def test_python_m_symgen_and_version():
    r = subprocess.run([sys.executable, "-m", "symgen", "--version"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"symgen {symgen.__version__}"
    # one version source: the package metadata (pyproject's dynamic version) reads it too
    assert 'version = {attr = "symgen._version.__version__"}' in (ROOT / "pyproject.toml").read_text()


@pytest.mark.parametrize(
    "name, expect",
    [("blackhole", "unknown scene 'blackhole'"), ("schwarzchild", "did you mean 'schwarzschild'")],
)
def test_unknown_scene_lists_the_built_in_ones(name, expect, capsys, tmp_path):
    assert cli.main(["render", name, "-q", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert expect in err and all(s in err for s in scenes.BUILTIN)
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x.png").exists()


def test_a_missing_scene_file_is_named_as_a_file(capsys, tmp_path):
    path = tmp_path / "mine.toml"
    assert cli.main(["render", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"scene file '{path}': it does not exist" in err and "unknown scene" not in err


def test_failed_pixels_give_a_summary_and_exit_1(capsys, tmp_path):
    # a step far too long for the implicit solve: every ray fails, none is painted as sky
    out = tmp_path / "bh.png"
    code = cli.main(["render", "schwarzschild", "--size", "6x6", "--dt", "20", "-q", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and out.stat().st_size > 0  # the image is still written
    assert err.strip().splitlines()[-1] == "symgen: 36 of 36 pixels newton_failed; try a smaller --dt"


def test_dt_and_newton_tol_reach_the_integrator(capsys, tmp_path):
    out = tmp_path / "bh.png"
    code = cli.main(
        ["render", "schwarzschild", "--size", "6x6", "--dt", "0.5", "--newton-tol", "1e-12", "-q", "-o", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    sc = with_size(scenes.schwarzschild(), 6)
    ref = symgen.render(sc, dt=0.5, newton_tol=1e-12)
    default = symgen.render(sc)
    from PIL import Image

    np.testing.assert_array_equal(np.asarray(Image.open(out)), ref.to_srgb8())
    assert ref.evaluations.sum() != default.evaluations.sum()  # the options changed the integration


def test_failure_summary_names_every_failure():
    assert cli.failure_summary({"sky": 10, "captured": 5}, 15) is None
    line = cli.failure_summary({"sky": 4, "max_steps": 2, "non_finite": 9}, 15)
    assert line == "9 of 15 pixels non_finite, 2 max_steps; try a smaller --dt"


def test_scenes_are_described_in_full(capsys):
    assert cli.main(["scenes"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for name, text in scenes.describe():
        assert f"{name} {text}" in out
    # the mirage's description is a whole paragraph, not its first line
    assert "so the medium must end before that height." in out


def test_generation_and_compilation_are_announced(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("SYMGEN_CACHE_DIR", str(tmp_path / "cache"))
    with caplog.at_level(logging.INFO, logger="symgen"):
        symgen.compile(models.harmonic(dim=1, omega=1.7), scheme="euler")
    text = caplog.text
    assert "generating C for" in text and "compiling the kernel with" in text and "compiled in" in text
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="symgen"):
        symgen.compile(models.harmonic(dim=1, omega=1.7), scheme="euler")  # from the cache: silent
    assert "generating" not in caplog.text and "compiling" not in caplog.text


def test_progress_estimate_ignores_the_time_before_tracing(monkeypatch):
    """The bar exists while the kernel compiles (5 s here); the rays then take
    10 s at a constant rate. The first estimate shown must be about the 10 s left,
    not the ~100 s that counting the compile time from the bar's creation gave."""
    now = [0.0]
    monkeypatch.setattr(cli.time, "perf_counter", lambda: now[0])

    class Out:
        text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    out = Out()
    bar = cli.ProgressBar(stream=out)
    total = 100_000
    now[0] = 5.0  # compilation done: tracing starts
    estimates = []
    for k in range(0, 101):
        now[0] = 5.0 + 0.1 * k
        bar(k * total // 100, total)
        eta = bar.eta(k * total // 100, total, now[0])
        if eta is not None:
            estimates.append((10.0 - 0.1 * k, eta))
    left, first = estimates[0]
    assert abs(first - left) < 0.05 * left, (first, left)
    assert "eta     ? s" in out.text.split("\r")[1]  # nothing is guessed from the first rays


def test_scene_files_parse_without_tomllib(tmp_path):
    """Python 3.10 has no tomllib: the scene-file reader falls back to tomli."""
    f = tmp_path / "lens.toml"
    f.write_text(LENS_SCENE + '[[objects]]\nname = "sky"\ng = "x^2 + y^2 + z^2 - 9"\n')
    code = (
        "import sys; sys.modules['tomllib'] = None\n"  # import tomllib now raises ImportError
        "from symgen.tracing.scenefile import load_scene, tomllib\n"
        "assert tomllib.__name__ == 'tomli', tomllib\n"
        f"s = load_scene({str(f)!r}); print(s.name, [o.name for o in s.objects])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "['sky']" in r.stdout
