"""Scene files: every key of sceneschema.SCHEMA is documented in docs/guide/scene-files.md
and refuses a bad value naming the key; unknown and misplaced keys are refused
naming the nearest valid key or the right table; [definitions]; runtime
parameters; `symgen render FILE --sky`."""

import pathlib
import re

import numpy as np
import pytest

import symgen
from symgen.cli import main as cli
from symgen.errors import InputError
from symgen.tracing import sceneschema as schema
from symgen.tracing.scenefile import load_scene

ROOT = pathlib.Path(__file__).resolve().parent.parent

# a lens of glass n = 1 + c exp(-r^2): every key has a valid value here
BASE = {
    "": 'name = "lens"\ndescription = "a soft lens"\nsky = "procedural"\n',
    "hamiltonian": 'q = ["x", "y", "z"]\np = ["px", "py", "pz"]\nparams = {c = 0.2}\n'
    'H = "(px^2 + py^2 + pz^2) / (2 * n^2)"\n',
    "definitions": 'rr = "x^2 + y^2 + z^2"\nn = "1 + c * exp(-rr)"\n',
    "camera": "position = [-3, 0, 0]\nlook_at = [0, 0, 0]\nup = [0, 0, 1]\nfov_deg = 30\nwidth = 6\nheight = 4\n",
    "integration": 'dt = 0.05\nmax_steps = 2000\nstart = "optical"\nstep_function = "1"\n'
    'sky_lookup = "direction"\nscheme = "gl4"\nnewton_tol = 1e-13\n',
    "objects": 'name = "sky"\ng = "25 - rr"\nshade = "sky"\n',
    "objects2": 'name = "floor"\ng = "z + 2"\nshade = "checker"\nchecker_size = 0.5\n',
}


def _text(over=None, extra=None):
    parts = {**BASE, **(over or {})}
    text = parts[""]
    for t in ("hamiltonian", "definitions", "camera", "integration"):
        text += f"[{t}]\n{parts[t]}" + (extra.get(t, "") if extra else "")
    text += f"[[objects]]\n{parts['objects']}" + (extra.get("objects", "") if extra else "")
    text += f"[[objects]]\n{parts['objects2']}"
    return text


def _load(tmp_path, text):
    f = tmp_path / "scene.toml"
    f.write_text(text)
    return load_scene(f)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def test_base_file_loads_and_renders(tmp_path):
    sc = _load(tmp_path, _text())
    assert (sc.name, sc.dt, sc.max_steps, sc.scheme, sc.newton_tol) == ("lens", 0.05, 2000, "gl4", 1e-13)
    assert sc.camera.fov_deg == 30 and sc.camera.shape == (4, 6)
    img = symgen.render(sc)
    assert set(img.counts()) <= {"sky", "floor"} and img.counts().get("sky", 0) > 0


def _with_key(table, key, value):
    line = f"{key} = {_toml_value(value)}\n"
    if table == "":
        return _text(
            over={"": "\n".join(l for l in BASE[""].splitlines() if not l.startswith(key + " ")) + "\n" + line}
        )
    src = "objects" if table == "objects" else table
    kept = "\n".join(l for l in BASE[src].splitlines() if not l.startswith(key + " ")) + "\n"
    return _text(over={src: kept + line})


# the built-in Kerr scene with its disk: every [kerr] and [disk] key has a valid value here
KERR = {
    "": 'name = "disk"\n',
    "kerr": "a = 0.9\nM = 1.0\nsky_radius = 1000.0\n",
    "disk": 'inner = "isco"\nouter = 20.0\nprograde = true\nemissivity = "novikov-thorne"\nopaque = true\n',
    "camera": "position = [-30, 0, 5]\nlook_at = [0, 0, 0]\nfov_deg = 40\nwidth = 6\nheight = 4\n",
    "integration": "dt = 0.75\nmax_steps = 4000\n",
}


def _kerr_text(over=None, extra=""):
    parts = {**KERR, **(over or {})}
    return parts[""] + "".join(f"[{t}]\n{parts[t]}" for t in ("kerr", "disk", "camera", "integration")) + extra


def _kerr_with_key(table, key, value):
    kept = "\n".join(l for l in KERR[table].splitlines() if not l.startswith(key + " ")) + "\n"
    return _kerr_text(over={table: kept + f"{key} = {_toml_value(value)}\n"})


@pytest.mark.parametrize("spec", [k for k in schema.SCHEMA if k.name != "*"], ids=lambda k: f"{k.table}.{k.name}")
def test_every_key_refuses_a_bad_value(tmp_path, spec):
    text = (
        _kerr_with_key(spec.table, spec.name, spec.bad)
        if spec.table in ("kerr", "disk")
        else _with_key(spec.table, spec.name, spec.bad)
    )
    with pytest.raises(InputError, match=re.escape(f"'{spec.name}'")):
        _load(tmp_path, text)


def test_kerr_file_is_the_builtin_kerr_scene_with_its_disk(tmp_path):
    sc = _load(tmp_path, _kerr_text())
    assert (sc.name, sc.dt, sc.max_steps) == ("disk", 0.75, 4000)
    v = sc.parameters()
    assert (v["M"], v["a"], v["r_out"]) == (1.0, 0.9, 20.0)
    assert v["r_in"] == pytest.approx(2.320883041761887, rel=1e-12)  # the prograde ISCO at a = 0.9 (BPT)
    assert [o.name for o in sc.objects] == ["sky", "captured", "disk", "equator"]
    ref = symgen.scenes.kerr(a=0.9, camera=sc.camera, disk=True)
    assert sc.traced.expr == ref.traced.expr and [o.expr for o in sc.objects] == [o.expr for o in ref.objects]
    assert sc.with_params(a=0.5).parameters()["r_in"] == pytest.approx(4.233, rel=1e-4)  # ISCO at a = 0.5
    thin = _load(tmp_path, _kerr_text(over={"disk": "inner = 6\nouter = 12\nemissivity = 3\nopaque = false\n"}))
    d = thin.info["disk"]
    assert (d.inner, d.outer, d.emissivity, d.opaque, d.prograde) == (6.0, 12.0, 3.0, False, True)
    assert thin.objects[2].transparent is True  # opaque = false: the disk is crossed
    plain = _load(tmp_path, _kerr_text().replace("[disk]\n" + KERR["disk"], ""))
    assert [o.name for o in plain.objects] == ["sky", "captured"]


@pytest.mark.parametrize(
    "text, message",
    [
        (_kerr_text(over={"kerr": "a = 1.2\n"}), r"a must satisfy \|a\| < M"),
        (_kerr_text(over={"disk": "inner = 1.5\n"}), r"disk inner radius 1.5 is inside the photon orbit"),
        (_kerr_text(over={"disk": "inner = 8\nouter = 6\n"}), r"disk outer radius 6.0 must exceed"),
        (_kerr_text(over={"integration": 'scheme = "gl4"\n'}), r"\[integration\]: 'scheme' is set by the built-in"),
        (_kerr_text(extra='[[objects]]\nname = "ball"\ng = "x"\n'), r"\[\[objects\]\] does not go with \[kerr\]"),
        (_kerr_text(over={"kerr": "spin = 0.5\n"}), r"\[kerr\]: unknown key 'spin'"),
        (_kerr_text(over={"disk": "outter = 5\n"}), r"\[disk\]: unknown key 'outter'; did you mean 'outer'"),
        (
            _kerr_text(over={"camera": KERR["camera"] + "a = 0.5\n"}),
            r"'a' does not belong here; it belongs in \[kerr\]",
        ),
        (_text(extra={"integration": "[disk]\nouter = 10\n"}), r"\[disk\] needs a \[kerr\] table"),
    ],
    ids=["spin", "inner", "edges", "scheme", "objects", "kerr-key", "disk-key", "misplaced", "disk-alone"],
)
def test_kerr_file_refuses(tmp_path, text, message):
    with pytest.raises(InputError, match=message):
        _load(tmp_path, text)


def test_definitions_refuse_bad_values(tmp_path):
    with pytest.raises(InputError, match=r"\[definitions\].*rr must be an expression string"):
        _load(tmp_path, _text(over={"definitions": 'rr = 2\nn = "1"\n'}))
    with pytest.raises(InputError, match=r"'x' is already a symbol"):
        _load(tmp_path, _text(over={"definitions": 'x = "1"\nrr = "1"\nn = "1"\n'}))
    with pytest.raises(InputError, match=r"unknown name 'n'"):  # used before it is defined
        _load(tmp_path, _text(over={"definitions": 'rr = "n * x"\nn = "1"\n'}))


def test_definitions_are_substituted(tmp_path):
    sc = _load(tmp_path, _text())
    x, y, z = sc.hamiltonian.q
    c = sc.hamiltonian.param_symbols()[0]
    px, py, pz = sc.hamiltonian.p
    import sympy as sp

    n = 1 + c * sp.exp(-(x**2 + y**2 + z**2))
    assert sp.simplify(sc.hamiltonian.expr - (px**2 + py**2 + pz**2) / (2 * n**2)) == 0
    assert sp.simplify(sc.objects[0].expr - (25 - x**2 - y**2 - z**2)) == 0


@pytest.mark.parametrize(
    "table, key, message",
    [
        ("integration", "dtt", r"\[integration\]: unknown key 'dtt'; did you mean 'dt'\?"),
        ("camera", "fov", r"\[camera\]: unknown key 'fov'; did you mean 'fov_deg'\?"),
        ("objects", "shader", r"\[\[objects\]\] #1: unknown key 'shader'; did you mean 'shade'\?"),
        ("hamiltonian", "param", r"\[hamiltonian\]: unknown key 'param'; did you mean 'params'\?"),
        ("camera", "dt", r"\[camera\]: 'dt' does not belong here; it belongs in \[integration\]"),
        ("integration", "fov_deg", r"\[integration\]: 'fov_deg' does not belong here; it belongs in \[camera\]"),
        ("hamiltonian", "sky", r"\[hamiltonian\]: 'sky' does not belong here; it belongs in the top level"),
    ],
)
def test_unknown_and_misplaced_keys(tmp_path, table, key, message):
    with pytest.raises(InputError, match=message):
        _load(tmp_path, _text(extra={table: f"{key} = 0.1\n"}))


def test_unknown_top_level_key_and_table(tmp_path):
    with pytest.raises(InputError, match=r"unknown key 'integratoin'; did you mean 'integration'\?"):
        _load(tmp_path, _text().replace("[integration]", "[integratoin]"))
    with pytest.raises(InputError, match=r"'dt' does not belong here; it belongs in \[integration\]"):
        _load(tmp_path, "dt = 0.1\n" + _text())


def test_every_key_is_documented():
    """docs/guide/scene-files.md has a row for every key, naming its type and default."""
    page = (ROOT / "docs" / "guide" / "scene-files.md").read_text()
    rows = {}
    for line in page.splitlines():
        m = re.match(r"\| `([\w*]+)` \| `?(\[[\w\[\]]+\]|top level)`? \| ([^|]+) \| ([^|]+) \|", line)
        if m:
            rows[(m.group(2), m.group(1))] = (m.group(3).strip(), m.group(4).strip())
    expected = {
        (("top level" if k.table == "" else ("[[objects]]" if k.table == "objects" else f"[{k.table}]")), k.name)
        for k in schema.SCHEMA
    }
    assert set(rows) == expected
    for k in schema.SCHEMA:
        table = "top level" if k.table == "" else ("[[objects]]" if k.table == "objects" else f"[{k.table}]")
        kind, default = rows[(table, k.name)]
        assert kind == k.kind, k.name
        if k.default is schema.REQUIRED:
            assert default == "required", k.name
        elif k.default not in (None, {}):
            assert _toml_value(list(k.default) if isinstance(k.default, tuple) else k.default) in default, k.name


def test_start_rule_honours_runtime_parameters(tmp_path):
    """One scene file, one kernel, a sweep of a parameter: with_params changes the
    start rule's speed normalisation too (optical start: |dx/dl| = 1 at the camera)."""
    sc = _load(
        tmp_path, _text(over={"camera": "position = [-0.5, 0, 0]\nlook_at = [0, 0, 0]\nwidth = 3\nheight = 3\n"})
    )
    o, d = sc.camera.origins(1), sc.camera.directions()[:1]
    for c in (0.2, 0.5):
        s2 = sc.with_params(c=c)
        q, p = s2.start(s2, o, d)
        n = 1 + c * np.exp(-0.25)
        assert np.linalg.norm(p) == pytest.approx(n**2, rel=1e-12)  # dx/dl = p / n^2 has length 1


def test_cli_render_scene_file_honours_sky_and_param(tmp_path):
    from PIL import Image

    f = tmp_path / "scene.toml"
    f.write_text(_text())
    sky = tmp_path / "red.png"
    Image.new("RGB", (16, 8), (255, 0, 0)).save(sky)
    out = tmp_path / "o.png"
    assert cli(["render", str(f), "--sky", str(sky), "-o", str(out), "-q"]) == 0
    rgb = np.asarray(Image.open(out))
    sc = load_scene(f)
    status = symgen.render(sc).status
    assert np.all(rgb[status == "sky"] == (255, 0, 0))
    assert cli(["render", str(f), "--param", "c=0.3", "-o", str(out), "-q"]) == 0
    assert cli(["render", str(f), "--param", "k=0.3", "-o", str(out), "-q"]) == 2


def test_transparent_masked_object_is_crossed(tmp_path):
    """A transparent disk between two radii in a scene file: crossings recorded, the
    rays go on to the sky; with transparent = false the same rays end on it."""
    ring = 'name = "ring"\ng = "z"\nmask = "(rr - 1) * (4 - rr)"\ndirection = 0\n'
    text = _text(
        over={
            "camera": "position = [0, 0, 3]\nlook_at = [0, 0, 0]\nup = [1, 0, 0]\nfov_deg = 60\n"
            "width = 9\nheight = 9\n",
            "objects2": ring + "transparent = true\n",
        }
    )
    import dataclasses

    sc = _load(tmp_path, text)
    sc = dataclasses.replace(sc, info={**sc.info, "max_crossings": 4})
    o, d = sc.camera.origins(81), sc.camera.directions()
    clear = symgen.trace(sc, o, d)
    assert "ring" not in set(clear.status)
    k = [ob.name for ob in sc.objects].index("ring")
    crossed = (clear.crossings.index == k).any(axis=1)
    assert 0 < crossed.sum() < 81
    sc2 = _load(tmp_path, text.replace("transparent = true", "transparent = false"))
    hit = symgen.trace(sc2, o, d).status == "ring"
    assert np.array_equal(hit, crossed)
