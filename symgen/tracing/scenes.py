"""Scenes: a Hamiltonian, a camera, how a ray starts from a pixel, the objects a
ray can meet and what each shows. Built in: the paper's black hole (eq. 11)
and mirage (eq. 12-13), and Maxwell's fish-eye lens."""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from symgen.errors import InputError
from symgen.integrators.registry import get as get_scheme
from symgen.outcomes import FAILED
from symgen.tracing import kerr as kerr_facts
from symgen.tracing.camera import Camera
from symgen.tracing.disk import ThinDisk
from symgen.tracing.disk import colour as disk_colour
from symgen.tracing.recipes import PENDING, SceneParts
from symgen.tracing.shading import checker
from symgen.tracing.sky import sky_from_spec
from symgen.tracing.start import null_start, optical_start

if TYPE_CHECKING:  # sympy is imported where an expression is built: not by a scene from the cache
    import sympy as sp

    from symgen.model.hamiltonian import Hamiltonian

#: what an object shows: colours (N, 3) for the rays that end on it
Shader = Callable[["Scene", np.ndarray, np.ndarray], np.ndarray]


@dataclass
class SceneObject:
    """A surface g(q) = 0 that rays meet, and its look. expr is g, > 0 on the
    side where rays are free: a ray ends on the object where g falls through
    zero. Rays that end on it get the status `status` (default: `name`;
    objects may share one). shade(scene, positions, directions) gives linear
    RGB (N, 3); None shades black; a shade function with ``wants_rays = True``
    is called as shade(scene, rays, selection). mask, transparent and
    direction make it an object a ray can cross (docs: Events and crossings).
    The built-in scenes build expr and mask (sympy) when they are first read
    (parts: their SceneParts)."""

    name: str
    expr: sp.Expr
    shade: Callable | None = None
    status: str | None = None
    mask: sp.Expr | None = None  # a crossing counts only where mask > 0 (a disk between two radii)
    transparent: bool = False  # True: crossings are recorded (Rays.crossings) and the ray goes on
    direction: int = -1  # -1: g falling through zero (opaque objects), +1 rising, 0 both
    parts: SceneParts | None = field(default=None, repr=False, compare=False)

    def __getattribute__(self, name):
        value = object.__getattribute__(self, name)
        if value is PENDING:  # a built-in scene's expression, built on first use
            value = object.__getattribute__(self, "parts").get()["objects"][object.__getattribute__(self, "name")][name]
            object.__setattr__(self, name, value)
        return value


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
    params        runtime parameters {name: value} overriding the traced
                  Hamiltonian's defaults, for the kernel and the start rule
                  alike (`with_params`); one kernel serves every value
    energy        energy(scene, q, p) -> (N,): the physical H at traced states (numpy),
                  for the rays' energy error; None: H lambdified with sympy
    parts         a built-in scene's SceneParts: hamiltonian, traced,
                  time_transform and the objects' expressions are built from it
                  (sympy) when first read; its kernel is found by its recipe
                  (symgen.tracing.recipes), without sympy when it is cached
    info          free-form; ``info["maps"]``, a function of (scene, rays) that
                  returns {name: (N,) array}, gives per-pixel maps that render()
                  assembles (RenderImage.maps); ``info["map_rules"]``
                  {name: "mean" | "mean_hit" | "majority"} says how a
                  supersampled pixel combines its rays' values (symgen.render.samples)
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
    params: dict = field(default_factory=dict)
    energy: Callable | None = None
    parts: SceneParts | None = field(default=None, repr=False, compare=False)

    def __getattribute__(self, name):
        value = object.__getattribute__(self, name)
        if value is PENDING:  # a built-in scene's Hamiltonians, built on first use
            value = object.__getattribute__(self, "parts").get()[name]
            object.__setattr__(self, name, value)
        return value

    def __post_init__(self):
        if not isinstance(self.camera, Camera):
            raise InputError(f"camera must be a symgen.Camera, got {type(self.camera).__name__}")
        if not self.objects:
            raise InputError("a scene needs at least one object (e.g. a sky sphere)")
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise InputError(f"object names must be unique, got {names}")
        taken = (set(names) | {o.status for o in self.objects if o.status}) & set(FAILED)
        if taken:
            raise InputError(f"object names {sorted(taken)} are reserved for outcomes")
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
        self.params = self._checked_params(self.params)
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

    def replace(self, **changes: object) -> Scene:
        """dataclasses.replace(scene, **changes), keeping the parts a built-in scene has
        not built yet unbuilt (dataclasses.replace would read, and so build, them)."""
        return _replace(self, **changes)

    def texts(self) -> dict:
        """The Hamiltonian (and its coordinates and momenta), the traced one, the time
        transformation and the objects as text, for an image's provenance. A built-in
        scene whose sympy parts are not built takes them from its kernel's manifest."""
        stored = self.parts.texts if self.parts is not None and not self.parts.built else None
        if stored is not None:
            return {**stored, "objects": dict(stored["objects"])}
        return {
            "hamiltonian": str(self.hamiltonian.expr),
            "coordinates": [str(s) for s in self.hamiltonian.q],
            "momenta": [str(s) for s in self.hamiltonian.p],
            "traced": str(self.traced.expr),
            "time_transform": None if self.time_transform is None else str(self.time_transform),
            "objects": {o.name: str(o.expr) for o in self.objects},
        }

    def _defaults(self) -> dict[str, float]:
        """{name: default} of the traced Hamiltonian's parameters, in its order."""
        if self.__dict__.get("traced") is PENDING:
            return dict(self.parts.defaults)
        return {str(s): v for s, v in self.traced.params.items()}

    def _checked_params(self, params):
        if not isinstance(params, dict):
            raise InputError(f"scene params must be a dict {{name: value}}, got {type(params).__name__}")
        known = list(self._defaults())
        out = {}
        for k, v in params.items():
            if str(k) not in known:
                raise InputError(f"unknown scene parameter {k!r}; {self.name} has: {', '.join(known) or 'none'}")
            out[str(k)] = _finite(f"scene parameter {k}", v)
        return out

    def parameters(self) -> dict[str, float]:
        """{name: value} of the traced Hamiltonian's parameters as this scene sets them."""
        values = self._defaults()
        values.update(self.params)
        return values

    def with_params(self, **params: float) -> Scene:
        """The same scene (same kernel) with runtime parameters changed, e.g.
        ``scene.with_params(a=0.5)``; a scene's info["check"] (if any) validates them."""
        scene = _replace(self, params={**self.params, **params})
        derive = scene.info.get("derive")  # parameters that follow from others (a disk's ISCO edge)
        if derive is not None:
            scene = _replace(scene, params={**scene.params, **derive(scene, params)})
        check = scene.info.get("check")
        if check is not None:
            check(scene)
        return scene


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
    """dataclasses.replace from the stored values: a part still PENDING stays so."""
    values = {f.name: scene.__dict__[f.name] for f in dataclasses.fields(scene) if f.init}
    unknown = set(kw) - set(values)
    if unknown:
        raise InputError(f"a Scene has no field {sorted(unknown)[0]!r}; its fields: {', '.join(values)}")
    return type(scene)(**{**values, **kw})


def renamed(scene: Scene, name: str, description: str) -> Scene:
    """The same scene (same kernel) under another name and description."""
    return _replace(scene, name=name, description=description)


def time_transformed(ham: Hamiltonian, g: sp.Expr, name: str | None = None) -> Hamiltonian:
    """Poincare time transformation K = g(q) (H - E) with E = 0 (light rays):
    on H = 0 the flow of K is the flow of H with dlambda = g ds, and a
    symplectic scheme applied to K stays symplectic, so g chooses the local
    step size without breaking symplecticity."""
    if g is None:
        return ham
    from symgen.model.hamiltonian import Hamiltonian

    out = Hamiltonian(g * ham.expr, ham.q, ham.p, params=ham.params, name=name or ham.name)
    # g <= 0 reverses or stops the rays: the kernels end a ray there (non_finite)
    out.positive = (g, *getattr(ham, "positive", ()))
    return out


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
# the start rules are public in symgen.tracing.start; the old private names stay
_null_start_quadratic = null_start
_optical_start = optical_start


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
    rg, sky_radius = float(rg), float(sky_radius)
    parts = SceneParts(
        "schwarzschild",
        _schwarzschild_parts,
        {"rg": rg, "sky_radius": sky_radius},
        recipe={"sky_radius": sky_radius, "horizon": rg > 0},
        defaults={"r_g": rg, "p_t": 1.0},
    )
    objects = [SceneObject("sky", PENDING, shade_sky, parts=parts)]
    if rg > 0:
        objects.append(SceneObject("captured", PENDING, None, parts=parts))
    # the Kerr-Schild metric at a = 0, M = r_g / 2 (numpy): no sympy to start the rays
    start = null_start(None, time=3, orientation=-1, metric=_schwarzschild_metric, dim=4, params={"r_g": rg})
    return Scene(
        "schwarzschild",
        "black hole, paper eq. 11 (Kerr-Schild coordinates)",
        PENDING,
        PENDING,
        camera,
        objects,
        start,
        dt=0.75 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="position",
        time_transform=PENDING,
        info={"rg": rg, "sky_radius": sky_radius},
        scheme="gl8",
        newton_tol=1e-9,
        dt_by_scheme={"gl4": 0.04, "gl6": 0.3},
        energy=_schwarzschild_energy,
        parts=parts,
    )


def _schwarzschild_parts(rg, sky_radius):
    """The sympy parts of schwarzschild(rg, sky_radius=...) (SceneParts)."""
    import sympy as sp

    from symgen.model import builtin as models
    from symgen.model.hamiltonian import reduce_cyclic

    # eq. 11 written compactly: the same H (tested), half the gradient's operations
    full = models.schwarzschild(rg, form="compact")
    # the reduced system: t removed, p_t = +1 (the past-directed normalisation)
    reduced, _ = reduce_cyclic(full, {3: 1.0})
    x, y, z = reduced.q
    r = sp.sqrt(x**2 + y**2 + z**2)
    r_g = reduced.param_symbols()[0]
    g = r**2 / (r + 3 * r_g)
    objects = {"sky": {"expr": sky_radius - r, "mask": None}}
    if rg > 0:  # the parameter, not the number: with_params(r_g=...) moves the horizon too
        objects["captured"] = {"expr": r - r_g, "mask": None}
    return {"hamiltonian": full, "traced": time_transformed(reduced, g), "time_transform": g, "objects": objects}


def _schwarzschild_metric(q, r_g):
    return kerr_facts.metric(q, r_g / 2, 0.0)


def _schwarzschild_energy(scene, q, p):
    v = scene.parameters()  # eq. 11 is Kerr-Schild at a = 0, M = r_g / 2
    return kerr_facts.hamiltonian(q, p, v["r_g"] / 2, 0.0, v["p_t"])


# --- Kerr ----------------------------------------------------------------------------
def _check_kerr(scene):
    """A Kerr scene's runtime parameters: |a| < M and the camera outside the horizon."""
    values = scene.parameters()
    M, a = kerr_facts.check_spin(values["M"], values["a"])
    if "disk" in scene.info:
        r_in, r_out = values["r_in"], values["r_out"]
        r_ph = kerr_facts.photon_orbit(M, a, scene.info["disk"].prograde)
        if not r_ph < r_in < r_out:
            raise InputError(
                f"the disk needs photon orbit r = {r_ph:.6g} < r_in < r_out, got r_in = {r_in:.6g}, r_out = {r_out:.6g}"
            )

    pos = np.asarray(scene.camera.position, dtype=float)
    r_cam = float(kerr_facts.radius(*pos, a))
    if r_cam <= kerr_facts.horizon(M, a):
        raise InputError(f"the camera (r = {r_cam:.6g}) is inside the horizon r+ = {kerr_facts.horizon(M, a):.6g}")
    if not scene.info["sky_radius"] > np.linalg.norm(pos):
        raise InputError(
            f"sky_radius ({scene.info['sky_radius']}) must exceed the camera's distance {np.linalg.norm(pos):.6g}"
        )


def kerr(
    a: float = 0.9,
    M: float = 1.0,
    camera: Camera | None = None,
    sky_radius: float = 1000.0,
    sky: object = None,
    dt: float | None = None,
    max_steps: int = 4000,
    disk: ThinDisk | bool | None = None,
) -> Scene:
    """A Kerr black hole in Cartesian Kerr-Schild coordinates (outgoing form,
    spin along +z: the hole turns counter-clockwise seen from +z).

    Traced like the Schwarzschild scene: into the past from the camera, t
    removed, p_t = +1; at a = 0 it is that scene with r_g = 2M. M and a are
    runtime parameters (``scene.with_params(a=0.5)`` uses the same kernel).
    Steps: time transformation g = r (r - r_-) / (r + 6M) in the Kerr-Schild
    r (r_- the inner horizon; at a = 0 the Schwarzschild scene's g): the
    factor (r - r_-)/r shortens the steps near the horizon of a fast-spinning
    hole, where rays on the prograde photon orbit (r = 1.07M at a = 0.998)
    made the fixed-point iteration fail. Integrator: gl8, dt = 0.75,
    fixed-point iteration to 1e-9, as for Schwarzschild (docs/guide/kerr.md: the
    accuracy it gives). The horizon object "captured" is r = r_+.

    disk: None, True (an opaque Novikov-Thorne disk from the ISCO to r = 20M)
    or a `symgen.tracing.disk.ThinDisk`: a thin disk in the equatorial plane
    (status "disk" where opaque), shaded by its observed bolometric intensity
    g^4 I_em on a perceptual colour map; render() then also gives the maps
    "intensity", "redshift" (g), "hit_radius" (r), "image_order" (equatorial
    crossings before the ray met the disk: 0 the direct image, 1 the first
    ring, ...) and "disk_crossings". The disk's edges are the runtime
    parameters r_in and r_out (an ISCO edge follows M and a in with_params)."""
    M, a = kerr_facts.check_spin(M, a)
    camera = _camera(
        camera, lambda: Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=60, width=400, height=400)
    )
    sky_radius = _finite("sky_radius", sky_radius)
    if disk is not None and disk is not False:
        disk = ThinDisk() if disk is True else disk
        if not isinstance(disk, ThinDisk):
            raise InputError(f"disk must be None, True or a symgen.tracing.disk.ThinDisk, got {disk!r}")
    else:
        disk = None
    defaults = {"M": M, "a": a, "p_t": 1.0}
    if disk is not None:
        defaults["r_in"], defaults["r_out"] = disk.radii(M, a)
    parts = SceneParts(
        "kerr",
        _kerr_parts,
        {"M": M, "a": a, "sky_radius": sky_radius, "disk": disk},
        {"sky_radius": sky_radius, "disk": disk},
        defaults,
    )
    objects = [SceneObject("sky", PENDING, shade_sky, parts=parts), SceneObject("captured", PENDING, None, parts=parts)]
    info = {"sky_radius": sky_radius, "check": _check_kerr}
    if disk is not None:
        shade = _shade_disk(disk) if disk.opaque else None
        objects += [
            SceneObject("disk", PENDING, shade, mask=PENDING, transparent=not disk.opaque, direction=0, parts=parts),
            SceneObject("equator", PENDING, None, transparent=True, direction=0, parts=parts),
        ]
        info.update(disk=disk, maps=_disk_maps, map_rules=DISK_MAP_RULES, derive=_derive_disk, max_crossings=16)
        if not disk.opaque:
            info["light"] = _disk_light
    start = null_start(None, time=3, orientation=-1, metric=kerr_facts.metric, dim=4, params={"M": M, "a": a})
    scene = Scene(
        "kerr",
        "Kerr black hole (Cartesian Kerr-Schild coordinates)",
        PENDING,
        PENDING,
        camera,
        objects,
        start,
        dt=0.75 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="position",
        time_transform=PENDING,
        info=info,
        scheme="gl8",
        newton_tol=1e-9,
        dt_by_scheme={"gl4": 0.04, "gl6": 0.3},
        energy=_kerr_energy,
        parts=parts,
    )
    _check_kerr(scene)
    return scene


def _kerr_parts(M, a, sky_radius, disk):
    """The sympy parts of kerr(a, M, sky_radius=..., disk=...) (SceneParts)."""
    import sympy as sp

    from symgen.model import builtin as models
    from symgen.model.hamiltonian import Hamiltonian, reduce_cyclic
    from symgen.model.implicit import KerrSchildR

    full = models.kerr_schild(M, a)
    reduced, _ = reduce_cyclic(full, {3: 1.0})
    x, y, z = reduced.q
    m, s = reduced.param_symbols()[:2]
    r = KerrSchildR(x, y, z, s)
    root = sp.sqrt(m**2 - s**2)
    g = r * (r - (m - root)) / (r + 6 * m)
    objects = {
        "sky": {"expr": sky_radius - sp.sqrt(x**2 + y**2 + z**2), "mask": None},
        # r = r_+ is the ellipsoid (x^2 + y^2)/(r_+^2 + a^2) + z^2/r_+^2 = 1 (r_+^2 + a^2 = 2 M r_+):
        # no square root of the coordinates in the event function, evaluated every step
        "captured": {"expr": (x**2 + y**2) / (2 * m * (m + root)) + z**2 / (m + root) ** 2 - 1, "mask": None},
    }
    if disk is not None:
        r_in, r_out = disk.radii(M, a)
        e_in, e_out = sp.symbols("r_in r_out")
        reduced = Hamiltonian(
            reduced.expr, reduced.q, reduced.p, name=reduced.name, params={**reduced.params, e_in: r_in, e_out: r_out}
        )
        objects["disk"] = {"expr": z, "mask": disk.mask(r, e_in, e_out)}
        objects["equator"] = {"expr": z, "mask": None}
    return {"hamiltonian": full, "traced": time_transformed(reduced, g), "time_transform": g, "objects": objects}


def _kerr_energy(scene, q, p):
    v = scene.parameters()
    return kerr_facts.hamiltonian(q, p, v["M"], v["a"], v["p_t"])


# how a supersampled pixel combines its samples' disk maps (symgen.render.samples): the
# intensity is the pixel's mean (samples that miss the disk count 0), the redshift and
# radius the mean over the samples that hit it, the image order that of most of them
DISK_MAP_RULES = {
    "intensity": "mean",
    "redshift": "mean_hit",
    "hit_radius": "mean_hit",
    "image_order": "majority",
    "disk_crossings": "majority",
}


def _derive_disk(scene, changed):
    """An ISCO inner edge follows M and a (unless r_in itself is set)."""
    d = scene.info["disk"]
    v = scene.parameters()
    if d.inner == "isco" and "r_in" not in changed and ({"M", "a"} & set(changed)):
        return {"r_in": float(kerr_facts.isco(v["M"], v["a"], d.prograde))}
    return {}


def _disk_hits(scene, rays):
    """Per ray: (the state where it met the disk first, or NaN; the number of
    equatorial crossings before that; the number of disk crossings; the
    observations {intensity (summed over the crossings), redshift, hit_radius}
    of the first one)."""
    v = scene.parameters()
    disk = scene.info["disk"]
    ut = float(kerr_facts.static_ut(np.asarray(scene.camera.position), v["M"], v["a"])[0])
    names = [o.name for o in scene.objects]
    k_disk, k_eq = names.index("disk"), names.index("equator")
    n = len(rays.status)
    rec = rays.crossings
    out = {k: np.full(n, np.nan) for k in ("intensity", "redshift", "hit_radius", "image_order", "disk_crossings")}
    idx = rec.index if rec is not None else np.full((n, 0), -1)
    t = rec.t if rec is not None else np.zeros((n, 0))
    is_disk = idx == k_disk
    count = is_disk.sum(axis=1)
    if disk.opaque:  # the ray ends on the disk: its final state is the hit
        hit = rays.object == "disk"
        q, p = rays.q, rays.p
        t_hit = np.where(is_disk.any(axis=1), np.nanmax(np.where(is_disk, t, -np.inf), axis=1), np.inf)
        count = hit.astype(int)
    else:
        hit = count > 0
        first = np.argmax(is_disk, axis=1)
        q = rec.q[np.arange(n), first] if rec is not None else rays.q
        p = rec.p[np.arange(n), first] if rec is not None else rays.p
        t_hit = np.where(hit, t[np.arange(n), first] if t.shape[1] else np.inf, np.inf)
    out["disk_crossings"] = count.astype(float)
    if not np.any(hit):
        return out
    obs = disk.observe(q[hit], p[hit], v["M"], v["a"], ut)
    for key in ("redshift", "hit_radius"):
        out[key][hit] = obs[key]
    if disk.opaque:
        out["intensity"][hit] = obs["intensity"]
    else:  # every crossing of the thin disk adds its g^4 I_em
        total = np.zeros(n)
        for j in range(idx.shape[1]):
            sel = idx[:, j] == k_disk
            if np.any(sel):
                total[sel] += disk.observe(rec.q[sel, j], rec.p[sel, j], v["M"], v["a"], ut)["intensity"]
        out["intensity"][hit] = total[hit]
    # the same plane crossing is one equator crossing too: count those strictly before
    tol = 1e-9 * (1 + np.abs(np.where(np.isfinite(t_hit), t_hit, 0)))
    before = (idx == k_eq) & (t < (t_hit - tol)[:, None])
    out["image_order"][hit] = before.sum(axis=1)[hit]
    return out


def _disk_maps(scene, rays):
    return _disk_hits(scene, rays)


def _disk_light(scene, rays, rgb):
    """An optically thin disk over what the rays end on: its colour, blended by
    its brightness on the colour scale."""
    v = scene.parameters()
    disk = scene.info["disk"]
    m = _disk_hits(scene, rays)
    lit = np.isfinite(m["intensity"]) & (m["intensity"] > 0)
    if np.any(lit):
        ref = 4 * disk.peak(v["M"], v["a"])
        col = disk_colour(m["intensity"][lit], ref)
        alpha = np.clip(np.log10(m["intensity"][lit] / ref) / 3 + 1, 0, 1)[:, None]
        rgb[lit] = (1 - alpha) * rgb[lit] + alpha * col
    return rgb


def _shade_disk(disk):
    def shade(scene, rays, sel):
        v = scene.parameters()
        ut = float(kerr_facts.static_ut(np.asarray(scene.camera.position), v["M"], v["a"])[0])
        obs = disk.observe(rays.q[sel], rays.p[sel], v["M"], v["a"], ut)
        return disk_colour(obs["intensity"], 4 * disk.peak(v["M"], v["a"]))

    shade.wants_rays = True
    return shade


# --- the mirage ------------------------------------------------------------------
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
    import sympy as sp

    from symgen.model import builtin as models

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
        optical_start(H),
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
    import sympy as sp

    from symgen.model import builtin as models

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
        optical_start(H),
        dt=0.01 if dt is None else dt,
        max_steps=max_steps,
        sky=sky,
        sky_lookup="direction",
        info={"radius": radius, "conjugate": c.tolist()},
    )


BUILTIN = {"schwarzschild": schwarzschild, "kerr": kerr, "mirage": mirage, "fisheye": fisheye}


def describe() -> list[tuple[str, str]]:
    """[(name, description)] of the built-in scenes: the first paragraph of each
    scene function's docstring, in full, on one line."""
    out = []
    for name, f in BUILTIN.items():
        first = (f.__doc__ or "").strip().split("\n\n")[0]
        out.append((name, " ".join(first.split())))
    return out
