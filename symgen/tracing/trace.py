"""Tracing rays through a scene with the generated kernels."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from symgen.errors import InputError
from symgen.integrators.registry import get as get_scheme
from symgen.runtime.kernel import Kernel
from symgen.tracing import recipes

if TYPE_CHECKING:
    from symgen.tracing.scenes import Scene

_kernels = {}


def scene_kernel(scene, scheme, mode, hessian=True):
    """The kernel of a scene's traced Hamiltonian with its objects as events,
    built once per process (and cached on disk across processes). It is compiled
    trace-only (half the compiler's time); its integrate() compiles the rest once.
    A built-in scene's kernel is found by its recipe (symgen.tracing.recipes):
    from the cache without sympy."""
    build = lambda: Kernel(
        scene.traced, scheme=scheme, mode=mode, events=object_events(scene), hessian=hessian, trace_only=True
    )
    parts = scene.parts
    if parts is not None:
        key = ("recipe", parts.key(scheme, mode, hessian))
        if key not in _kernels:
            _kernels[key] = recipes.kernel(key[1], parts, build, scene.texts)
        return _kernels[key]
    # sympy expressions hash structurally (and the hash is cached on them):
    # keying by them, not by their srepr, keeps a repeated trace() cheap
    key = (
        scene.traced.expr,
        tuple(scene.traced.q),
        tuple(scene.traced.p),
        tuple((o.expr, getattr(o, "mask", None)) for o in scene.objects),
        scheme,
        mode,
        hessian,
    )
    if key not in _kernels:
        _kernels[key] = build()
    return _kernels[key]


def object_settings(scene) -> tuple[list[int], list[bool]]:
    """The objects' run-time settings (direction, terminal) as kernel events: opaque
    ones end a ray where g falls through zero, transparent ones are recorded and the
    ray goes on (docs: Events and crossings). No expressions: no sympy."""
    return (
        [int(getattr(o, "direction", -1)) for o in scene.objects],
        [not getattr(o, "transparent", False) for o in scene.objects],
    )


def object_events(scene):
    """The scene's objects as kernel events, with their object_settings."""
    from symgen.model.events import Event

    direction, terminal = object_settings(scene)
    return [
        Event(o.expr, direction=d, terminal=t, mask=getattr(o, "mask", None), name=o.name)
        for o, d, t in zip(scene.objects, direction, terminal)
    ]


def kernel_for(scene, scheme, mode, solver="auto"):
    """(kernel, solver) that trace() uses: solver "auto" is fixed-point iteration
    for the Gauss-Legendre schemes, else Newton; no Hessian code when nothing
    will call it."""
    scheme = scene.integration(scheme)[0]
    if solver == "auto":
        solver = "fixed_point" if get_scheme(scheme).fixed_point else "newton"
    return scene_kernel(scene, scheme, mode, hessian=get_scheme(scheme).implicit and solver == "newton"), solver


_energies = {}


def _energy_function(scene):
    """Physical H on the traced state (numpy) at the scene's parameters, for the
    per-ray energy drift: the scene's own (Scene.energy), else lambdified once per
    Hamiltonian (parameters are arguments)."""
    if scene.energy is not None:
        return lambda q, p: np.asarray(scene.energy(scene, q, p), dtype=float)
    key = (scene.hamiltonian.expr, scene.traced.expr, tuple(scene.traced.params))
    if key not in _energies:
        _energies[key] = _make_energy_function(scene)
    f = _energies[key]
    values = scene.parameters()
    pars = [values[str(s)] for s in scene.traced.params]
    return lambda q, p: f(q, p, pars)


def _make_energy_function(scene):
    import sympy as sp
    from sympy.printing.numpy import NumPyPrinter

    ham = scene.traced
    # the traced H may be time-transformed: use the physical one, reduced alike (its
    # cyclic coordinates' momenta are parameters of the traced system); implicit
    # functions such as the Kerr-Schild r are printed in their explicit form
    expr = scene.hamiltonian.expr
    args = list(ham.q) + list(ham.p) + list(ham.params)
    missing = expr.free_symbols - set(args)
    if missing:  # coordinates H does not depend on
        expr = expr.subs({s: 0.0 for s in missing})
    # numpy functions by name, without lambdify's "from numpy import *" (0.3 s in a new process)
    f = sp.lambdify(args, expr, modules=[{"numpy": np}], printer=NumPyPrinter({"fully_qualified_modules": True}))

    def energy(q, p, pars):
        return np.broadcast_to(np.asarray(f(*q.T, *p.T, *pars), dtype=float), (q.shape[0],))

    return energy


@dataclass
class Rays:
    """Per ray: status ("sky", "captured", an object's name, "max_steps",
    "newton_failed", "non_finite"), where it ended (position, the spatial
    coordinates), its final direction of motion, state and costs."""

    status: np.ndarray
    position: np.ndarray
    direction: np.ndarray
    q: np.ndarray
    p: np.ndarray
    evaluations: np.ndarray
    newton_iterations: np.ndarray
    steps: np.ndarray
    energy_error: np.ndarray
    object: np.ndarray | None = None  # the object's own name where status is its shared status
    crossings: object = None  # EventRecord: the objects' counted crossings (docs: Events and crossings)


def _as_rays(a, name):
    try:
        a = np.array(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an (N, 3) array of numbers") from None
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"{name} must have shape (N, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains NaN or inf")
    return a


def trace(
    scene: Scene,
    origins: ArrayLike,
    directions: ArrayLike,
    scheme: str | None = None,
    mode: str = "symbolic",
    dt: float | None = None,
    max_steps: int | None = None,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    newton_tol: float | None = None,
    newton_maxiter: int = 50,
    solver: str = "auto",
) -> Rays:
    """Trace rays from origins (N, 3) along directions (N, 3) (normalised here).
    scheme, dt, newton_tol: None takes the scene's (Scene.integration).
    solver "auto": fixed-point iteration for the Gauss-Legendre schemes (about 3x
    faster than Newton per ray on eq. 11, same result to round-off), else Newton."""
    origins = _as_rays(origins, "origins")
    directions = _as_rays(directions, "directions")
    if origins.shape != directions.shape:
        if origins.shape[0] == 1:
            origins = np.repeat(origins, directions.shape[0], axis=0)
        else:
            raise InputError(f"origins {origins.shape} and directions {directions.shape} differ")
    norms = np.linalg.norm(directions, axis=1, keepdims=True)
    if np.any(norms == 0):
        raise InputError("directions contain a zero vector")
    directions = directions / norms
    scheme, scene_dt, scene_tol = scene.integration(scheme)
    k, solver = kernel_for(scene, scheme, mode, solver)
    q0, p0 = scene.start(scene, origins, directions)
    # parameters are runtime arguments: one kernel serves every value of rg, b, ...
    params = scene.parameters()
    direction, terminal = object_settings(scene)
    res = k.trace(
        q0,
        p0,
        direction=direction,
        terminal=terminal,
        max_crossings=int(scene.info.get("max_crossings", 0)),
        dt=scene_dt if dt is None else dt,
        max_steps=scene.max_steps if max_steps is None else max_steps,
        params=params,
        threads=threads,
        progress=progress,
        newton_tol=scene_tol if newton_tol is None else newton_tol,
        newton_maxiter=newton_maxiter,
        solver=solver,
    )
    names = np.array([o.name for o in scene.objects] + ["?"])
    shown = np.array([getattr(o, "status", None) or o.name for o in scene.objects] + ["?"])
    ev = res.info["event"]
    which = np.where(ev >= 0, ev, len(names) - 1)
    status = np.where(res.status == "event", shown[which], res.status)
    objects = np.where(res.status == "event", names[which], res.status)
    energy = _energy_function(scene)
    err = np.abs(energy(res.q, res.p) - energy(q0, p0))
    sp_idx = list(scene.spatial)
    _, dp = k.derivatives(res.q, res.p, params=params, hessian=False)  # dx/ds = dK/dp
    vel = dp[:, sp_idx]
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = vel / np.linalg.norm(vel, axis=1, keepdims=True)
    return Rays(
        status=status,
        position=res.q[:, sp_idx],
        direction=direction,
        q=res.q,
        p=res.p,
        evaluations=res.evaluations,
        newton_iterations=res.newton_iterations,
        steps=res.steps,
        energy_error=err,
        object=objects,
        crossings=res.events,
    )
