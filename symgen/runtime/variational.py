"""Variational equations along a trajectory (docs/guide/variational.md): the
state-transition matrix of the discrete map, the largest Lyapunov exponent
and MEGNO, computed by the kernel step by step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symgen.errors import InputError
from symgen.runtime.arguments import parameters
from symgen.runtime.checks import _as_int, _as_nonzero_float, _newton_options, _state_pair

C_VARIATIONAL = """
void sg_variational(long n, const double *q0, const double *p0, const double *par, long par_stride,
                    double dt, long steps, long save_every,
                    double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
                    const double *w0, double *q_out, double *p_out, double *stm, double *w_out,
                    double *lyap, double *megno_y, double *megno, double *traj_q, double *traj_p,
                    double *traj_lyap, double *traj_megno,
                    long *n_grad, long *n_hess, long *n_newton, long *n_steps, int *status);
"""


@dataclass
class Variational:
    """What Kernel.variational returns; arrays per trajectory (the leading N
    axis dropped for one trajectory given as (d,) arrays).

    q, p: final states; stm (N, 2d, 2d): the state-transition matrix
    d(q, p)(t) / d(q, p)(t0) of the discrete map, state order (q, p) (None
    with stm=False); tangent (N, 2d): the final unit tangent vector;
    lyapunov (N,): the largest Lyapunov exponent estimate sum(log r_k) / t;
    megno (N,): the mean MEGNO <Y>; megno_y (N,): MEGNO Y itself; with
    save_every: t and q_traj, p_traj, lyapunov_traj, megno_traj (<Y>) at the
    saved steps; counters and status as in Result.

    Example:
        >>> k = symgen.compile(symgen.models.henon_heiles(), "s4-sym")
        >>> v = k.variational([0.0, 0.1], [0.39, 0.0], 0.05, 2000, save_every=200)
        >>> M = v.stm                              # (4, 4), state order (q, p)
        >>> J = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])
        >>> np.abs(M.T @ J @ M - J).max()          # 2.9e-14: the map is symplectic
        >>> v.megno_traj                           # <Y> at t = 0, 10, ..., 100
    """

    q: np.ndarray
    p: np.ndarray
    stm: np.ndarray | None
    tangent: np.ndarray
    lyapunov: np.ndarray
    megno: np.ndarray
    megno_y: np.ndarray
    evaluations: np.ndarray
    gradient_evaluations: np.ndarray
    hessian_evaluations: np.ndarray
    newton_iterations: np.ndarray
    steps: np.ndarray
    status: np.ndarray
    t: np.ndarray | None = None
    q_traj: np.ndarray | None = None
    p_traj: np.ndarray | None = None
    lyapunov_traj: np.ndarray | None = None
    megno_traj: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> np.ndarray:
        return np.asarray(self.status) == "ok"


def default_tangent(dim):
    """A fixed unit vector with unequal components in every direction (a
    seeded normal draw): reproducible, and not confined to a symmetric subspace."""
    w = np.random.default_rng(20260101).standard_normal(2 * dim)
    return w / np.linalg.norm(w)


def variational(
    kernel,
    q0,
    p0,
    dt,
    steps,
    params=None,
    save_every=None,
    stm=True,
    tangent=None,
    newton_tol=None,
    newton_maxiter=50,
    newton_fixed=None,
    threads=None,
    solver="newton",
    guess=True,
    target=None,
):
    """Kernel.variational (see there): the arguments are checked against `kernel`;
    target() gives the kernel whose library has the variational code (kernel itself,
    or a sibling compiled on first use), asked for only once they have passed."""
    from symgen.runtime.result import counted

    q, p, single = _state_pair(q0, p0, kernel.dim)
    n, d = q.shape
    dt = _as_nonzero_float(dt, "dt")
    steps = _as_int(steps, "steps", 0)
    every = 0 if save_every is None else _as_int(save_every, "save_every", 1)
    tol, maxiter, fixed = _newton_options(newton_tol, newton_maxiter, newton_fixed)
    par, stride = parameters(kernel.hamiltonian, params, n)
    w0 = _tangents(tangent, n, d)
    kernel = target() if target is not None else kernel
    solver_code = kernel._solver(solver)
    ffi = kernel._ffi
    buf = lambda a: ffi.from_buffer("double[]", a) if a is not None else ffi.NULL
    lng = lambda a: ffi.from_buffer("long[]", a)
    qo, po, wo = np.empty_like(q), np.empty_like(p), np.empty_like(w0)
    M = np.empty((n, 2 * d, 2 * d)) if stm else None
    lyap, my, mm = np.zeros(n), np.zeros(n), np.zeros(n)
    nsave = steps // every + 1 if every else 0
    tq = np.full((n, nsave, d), np.nan) if every else None
    tp = np.full((n, nsave, d), np.nan) if every else None
    tl = np.full((n, nsave), np.nan) if every else None
    tm = np.full((n, nsave), np.nan) if every else None
    cnt = {c: np.zeros(n, dtype=np.int64) for c in ("grad", "hess", "newton", "steps")}
    status = np.zeros(n, dtype=np.int32)
    kernel._lib.sg_variational(
        n,
        buf(q),
        buf(p),
        buf(par),
        stride,
        dt,
        steps,
        every,
        tol,
        maxiter,
        fixed,
        solver_code,
        int(bool(guess)),
        kernel._threads(threads),
        buf(w0),
        buf(qo),
        buf(po),
        buf(M),
        buf(wo),
        buf(lyap),
        buf(my),
        buf(mm),
        buf(tq),
        buf(tp),
        buf(tl),
        buf(tm),
        lng(cnt["grad"]),
        lng(cnt["hess"]),
        lng(cnt["newton"]),
        lng(cnt["steps"]),
        ffi.from_buffer("int[]", status),
    )
    one = (lambda a: a[0]) if single else (lambda a: a)
    res = Variational(
        q=one(qo),
        p=one(po),
        stm=one(M) if stm else None,
        tangent=one(wo),
        lyapunov=one(lyap),
        megno=one(mm),
        megno_y=one(my),
        **counted(cnt, status, single),
        info={"scheme": kernel.scheme.name, "mode": kernel.mode, "dt": dt},
    )
    if every:
        res.t = dt * every * np.arange(nsave)
        res.q_traj, res.p_traj = one(tq), one(tp)
        res.lyapunov_traj, res.megno_traj = one(tl), one(tm)
    return res


def _tangents(tangent, n, d):
    if tangent is None:
        return np.ascontiguousarray(np.tile(default_tangent(d), (n, 1)))
    try:
        w = np.array(tangent, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"tangent must be an array of numbers of shape ({2 * d},) or (N, {2 * d})") from None
    if w.ndim == 1:
        w = np.tile(w, (n, 1))
    if w.shape != (n, 2 * d):
        raise InputError(f"tangent must have shape ({2 * d},) or ({n}, {2 * d}), got {np.shape(tangent)}")
    if not np.all(np.isfinite(w)):
        raise InputError("tangent contains NaN or inf")
    norms = np.linalg.norm(w, axis=1)
    if np.any(norms == 0):
        raise InputError("tangent contains a zero vector")
    return np.ascontiguousarray(w / norms[:, None])
