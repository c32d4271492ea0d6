"""The arguments of Kernel.integrate, checked and converted in one place: the
C engine (templates/sg_engine.h) takes them as one sg_run struct. New options
of integrate are added here (a field of IntegrateArgs and its check)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgen.errors import InputError
from symgen.runtime.checks import (
    _as_finite_float,
    _as_int,
    _as_nonzero_float,
    _newton_options,
    _state_pair,
    check_memory,
    trajectory_bytes,
)

SOLVERS = {"newton": 0, "fixed_point": 1}


@dataclass
class IntegrateArgs:
    q: np.ndarray  # (n, d) initial states
    p: np.ndarray
    single: bool  # a (d,) state was given: results per trajectory are scalars
    dt: float  # < 0: backward
    steps: int
    par: np.ndarray  # (npar,) shared, or (n, npar) per trajectory
    par_stride: int  # 0 or npar
    tol: float
    maxiter: int
    fixed: int
    solver: int
    guess: bool
    packets: bool
    t0: float
    t_out: np.ndarray | None  # the output times (None: no trajectory saved)
    out_k: np.ndarray  # output j is the state at step out_k[j] + out_theta[j]
    out_theta: np.ndarray

    @property
    def n(self) -> int:
        return self.q.shape[0]


def param_vector(names, defaults, overrides) -> list[float]:
    """Hamiltonian.param_vector for a kernel without its Hamiltonian (loaded from a
    manifest): values in the order of `names`, overrides by name (or Symbol)."""
    if overrides is not None and not isinstance(overrides, dict):
        raise InputError(f"params must be a dict {{name or Symbol: value}}, got {type(overrides).__name__}")
    vals = dict(zip(names, defaults))
    for k, v in (overrides or {}).items():
        if str(k) not in vals:
            raise InputError(f"unknown parameter {k!r}; this Hamiltonian has: {', '.join(names) or 'none'}")
        if isinstance(v, (str, bytes, complex)):
            raise InputError(f"parameter {k} must be a real number, got {v!r}")
        try:
            vals[str(k)] = float(v)
        except (TypeError, ValueError):
            raise InputError(f"parameter {k} must be a real number, got {v!r}") from None
        if not np.isfinite(vals[str(k)]):
            raise InputError(f"parameter {k} has non-finite value {v!r}; give a finite number")
    return [vals[n] for n in names]


def parameters(ham, params, n):
    """(values, stride): the parameter vector shared by all trajectories
    (stride 0), or an (n, npar) array when some value is an array of shape
    (n,) (stride npar). Every value is checked by Hamiltonian.param_vector."""
    if params is not None and not isinstance(params, dict):
        raise InputError(f"params must be a dict {{name or Symbol: value}}, got {type(params).__name__}")
    scalars, arrays = {}, {}
    for key, v in (params or {}).items():
        if isinstance(v, (list, tuple, np.ndarray)):
            a = np.asarray(v)
            if a.ndim == 0:
                scalars[key] = a.item()
                continue
            if a.dtype.kind not in "biuf":
                raise InputError(f"parameter {key} must hold real numbers, got dtype {a.dtype}")
            if a.shape != (n,):
                raise InputError(
                    f"parameter {key} must be a number or an array of shape ({n},) "
                    f"(one value per trajectory), got shape {a.shape}"
                )
            if not np.all(np.isfinite(a)):
                raise InputError(
                    f"parameter {key} has non-finite values (first at trajectory "
                    f"{int(np.argwhere(~np.isfinite(a))[0][0])})"
                )
            arrays[key] = a.astype(np.float64)
        else:
            scalars[key] = v
    base = ham.param_vector(scalars)  # checks the names and the scalar values
    if not arrays:
        return np.array(base or [0.0], dtype=np.float64), 0
    ham.param_vector({k: 0.0 for k in arrays})  # checks the names of the arrays
    syms = list(ham.param_symbols())
    by_name = {str(s): s for s in syms}
    out = np.tile(np.array(base, dtype=np.float64), (n, 1))
    for key, a in arrays.items():
        out[:, syms.index(by_name.get(key, key) if isinstance(key, str) else key)] = a
    return np.ascontiguousarray(out), len(syms)


def output_times(t_eval, save_every, t0, dt, steps, n=1, dim=1):
    """(times, out_k, out_theta): the requested output times as step index and
    fraction of a step. Times on the step grid (to a few ulps) are snapped onto
    it, so that they are the states of the steps themselves. The memory of the
    n trajectories' saved states is checked before anything is allocated."""
    if t_eval is not None and save_every is not None:
        raise InputError("give either save_every or t_eval, not both")
    if save_every is not None:
        every = _as_int(save_every, "save_every", 1)
        n_out = steps // every + 1
        # the states, and the times with their step indices and fractions
        check_memory(trajectory_bytes(n, n_out, dim) + 24 * n_out, "the saved trajectories")
        k = np.arange(0, steps + 1, every, dtype=np.int64)
        return t0 + dt * k, k, np.zeros(len(k))
    if t_eval is None:
        return None, np.zeros(0, dtype=np.int64), np.zeros(0)
    try:
        t = np.array(t_eval, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"t_eval must be a 1-D array of times, got {type(t_eval).__name__}") from None
    if t.ndim != 1:
        raise InputError(f"t_eval must be a 1-D array of times, got shape {t.shape}")
    check_memory(trajectory_bytes(n, len(t), dim) + 24 * len(t), "the saved trajectories")
    if not np.all(np.isfinite(t)):
        raise InputError("t_eval contains NaN or inf")
    s = (t - t0) / dt  # in steps, increasing in the direction of integration
    slack = 8 * np.finfo(float).eps * max(1.0, steps)
    if np.any(s < -slack) or np.any(s > steps + slack):
        bad = t[(s < -slack) | (s > steps + slack)][0]
        raise InputError(f"t_eval must lie between t0 = {t0!r} and t0 + steps*dt = {t0 + steps * dt!r}; got {bad!r}")
    if np.any(np.diff(s) < 0):
        raise InputError(
            "t_eval must be sorted in the direction of integration "
            f"({'increasing' if dt > 0 else 'decreasing'}, as dt {'>' if dt > 0 else '<'} 0)"
        )
    s = np.clip(s, 0.0, float(steps))
    r = np.rint(s)
    on_grid = np.abs(s - r) <= 8 * np.finfo(float).eps * np.maximum(1.0, np.abs(s))
    s = np.where(on_grid, r, s)
    k = np.floor(s).astype(np.int64)
    theta = s - k
    return t, k, theta


def integrate_arguments(
    kernel,
    q0,
    p0,
    dt,
    steps,
    params=None,
    save_every=None,
    newton_tol=None,
    newton_maxiter=50,
    newton_fixed=None,
    solver="newton",
    guess=True,
    t0=0.0,
    t_eval=None,
    packets=None,
) -> IntegrateArgs:
    solver = kernel.solver if solver is None else solver  # the kernel's default (compile(solver=))
    q, p, single = _state_pair(q0, p0, kernel.dim)
    dt = _as_nonzero_float(dt, "dt")
    steps = _as_int(steps, "steps", 0)
    t0 = _as_finite_float(t0, "t0")
    tol, maxiter, fixed = _newton_options(newton_tol, newton_maxiter, newton_fixed)
    solver_code = kernel._solver(solver)
    par, stride = parameters(kernel.hamiltonian, params, q.shape[0])
    t_out, out_k, out_theta = output_times(t_eval, save_every, t0, dt, steps, q.shape[0], kernel.dim)
    can = kernel.scheme.lanes(solver)
    if packets and not can:
        raise InputError(
            f"packets=True needs a scheme whose steps run in SIMD lanes, not {kernel.scheme.name}: "
            "Gauss-Legendre, the explicit splittings or rk4"
        )
    if packets is None:
        # by default where packets pay; not for one trajectory alone (a packet
        # would compute its empty lanes too: 1.5x slower)
        packets = kernel.scheme.packets(solver) and q.shape[0] > 1
    return IntegrateArgs(
        q=q,
        p=p,
        single=single,
        dt=dt,
        steps=steps,
        par=par,
        par_stride=stride,
        tol=tol,
        maxiter=maxiter,
        fixed=fixed,
        solver=solver_code,
        guess=bool(guess),
        packets=can and bool(packets),
        t0=t0,
        t_out=t_out,
        out_k=np.ascontiguousarray(out_k, dtype=np.int64),
        out_theta=np.ascontiguousarray(out_theta, dtype=np.float64),
    )
