"""Scenes: a Hamiltonian, a camera, how a ray starts from a pixel, the objects a
ray can meet and what each shows. Built in: the paper's black hole (eq. 11)
and mirage (eq. 12-13), and Maxwell's fish-eye lens."""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from symgen.errors import InputError
from symgen.integrators.registry import get as get_scheme
from symgen.model import builtin as models
from symgen.model.hamiltonian import Hamiltonian, reduce_cyclic
from symgen.outcomes import FAILED
from symgen.tracing.camera import Camera
from symgen.tracing.shading import checker
from symgen.tracing.sky import sky_from_spec

#: what an object shows: colours (N, 3) for the rays that end on it
Shader = Callable[["Scene", np.ndarray, np.ndarray], np.ndarray]


@dataclass
class SceneObject:
    """A stop condition g(q) (> 0 on the side where rays are free) and its look.
    Rays that end on it get the status `name`. shade(scene, positions, directions)
    gives linear RGB (N, 3); None shades black."""

    name: str
    expr: sp.Expr
    shade: Callable | None = None


@dataclass
class Scene:
    """What symgen.trace and symgen.render need.

    hamiltonian   the physical H, as the user wrote it
    traced        the Hamiltonian the kernel integrates (cyclic coordinates
                  removed, time-transformed); same state variables as `start`
    start(scene, origins, directions) -> (q0, p0) of the traced system
    spatial       indices of the traced q that are the spatial position x, y, z
    scheme, dt, newton_tol
                  the scene's default integrator, its step in the traced
                  system's time and its iteration tolerance (chosen together
                  for the scene's accuracy); max_steps per ray
    dt_by_scheme  steps for other schemes (else dt); they iterate to 1e-14
    sky_lookup    "position": the sky is a sphere, looked up by where the ray
                  ends; "direction": looked up by the ray's final direction
    """

    name: str
    description: str
    hamiltonian: Hamiltonian
    traced: Hamiltonian
    camera: Camera
    objects: list
    start: Callable
    spatial: tuple = (0, 1, 2)
    dt: float = 0.05
    max_steps: int = 20000
    scheme: str = "gl4"
    newton_tol: float = 1e-14
    dt_by_scheme: dict = field(default_factory=dict)
    sky: object = None
    sky_lookup: str = "position"
    time_transform: sp.Expr | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.camera, Camera):
            raise InputError(f"camera must be a symgen.Camera, got {type(self.camera).__name__}")
        if not self.objects:
            raise InputError("a scene needs at least one object (e.g. a sky sphere)")
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise InputError(f"object names must be unique, got {names}")
        reserved = set(FAILED)
        if reserved & set(names):
            raise InputError(f"object names {sorted(reserved & set(names))} are reserved for outcomes")
        if self.sky_lookup not in ("position", "direction"):
            raise InputError("sky_lookup must be 'position' or 'direction'")
        if not (_finite("scene dt", self.dt) > 0):
            raise InputError(f"scene dt must be finite and > 0, got {self.dt}")
        get_scheme(self.scheme)
        if not (_finite("scene newton_tol", self.newton_tol) > 0):
            raise InputError(f"scene newton_tol must be finite and > 0, got {self.newton_tol}")
        for name, dt in self.dt_by_scheme.items():
            get_scheme(name)
            if not (_finite(f"scene dt for {name}", dt) > 0):
                raise InputError(f"scene dt for {name} must be finite and > 0, got {dt}")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, numbers.Integral) or self.max_steps < 1:
            raise InputError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        try:
            self.sky = sky_from_spec(self.sky)
        except (ValueError, TypeError, OSError) as e:  # InputError is a ValueError: kept as is
            raise e if isinstance(e, InputError) else InputError(f"sky: {e}") from e

    def integration(self, scheme: str | None = None) -> tuple[str, float, float]:
        """(scheme, dt, newton_tol) for tracing with `scheme` (None: the scene's own)."""
        if scheme is None or scheme == self.scheme:
            return self.scheme, self.dt, self.newton_tol
        return scheme, self.dt_by_scheme.get(scheme, self.dt), 1e-14

    def with_camera(self, camera: Camera) -> Scene:
        """The same scene seen by another camera."""
        return _replace(self, camera=camera)


def _finite(name, value):
    """value as a float, or InputError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _camera(camera, default):
    if camera is None:
        return default()
    if not isinstance(camera, Camera):
        raise InputError(f"camera must be a symgen.Camera, got {type(camera).__name__}")
    return camera


def _replace(scene, **kw):
    import dataclasses

    return dataclasses.replace(scene, **kw)


def time_transformed(ham: Hamiltonian, g: sp.Expr, name: str | None = None) -> Hamiltonian:
    """Poincare time transformation K = g(q) (H - E) with E = 0 (light rays):
    on H = 0 the flow of K is the flow of H with dlambda = g ds, and a
    symplectic scheme applied to K stays symplectic, so g chooses the local
    step size without breaking symplecticity."""
    if g is None:
        return ham
    return Hamiltonian(g * ham.expr, ham.q, ham.p, params=ham.params, name=name or ham.name)


# --- shading -----------------------------------------------------------------
def shade_sky(scene: Scene, positions: np.ndarray, directions: np.ndarray) -> np.ndarray:
    d = positions if scene.sky_lookup == "position" else directions
    return scene.sky(d)


def shade_checker(size: float) -> Shader:
    def shade(scene, positions, directions):
        return checker(positions, size=size)

    return shade


def shade_globe(centre: Sequence[float], cells: int = 12) -> Shader:
    """A latitude-longitude checker on a ball around centre, so that one can see
    which part of the ball each pixel shows."""
    c = np.asarray(centre, dtype=float)
    pal = np.array([[0.9, 0.85, 0.7], [0.15, 0.35, 0.6]])

    def shade(scene, positions, directions):
        v = positions - c
        lon = np.arctan2(v[:, 1], v[:, 0])
        lat = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
        k = np.floor(lon / (2 * np.pi) * 2 * cells).astype(int) + np.floor(lat / np.pi * cells).astype(int)
        rgb = pal[k & 1].copy()
        rgb[np.abs(lat) < np.pi / (4 * cells)] = (0.8, 0.1, 0.1)  # the equator
        return rgb

    return shade


# --- the black hole ------------------------------------------------------------
def _null_start_quadratic(full, time_index, orientation):
    """Initial state on H = 0 for H = 1/2 g^{mu nu}(q) p_mu p_nu: the ray moves
    along the given spatial direction, with dt/dlambda of the given sign
    (-1: traced into the past, as a camera sees), normalised to |p_t| = 1."""
    from symgen.runtime.kernel import Kernel

    kern = {}

    def start(scene, origins, directions):
        if "k" not in kern:
            kern["k"] = Kernel(full, scheme="rk4")
        n = origins.shape[0]
        d = full.dim
        q = np.zeros((n, d))
        space = [i for i in range(d) if i != time_index]
        q[:, space] = origins
        # the metric once per distinct origin (a pinhole camera has one for all rays)
        if np.all(origins == origins[:1]):
            where, at = q[:1], np.zeros(n, dtype=np.intp)
        else:
            where, at = np.unique(q, axis=0, return_inverse=True)
        _, _, _, _, ginv = kern["k"].derivatives(where, np.zeros_like(where))
        metric = np.linalg.inv(ginv.reshape(-1, d, d))[at.ravel()]
        k = np.zeros((n, d))
        k[:, space] = directions
        a_tt = metric[:, time_index, time_index]
        a_ts = np.einsum("ni,ni->n", metric[:, time_index, :], k)
        a_ss = np.einsum("ni,nij,nj->n", k, metric, k)
        disc = a_ts**2 - a_tt * a_ss
        if np.any(disc < 0):
            raise InputError("no null direction there: is the camera inside the horizon?")
        roots = np.stack([(-a_ts + np.sqrt(disc)) / a_tt, (-a_ts - np.sqrt(disc)) / a_tt], axis=1)
        pick = np.where(np.sign(roots[:, 0]) == orientation, roots[:, 0], roots[:, 1])
        if np.any(np.sign(pick) != orientation):
            raise InputError("no null direction with the requested time orientation")
        k[:, time_index] = pick
        p = np.einsum("nij,nj->ni", metric, k)
        p /= np.abs(p[:, [time_index]])
        return q, p

    return start


def schwarzschild(
    rg: float = 1.0,
    camera: Camera | None = None,
    sky_radius: float = 1000.0,
    sky: str | None = None,
    dt: float | None = None,
    max_steps: int = 4000,
) -> Scene:
    """The paper's black hole, eq. 11, in Kerr-Schild coordinates.

    Rays are traced into the past from the camera. Eq. 11 is the Kerr-Schild
    form with g = eta + (rg/r) l l, l_mu = (-1, x/r): in these coordinates
    the past-directed rays cross r = rg at finite affine parameter with finite
    momenta, so captured rays end cleanly on the horizon (future-directed ones
    would pile up at r -> rg; see tests/test_render.py). t is cyclic: p_t is
    fixed at 1 and t is not integrated. Steps: time transformation
    g = r^2 / (r + 3 rg): the affine step is ~ r / 3 near the hole and grows
    like r far from it (docs: "Kernels and step control": the steps it saves against a
    constant step, and why 3). Integrator: gl8 (order 8) with dt = 0.75 and
    fixed-point iteration to 1e-9, chosen for exit directions within 1e-8 rad
    of the exact orbit (tests/test_render.py; docs: "Kernels and step control"); gl6
    gets dt = 0.3, gl4 dt = 0.04."""
    if not (_finite("rg", rg) >= 0):
        raise InputError(f"rg must be finite and >= 0, got {rg}")
    camera = _camera(
        camera, lambda: Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=60, width=400, height=400)
    )
    r_cam = float(np.linalg.norm(camera.position))
    if not (_finite("sky_radius", sky_radius) > r_cam):
        raise InputError(f"sky_radius ({sky_radius}) must exceed the camera's distance {r_cam:.6g}")
    if r_cam <= rg:
        raise InputError(f"the camera (r = {r_cam:.6g}) is inside the horizon rg = {rg}")
    # eq. 11 written compactly: the same H (tested), half the gradient's operations
    full = models.schwarzschild(rg, form="compact")
    start_full = _null_start_quadratic(full, time_index=3, orientation=-1)
    # the reduced system: t removed, p_t = +1 (the past-directed normalisation)
    reduced, _ = reduce_cyclic(full, {3: 1.0})
    x, y, z = reduced.q
    r = sp.sqrt(x**2 + y**2 + z**2)
    g = r**2 / (r + 3 * reduced.param_symbols()[0])  # r_g is the first parameter
    traced = time_transformed(reduced, g)

    def start(scene, origins, directions):
        q, p = start_full(scene, origins, directions)
        return q[:, :3], p[:, :3]

    objects = [SceneObject("sky", sky_radius - r, shade_sky)]
    if rg > 0:
        objects.append(SceneObject("captured", r - rg, None))
    return Scene(
        "schwarzschild",
        "black hole, paper eq. 11 (Kerr-Schild coordinates)",
        full,
        traced,
        camera,
        objects,
        start,
        dt=0.75 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="position",
        time_transform=g,
        info={"rg": rg, "sky_radius": sky_radius},
        scheme="gl8",
        newton_tol=1e-9,
        dt_by_scheme={"gl4": 0.04, "gl6": 0.3},
    )


# --- the mirage ------------------------------------------------------------------
def _optical_start(ham):
    """H = 1/2 m(q)|p|^2: dx/dl = m p, so p points along the direction, with
    the length that makes the initial speed |dx/dl| one (H is homogeneous in
    p, so the length only rescales time; unit speed makes dt a length)."""
    from symgen.runtime.kernel import Kernel

    kern = {}

    def start(scene, origins, directions):
        if "k" not in kern:
            kern["k"] = Kernel(ham, scheme="rk4")
        d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        _, v = kern["k"].derivatives(origins, d, hessian=False)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        if not np.all(np.isfinite(speed) & (speed > 0)):
            raise InputError("the medium has zero or non-finite index at the camera")
        return origins.copy(), d / speed

    return start


def mirage(
    camera: Camera | None = None,
    ground: float = -0.3,
    temperature: float = 0.3,
    ripple: float = 0.03,
    sky_radius: float = 30.0,
    sky_height: float = 1.0,
    sky: str | None = None,
    dt: float | None = None,
    max_steps: int = 20000,
) -> Scene:
    """The paper's mirage on a hot stone pavement, eq. 12-13: camera at the
    origin, the checkered pavement at z = ground < 0, n = 0.85 - b z^3 +
    c cos(3 pi x) with b = temperature, c = ripple. Rays slightly below the horizon turn
    upward before they reach the pavement (the 'escaping water'). The sky is
    the plane z = sky_height and the cylinder at horizontal distance
    sky_radius: n of eq. 13 falls below zero above z = (0.85/b)^(1/3), so the
    medium must end before that height."""
    if not (_finite("ground", ground) < 0):
        raise InputError(f"ground must be below the camera (< 0), got {ground}")
    for name, v in (("temperature", temperature), ("ripple", ripple), ("sky_height", sky_height)):
        _finite(name, v)
    if not (_finite("sky_radius", sky_radius) > 0):
        raise InputError(f"sky_radius must be > 0, got {sky_radius}")
    camera = _camera(
        camera,
        lambda: Camera(position=(0, 0, 0), look_at=(10, 0, -0.6), up=(0, 0, 1), fov_deg=40, width=400, height=300),
    )
    if camera.position[2] <= ground:
        raise InputError("the camera is below the ground plane")
    if not (camera.position[2] < sky_height and np.hypot(*camera.position[:2]) < sky_radius):
        raise InputError(
            f"the camera must be inside the sky (below z = sky_height = {sky_height}, "
            f"within sky_radius = {sky_radius} of the z axis)"
        )
    H = models.mirage(b=temperature, c=ripple)
    x, y, z = H.q
    if temperature > 0 and not sky_height < (0.85 / temperature) ** (1 / 3):
        raise InputError(f"sky_height {sky_height} is where n = 0.85 - b z^3 <= 0; lower it")
    objects = [
        SceneObject("ground", z - ground, shade_checker(0.5)),
        SceneObject("sky", sp.Min(sky_height - z, sky_radius - sp.sqrt(x**2 + y**2)), shade_sky),
    ]
    return Scene(
        "mirage",
        "mirage over a hot pavement, paper eq. 12-13",
        H,
        H,
        camera,
        objects,
        _optical_start(H),
        dt=0.1 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="direction",
        info={"ground": ground, "temperature": temperature},
    )


# --- Maxwell's fish-eye ----------------------------------------------------------
def fisheye(
    camera: Camera | None = None,
    radius: float = 1.0,
    ball: float = 0.15,
    sky_radius: float = 6.0,
    sky: str | None = None,
    dt: float | None = None,
    max_steps: int = 20000,
) -> Scene:
    """Maxwell's fish-eye lens n = 1/(1 + r^2/R^2): every ray is a circle, and
    all rays from a point x0 meet again at its conjugate -R^2 x0/|x0|^2. A
    checkered ball sits at the conjugate of the camera, so every ray ends on
    it or, on a circle too large, on the sky."""
    for name, v in (("radius", radius), ("ball", ball)):
        if not (_finite(name, v) > 0):
            raise InputError(f"{name} must be > 0, got {v}")
    camera = _camera(
        camera, lambda: Camera(position=(-2, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=90, width=300, height=300)
    )
    x0 = np.array(camera.position, dtype=float)
    if np.linalg.norm(x0) == 0:
        raise InputError("the fish-eye camera must not sit at the lens centre")
    if not (_finite("sky_radius", sky_radius) > np.linalg.norm(x0)):
        raise InputError(
            f"sky_radius ({sky_radius}) must exceed the camera's distance {np.linalg.norm(x0):.6g} from the lens centre"
        )
    c = -(radius**2) * x0 / np.dot(x0, x0)
    if not np.linalg.norm(x0 - c) > ball:
        raise InputError(f"the camera is inside the ball (radius {ball}) at the conjugate point {c.tolist()}")
    H = models.fisheye(radius)
    x, y, z = H.q
    objects = [
        SceneObject("ball", sp.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - ball, shade_globe(c)),
        SceneObject("sky", sky_radius - sp.sqrt(x**2 + y**2 + z**2), shade_sky),
    ]
    return Scene(
        "fisheye",
        "Maxwell's fish-eye lens: rays are exact circles",
        H,
        H,
        camera,
        objects,
        _optical_start(H),
        dt=0.01 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="direction",
        info={"radius": radius, "conjugate": c.tolist()},
    )


BUILTIN = {"schwarzschild": schwarzschild, "mirage": mirage, "fisheye": fisheye}


def describe() -> list[tuple[str, str]]:
    """[(name, description)] of the built-in scenes: the first paragraph of each
    scene function's docstring, in full, on one line."""
    out = []
    for name, f in BUILTIN.items():
        first = (f.__doc__ or "").strip().split("\n\n")[0]
        out.append((name, " ".join(first.split())))
    return out
