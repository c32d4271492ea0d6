"""Scene files are untrusted data: the paths they name stay in the scene file's
folder (unless the caller opts in) and resolve against it, only regular files
are read (with a size limit that does not trust st_size), every unreadable path
gets the same message, no string of the API goes through sympify, and names
that Python's parser would merge (NFKC) are refused. Through the API and the CLI."""

import os
import threading

import numpy as np
import pytest
import sympy as sp
from helpers import memory_limit, one_line_error, run_cli, run_python, straight_rays_scene

import symgen
from symgen import HamiltonianError, InputError
from symgen.tracing.scenefile import load_scene

SCENE = straight_rays_scene("position = [0, 0, 0]\nlook_at = [1, 0, 0]", "dt = 0.5", 2)


def _scene_file(folder, sky=None, text=SCENE):
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / "scene.toml"
    f.write_text((f"sky = {sky!r}\n" if sky is not None else "") + text)
    return f


def _png(path, w=8, h=4):
    from PIL import Image

    Image.fromarray(np.full((h, w, 3), 200, dtype=np.uint8)).save(path, format="PNG")
    return path


_LIMIT = memory_limit(4)


def _api_child(call):
    """load_scene in a child with bounded memory and time (reading /dev/zero must not take the machine)."""
    code = (
        "from symgen.tracing.scenefile import load_scene\n"
        f"try:\n    {call}\nexcept Exception as e:\n    print(type(e).__name__, e)\n"
    )
    return run_python("-c", code, timeout=60, preexec_fn=_LIMIT)


# --- confinement ------------------------------------------------------------------------
@pytest.mark.parametrize("where", ["absolute", "dotdot", "symlink"])
def test_sky_path_outside_the_scene_folder_is_refused(tmp_path, where):
    outside = _png(tmp_path / "outside.png")
    folder = tmp_path / "scenes"
    folder.mkdir()
    if where == "absolute":
        sky = str(outside)
    elif where == "dotdot":
        sky = "../outside.png"
    else:
        (folder / "link.png").symlink_to(outside)
        sky = "link.png"
    f = _scene_file(folder, sky)
    with pytest.raises(InputError, match=r"outside the scene file's folder.*allow_outside") as info:
        load_scene(f)
    assert type(info.value) is InputError
    sc = load_scene(f, allow_outside=True)  # the caller's explicit opt-in
    assert sc.sky.width == 8 and sc.sky.height == 4
    one_line_error(
        run_cli("render", f, "-o", tmp_path / "o.png"), "outside the scene file's folder", "--allow-outside-paths"
    )
    out = run_cli("render", f, "--allow-outside-paths", "-q", "-o", tmp_path / "o.png")
    assert out.returncode == 0, out.stderr[-2000:]


def test_relative_sky_path_resolves_against_the_scene_folder(tmp_path, monkeypatch):
    folder = tmp_path / "scenes"
    _png(folder.mkdir() or folder / "sky.png", w=16, h=8)
    f = _scene_file(folder, "sky.png")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _png(elsewhere / "sky.png", w=6, h=3)  # a decoy in the current directory
    monkeypatch.chdir(elsewhere)
    sc = load_scene(f)
    assert (sc.sky.width, sc.sky.height) == (16, 8)
    out = run_cli("render", f, "-q", "-o", tmp_path / "o.png", cwd=elsewhere)
    assert out.returncode == 0, out.stderr[-2000:]


# --- only regular files, a size limit that does not trust st_size --------------------------
def _load_in_thread(f, **kw):
    box = {}
    t = threading.Thread(target=_load_into, args=(box, f), kwargs=kw, daemon=True)
    t.start()
    t.join(30)
    assert not t.is_alive(), f"loading {f} hangs"
    return box


def test_scene_file_that_is_a_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    box = _load_in_thread(fifo)
    assert isinstance(box.get("error"), InputError) and "cannot read scene file" in str(box["error"]), box
    one_line_error(run_cli("render", fifo, timeout=60), "cannot read scene file", fifo)


def test_scene_file_linked_to_dev_zero_is_refused(tmp_path):
    link = tmp_path / "scene.toml"
    link.symlink_to("/dev/zero")
    out = _api_child(f"load_scene({str(link)!r})")
    assert out.stdout.startswith("InputError") and "cannot read scene file" in out.stdout, out
    one_line_error(run_cli("render", link, timeout=60, preexec_fn=_LIMIT), "cannot read scene file")


@pytest.mark.skipif(not os.path.exists("/proc/self/pagemap"), reason="needs Linux /proc")
def test_size_limit_does_not_trust_st_size(tmp_path):
    """/proc/self/pagemap is a regular file with st_size 0 and gigabytes of content."""
    assert os.stat("/proc/self/pagemap").st_size == 0
    out = _api_child("load_scene('/proc/self/pagemap')")
    assert out.stdout.startswith("InputError") and "larger than 1000000 bytes" in out.stdout, out
    one_line_error(run_cli("render", "/proc/self/pagemap", timeout=60, preexec_fn=_LIMIT), "larger than 1000000 bytes")


def test_sky_in_the_folder_that_is_a_fifo_is_refused_without_hanging(tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    os.mkfifo(folder / "sky.png")
    f = _scene_file(folder, "sky.png")
    box = _load_in_thread(f)
    assert isinstance(box.get("error"), InputError), box


def _load_into(box, f, **kw):
    try:
        box["scene"] = load_scene(f, **kw)
    except Exception as e:
        box["error"] = e


def test_one_message_for_every_unreadable_sky_path(tmp_path):
    """Missing, a directory, a FIFO, a device: no message tells which (no existence oracle)."""
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "dir.png").mkdir()
    os.mkfifo(folder / "fifo.png")
    (folder / "zero.png").symlink_to("/dev/zero")
    messages = {}
    for name in ("missing.png", "dir.png", "fifo.png", "zero.png"):
        f = _scene_file(folder, name)
        box = _load_in_thread(f, allow_outside=True)
        assert isinstance(box.get("error"), InputError), (name, box)
        messages[name] = str(box["error"]).replace(name, "NAME")
    assert len(set(messages.values())) == 1, messages


# --- no sympify of strings -----------------------------------------------------------------
def test_split_strings_are_not_evaluated(tmp_path):
    marker = tmp_path / "marker"
    q, p = sp.symbols("q p")
    code = f"__import__('pathlib').Path({str(marker)!r}).touch() or q"
    with pytest.raises(HamiltonianError, match=r"split.*sympy expression.*str"):
        symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p], split=[code, "p**2/2"])
    assert not marker.exists(), "a split string was run as Python"


def test_event_strings_are_not_evaluated(tmp_path):
    marker = tmp_path / "marker"
    q, p = sp.symbols("q p")
    H = symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p])
    code = f"__import__('pathlib').Path({str(marker)!r}).touch() or q"
    with pytest.raises(InputError):  # parsed by the whitelisting parser: a call of __import__ is refused
        symgen.compile(H, scheme="gl4", events=[code])
    assert not marker.exists(), "an event string was run as Python"


def test_parameter_names_must_be_identifiers():
    q, p = sp.symbols("q p")
    with pytest.raises(HamiltonianError, match=r"parameter name 'a\+b' is not an identifier"):
        symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p], params={"a+b": 1.0})


# --- Unicode normalisation ------------------------------------------------------------------
def test_names_that_normalise_to_another_declared_name_are_refused(tmp_path):
    text = SCENE.replace(
        'H = "(px^2 + py^2 + pz^2) / 2"',
        'H = "(px^2 + py^2 + pz^2) / 2 * fi + \ufb01"\nparams = {fi = 1.0, "\ufb01" = 2.0}',
    )
    f = _scene_file(tmp_path, text=text)
    with pytest.raises(InputError, match="\ufb01.*fi|fi.*\ufb01") as info:
        load_scene(f)
    assert "NFKC" in str(info.value) or "normalis" in str(info.value)
    one_line_error(run_cli("render", f), "fi")


def test_a_name_written_in_another_normal_form_is_the_declared_name(tmp_path):
    """Python's parser turns the fullwidth \uff5a into z: declared as \uff5a, it must still be found."""
    text = SCENE.replace('q = ["x", "y", "z"]', 'q = ["x", "y", "\uff5a"]').replace("z^2", "\uff5a^2")
    sc = load_scene(_scene_file(tmp_path, text=text))
    assert len(sc.hamiltonian.q) == 3
