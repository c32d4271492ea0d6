"""Start rules: how a pixel's origin and direction become a ray's initial state.

A start rule is a callable ``start(scene, origins, directions) -> (q0, p0)``
giving the state of the scene's *traced* system (the one the kernel
integrates). It reads the scene's runtime parameters (`Scene.parameters`), so
one scene and one kernel serve a sweep over them (``scene.with_params(a=0.5)``).

- `null_start` for H = 1/2 g^{mu nu}(q) p_mu p_nu (a metric): the null ray
  along the given spatial coordinate direction, traced into the past
  (dt/dlambda < 0, as a camera sees), normalised to p_t = +1, with the time
  coordinate removed (t is cyclic; p_t becomes the parameter of the traced system).
- `optical_start` for H = 1/2 m(q) |p|^2 (a medium): p along the direction,
  scaled so that the initial speed |dx/dlambda| is one.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from symgen.errors import InputError


def parameters(scene, ham):
    """{name: value} of ham's parameters (a Hamiltonian, or a dict {name: default})
    as the scene sets them (its runtime parameters override the defaults)."""
    values = getattr(scene, "parameters", None)
    values = values() if callable(values) else {}
    defaults = ham if isinstance(ham, dict) else ham.params
    return {str(s): float(values.get(str(s), v)) for s, v in defaults.items()}


def null_start(
    full,
    time,
    orientation=-1,
    metric: Callable | None = None,
    dim: int | None = None,
    params: dict[str, float] | None = None,
):
    """Start rule for a metric Hamiltonian `full` (H = 1/2 g^{mu nu} p_mu p_nu,
    its time coordinate among q). time: index or name of the time coordinate.
    orientation -1 traces into the past (the camera's rays), +1 into the future.
    metric(q, **params) -> covariant g_{mu nu} (N, d, d) at full states q (N, d);
    default: the inverse of d2H/dp2 evaluated by a compiled kernel of `full`.
    With a metric, `full` may be None: then dim (the number of coordinates, time
    included) and params ({name: default} of the metric's parameters) say what
    it would have said, and time is an index (no sympy is needed to start rays).
    Returns start(scene, origins, directions) -> (q0, p0) without the time
    coordinate, p_t = -orientation (= +1 for rays traced into the past)."""
    if full is None:
        if metric is None or dim is None or params is None:
            raise InputError("null_start without a Hamiltonian needs metric, dim and params")
        names, d, params = [f"q{i}" for i in range(dim)], int(dim), {str(k): float(v) for k, v in params.items()}
    else:
        names, d, params = [str(s) for s in full.q], full.dim, full
    if isinstance(time, str):
        if full is None:
            raise InputError(f"null_start without a Hamiltonian takes time as an index 0..{d - 1}, got {time!r}")
        if time not in names:
            raise InputError(f"time coordinate {time!r} is not one of q = {names}")
        time = names.index(time)
    if not (isinstance(time, int) and 0 <= time < d):
        raise InputError(f"time must be an index 0..{d - 1} or a name in {names}, got {time!r}")
    if orientation not in (-1, 1):
        raise InputError(f"orientation must be -1 (into the past) or +1, got {orientation!r}")
    space = [i for i in range(d) if i != time]
    cache = {}

    def covariant(where, params):
        if metric is not None:
            return np.asarray(metric(where, **params), dtype=float)
        if "k" not in cache:
            from symgen.runtime.kernel import Kernel

            # the metric from H's Hessian: a kernel of derivatives alone (trace_only, no objects)
            cache["k"] = Kernel(full, scheme="rk4", hessian=True, trace_only=True)
        _, _, _, _, ginv = cache["k"].derivatives(where, np.zeros_like(where), params=params)
        return np.linalg.inv(ginv.reshape(-1, d, d))

    def start(scene, origins, directions):
        n = origins.shape[0]
        if origins.shape[1] != len(space):
            raise InputError(f"origins must have {len(space)} coordinates, got {origins.shape[1]}")
        q = np.zeros((n, d))
        q[:, space] = origins
        # the metric once per distinct origin (a pinhole camera has one for all rays)
        if np.all(origins == origins[:1]):
            where, at = q[:1], np.zeros(n, dtype=np.intp)
        else:
            where, at = np.unique(q, axis=0, return_inverse=True)
        g = covariant(where, parameters(scene, params))[at.ravel()]
        k = np.zeros((n, d))
        k[:, space] = directions
        a_tt = g[:, time, time]
        a_ts = np.einsum("ni,ni->n", g[:, time, :], k)
        a_ss = np.einsum("ni,nij,nj->n", k, g, k)
        disc = a_ts**2 - a_tt * a_ss
        if np.any(~(disc >= 0)) or np.any(a_tt == 0):
            raise InputError("no null direction there: is the camera inside the horizon?")
        roots = np.stack([(-a_ts + np.sqrt(disc)) / a_tt, (-a_ts - np.sqrt(disc)) / a_tt], axis=1)
        pick = np.where(np.sign(roots[:, 0]) == orientation, roots[:, 0], roots[:, 1])
        if np.any(np.sign(pick) != orientation):
            raise InputError("no null direction with the requested time orientation")
        k[:, time] = pick
        p = np.einsum("nij,nj->ni", g, k)
        p /= np.abs(p[:, [time]])
        return q[:, space], p[:, space]

    start.time_index = time
    return start


def optical_start(ham):
    """Start rule for H = 1/2 m(q)|p|^2: dx/dl = m p, so p points along the
    direction, with the length that makes the initial speed |dx/dl| one (H is
    homogeneous in p, so the length only rescales time; unit speed makes dt a
    length)."""
    cache = {}

    def start(scene, origins, directions):
        if "k" not in cache:
            from symgen.runtime.kernel import Kernel

            cache["k"] = Kernel(ham, scheme="rk4", trace_only=True)  # dx/dl = dH/dp alone
        dirs = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        _, v = cache["k"].derivatives(origins, dirs, params=parameters(scene, ham), hessian=False)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        if not np.all(np.isfinite(speed) & (speed > 0)):
            raise InputError("the medium has zero or non-finite index at the camera")
        return origins.copy(), dirs / speed

    return start
