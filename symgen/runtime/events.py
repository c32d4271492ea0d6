"""Events on Kernel.integrate and the record of crossings of Kernel.trace
(docs/guide/events.md): the run-time settings, the record arrays the kernels fill,
and the kernel with the right event code."""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from symgen.errors import InputError
from symgen.runtime.checks import _as_int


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


class EventSetting(NamedTuple):
    """What the kernel needs of an event at run time (its expression is compiled in)."""

    name: str
    direction: int
    terminal: bool


def settings_of(specs) -> tuple[EventSetting, ...]:
    """The run-time settings of symgen.Event objects, with their result names (event<k> if unnamed)."""
    return tuple(EventSetting(e.name or f"event{k}", e.direction, e.terminal) for k, e in enumerate(specs))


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


def event_kernel(kernel, events, hessian: bool | None = None):
    """The kernel of the same Hamiltonian, scheme and mode whose compiled event
    code is that of `events` (this one if it agrees; else built once and kept).
    hessian: whether the call needs Hessian code (None: as `kernel`); a kernel
    built for a call without Newton's method leaves it out (a third less to compile
    for gl8), and one with Hessians serves both kinds of call."""
    import sympy as sp

    from symgen.model.events import resolve

    exprs = resolve(kernel.hamiltonian, events)
    if exprs == kernel.event_exprs:
        return kernel
    hessian = kernel.hessian if hessian is None else hessian and kernel.hessian
    key = tuple((sp.srepr(g), None if m is None else sp.srepr(m)) for g, m in exprs)
    cache = kernel.__dict__.setdefault("_event_kernels", {})
    for h in (True, hessian):  # one with Hessians serves a call that needs none
        if (key, h) in cache:
            return cache[key, h]
    cache[key, hessian] = type(kernel)(
        kernel.hamiltonian,
        scheme=kernel.scheme.name,
        mode=kernel.mode,
        events=list(events),
        hessian=hessian,
        solver=kernel.solver,
    )
    return cache[key, hessian]


class EventRun:
    """The events of one Kernel.integrate call: the kernel whose compiled event
    code is theirs, their run-time settings and the record arrays the engine
    fills (templates/sg_engine.h), and what they add to the Result."""

    def __init__(self, kernel, events, max_events: int, n: int, solver: str | None = None):
        import sympy as sp

        from symgen.model.events import Event, as_event

        if isinstance(events, (Event, str, sp.Basic)):
            events = [events]
        try:
            self.specs = [as_event(e) for e in events]
        except TypeError:
            raise InputError(f"events must be a list of symgen.Event (or expressions), got {events!r}") from None
        if not self.specs:
            raise InputError("events is empty: give at least one Event, or events=None")
        cap = _as_int(max_events, "max_events", 0, 2**31 - 1)
        hessian = None if solver is None else kernel.scheme.needs_hessian(solver)
        self.kernel = event_kernel(kernel, self.specs, hessian)
        self.dirs, self.terms = settings(self.specs)
        self.rec = Record(n, cap, kernel.dim)
        self.stop = np.full(n, -1, dtype=np.int32)
        self.t_end = np.zeros(n)

    def c_fields(self, ffi) -> dict:
        """The event fields of the engine's sg_run struct."""
        cap, count, index, direction, t, q, p = self.rec.c_args(ffi)
        return dict(
            events=1,
            ev_dir=ffi.from_buffer("int[]", self.dirs),
            ev_term=ffi.from_buffer("int[]", self.terms),
            cap=cap,
            x_count=count,
            x_index=index,
            x_dir=direction,
            x_t=t,
            x_q=q,
            x_p=p,
            ev_stop=ffi.from_buffer("int[]", self.stop),
            t_end=ffi.from_buffer("double[]", self.t_end),
        )

    def attach(self, res, single: bool) -> None:
        """Result.events (an EventRecord), .event and .t_end."""
        one = (lambda a: a[0]) if single else (lambda a: a)
        from symgen.model.events import names as event_names

        res.events = self.rec.result(event_names(self.specs), single)
        res.event = one(self.stop)
        res.t_end = one(self.t_end)
