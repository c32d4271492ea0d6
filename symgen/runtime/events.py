"""Events on Kernel.integrate and the record of crossings of Kernel.trace
(docs/guide/events.md): the run-time settings, the record arrays the kernels fill,
and the kernel with the right event code."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
import sympy as sp

from symgen.errors import InputError
from symgen.model.events import Event, as_event
from symgen.model.events import names as event_names
from symgen.runtime.checks import _as_int, _newton_options, _state_pair

C_EVENTS = """
void sg_integrate_events(long n, const double *q0, const double *p0, const double *par, long par_stride,
                         double t0, double dt, long steps, long save_every,
                         double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
                         const int *ev_dir, const int *ev_term, long cap,
                         double *q_out, double *p_out, double *traj_q, double *traj_p,
                         long *n_grad, long *n_hess, long *n_newton, long *n_steps, int *status,
                         int *ev_stop, double *t_end, long *x_count, int *x_index, int *x_dir,
                         double *x_t, double *x_q, double *x_p);
"""


@dataclass
class EventRecord:
    """The crossings recorded per trajectory (or ray), in order of time.

    count (N,): all counted crossings, also those beyond the capacity;
    index (N, cap): the event (position in the events list), -1 where unused;
    direction (N, cap): +1 rising, -1 falling, 0 where unused;
    t (N, cap): time (trace: evolution parameter) of the crossing, NaN where unused;
    q, p (N, cap, d): the state on the surface, NaN where unused;
    names: the events' names; capacity: crossings stored per trajectory.
    For one trajectory given as (d,) arrays the leading N axis is dropped.

    Example:
        >>> ev = res.events
        >>> t, q, p = ev.select(0)          # event 0 of trajectory 0
        >>> lost = ev.overflow.any()        # raise max_events if True
    """

    count: np.ndarray
    index: np.ndarray
    direction: np.ndarray
    t: np.ndarray
    q: np.ndarray
    p: np.ndarray
    names: tuple
    capacity: int

    @property
    def overflow(self) -> np.ndarray:
        """True where crossings occurred beyond the capacity (they are not stored)."""
        return np.asarray(self.count) > self.capacity

    def select(self, k: int | str, i: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, q, p) of the stored crossings of event k (index or name) of
        trajectory i (ignored for a single trajectory)."""
        if isinstance(k, str):
            if k not in self.names:
                raise InputError(f"no event named {k!r}; the events are: {', '.join(self.names)}")
            k = self.names.index(k)
        single = np.ndim(self.count) == 0
        idx, t, q, p = (
            (self.index, self.t, self.q, self.p) if single else (self.index[i], self.t[i], self.q[i], self.p[i])
        )
        sel = idx == k
        return t[sel], q[sel], p[sel]


class Record:
    """The record arrays of n trajectories with room for cap crossings each."""

    def __init__(self, n, cap, dim):
        self.cap = cap
        self.count = np.zeros(n, dtype=np.int64)
        c = max(cap, 1)  # cffi wants a buffer even when nothing is stored
        self.index = np.full((n, c), -1, dtype=np.int32)
        self.dir = np.zeros((n, c), dtype=np.int32)
        self.t = np.full((n, c), np.nan)
        self.q = np.full((n, c, dim), np.nan)
        self.p = np.full((n, c, dim), np.nan)

    def c_args(self, ffi):
        d = lambda a: ffi.from_buffer("double[]", a)
        return (
            self.cap,
            ffi.from_buffer("long[]", self.count),
            ffi.from_buffer("int[]", self.index),
            ffi.from_buffer("int[]", self.dir),
            d(self.t),
            d(self.q),
            d(self.p),
        )

    def result(self, names, single=False):
        cap = self.cap
        one = (lambda a: a[0]) if single else (lambda a: a)
        return EventRecord(
            count=one(self.count),
            index=one(self.index[:, :cap]),
            direction=one(self.dir[:, :cap].astype(np.int8)),
            t=one(self.t[:, :cap]),
            q=one(self.q[:, :cap]),
            p=one(self.p[:, :cap]),
            names=tuple(names),
            capacity=cap,
        )


def settings(specs, direction=None, terminal=None):
    """(direction, terminal) int32 arrays for the C kernels: the events'
    own, or per-call overrides (one entry per event)."""
    n = len(specs)
    dirs = [e.direction for e in specs]
    terms = [int(e.terminal) for e in specs]
    if direction is not None:
        dirs = _per_event(direction, n, "direction")
        for d in dirs:
            if isinstance(d, bool) or not isinstance(d, numbers.Integral) or int(d) not in (-1, 0, 1):
                raise InputError(f"direction entries must be +1, -1 or 0, got {d!r}")
    if terminal is not None:
        terms = _per_event(terminal, n, "terminal")
        for t in terms:
            if not isinstance(t, (bool, np.bool_)):
                raise InputError(f"terminal entries must be True or False, got {t!r}")
    return (np.array([int(d) for d in dirs], dtype=np.int32), np.array([int(bool(t)) for t in terms], dtype=np.int32))


def _per_event(v, n, what):
    try:
        v = list(v)
    except TypeError:
        raise InputError(f"{what} must be a sequence with one entry per event ({n}), got {v!r}") from None
    if len(v) != n:
        raise InputError(f"{what} has {len(v)} entries but the kernel has {n} events")
    return v


def event_kernel(kernel, events):
    """The kernel of the same Hamiltonian, scheme and mode whose compiled event
    code is that of `events` (this one if it agrees; else built once and kept)."""
    from symgen.model.events import resolve

    exprs = resolve(kernel.hamiltonian, events)
    if exprs == kernel.event_exprs:
        return kernel
    key = tuple((sp.srepr(g), None if m is None else sp.srepr(m)) for g, m in exprs)
    cache = kernel.__dict__.setdefault("_event_kernels", {})
    if key not in cache:
        cache[key] = type(kernel)(
            kernel.hamiltonian, scheme=kernel.scheme.name, mode=kernel.mode, events=list(events), hessian=kernel.hessian
        )
    return cache[key]


def as_step(dt):
    """dt: a finite nonzero number (negative: backward in time)."""
    try:
        v = float(dt)
    except (TypeError, ValueError):
        raise InputError(f"dt must be a number, got {dt!r}") from None
    if isinstance(dt, (bool, str)) or not np.isfinite(v) or v == 0.0:
        raise InputError(f"dt must be finite and nonzero, got {dt!r}")
    return v


def param_rows(ham, params, n):
    """(parameters, stride): one shared vector (stride 0), or one row per
    trajectory when a value is an array of shape (n,)."""
    params = params or {}
    if not isinstance(params, dict):
        raise InputError(f"params must be a dict {{name or Symbol: value}}, got {type(params).__name__}")
    scalars, arrays = {}, {}
    for k, v in params.items():
        if isinstance(v, (list, tuple, np.ndarray)) and np.ndim(v) > 0:
            arrays[k] = v
        else:
            scalars[k] = v
    base = ham.param_vector(scalars)
    if not arrays:
        return np.array(base or [0.0], dtype=np.float64), 0
    order = {str(s): i for i, s in enumerate(ham.params)}
    table = np.tile(np.array(base, dtype=np.float64), (n, 1))
    for k, v in arrays.items():
        name = str(k)
        if name not in order:
            raise InputError(f"unknown parameter {k!r}; this Hamiltonian has: {', '.join(order) or 'none'}")
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"parameter {name} must be a number or an array of numbers, got {v!r}") from None
        if a.shape != (n,):
            raise InputError(
                f"parameter {name} has shape {a.shape}; an array of values must have shape "
                f"({n},): one value per trajectory"
            )
        if not np.all(np.isfinite(a)):
            raise InputError(f"parameter {name} contains NaN or inf")
        table[:, order[name]] = a
    return np.ascontiguousarray(table), table.shape[1]


def integrate(
    kernel,
    q0,
    p0,
    dt,
    steps,
    events,
    max_events=1000,
    params=None,
    save_every=None,
    newton_tol=1e-14,
    newton_maxiter=50,
    newton_fixed=None,
    threads=None,
    solver="newton",
    guess=True,
    t0=0.0,
):
    """Kernel.integrate with events (see there and docs/guide/events.md)."""
    from symgen.runtime.result import Result, counted

    if isinstance(events, (Event, str, sp.Basic)):
        events = [events]
    try:
        specs = [as_event(e) for e in events]
    except TypeError:
        raise InputError(f"events must be a list of symgen.Event (or expressions), got {events!r}") from None
    if not specs:
        raise InputError("events is empty: give at least one Event, or events=None")
    k = event_kernel(kernel, specs)
    q, p, single = _state_pair(q0, p0, kernel.dim)
    dt = as_step(dt)
    steps = _as_int(steps, "steps", 0)
    cap = _as_int(max_events, "max_events", 0, 2**31 - 1)
    every = 0 if save_every is None else _as_int(save_every, "save_every", 1)
    try:
        t0 = float(t0)
    except (TypeError, ValueError):
        raise InputError(f"t0 must be a number, got {t0!r}") from None
    if not np.isfinite(t0):
        raise InputError(f"t0 must be finite, got {t0!r}")
    tol, maxiter, fixed = _newton_options(newton_tol, newton_maxiter, newton_fixed)
    n, d = q.shape
    par, stride = param_rows(kernel.hamiltonian, params, n)
    dirs, terms = settings(specs)
    ffi = k._ffi
    buf = lambda a: ffi.from_buffer("double[]", a) if a is not None else ffi.NULL
    qo, po = np.empty_like(q), np.empty_like(p)
    nsave = steps // every + 1 if every else 0
    tq = np.full((n, nsave, d), np.nan) if every else None
    tp = np.full((n, nsave, d), np.nan) if every else None
    cnt = {c: np.zeros(n, dtype=np.int64) for c in ("grad", "hess", "newton", "steps")}
    status = np.zeros(n, dtype=np.int32)
    stop = np.full(n, -1, dtype=np.int32)
    t_end = np.zeros(n)
    rec = Record(n, cap, d)
    lng = lambda a: ffi.from_buffer("long[]", a)
    k._lib.sg_integrate_events(
        n,
        buf(q),
        buf(p),
        buf(par),
        stride,
        t0,
        dt,
        steps,
        every,
        tol,
        maxiter,
        fixed,
        k._solver(solver),
        int(bool(guess)),
        k._threads(threads),
        ffi.from_buffer("int[]", dirs),
        ffi.from_buffer("int[]", terms),
        cap,
        buf(qo),
        buf(po),
        buf(tq),
        buf(tp),
        lng(cnt["grad"]),
        lng(cnt["hess"]),
        lng(cnt["newton"]),
        lng(cnt["steps"]),
        ffi.from_buffer("int[]", status),
        ffi.from_buffer("int[]", stop),
        buf(t_end),
        *rec.c_args(ffi)[1:],
    )
    one = (lambda a: a[0]) if single else (lambda a: a)
    res = Result(
        q=one(qo),
        p=one(po),
        **counted(cnt, status, single),
        info={"scheme": kernel.scheme.name, "mode": kernel.mode, "dt": dt},
    )
    if every:
        res.t = t0 + dt * every * np.arange(nsave)
        res.q_traj, res.p_traj = one(tq), one(tp)
    res.events = rec.result(event_names(specs), single)
    res.event = one(stop)
    res.t_end = one(t_end)
    return res
