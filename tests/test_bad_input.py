"""Bad input: every case raises the exact symgen exception type with a message
that names the problem (and, where there is one, the fix). Arrays in unusual
memory layouts are accepted by copying. Non-smooth functions compile and are
differentiated almost everywhere. See docs/robustness.md."""

import time

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import Camera, ExpressionTooLargeError, HamiltonianError, InputError, UnsupportedFunctionError, scenes
from symgen.codegen import budget
from symgen.model import hamiltonian
from symgen.tracing.scenefile import load_scene

q, p, a = sp.symbols("q p a")
x, y, px, py, lam = sp.symbols("x y px py lam")


def H1(expr, qs=(q,), ps=(p,), **kw):
    return symgen.Hamiltonian(expr, list(qs), list(ps), **kw)


@pytest.fixture(scope="module")
def kern():
    """A 2-dof kernel with one parameter (lam), gl4."""
    ham = symgen.Hamiltonian(
        (px**2 + py**2) / 2 + (x**2 + y**2) / 2 + lam * x**2 * y, [x, y], [px, py], params={lam: 0.1}
    )
    return symgen.compile(ham, scheme="gl4")


Q0 = np.array([[0.1, 0.2], [0.3, -0.1]])
P0 = np.array([[0.0, 0.1], [0.2, 0.0]])


def _integ(k, q0=Q0, p0=P0, **kw):
    args = {"dt": 0.01, "steps": 5, **kw}
    return k.integrate(q0, p0, **args)


def _deep(levels):
    """A tree of 3 * 2**levels operations built in a few milliseconds (shared subtrees)."""
    e = q
    for _ in range(levels):
        e = e * e + sp.sin(e)
    return e


# (id, call(kernel), exact exception type, regex the message must match)
CASES = [
    # --- the expression and its declaration ---------------------------------------
    ("H-string", lambda k: H1("p**2/2"), HamiltonianError, r"must be a sympy expression, got str.*sympy\.symbols"),
    ("H-list", lambda k: H1([p**2]), HamiltonianError, r"must be a sympy expression, got list"),
    ("H-None", lambda k: H1(None), HamiltonianError, r"must be a sympy expression, got NoneType"),
    ("H-matrix", lambda k: H1(sp.Matrix([p**2])), HamiltonianError, r"must be a sympy expression"),
    ("H-equation", lambda k: H1(sp.Eq(p**2, q)), HamiltonianError, r"must be a sympy expression, got Equality"),
    (
        "free-symbol",
        lambda k: H1(p**2 / 2 + a * q),
        HamiltonianError,
        r"free symbols a .*neither in q, p nor params.*params=\{symbol: value\}",
    ),
    ("duplicate-q", lambda k: H1(p**2 + q, qs=(q, q), ps=(p, a)), HamiltonianError, r"more than once in q and p: q"),
    ("q-p-overlap", lambda k: H1(p**2 + q, qs=(q,), ps=(q,)), HamiltonianError, r"more than once in q and p: q"),
    (
        "same-name-two-symbols",
        lambda k: H1(p**2 + q + sp.Symbol("q", positive=True), qs=(q,), ps=(sp.Symbol("q", positive=True),)),
        HamiltonianError,
        r"share the name q.*own name",
    ),
    (
        "len-q-ne-len-p",
        lambda k: H1(p**2 + q, qs=(q,), ps=(p, a)),
        HamiltonianError,
        r"q has 1 coordinates but p has 2 momenta; give exactly one momentum per coordinate",
    ),
    ("empty-q", lambda k: H1(sp.Integer(1), qs=(), ps=()), HamiltonianError, r"q is empty"),
    ("q-not-symbol", lambda k: H1(p**2, qs=(q + 1,)), HamiltonianError, r"Symbols only.*sympy\.symbols"),
    ("q-string", lambda k: H1(p**2, qs=("q",)), HamiltonianError, r"Symbols only; 'q' is a str"),
    ("complex-I", lambda k: H1(p**2 + sp.I * q), HamiltonianError, r"complex constant I; a Hamiltonian must be real"),
    ("complex-python", lambda k: H1(p**2 + (1 + 2j) * q), HamiltonianError, r"complex constant"),
    ("zoo", lambda k: H1(p**2 + q / sp.Integer(0)), HamiltonianError, r"non-finite constant zoo.*division by zero"),
    ("nan", lambda k: H1(p**2 + sp.nan * q), HamiltonianError, r"non-finite constant nan"),
    ("oo", lambda k: H1(p**2 + sp.oo * q), HamiltonianError, r"non-finite constant oo"),
    (
        "constant-overflows-double",
        lambda k: H1(p**2 + sp.Integer(10) ** 400 * q),
        HamiltonianError,
        r"too large for a double",
    ),
    (
        "param-is-coordinate",
        lambda k: H1(p**2 + q, params={q: 1.0}),
        HamiltonianError,
        r"parameter q is also a coordinate or momentum",
    ),
    (
        "param-non-numeric",
        lambda k: H1(p**2 + a * q, params={a: "x"}),
        HamiltonianError,
        r"parameter a has non-numeric value 'x'",
    ),
    (
        "param-nan",
        lambda k: H1(p**2 + a * q, params={a: float("nan")}),
        HamiltonianError,
        r"parameter a has non-finite value",
    ),
    ("params-not-dict", lambda k: H1(p**2 + a * q, params=[1.0]), HamiltonianError, r"params must be a dict"),
    # --- functions the C printer cannot print ----------------------------------------
    (
        "gamma",
        lambda k: symgen.compile(H1(p**2 + sp.gamma(q))),
        UnsupportedFunctionError,
        r"uses gamma, which symgen cannot print to C; supported functions: .*exp.*Rewrite",
    ),
    ("besselj", lambda k: symgen.compile(H1(p**2 + sp.besselj(0, q))), UnsupportedFunctionError, r"uses besselj"),
    (
        "undefined-function",
        lambda k: symgen.compile(H1(p**2 + sp.Function("f")(q))),
        UnsupportedFunctionError,
        r"uses f,",
    ),
    (
        "Derivative",
        lambda k: symgen.compile(H1(p**2 + sp.Derivative(sp.Function("V")(q), q))),
        UnsupportedFunctionError,
        r"uses Derivative",
    ),
    (
        "Integral",
        lambda k: symgen.compile(H1(p**2 + sp.Integral(q * a, (a, 0, 1)))),
        UnsupportedFunctionError,
        r"uses Integral",
    ),
    ("floor", lambda k: symgen.compile(H1(p**2 + sp.floor(q))), UnsupportedFunctionError, r"uses floor"),
    ("Heaviside", lambda k: symgen.compile(H1(p**2 + sp.Heaviside(q))), UnsupportedFunctionError, r"uses Heaviside"),
    (
        "unsupported-in-autodiff",
        lambda k: symgen.compile(H1(p**2 + sp.gamma(q)), mode="autodiff"),
        UnsupportedFunctionError,
        r"uses gamma",
    ),
    (
        "unsupported-in-object",
        lambda k: symgen.compile(H1(p**2 / 2 + q**2 / 2), events=[sp.loggamma(q)]),
        UnsupportedFunctionError,
        r"object 0 uses loggamma",
    ),
    (
        "unknown-symbol-in-object",
        lambda k: symgen.compile(H1(p**2 / 2 + q**2 / 2), events=[a - q]),
        UnsupportedFunctionError,
        r"object 0 uses symbols a that are not coordinates",
    ),
    # --- too large ------------------------------------------------------------------
    (
        "huge-expression",
        lambda k: H1(p**2 / 2 + _deep(20)),
        ExpressionTooLargeError,
        r"H has 3145728 operations, more than the limit of 2000000; .*Simplify H.*MAX_OPS",
    ),
    (
        "over-codegen-budget",
        lambda k: symgen.compile(H1(p**2 / 2 + _deep(14))),
        ExpressionTooLargeError,
        r"H has 49152 operations to print unrolled, more than the code-generation budget of 20000 "
        r"\(symgen\.codegen\.budget\.MAX_UNROLLED_OPS\)",
    ),
    # --- compile() arguments ----------------------------------------------------------
    (
        "compile-not-hamiltonian",
        lambda k: symgen.compile(p**2 / 2),
        InputError,
        r"takes a symgen\.Hamiltonian, got Mul",
    ),
    (
        "unknown-scheme",
        lambda k: symgen.compile(H1(p**2 / 2 + q**2 / 2), scheme="gl5"),
        InputError,
        r"unknown scheme 'gl5'; available: .*gl4",
    ),
    (
        "unknown-mode",
        lambda k: symgen.compile(H1(p**2 / 2 + q**2 / 2), mode="numeric"),
        InputError,
        r"unknown mode 'numeric'; available: symbolic, autodiff",
    ),
    # --- arrays -------------------------------------------------------------------------
    (
        "shape-wrong-d",
        lambda k: _integ(k, q0=np.zeros((2, 3))),
        InputError,
        r"q0 must have shape \(2,\) or \(N, 2\), got \(2, 3\)",
    ),
    ("shape-3d", lambda k: _integ(k, q0=np.zeros((2, 2, 2))), InputError, r"q0 must have shape .*got \(2, 2, 2\)"),
    ("shape-scalar", lambda k: _integ(k, q0=0.5), InputError, r"q0 must have shape .*got \(\)"),
    ("shape-N-mismatch", lambda k: _integ(k, q0=np.zeros((3, 2))), InputError, r"q0 and p0 have different shapes"),
    (
        "dtype-strings",
        lambda k: _integ(k, q0=np.array([["a", "b"], ["c", "d"]])),
        InputError,
        r"q0 must be an array of real numbers",
    ),
    ("dtype-complex", lambda k: _integ(k, p0=P0 + 1j), InputError, r"p0 must be real, got a complex array"),
    (
        "dtype-object",
        lambda k: _integ(k, q0=np.array([[None, 1.0], [0.0, 0.0]], dtype=object)),
        InputError,
        r"q0 must be an array of real numbers",
    ),
    ("ragged", lambda k: _integ(k, q0=[[0.1, 0.2], [0.3]]), InputError, r"q0 must be an array of real numbers"),
    ("dict-as-array", lambda k: _integ(k, q0={"x": 1}), InputError, r"q0 must be an array of real numbers"),
    (
        "nan-in-q0",
        lambda k: _integ(k, q0=np.array([[0.1, 0.2], [np.nan, 0.0]])),
        InputError,
        r"q0 contains NaN or inf \(first in trajectory 1\)",
    ),
    ("inf-in-p0", lambda k: _integ(k, p0=np.array([[0.0, np.inf], [0.0, 0.0]])), InputError, r"p0 contains NaN or inf"),
    ("energy-shape", lambda k: k.energy(np.zeros(3), np.zeros(3)), InputError, r"q must have shape \(2,\)"),
    ("derivatives-nan", lambda k: k.derivatives(np.full((1, 2), np.nan), np.zeros((1, 2))), InputError, r"NaN or inf"),
    # --- scalars ------------------------------------------------------------------------
    ("dt-zero", lambda k: _integ(k, dt=0), InputError, r"dt must be finite and nonzero \(negative: backward\), got 0"),
    ("dt-nan", lambda k: _integ(k, dt=float("nan")), InputError, r"dt must be finite and nonzero"),
    ("dt-inf", lambda k: _integ(k, dt=float("inf")), InputError, r"dt must be finite and nonzero"),
    ("dt-text", lambda k: _integ(k, dt="fast"), InputError, r"dt must be a number, got 'fast'"),
    ("steps-negative", lambda k: _integ(k, steps=-1), InputError, r"steps must be >= 0, got -1"),
    ("steps-float", lambda k: _integ(k, steps=1.5), InputError, r"steps must be an integer, got 1\.5"),
    ("steps-bool", lambda k: _integ(k, steps=True), InputError, r"steps must be an integer, got True"),
    ("steps-overflow-C-long", lambda k: _integ(k, steps=2**70), InputError, r"steps must be <= "),
    ("save_every-zero", lambda k: _integ(k, save_every=0), InputError, r"save_every must be >= 1"),
    (
        "unknown-solver",
        lambda k: _integ(k, solver="bfgs"),
        InputError,
        r"unknown solver 'bfgs'; available: newton, fixed_point",
    ),
    (
        "unknown-parameter",
        lambda k: _integ(k, params={"mu": 1.0}),
        InputError,
        r"unknown parameter 'mu'; this Hamiltonian has: lam",
    ),
    (
        "parameter-nan",
        lambda k: _integ(k, params={"lam": float("nan")}),
        InputError,
        r"parameter lam has non-finite value",
    ),
    ("parameter-text", lambda k: _integ(k, params={"lam": "0.2"}), InputError, r"parameter lam must be a real number"),
    ("params-list", lambda k: _integ(k, params=[0.2]), InputError, r"params must be a dict"),
    (
        "threads-zero",
        lambda k: _integ(k, threads=0),
        InputError,
        r"threads must be an integer from 1 to \d+ .*got (0|-3)",
    ),
    ("newton_tol-zero", lambda k: _integ(k, newton_tol=0.0), InputError, r"newton_tol must be finite and > 0"),
    ("newton_maxiter-zero", lambda k: _integ(k, newton_maxiter=0), InputError, r"newton_maxiter must be >= 1"),
    (
        "part-not-compiled",
        lambda k: k.derivatives(Q0, P0, part=1),
        InputError,
        r"part 1 is not compiled for scheme gl4",
    ),
    (
        "trace-without-objects",
        lambda k: k.trace(Q0, P0, dt=0.1, max_steps=10),
        InputError,
        r"compiled without objects: compile\(\.\.\., events=\[\.\.\.\]\)",
    ),
]


@pytest.mark.parametrize("call, exc, match", [pytest.param(c, e, m, id=i) for i, c, e, m in CASES])
def test_bad_input_raises_exact_type_and_says_why(kern, call, exc, match):
    with pytest.raises(exc, match=match) as info:
        call(kern)
    assert type(info.value) is exc, f"{type(info.value).__name__} instead of {exc.__name__}"
    assert isinstance(info.value, (ValueError, RuntimeError)) and isinstance(info.value, symgen.SymgenError)


@pytest.mark.filterwarnings("error")
def test_complex_states_are_refused_before_any_cast(kern):
    """No numpy ComplexWarning ('discards the imaginary part') on the way to the error."""
    with pytest.raises(InputError, match="q0 must be real"):
        kern.integrate(Q0 + 1j, P0, dt=0.1, steps=1)


def test_fixed_point_solver_only_for_gauss_legendre():
    k = symgen.compile(H1(p**2 / 2 + q**2 / 2), scheme="rk4")
    with pytest.raises(InputError, match=r"fixed_point.*Gauss-Legendre.*not rk4"):
        k.integrate([0.1], [0.0], dt=0.1, steps=3, solver="fixed_point")


# --- cameras and scenes ------------------------------------------------------------------
CAM = dict(position=(-30, 0, 0), look_at=(0, 0, 0))
FLAT = symgen.Hamiltonian(sum(s**2 for s in sp.symbols("k0:3")) / 2, sp.symbols("x0:3"), sp.symbols("k0:3"))
R = sp.sqrt(sum(s**2 for s in FLAT.q))


def _scene(**kw):
    args = dict(
        name="t",
        description="t",
        hamiltonian=FLAT,
        traced=FLAT,
        camera=Camera(**CAM, width=4, height=4),
        objects=[scenes.SceneObject("sky", 40 - R, None)],
        start=scenes._optical_start(FLAT),
    )
    args.update(kw)
    return scenes.Scene(**args)


SCENE_CASES = [
    ("fov-zero", lambda: Camera(**CAM, fov_deg=0), r"fov_deg must satisfy 0 < fov_deg < 180, got 0"),
    ("fov-180", lambda: Camera(**CAM, fov_deg=180), r"0 < fov_deg < 180"),
    ("fov-nan", lambda: Camera(**CAM, fov_deg=float("nan")), r"0 < fov_deg < 180"),
    ("fov-text", lambda: Camera(**CAM, fov_deg="60"), r"fov_deg must be a number"),
    ("width-zero", lambda: Camera(**CAM, width=0), r"width must be in 1\.\.16384, got 0"),
    ("width-float", lambda: Camera(**CAM, width=10.0), r"width must be a positive int"),
    ("height-huge", lambda: Camera(**CAM, height=100_000), r"height must be in 1\.\.16384"),
    ("look_at-is-position", lambda: Camera(position=(1, 1, 1), look_at=(1, 1, 1)), r"look_at must differ from"),
    ("up-parallel", lambda: Camera(position=(0, 0, 0), look_at=(0, 0, 5)), r"up .* is parallel to the view direction"),
    ("up-zero", lambda: Camera(**CAM, up=(0, 0, 0)), r"up must be a non-zero vector"),
    ("position-nan", lambda: Camera(position=(np.nan, 0, 0), look_at=(0, 0, 0)), r"position must be finite"),
    ("position-2d", lambda: Camera(position=(1, 0), look_at=(0, 0, 0)), r"position must be a 3-vector"),
    ("position-text", lambda: Camera(position="abc", look_at=(0, 0, 0)), r"position must be a 3-vector"),
    ("position-overflow", lambda: Camera(position=(1e308, 0, 0), look_at=(-1e308, 0, 0)), r"overflows"),
    ("bh-rg-negative", lambda: scenes.schwarzschild(rg=-1), r"rg must be finite and >= 0, got -1"),
    ("bh-rg-text", lambda: scenes.schwarzschild(rg="big"), r"rg must be a finite number, got 'big'"),
    ("bh-rg-nan", lambda: scenes.schwarzschild(rg=float("nan")), r"rg must be a finite number"),
    (
        "bh-sky-inside-camera",
        lambda: scenes.schwarzschild(sky_radius=10),
        r"sky_radius \(10\) must exceed the camera's distance 30",
    ),
    ("bh-camera-in-horizon", lambda: scenes.schwarzschild(rg=50), r"inside the horizon"),
    ("bh-camera-not-camera", lambda: scenes.schwarzschild(camera="front"), r"camera must be a symgen\.Camera, got str"),
    ("bh-dt-zero", lambda: scenes.schwarzschild(dt=0), r"scene dt must be finite and > 0, got 0"),
    ("bh-dt-text", lambda: scenes.schwarzschild(dt="x"), r"scene dt must be a finite number"),
    ("bh-max_steps-zero", lambda: scenes.schwarzschild(max_steps=0), r"max_steps must be an integer >= 1, got 0"),
    ("bh-max_steps-float", lambda: scenes.schwarzschild(max_steps=1.5), r"max_steps must be an integer"),
    (
        "bh-sky-missing-file",
        lambda: scenes.schwarzschild(sky="/nonexistent/sky.png"),
        r"cannot read sky image '/nonexistent/sky.png': it does not exist or is not a readable regular file",
    ),
    ("bh-sky-not-an-image", lambda: scenes.schwarzschild(sky="/etc/hostname"), r"sky: .*not an image"),
    ("mirage-ground-above", lambda: scenes.mirage(ground=0.3), r"ground must be below the camera \(< 0\)"),
    (
        "mirage-sky-too-high",
        lambda: scenes.mirage(sky_height=5),
        r"sky_height 5 is where n = 0\.85 - b z\^3 <= 0; lower it",
    ),
    ("mirage-temperature-nan", lambda: scenes.mirage(temperature=float("nan")), r"temperature must be a finite number"),
    ("mirage-sky_radius-negative", lambda: scenes.mirage(sky_radius=-1), r"sky_radius must be > 0"),
    (
        "mirage-camera-above-sky",
        lambda: scenes.mirage(camera=Camera(position=(0, 0, 2), look_at=(1, 0, 0))),
        r"camera must be inside the sky",
    ),
    ("fisheye-radius-zero", lambda: scenes.fisheye(radius=0), r"radius must be > 0"),
    ("fisheye-ball-negative", lambda: scenes.fisheye(ball=-1), r"ball must be > 0"),
    (
        "fisheye-camera-at-centre",
        lambda: scenes.fisheye(camera=Camera(position=(0, 0, 0), look_at=(1, 0, 0))),
        r"must not sit at the lens centre",
    ),
    (
        "fisheye-sky-inside-camera",
        lambda: scenes.fisheye(sky_radius=1),
        r"sky_radius \(1\) must exceed the camera's distance",
    ),
    ("scene-no-objects", lambda: _scene(objects=[]), r"at least one object"),
    (
        "scene-duplicate-names",
        lambda: _scene(objects=[scenes.SceneObject("sky", 40 - R), scenes.SceneObject("sky", R - 1)]),
        r"object names must be unique",
    ),
    (
        "scene-reserved-name",
        lambda: _scene(objects=[scenes.SceneObject("max_steps", 40 - R)]),
        r"reserved for outcomes",
    ),
    ("scene-sky_lookup", lambda: _scene(sky_lookup="normal"), r"sky_lookup must be 'position' or 'direction'"),
    ("scene-camera", lambda: _scene(camera=None), r"camera must be a symgen\.Camera"),
]


@pytest.mark.parametrize("call, match", [pytest.param(c, m, id=i) for i, c, m in SCENE_CASES])
def test_bad_camera_and_scene_values(call, match):
    with pytest.raises(InputError, match=match) as info:
        call()
    assert type(info.value) is InputError and isinstance(info.value, ValueError)


@pytest.fixture(scope="module")
def small_scene():
    return _scene(dt=5.0, max_steps=20)


RENDER_CASES = [
    (
        "supersample-zero",
        lambda s: symgen.render(s, supersample=0),
        r"supersample must be an integer from 1 to 8, got 0",
    ),
    ("supersample-nine", lambda s: symgen.render(s, supersample=9), r"supersample must be an integer from 1 to 8"),
    ("supersample-bool", lambda s: symgen.render(s, supersample=True), r"supersample must be an integer"),
    ("render-scheme", lambda s: symgen.render(s, scheme="xx"), r"unknown scheme 'xx'"),
    ("render-mode", lambda s: symgen.render(s, mode="xx"), r"unknown mode 'xx'"),
    ("render-dt-negative", lambda s: symgen.render(s, dt=-1.0), r"dt must be finite and > 0"),
    ("render-tile_rows-zero", lambda s: symgen.render(s, tile_rows=0), r"tile_rows must be"),
    ("render-tile_rows-negative", lambda s: symgen.render(s, tile_rows=-1), r"tile_rows must be"),
    ("render-max_steps-zero", lambda s: symgen.render(s, max_steps=0), r"max_steps must be >= 1, got 0"),
    ("trace-dt-zero", lambda s: symgen.trace(s, [[0, 0, 0]], [[1, 0, 0]], dt=0), r"dt must be finite and > 0, got 0"),
    ("trace-zero-direction", lambda s: symgen.trace(s, [[0, 0, 0]], [[0, 0, 0]]), r"directions contain a zero vector"),
    (
        "trace-nan-direction",
        lambda s: symgen.trace(s, [[0, 0, 0]], [[np.nan, 0, 0]]),
        r"directions contains NaN or inf",
    ),
    ("trace-direction-shape", lambda s: symgen.trace(s, [[0, 0, 0]], [[1, 0]]), r"directions must have shape \(N, 3\)"),
    ("trace-origin-text", lambda s: symgen.trace(s, [["a", 0, 0]], [[1, 0, 0]]), r"origins must be an \(N, 3\) array"),
    (
        "trace-count-mismatch",
        lambda s: symgen.trace(s, np.zeros((2, 3)), np.eye(3)),
        r"origins \(2, 3\) and directions \(3, 3\) differ",
    ),
    ("trace-solver", lambda s: symgen.trace(s, [[0, 0, 0]], [[1, 0, 0]], solver="xx"), r"unknown solver 'xx'"),
    (
        "trace-threads",
        lambda s: symgen.trace(s, [[0, 0, 0]], [[1, 0, 0]], threads=-3),
        r"threads must be an integer from 1 to \d+ .*got (0|-3)",
    ),
]


@pytest.mark.parametrize("call, match", [pytest.param(c, m, id=i) for i, c, m in RENDER_CASES])
def test_bad_render_and_trace_arguments(small_scene, call, match):
    with pytest.raises(InputError, match=match) as info:
        call(small_scene)
    assert type(info.value) is InputError


# --- scene files -------------------------------------------------------------------------
GOOD = {
    "hamiltonian": 'q = ["x", "y", "z"]\np = ["px", "py", "pz"]\nH = "(px^2 + py^2 + pz^2) / 2"\n',
    "camera": "position = [0, 0, 0]\nlook_at = [1, 0, 0]\nwidth = 4\nheight = 4\n",
    "integration": "dt = 0.5\n",
    "objects": 'name = "sky"\ng = "2 - sqrt(x^2 + y^2 + z^2)"\nshade = "sky"\n',
}


def _toml(**over):
    parts = {**GOOD, **over}
    text = ""
    for table in ("hamiltonian", "camera", "integration"):
        if parts[table] is not None:
            text += f"[{table}]\n{parts[table]}"
    if parts["objects"] is not None:
        text += f"[[objects]]\n{parts['objects']}"
    return text


SCENEFILE_CASES = [
    ("missing-file", None, r"does not exist"),
    ("not-toml", "this is = = not toml", r"not valid TOML"),
    ("binary", b"\xff\xfe\x00garbage", r"cannot read scene file"),
    ("no-hamiltonian", _toml(hamiltonian=None), r"missing table \[hamiltonian\]"),
    (
        "bad-symbol-name",
        _toml(hamiltonian='q = ["x; import os", "y", "z"]\np = ["px", "py", "pz"]\nH = "px^2"\n'),
        r"'x; import os' is not a valid symbol name",
    ),
    (
        "duplicate-names",
        _toml(hamiltonian='q = ["x", "x", "z"]\np = ["px", "py", "pz"]\nH = "px^2"\n'),
        r"a name is used twice",
    ),
    (
        "unknown-name-in-H",
        _toml(hamiltonian='q = ["x", "y", "z"]\np = ["px", "py", "pz"]\nH = "w * px^2"\n'),
        r"unknown name 'w'.*declare it",
    ),
    (
        "camera-unknown-key",
        _toml(camera="position = [0, 0, 0]\nlook_at = [1, 0, 0]\nzoom = 2\n"),
        r"\[camera\]: .*zoom",
    ),
    (
        "camera-bad-fov",
        _toml(camera="position = [0, 0, 0]\nlook_at = [1, 0, 0]\nfov_deg = 500\n"),
        r"0 < fov_deg < 180",
    ),
    # a top-level key must come before the first table
    (
        "integration-not-table",
        "integration = 3\n" + _toml(integration=None),
        r"'integration' must be a table \[integration\], got 3",
    ),
    ("dt-negative", _toml(integration="dt = -0.5\n"), r"'dt' must be a positive number, got -0\.5"),
    ("dt-text", _toml(integration='dt = "fast"\n'), r"'dt' must be a positive number, got 'fast'"),
    ("max_steps-float", _toml(integration="max_steps = 2.5\n"), r"'max_steps' must be a positive integer"),
    (
        "bad-start",
        _toml(integration='start = "teleport"\n'),
        r"'start' must be one of 'optical', 'null', got 'teleport'",
    ),
    ("unknown-scheme", _toml(integration='scheme = "gl5"\n'), r"unknown scheme 'gl5'; available: euler"),
    ("scheme-not-text", _toml(integration="scheme = 4\n"), r"'scheme' must be a string, got 4"),
    ("newton_tol-zero", _toml(integration="newton_tol = 0\n"), r"'newton_tol' must be a positive number, got 0"),
    ("object-not-table", "objects = [1, 2]\n" + _toml(objects=None), r"must be a table with 'name' and 'g'"),
    (
        "bad-shade",
        _toml(objects='name = "sky"\ng = "1"\nshade = "glitter"\n'),
        r"'shade' must be one of 'black', 'sky', 'checker', got 'glitter'",
    ),
    (
        "checker_size-zero",
        _toml(objects='name = "b"\ng = "1"\nshade = "checker"\nchecker_size = 0\n'),
        r"'checker_size' must be a positive number",
    ),
    ("complex-in-object", _toml(objects='name = "sky"\ng = "sqrt(-1) - x"\n'), r"complex constant I"),
    ("division-by-zero", _toml(objects='name = "sky"\ng = "1/0 - x"\n'), r"non-finite constant zoo"),
    ("wrong-argument-count", _toml(objects='name = "sky"\ng = "atan2(x)"\n'), r"bad call atan2"),
    ("sky-not-an-image", 'sky = "scene.toml"\n' + _toml(), r"sky: .*not an image"),
    ("sky-outside-the-folder", 'sky = "/etc/hostname"\n' + _toml(), r"outside the scene file's folder"),
]


@pytest.mark.parametrize("content, match", [pytest.param(c, m, id=i) for i, c, m in SCENEFILE_CASES])
def test_bad_scene_files(tmp_path, content, match):
    f = tmp_path / "scene.toml"
    if isinstance(content, bytes):
        f.write_bytes(content)
    elif content is not None:
        f.write_text(content)
    with pytest.raises(InputError, match=match) as info:
        load_scene(f)
    assert type(info.value) is InputError


def test_good_scene_file_loads(tmp_path):
    f = tmp_path / "scene.toml"
    f.write_text(_toml())
    sc = load_scene(f)
    assert sc.dt == 0.5 and [o.name for o in sc.objects] == ["sky"]


# --- memory layouts are accepted by copying ---------------------------------------------
def _layouts():
    fortran = np.asfortranarray(Q0)
    wide = np.zeros((2, 4))
    wide[:, ::2] = Q0
    strided = wide[:, ::2]
    readonly = Q0.copy()
    readonly.flags.writeable = False
    reversed_ = Q0[::-1].copy()[::-1]
    big_endian = Q0.astype(">f8")
    return {
        "fortran": fortran,
        "non-contiguous": strided,
        "read-only": readonly,
        "negative-strides": reversed_,
        "big-endian": big_endian,
        "list": Q0.tolist(),
        "tuple": tuple(map(tuple, Q0)),
    }


@pytest.mark.parametrize("layout", list(_layouts()))
def test_any_memory_layout_is_accepted_by_copying(kern, layout):
    arr = _layouts()[layout]
    before = np.array(arr, dtype=np.float64, copy=True)
    ref = _integ(kern, steps=20)
    got = _integ(kern, q0=arr, steps=20)
    np.testing.assert_array_equal(got.q, ref.q)
    np.testing.assert_array_equal(got.p, ref.p)
    np.testing.assert_array_equal(np.asarray(arr, dtype=np.float64), before)  # input untouched
    np.testing.assert_array_equal(kern.energy(arr, P0), kern.energy(Q0, P0))
    dq, *_ = kern.derivatives(arr, P0)
    np.testing.assert_array_equal(dq, kern.derivatives(Q0, P0)[0])


def test_integer_and_float32_arrays_are_converted(kern):
    r_int = kern.integrate(np.array([[1, 0]]), np.array([[0, 1]]), dt=0.01, steps=5)
    r_flt = kern.integrate(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), dt=0.01, steps=5)
    np.testing.assert_array_equal(r_int.q, r_flt.q)
    r32 = kern.integrate(Q0.astype(np.float32), P0, dt=0.01, steps=5)
    assert r32.q.dtype == np.float64 and np.all(r32.status == "ok")


def test_empty_batch_is_fine(kern):
    r = kern.integrate(np.zeros((0, 2)), np.zeros((0, 2)), dt=0.1, steps=3)
    assert r.q.shape == (0, 2) and r.status.shape == (0,)


# --- the size limit ----------------------------------------------------------------------
def test_huge_expression_is_refused_quickly():
    # counted over the 63 distinct subexpressions, not the 3 million of the tree
    t0 = time.perf_counter()
    with pytest.raises(ExpressionTooLargeError, match=r"H has 3145728 operations"):
        H1(p**2 / 2 + _deep(20))
    with pytest.raises(ExpressionTooLargeError, match=r"49152 operations to print unrolled"):
        symgen.compile(H1(p**2 / 2 + _deep(14)))
    assert time.perf_counter() - t0 < 2.0


def test_size_limits_can_be_lowered_and_raised(monkeypatch):
    ham = H1(p**2 / 2 + sum(sp.cos(i * q) for i in range(1, 12)))
    monkeypatch.setattr(budget, "MAX_UNROLLED_OPS", 10)
    with pytest.raises(ExpressionTooLargeError, match=r"more than the code-generation budget of 10 "):
        symgen.compile(ham)  # the budget is read when code is generated
    monkeypatch.setattr(hamiltonian, "MAX_OPS", 10)
    with pytest.raises(ExpressionTooLargeError, match=r"more than the limit of 10;"):
        H1(p**2 / 2 + sum(sp.cos(i * q) for i in range(1, 12)))
    monkeypatch.setattr(hamiltonian, "MAX_OPS", 10**7)
    assert H1(p**2 / 2 + _deep(20)).dim == 1  # the user may raise the limit


def test_sum_to_a_large_power_does_not_hang_structure_analysis():
    t0 = time.perf_counter()
    ham = H1((q + p) ** (10**9))
    assert not ham.structure.separable
    ham.parts()
    assert time.perf_counter() - t0 < 5.0


# --- non-smooth functions: they compile; derivatives are taken almost everywhere ---------
KINKED = {
    "Abs": (sp.Abs(q), {"at": 0.0, "V": 0.0, "dV": 0.0, "d2V": 0.0}),  # sign(0) = 0
    "sign": (sp.sign(q) * q, {"at": 0.0, "V": 0.0, "dV": 0.0, "d2V": 0.0}),  # = |q|
    "Piecewise": (sp.Piecewise((q**2, q > 0), (-q, True)), {"at": 0.0, "V": 0.0, "dV": -1.0, "d2V": 0.0}),
    "Max": (sp.Max(q, 0) ** 2, {"at": 0.0, "V": 0.0, "dV": 0.0, "d2V": 0.5}),  # sympy: Heaviside(0) = 1/2
    "Min": (sp.Min(q, 1) + q**2, {"at": 1.0, "V": 2.0, "dV": 2.5, "d2V": 2.0}),
}


@pytest.mark.parametrize("name", list(KINKED))
def test_non_smooth_functions_compile_and_behave_at_and_away_from_the_kink(name):
    V, at_kink = KINKED[name]
    ham = H1(p**2 / 2 + V)
    k = symgen.compile(ham, scheme="gl4")
    qs = sp.Symbol("q", real=True)  # sympy's reference derivatives of Abs, sign need a real symbol
    V = V.subs(q, qs)
    # away from the kink: exactly sympy's derivatives
    pts = np.array([-0.7, -0.3, 0.4, 0.9, 1.3])
    dq, dp, hqq, hqp, hpp = k.derivatives(pts[:, None], np.full((5, 1), 0.25))
    for i, v in enumerate(pts):
        ref_d = float(sp.diff(V, qs).subs(qs, v).evalf(30))
        ref_dd = float(sp.diff(V, qs, 2).subs(qs, v).replace(sp.DiracDelta, lambda *a: 0).evalf(30))
        assert dq[i, 0] == pytest.approx(ref_d, rel=1e-14, abs=1e-14)
        assert hqq[i, 0, 0] == pytest.approx(ref_dd, rel=1e-14, abs=1e-14)
    np.testing.assert_allclose(dp[:, 0], 0.25)
    # at the kink: the almost-everywhere derivative with sympy's conventions
    e = k.energy([at_kink["at"]], [0.0])
    dq, dp, hqq, _, _ = k.derivatives([[at_kink["at"]]], [[0.0]])
    assert (e, dq[0, 0], hqq[0, 0, 0]) == pytest.approx((at_kink["V"], at_kink["dV"], at_kink["d2V"]))
    # integrating from the kink and through it: no crash, finite, energy roughly kept
    for q0, p0 in ((at_kink["at"], 0.0), (-0.6, 0.0), (0.5, -1.0)):
        r = k.integrate([q0], [p0], dt=0.01, steps=500)
        assert r.status == "ok" and np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.p))
        assert abs(k.energy(r.q, r.p) - k.energy([q0], [p0])) < 1e-2
