"""The compiled-kernel object: integrate batches of trajectories held in numpy arrays."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from symgen.build import cache as build_cache
from symgen.errors import InputError
from symgen.integrators import registry as schemes
from symgen.integrators.ctables import c_tables
from symgen.runtime import contents as contents_mod
from symgen.runtime import events as events_mod
from symgen.runtime import ffi as ffi_mod
from symgen.runtime import threads as threads_mod
from symgen.runtime import variational as variational_mod
from symgen.runtime.arguments import SOLVERS, integrate_arguments, param_vector
from symgen.runtime.checks import _as_int, _as_positive_float, _newton_options, _state_pair, as_states
from symgen.runtime.result import Result, counted
from symgen.runtime.threads import _run_cancellable
from symgen.runtime.variational import Variational

if TYPE_CHECKING:
    import sympy as sp

    from symgen.codegen.generate import Generated
    from symgen.model.events import Event
    from symgen.model.hamiltonian import Hamiltonian

Params = Mapping[object, object]  # parameter values by Symbol or name: numbers, or arrays of shape (N,)

log = logging.getLogger("symgen")

_ffi = ffi_mod.FFI
MODES = ("symbolic", "autodiff")


def _buf(a):
    return _ffi.from_buffer("double[]", a) if a is not None else _ffi.NULL


class Kernel:
    """A Hamiltonian compiled with one scheme in one mode (``symgen.compile`` makes
    one). ``trace_only=True`` compiles only trace(), derivatives() and energy()
    (without events: energy() and derivatives() alone, the kernel of someone who
    wants the compiled derivatives); integrate() and variational() on it compile
    the full kernel on first use. ``variational`` is compile()'s; ``newton_packets=True``
    compiles Newton's method in SIMD packets in now (else integrate(packets=True,
    solver="newton") compiles a kernel with it on first use). ``defines`` lists the
    parts the library holds (docs/guide/kernels.md)."""

    _ffi = _ffi
    # what a kernel loaded from a manifest (from_manifest) builds on first use, with sympy
    _DEFERRED = ("hamiltonian", "event_specs", "event_exprs", "events", "source", "tables", "built_source")

    def __init__(
        self,
        ham: Hamiltonian,
        scheme: str = "gl4",
        mode: str = "symbolic",
        events: Sequence[Event | sp.Expr | str] | None = None,
        hessian: bool | str = "auto",
        generated: Generated | None = None,
        solver: str | None = None,
        trace_only: bool = False,
        variational: bool | str = "auto",
        newton_packets: bool = False,
    ) -> None:
        self.hamiltonian = ham
        self.scheme = schemes.get(scheme)
        if solver is not None and solver not in SOLVERS:
            raise InputError(f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}")
        #: the implicit solver integrate() and trace() use when given none
        self.solver = solver or "newton"
        if mode not in MODES:
            raise InputError(f"unknown mode {mode!r}; available: {', '.join(MODES)}")
        self.mode = mode
        self.dim = ham.dim
        from symgen.model import events as event_specs  # sympy: not on a manifest kernel's path

        # events: Event objects or bare expressions (trace's objects: an opaque
        # surface where g falls to <= 0); compiled: each g and its mask
        self.event_specs = tuple(event_specs.as_event(e, object_default=True) for e in (events or ()))
        self.event_exprs = event_specs.resolve(ham, self.event_specs)
        self.events = tuple(g for g, _ in self.event_exprs)
        self.event_settings = events_mod.settings_of(self.event_specs)
        self.param_names = tuple(str(s) for s in ham.params)
        # the generated source is cached under a hash of its inputs, so that a
        # kernel already built loads without running sympy at all
        # hessian=False: only fixed-point iteration and explicit schemes can run
        variational = contents_mod.variational_option(variational)
        self._hessian_auto = hessian == "auto"
        self.hessian = (
            (variational is True or needs_hessian(self.scheme, self.solver))
            if self._hessian_auto
            else _as_flag(hessian)
        )
        # the options this kernel was built with: its siblings (_sibling) change some
        self._options = dict(hessian=hessian, solver=solver, trace_only=trace_only, variational=variational,
                             newton_packets=newton_packets)  # fmt: skip
        self._siblings = {}
        key = build_cache.source_key(ham, self.scheme.parts, mode, self.event_exprs) + (
            "" if self.hessian else "-nohess"
        )
        cached = (generated.source, generated.flops) if generated is not None else build_cache.load_source(key)
        if self.scheme.requires_separable and (cached is None or generated is not None):
            # a source stored under this key passed this check (same H, same generator):
            # a cached kernel needs no structure analysis
            _check_separable(ham, self.scheme.name)
        if cached is None:
            log.info("symgen: generating C for %s (%s, %s mode) with sympy", ham.name, self.scheme.name, mode)
            from symgen.codegen.generate import generate  # only when the cache has no source: sympy's printers

            gen = generate(ham, self.scheme.parts, mode, hessian=self.hessian, events=self.event_specs)
            source, flops = gen.source, gen.flops
            build_cache.store_source(key, source, flops)
        else:
            source, flops = cached
        self.source, self.flops = source, flops
        # what is compiled: the generated source and the scheme's coefficient
        # tables, written from its declaration (symgen/integrators/)
        self.tables = c_tables(self.scheme)
        self.built_source = source + "\n" + self.tables
        # what the library holds (symgen/runtime/contents.py): trace_only, the C of
        # trace(), derivatives() and energy() only (without events, energy() and
        # derivatives() alone); integrate() and variational() then compile the full
        # kernel once. packets_only: a trace-only Gauss-Legendre kernel without Hessians
        # traces in packets only (packets=False, static_chunk: the full kernel). The
        # variational equations and Newton's method in packets: compiled in when asked
        # for now, else by the first call that needs them (a sibling).
        self.trace_only = _as_flag(trace_only, "trace_only")
        self.contents = contents_mod.contents(
            self.scheme, self.hessian, self.trace_only, variational, _as_flag(newton_packets, "newton_packets")
        )
        self.packets_only = self.contents.packets_only
        self.defines = self.contents.defines
        path, self.build_info = build_cache.build(self.built_source, self.defines)
        self._lib = ffi_mod.open_library(path)
        self.library = path

    # --- a kernel from a manifest ------------------------------------------------------
    @classmethod
    def from_manifest(cls, manifest: dict, defaults: Mapping[str, float], build: Callable[[], Kernel]) -> Kernel | None:
        """The kernel that `manifest` (Kernel.manifest()) describes, its library loaded
        from the cache without its Hamiltonian (no sympy); None if the library is not
        in the cache (or does not verify), the manifest does not read or its
        parameters are not those of `defaults` ({name: value}, in the kernel's
        order). build() makes the same kernel
        the normal way: its Hamiltonian, events and source are taken from it on first
        use (integrate, variational, Hessians, pickling)."""
        try:
            found = build_cache.cached_library(manifest["library"])
            if found is None or list(defaults) != list(manifest["params"]):
                return None
            k = cls.__new__(cls)
            k.__dict__.update(
                scheme=schemes.get(manifest["scheme"]),
                solver=manifest["solver"],
                mode=manifest["mode"],
                dim=int(manifest["dim"]),
                hessian=bool(manifest["hessian"]),
                _hessian_auto=bool(manifest["hessian_auto"]),
                _options=dict(manifest["options"]),
                _siblings={},
                contents=contents_mod.of_defines(manifest["defines"]),
                flops={int(n): v for n, v in manifest["flops"].items()},
                trace_only=bool(manifest["trace_only"]),
                packets_only=bool(manifest["packets_only"]),
                defines=tuple(manifest["defines"]),
                event_settings=tuple(
                    events_mod.EventSetting(str(n), int(d), bool(t)) for n, d, t in manifest["events"]
                ),
                param_names=tuple(map(str, manifest["params"])),
                _param_defaults=[float(v) for v in defaults.values()],
                _deferred=build,
            )
        except (KeyError, TypeError, ValueError, AttributeError, InputError):
            return None
        k.library, k.build_info = found
        k._lib = ffi_mod.open_library(k.library)
        return k

    def manifest(self) -> dict:
        """What from_manifest needs to load this kernel again (JSON)."""
        return {
            "dim": self.dim,
            "params": list(self.param_names),
            "events": [list(e) for e in self.event_settings],
            "scheme": self.scheme.name,
            "mode": self.mode,
            "solver": self.solver,
            "hessian": self.hessian,
            "hessian_auto": self._hessian_auto,
            "options": self._options,
            "trace_only": self.trace_only,
            "packets_only": self.packets_only,
            "defines": list(self.defines),
            "flops": {str(n): v for n, v in self.flops.items()},
            "library": self.build_info["key"],
        }

    def __getattr__(self, name):
        # only for attributes not set: those a manifest's kernel builds on first use
        deferred = self.__dict__.get("_deferred")
        if deferred is None or name not in Kernel._DEFERRED:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        real = deferred()
        self.__dict__.update({n: real.__dict__[n] for n in Kernel._DEFERRED})
        del self.__dict__["_deferred"]
        return self.__dict__[name]

    # --- helpers -----------------------------------------------------------------
    def _params(self, params):
        ham = self.__dict__.get("hamiltonian")  # None on a manifest's kernel: no sympy for the names
        values = (
            ham.param_vector(params)
            if ham is not None
            else param_vector(self.param_names, self._param_defaults, params)
        )
        return np.array(values or [0.0], dtype=np.float64)

    def _solver(self, solver):
        solver = self.solver if solver is None else solver
        if solver not in SOLVERS:
            raise InputError(f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}")
        if solver == "newton" and self.scheme.implicit and not self.hessian:
            raise InputError(
                "this kernel was compiled without Hessians (hessian=False, or solver='fixed_point' at "
                "compile): use solver='fixed_point' or compile with hessian=True"
            )
        if solver == "fixed_point" and not self.scheme.fixed_point:
            able = ", ".join(n for n, s in schemes.REGISTRY.items() if s.fixed_point)
            raise InputError(
                f"solver='fixed_point' is implemented for the Gauss-Legendre schemes ({able}), not {self.scheme.name}"
            )
        return SOLVERS[solver]

    def _threads(self, threads):
        return threads_mod.thread_count(threads)

    # --- public ------------------------------------------------------------------
    def integrate(
        self,
        q0: ArrayLike,
        p0: ArrayLike,
        dt: float,
        steps: int,
        params: Params | None = None,
        save_every: int | None = None,
        newton_tol: float | None = None,
        newton_maxiter: int = 50,
        newton_fixed: int | None = None,
        threads: int | None = None,
        solver: str | None = None,
        guess: bool = True,
        t0: float = 0.0,
        t_eval: ArrayLike | None = None,
        packets: bool | None = None,
        events: Sequence[Event | sp.Expr | str] | None = None,
        max_events: int = 1000,
    ) -> Result:
        """Integrate every trajectory for `steps` steps of size dt (dt < 0:
        backward in time), from time t0.

        params: values by name or Symbol; each may be a number or an array of
        shape (N,), one value per trajectory. solver: "newton" (exact Jacobian)
        or "fixed_point" (Gauss-Legendre only); None: the kernel's
        (compile(..., solver=...), default "newton"). newton_tol: None (default)
        iterates the implicit solves until the update stops shrinking at
        round-off level, which keeps the schemes symplectic to round-off; a
        number stops when the scaled update falls below it. guess: start
        Gauss-Legendre's iteration from the previous step's collocation
        polynomial (True) or from the current state (False).
        save_every: keep the states at steps 0, save_every, 2 save_every, ...;
        t_eval: keep the states at exactly these times (1-D, between t0 and
        t0 + steps*dt, sorted in the direction of integration): a time inside
        a step is a real step of the scheme from that step's start, of the
        scheme's order. The result's t, q_traj, p_traj hold them.
        packets: SIMD packets of trajectories (default None: where they pay,
        Scheme.packets: every scheme with lane steps but not with Newton's
        method, and not for one trajectory alone); True forces them wherever
        the step has lanes (Scheme.lanes: all but the Euler compositions,
        Newton included), False forces one trajectory at a time. Each
        trajectory's numbers and counts are the same either way.

        events: a list of symgen.Event (docs/guide/events.md): their crossings are
        located inside the steps to the scheme's accuracy and recorded in
        ``result.events`` (an EventRecord: count, index, direction, t, q, p per
        trajectory, room for max_events each); a terminal event ends its
        trajectory on the surface (status "event", ``result.event`` its index,
        ``result.t_end`` the time). Events combine with everything else: t0,
        t_eval (the states at those times and the events, in one run), dt < 0,
        per-trajectory parameters and packets (each lane locates its own
        crossings: the same record as one trajectory at a time).

        Example:
            >>> k = symgen.compile(symgen.models.harmonic(), "gl8", hessian=False)
            >>> q = k.hamiltonian.q[0]
            >>> r = k.integrate([1.0], [0.0], 0.1, 1000, solver="fixed_point",
            ...                 events=[symgen.Event(q, direction=-1)])
            >>> r.events.t[:2]          # pi/2 and 5 pi/2: q = cos t falls through 0
            >>> hh = symgen.compile(symgen.models.henon_heiles(), "gl8", hessian=False)
            >>> s = hh.integrate(q0, p0, 0.1, 20000, solver="fixed_point",   # q0, p0: (N, 2)
            ...                  t_eval=np.linspace(0.0, 2000.0, 201),
            ...                  events=[symgen.Event("x", direction=1)], max_events=2000)
            >>> s.events.count, s.q_traj.shape   # section points per orbit; states every 10
        """
        # what integrate_arguments checks; a trace-only kernel hands the call to its full kernel
        options = dict(params=params, save_every=save_every, newton_tol=newton_tol, newton_maxiter=newton_maxiter,
                       newton_fixed=newton_fixed, solver=solver, guess=guess, t0=t0, t_eval=t_eval, packets=packets)  # fmt: skip
        if self.trace_only:
            return self._full_kernel().integrate(
                q0, p0, dt, steps, threads=threads, events=events, max_events=max_events, **options
            )
        a = integrate_arguments(self, q0, p0, dt, steps, **options)
        n, d = a.q.shape
        # with events: the kernel with their compiled code (this one if it has it)
        ev = events_mod.EventRun(self, events, max_events, n, solver or self.solver) if events is not None else None
        kern = ev.kernel if ev else self
        if a.packets and contents_mod.needs_newton_packets(kern, a.solver == SOLVERS["newton"]):
            kern = kern._sibling("Newton's method in packets", newton_packets=True)  # compiled on first use
        n_out = len(a.out_k)
        qo, po = np.empty_like(a.q), np.empty_like(a.p)
        tq = np.full((n, n_out, d), np.nan) if a.t_out is not None else None
        tp = np.full((n, n_out, d), np.nan) if a.t_out is not None else None
        cnt = {k: np.zeros(n, dtype=np.int64) for k in ("grad", "hess", "newton", "steps")}
        status = np.zeros(n, dtype=np.int32)
        c_long = lambda x: _ffi.from_buffer("long[]", x)
        run = _ffi.new(
            "sg_run *",
            dict(
                n=n,
                q0=_buf(a.q),
                p0=_buf(a.p),
                par=_buf(a.par),
                par_stride=a.par_stride,
                t0=a.t0,
                dt=a.dt,
                steps=a.steps,
                n_out=n_out,
                out_k=c_long(a.out_k),
                out_theta=_buf(a.out_theta),
                tol=a.tol,
                maxiter=a.maxiter,
                fixed=a.fixed,
                solver=a.solver,
                guess=int(a.guess),
                nthreads=self._threads(threads),
                packets=int(a.packets),
                q_out=_buf(qo),
                p_out=_buf(po),
                traj_q=_buf(tq),
                traj_p=_buf(tp),
                n_grad=c_long(cnt["grad"]),
                n_hess=c_long(cnt["hess"]),
                n_newton=c_long(cnt["newton"]),
                n_steps=c_long(cnt["steps"]),
                status=_ffi.from_buffer("int[]", status),
                **(ev.c_fields(_ffi) if ev else {"events": 0}),
            ),
        )
        kern._lib.sg_integrate(run)
        one = (lambda x: x[0]) if a.single else (lambda x: x)
        res = Result(
            q=one(qo),
            p=one(po),
            **counted(cnt, status, a.single),
            info={"scheme": self.scheme.name, "mode": self.mode, "dt": a.dt, "t0": a.t0, "packets": a.packets},
        )
        if a.t_out is not None:
            res.t = a.t_out
            res.q_traj, res.p_traj = one(tq), one(tp)
        if ev:
            ev.attach(res, a.single)
        return res

    def energy(self, q: ArrayLike, p: ArrayLike, params: Params | None = None) -> np.ndarray | float:
        """H at the given states: shape (N,) for (N, d) input, a float for (d,)."""
        qa, single = as_states(q, "q", self.dim)
        pa, _ = as_states(p, "p", self.dim)
        if qa.shape != pa.shape:
            raise InputError(f"q and p have different shapes {np.shape(q)} and {np.shape(p)}")
        out = np.empty(qa.shape[0])
        self._lib.sg_energy(qa.shape[0], _buf(qa), _buf(pa), _buf(self._params(params)), _buf(out))
        return float(out[0]) if single else out

    def derivatives(
        self, q: ArrayLike, p: ArrayLike, params: Params | None = None, part: int = 0, hessian: bool = True
    ) -> tuple[np.ndarray, ...]:
        """Gradient (dq, dp) and, with hessian, (Hqq, Hqp, Hpp) at states (N, d),
        evaluated by the compiled code (part 0 = H, 1 = HA, 2 = HB)."""
        if part not in self.scheme.parts:
            raise InputError(f"part {part} is not compiled for scheme {self.scheme.name}")
        if hessian and not self.hessian:
            return self._with_hessians().derivatives(q, p, params=params, part=part, hessian=True)
        qa, _ = as_states(q, "q", self.dim)
        pa, _ = as_states(p, "p", self.dim)
        n, d = qa.shape
        dq, dp = np.empty((n, d)), np.empty((n, d))
        hs = [np.empty((n, d, d)) for _ in range(3)] if hessian else [None] * 3
        self._lib.sg_derivatives(
            part, n, _buf(qa), _buf(pa), _buf(self._params(params)), _buf(dq), _buf(dp), *[_buf(h) for h in hs]
        )
        return (dq, dp, *hs) if hessian else (dq, dp)

    def trace(
        self,
        q0: ArrayLike,
        p0: ArrayLike,
        dt: float,
        max_steps: int,
        params: Params | None = None,
        newton_tol: float = 1e-14,
        newton_maxiter: int = 50,
        newton_fixed: int | None = None,
        threads: int | None = None,
        progress: Callable[[int, int], None] | None = None,
        solver: str | None = None,
        packets: bool | None = None,
        guess: bool = True,
        static_chunk: int = 0,
        max_crossings: int = 0,
        direction: Sequence[int] | None = None,
        terminal: Sequence[bool] | None = None,
    ) -> Result:
        """Integrate each ray until it meets an object (an event of compile(...,
        events=...)), at most max_steps steps. Returns a Result whose `event` is
        the index of the object met (-1 if none) and status "event" for those.
        progress(done, total) is called about ten times a second from this thread;
        Ctrl-C cancels the remaining rays within a fraction of a second.
        packets: trace SIMD packets of rays (default: whenever possible, i.e.
        Gauss-Legendre with solver="fixed_point"); the results are those of
        the one-ray-at-a-time loop, up to the compiler's choice of fused
        multiply-adds. static_chunk > 0 (one ray at a time only): hand out
        blocks of that many rays in order instead of one ray at a time.

        Objects a ray can cross (docs/guide/events.md): each compiled event is opaque
        (terminal: the ray ends on it) or transparent (the crossing is
        recorded, the ray goes on), with a direction and an optional mask;
        `direction` and `terminal` (one entry per event) override the
        compiled settings for this call. Every counted crossing goes to
        ``result.events`` (EventRecord; its t is the evolution parameter at the
        crossing), up to max_crossings per ray (count: all of them).

        Example:
            >>> disk = symgen.Event(z, mask=(r2 - 4) * (36 - r2), name="disk")
            >>> k = symgen.compile(traced, "gl8", hessian=False, events=[horizon, disk, sky])
            >>> res = k.trace(q0, p0, dt, 4000, solver="fixed_point", max_crossings=8)
            >>> order = (res.events.index == 1).sum(axis=1)   # crossings of the disk per ray
        """
        if not self.event_settings:
            raise InputError("this kernel was compiled without objects: compile(..., events=[...])")
        q, p, _ = _state_pair(q0, p0, self.dim)
        dt = _as_positive_float(dt, "dt")
        max_steps = _as_int(max_steps, "max_steps", 1)
        tol, maxiter, fixed = _newton_options(newton_tol, newton_maxiter, newton_fixed)
        par = self._params(params)
        n = q.shape[0]
        qo, po = np.empty_like(q), np.empty_like(p)
        cnt = {k: np.zeros(n, dtype=np.int64) for k in ("grad", "hess", "newton", "steps", "done")}
        status = np.zeros(n, dtype=np.int32)
        event = np.zeros(n, dtype=np.int32)
        cancel = np.zeros(1, dtype=np.int32)
        c_long = lambda a: _ffi.from_buffer("long[]", a)
        cap = _as_int(max_crossings, "max_crossings", 0, 2**31 - 1)
        dirs, terms = events_mod.settings(self.event_settings, direction, terminal)
        rec = events_mod.Record(n, cap, self.dim)
        args = (
            n,
            _buf(q),
            _buf(p),
            _buf(par),
            dt,
            max_steps,
            tol,
            maxiter,
            fixed,
            self._solver(solver),
            int(bool(guess)),
            self._threads(threads),
            _buf(qo),
            _buf(po),
            c_long(cnt["grad"]),
            c_long(cnt["hess"]),
            c_long(cnt["newton"]),
            c_long(cnt["steps"]),
            _ffi.from_buffer("int[]", status),
            _ffi.from_buffer("int[]", event),
            _ffi.from_buffer("int[]", cancel),
            c_long(cnt["done"]),
            _ffi.from_buffer("int[]", dirs),
            _ffi.from_buffer("int[]", terms),
            *rec.c_args(_ffi),
        )
        can_pack = self.scheme.family == "gauss" and (solver or self.solver) == "fixed_point"
        if packets and not can_pack:
            raise InputError("packets=True needs a Gauss-Legendre scheme with solver='fixed_point'")
        static_chunk = _as_int(static_chunk, "static_chunk", 0)
        if can_pack and packets is not False and not static_chunk:
            call = lambda: self._lib.sg_trace_packets(*args)
        elif self.packets_only:  # one ray at a time: the full kernel has that loop
            return self._full_kernel().trace(
                q0,
                p0,
                dt,
                max_steps,
                params=params,
                newton_tol=newton_tol,
                newton_maxiter=newton_maxiter,
                newton_fixed=newton_fixed,
                threads=threads,
                progress=progress,
                solver=solver,
                packets=packets,
                guess=guess,
                static_chunk=static_chunk,
                max_crossings=max_crossings,
                direction=direction,
                terminal=terminal,
            )
        else:
            call = lambda: self._lib.sg_trace(*args, static_chunk)
        _run_cancellable(call, cancel, (lambda: progress(int(cnt["done"][0]), n)) if progress else None)
        return Result(
            q=qo,
            p=po,
            **counted(cnt, status),
            info={"scheme": self.scheme.name, "mode": self.mode, "dt": dt, "event": event},
            events=rec.result([e.name for e in self.event_settings]),
            event=event,
        )

    def variational(
        self,
        q0: ArrayLike,
        p0: ArrayLike,
        dt: float,
        steps: int,
        params: Params | None = None,
        save_every: int | None = None,
        stm: bool = True,
        tangent: ArrayLike | None = None,
        newton_tol: float | None = None,
        newton_maxiter: int = 50,
        newton_fixed: int | None = None,
        threads: int | None = None,
        solver: str = "newton",
        guess: bool = True,
    ) -> Variational:
        """Integrate with the variational equations of the discrete map
        (docs/guide/variational.md): the state-transition matrix ``stm`` (N, 2d, 2d)
        of the whole run in the state order (q, p) (for the Gauss-Legendre
        schemes the derivative of the collocation map itself, symplectic to
        round-off; for the explicit splittings the product of the stages'
        shears; for the Euler compositions the product of the substeps'
        implicit tangents, symplectic too; for rk4 the tangent of its
        stages), for every scheme, and from a unit tangent
        vector (`tangent`, default a fixed random direction) renormalised every
        step, the largest Lyapunov exponent ``lyapunov`` and the mean MEGNO
        ``megno`` (``megno_traj``, ``lyapunov_traj`` at the saved steps).
        Needs the Hessian of H and the variational code, which a kernel compiled with
        variational="auto" (the default) leaves out: the first call compiles a kernel
        with them, once (with Hessians, if this one has none and hessian="auto");
        compile(..., variational=True) puts them in at once. hessian=False and
        variational=False refuse.
        stm=False skips the matrix product (Lyapunov and MEGNO only).

        Example:
            >>> k = symgen.compile(symgen.models.henon_heiles(), "gl8")
            >>> v = k.variational([0.0, 0.1], [0.39, 0.0], 0.1, 20000, solver="fixed_point")
            >>> v.megno, v.lyapunov      # about 2 and 0 on a regular orbit
        """
        return variational_mod.variational(
            self,
            q0,
            p0,
            dt,
            steps,
            params=params,
            save_every=save_every,
            stm=stm,
            tangent=tangent,
            newton_tol=newton_tol,
            newton_maxiter=newton_maxiter,
            newton_fixed=newton_fixed,
            threads=threads,
            solver=solver,
            guess=guess,
            target=self._variational_kernel,
        )

    def _with_hessians(self) -> Kernel:
        """This kernel with Hessian code, for derivatives with Hessians: compiled on
        first use when this one was compiled with hessian="auto" and did not need
        them; refused when it was compiled with hessian=False."""
        if not self._hessian_auto:
            raise InputError(
                f"this {self.scheme.name} kernel was compiled with hessian=False: compile with "
                "hessian=True (or 'auto') for Hessians"
            )
        return self._sibling("Hessians", hessian=True)

    def _full_kernel(self) -> Kernel:
        """This trace-only kernel with every entry point (integrate, variational),
        compiled on first use."""
        return self._sibling("integrate and the one-ray loop", trace_only=False)

    def _variational_kernel(self) -> Kernel:
        """The kernel whose library has the variational equations: this one when
        compiled with variational=True, else (variational="auto") a sibling with them,
        and with Hessians, compiled on the first call."""
        if self.contents.variational:
            return self
        if not (self.hessian or self._hessian_auto):
            raise InputError(
                "variational equations need the Hessian of H: this kernel was compiled with "
                "hessian=False; compile it with symgen.compile(..., hessian=True)"
            )
        if self._options["variational"] is False:
            raise InputError(
                f"this {self.scheme.name} kernel was compiled with variational=False: compile with "
                "variational=True (or 'auto', the default) for variational()"
            )
        return self._sibling("the variational equations", trace_only=False, variational=True)

    def _sibling(self, what: str, **changes) -> Kernel:
        """This kernel with some of its options changed, for `what` this one's library
        leaves out (symgen/runtime/contents.py): compiled on first use, kept."""
        options = {**self._options, **changes}
        key = tuple(sorted(options.items()))
        if key not in self._siblings:
            log.info("symgen: this call needs %s, which the kernel leaves out: compiling them (once)", what)
            self._siblings[key] = Kernel(self.hamiltonian, self.scheme.name, self.mode, self.event_specs, **options)
        return self._siblings[key]

    @property
    def openmp(self) -> bool:
        return bool(self._lib.sg_openmp())

    def __repr__(self):
        return f"<symgen.Kernel scheme={self.scheme.name} mode={self.mode} dim={self.dim}>"


def _check_separable(ham, name):
    """The explicit splitting schemes drift with dT/dp of part 1 and kick with
    dV/dq of part 2: both must be what Hamiltonian.parts() returns."""
    ha, hb = ham.parts()
    if not (ham.structure.separable and not ha.has(*ham.q) and not hb.has(*ham.p)):
        raise InputError(
            f"scheme {name!r} is explicit and needs a separable H = T(p) + V(q), split as "
            f"(T, V) with both parts nonzero; {ham.name} is not ({ham.structure.reason}): use gl4 or s4-sym, "
            f"which work for any H"
        )


def needs_hessian(scheme, solver="newton") -> bool:
    """Whether a kernel of this scheme calls Hessians with this solver: only
    implicit schemes solved by Newton's method do (explicit splittings and rk4
    never; Gauss-Legendre by fixed-point iteration never)."""
    return scheme.needs_hessian(solver)


def _as_flag(value, name="hessian"):
    if not isinstance(value, (bool, np.bool_)):
        allowed = "'auto', True or False" if name == "hessian" else "True or False"
        raise InputError(f"{name} must be {allowed}, got {value!r}")
    return bool(value)


def compile(
    ham: Hamiltonian | Generated,
    scheme: str = "gl4",
    mode: str = "symbolic",
    events: Sequence[Event | sp.Expr | str] | None = None,
    hessian: bool | str = "auto",
    fold_params: bool = False,
    solver: str | None = None,
    variational: bool | str = "auto",
) -> Kernel:
    """Generate, compile (or fetch from the cache) and load a kernel. events:
    symgen.Event objects, or sympy expressions of the objects a ray can meet
    (opaque where g falls to <= 0; see Kernel.trace and docs/guide/events.md). hessian: "auto"
    (default) generates Hessian code only if something will call it: the implicit
    schemes solved by Newton's method (see needs_hessian); True always, False never
    (then only fixed-point iteration and explicit schemes run). solver: the
    kernel's default implicit solver, "newton" (default) or "fixed_point"
    (Gauss-Legendre): with "fixed_point" no Hessian code is generated.
    fold_params=True prints the parameters' values into the code as constants
    (then they cannot be changed without recompiling). variational: "auto"
    (default) leaves the variational equations out of the kernel (less to
    compile) and compiles them on the first Kernel.variational call; True compiles
    them in now (and the Hessians they need); False never (variational() refuses).
    docs/guide/kernels.md lists what a kernel contains.

    ``ham`` may also be the artifact of ``symgen.generate``: the kernel is then
    built from exactly that source (its mode, Hessians and objects)."""
    from symgen.codegen.generate import Generated
    from symgen.model.hamiltonian import Hamiltonian

    if isinstance(ham, Generated):
        gen = ham
        missing = set(schemes.get(scheme).parts) - set(gen.parts)
        if missing:
            raise InputError(
                f"scheme {scheme!r} needs parts {sorted(missing)} of H that this generated "
                f"source lacks (it has {list(gen.parts)}): generate(ham, {scheme!r})"
            )
        return Kernel(
            gen.hamiltonian,
            scheme=scheme,
            mode=gen.mode,
            events=gen.events,
            hessian=gen.hessian,
            generated=gen,
            solver=solver,
            variational=variational,
        )
    if not isinstance(ham, Hamiltonian):
        raise InputError(f"compile() takes a symgen.Hamiltonian, got {type(ham).__name__}")
    if fold_params:
        ham = ham.with_params_folded()
    return Kernel(ham, scheme=scheme, mode=mode, events=events, hessian=hessian, solver=solver, variational=variational)
