"""The compiled-kernel object: integrate batches of trajectories held in numpy arrays."""
from __future__ import annotations

import numbers
import os
import threading
import warnings
from dataclasses import dataclass, field

import cffi
import numpy as np

from . import build, cprint, schemes
from .errors import InputError

CDEF = """
int sg_dim(void);
int sg_openmp(void);
void sg_energy(long n, const double *q, const double *p, const double *par, double *out);
void sg_derivatives(int part, long n, const double *q, const double *p, const double *par,
                    double *dq, double *dp, double *hqq, double *hqp, double *hpp);
void sg_integrate(long n, const double *q0, const double *p0, const double *par,
                  double dt, long steps, long save_every,
                  double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
                  double *q_out, double *p_out, double *traj_q, double *traj_p,
                  long *n_grad, long *n_hess, long *n_newton, long *n_steps, int *status);
"""
CDEF_TRACE = """
void sg_trace(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done,
              long static_chunk);
void sg_trace_packets(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done);
"""
# Outcome codes of templates/sg_common.h (0 ok, 1 newton_failed, 2 non_finite,
# 3 max_steps, 4 event), shifted by one: -1 means not traced (cancelled)
_STATUS_NAMES = np.array(["cancelled", "ok", "newton_failed", "non_finite", "max_steps", "event"])


def status_names(codes):
    """Outcome names for an int array of codes (vectorised: renders have millions)."""
    return _STATUS_NAMES[np.asarray(codes) + 1]

_ffi = cffi.FFI()
_ffi.cdef(CDEF + CDEF_TRACE)
MODES = ("symbolic", "autodiff")
SOLVERS = {"newton": 0, "fixed_point": 1}


@dataclass
class Result:
    """What integrate() returns. Arrays are per trajectory; for a single (d,)
    initial state the per-trajectory values are scalars."""
    q: np.ndarray
    p: np.ndarray
    evaluations: np.ndarray        # gradient + Hessian evaluations (see symgen.schemes)
    gradient_evaluations: np.ndarray
    hessian_evaluations: np.ndarray
    newton_iterations: np.ndarray  # total over all implicit solves
    steps: np.ndarray              # steps completed (less than asked when status != ok)
    status: np.ndarray             # "ok", "newton_failed", "non_finite"
    t: np.ndarray | None = None    # with save_every: times of the saved states
    q_traj: np.ndarray | None = None   # (N, len(t), d), or (len(t), d) for one trajectory
    p_traj: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def ok(self):
        return np.asarray(self.status) == "ok"


C_INT_MAX, C_LONG_MAX = 2**31 - 1, 2**63 - 1


def _as_int(value, name, minimum, maximum=C_LONG_MAX):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value}")
    if value > maximum:
        raise InputError(f"{name} must be <= {maximum}, got {value}")
    return int(value)


def _real(v):
    if v is None or isinstance(v, (str, bytes, complex)):
        raise TypeError(f"not a real number: {v!r}")
    return float(v)


def _as_positive_float(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}")
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v


def as_states(x, name, dim):
    """(N, d) C-contiguous float64 copy of x given as (d,) or (N, d); (array, single?)."""
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of real numbers, got {type(x).__name__}")
    if raw.dtype.kind == "c":
        raise InputError(f"{name} must be real, got a complex array")
    if raw.dtype.kind == "O":   # e.g. sympy Floats: converted one by one; None, text, complex refused
        try:
            raw = np.array([_real(v) for v in raw.ravel()], dtype=np.float64).reshape(raw.shape)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be an array of real numbers; it holds {type(x).__name__} "
                             "with non-numbers (None, text, ...)")
    elif raw.dtype.kind not in "biuf":
        raise InputError(f"{name} must be an array of real numbers, got dtype {raw.dtype}")
    a = np.array(raw, dtype=np.float64, order="C", copy=True)
    single = a.ndim == 1
    if single:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != dim:
        raise InputError(f"{name} must have shape ({dim},) or (N, {dim}), got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0][0])
        raise InputError(f"{name} contains NaN or inf (first in trajectory {bad})")
    return a, single


def _state_pair(q0, p0, dim):
    q, single = as_states(q0, "q0", dim)
    p, _ = as_states(p0, "p0", dim)
    if q.shape != p.shape:
        raise InputError(f"q0 and p0 have different shapes {np.shape(q0)} and {np.shape(p0)}")
    return q, p, single


def _newton_options(newton_tol, newton_maxiter, newton_fixed):
    """(tol, maxiter, fixed) as the C kernels take them; fixed = 0: to convergence."""
    return (_as_positive_float(newton_tol, "newton_tol"),
            _as_int(newton_maxiter, "newton_maxiter", 1, C_INT_MAX),
            0 if newton_fixed is None else _as_int(newton_fixed, "newton_fixed", 1, C_INT_MAX))


def _buf(a):
    return _ffi.from_buffer("double[]", a) if a is not None else _ffi.NULL


class Kernel:
    """A Hamiltonian compiled with one scheme in one mode."""

    def __init__(self, ham, scheme="gl4", mode="symbolic", events=None, hessian=True):
        self.hamiltonian = ham
        self.scheme = schemes.get(scheme)
        if self.scheme.requires_separable:
            _check_separable(ham, self.scheme.name)
        if mode not in MODES:
            raise InputError(f"unknown mode {mode!r}; available: {', '.join(MODES)}")
        self.mode = mode
        self.dim = ham.dim
        self.events = tuple(events or ())
        # the generated source is cached under a hash of its inputs, so that a
        # kernel already built loads without running sympy at all
        # hessian=False: only fixed-point iteration and explicit schemes can run
        self.hessian = bool(hessian)
        key = build.source_key(ham, self.scheme.parts, mode, self.events) + ("" if self.hessian else "-nohess")
        cached = build.load_source(key)
        if cached is None:
            source, flops = generate(ham, self.scheme.parts, mode, hessian=self.hessian)
            if self.events:
                source += "\n" + cprint.events_function(ham, self.events)
            build.store_source(key, source, flops)
        else:
            source, flops = cached
        self.source, self.flops = source, flops
        path, self.build_info = build.build(self.source, (f"SG_SCHEME_{self.scheme.macro}",))
        self._lib = _ffi.dlopen(str(path))
        self.library = path

    # --- helpers -----------------------------------------------------------------
    def _params(self, params):
        return np.array(self.hamiltonian.param_vector(params) or [0.0], dtype=np.float64)

    def _solver(self, solver):
        if solver not in SOLVERS:
            raise InputError(f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}")
        if solver == "newton" and self.scheme.implicit and not self.hessian:
            raise InputError("this kernel was compiled without Hessians (hessian=False): "
                             "use solver='fixed_point' or compile with hessian=True")
        if solver == "fixed_point" and not self.scheme.name.startswith("gl"):
            raise InputError(f"solver='fixed_point' is implemented for the Gauss-Legendre schemes "
                             f"(gl2, gl4, gl6), not {self.scheme.name}")
        return SOLVERS[solver]

    def _threads(self, threads):
        global _openmp_started
        n = 0 if threads is None else _as_int(threads, "threads", 1, C_INT_MAX)
        if _forked_after_openmp and n != 1:
            warnings.warn("this process was forked after OpenMP had run in its parent, where "
                          "OpenMP cannot start threads: symgen's kernels run single-threaded here "
                          "(use the 'spawn' or 'forkserver' start method for parallel children)",
                          RuntimeWarning, stacklevel=3)
            return 1
        if n != 1:
            _openmp_started = True
        return n

    # --- public ------------------------------------------------------------------
    def integrate(self, q0, p0, dt, steps, params=None, save_every=None, newton_tol=1e-14,
                  newton_maxiter=50, newton_fixed=None, threads=None, solver="newton", guess=True):
        """Integrate every trajectory for `steps` steps of size dt. solver:
        "newton" (exact Jacobian) or "fixed_point" (Gauss-Legendre only). guess:
        start Gauss-Legendre's iteration from the previous step's collocation
        polynomial (True) or from the current state (False)."""
        q, p, single_q = _state_pair(q0, p0, self.dim)
        dt = _as_positive_float(dt, "dt")
        steps = _as_int(steps, "steps", 0)
        every = 0 if save_every is None else _as_int(save_every, "save_every", 1)
        tol, maxiter, fixed = _newton_options(newton_tol, newton_maxiter, newton_fixed)
        par = self._params(params)
        n = q.shape[0]
        qo, po = np.empty_like(q), np.empty_like(p)
        nsave = steps // every + 1 if every else 0
        tq = np.zeros((n, nsave, self.dim)) if every else None
        tp = np.zeros((n, nsave, self.dim)) if every else None
        cnt = {k: np.zeros(n, dtype=np.int64) for k in ("grad", "hess", "newton", "steps")}
        status = np.zeros(n, dtype=np.int32)
        c_long = lambda a: _ffi.from_buffer("long[]", a)
        self._lib.sg_integrate(n, _buf(q), _buf(p), _buf(par), dt, steps, every, tol, maxiter, fixed,
                               self._solver(solver), int(bool(guess)), self._threads(threads), _buf(qo), _buf(po), _buf(tq), _buf(tp),
                               c_long(cnt["grad"]), c_long(cnt["hess"]), c_long(cnt["newton"]),
                               c_long(cnt["steps"]), _ffi.from_buffer("int[]", status))
        st = status_names(status)
        one = (lambda a: a[0]) if single_q else (lambda a: a)
        res = Result(q=one(qo), p=one(po), evaluations=one(cnt["grad"] + cnt["hess"]),
                     gradient_evaluations=one(cnt["grad"]), hessian_evaluations=one(cnt["hess"]),
                     newton_iterations=one(cnt["newton"]), steps=one(cnt["steps"]), status=one(st),
                     info={"scheme": self.scheme.name, "mode": self.mode, "dt": dt})
        if every:
            res.t = dt * every * np.arange(nsave)
            res.q_traj, res.p_traj = one(tq), one(tp)
        return res

    def energy(self, q, p, params=None):
        """H at the given states: shape (N,) for (N, d) input, a float for (d,)."""
        qa, single = as_states(q, "q", self.dim)
        pa, _ = as_states(p, "p", self.dim)
        if qa.shape != pa.shape:
            raise InputError(f"q and p have different shapes {np.shape(q)} and {np.shape(p)}")
        out = np.empty(qa.shape[0])
        self._lib.sg_energy(qa.shape[0], _buf(qa), _buf(pa), _buf(self._params(params)), _buf(out))
        return float(out[0]) if single else out

    def derivatives(self, q, p, params=None, part=0, hessian=True):
        """Gradient (dq, dp) and, with hessian, (Hqq, Hqp, Hpp) at states (N, d),
        evaluated by the compiled code (part 0 = H, 1 = HA, 2 = HB)."""
        if part not in self.scheme.parts:
            raise InputError(f"part {part} is not compiled for scheme {self.scheme.name}")
        qa, _ = as_states(q, "q", self.dim)
        pa, _ = as_states(p, "p", self.dim)
        n, d = qa.shape
        dq, dp = np.empty((n, d)), np.empty((n, d))
        hs = [np.empty((n, d, d)) for _ in range(3)] if hessian else [None] * 3
        self._lib.sg_derivatives(part, n, _buf(qa), _buf(pa), _buf(self._params(params)),
                                 _buf(dq), _buf(dp), *[_buf(h) for h in hs])
        return (dq, dp, *hs) if hessian else (dq, dp)

    def trace(self, q0, p0, dt, max_steps, params=None, newton_tol=1e-14, newton_maxiter=50,
              newton_fixed=None, threads=None, progress=None, solver="newton", packets=None,
              guess=True, static_chunk=0):
        """Integrate each ray until it meets an object (an event of compile(...,
        events=...)), at most max_steps steps. Returns a Result whose `event` is
        the index of the object met (-1 if none) and status "event" for those.
        progress(done, total) is called about ten times a second from this thread;
        Ctrl-C cancels the remaining rays within a fraction of a second.
        packets: trace SIMD packets of rays (default: whenever possible, i.e.
        Gauss-Legendre with solver="fixed_point"); the results are those of
        the one-ray-at-a-time loop, up to the compiler's choice of fused
        multiply-adds. static_chunk > 0 (one ray at a time only): hand out
        blocks of that many rays in order instead of one ray at a time."""
        if not self.events:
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
        args = (n, _buf(q), _buf(p), _buf(par), dt, max_steps, tol, maxiter, fixed,
                self._solver(solver), int(bool(guess)), self._threads(threads), _buf(qo), _buf(po), c_long(cnt["grad"]), c_long(cnt["hess"]),
                c_long(cnt["newton"]), c_long(cnt["steps"]), _ffi.from_buffer("int[]", status),
                _ffi.from_buffer("int[]", event), _ffi.from_buffer("int[]", cancel), c_long(cnt["done"]))
        can_pack = self.scheme.name.startswith("gl") and solver == "fixed_point"
        if packets and not can_pack:
            raise InputError("packets=True needs a Gauss-Legendre scheme with solver='fixed_point'")
        static_chunk = _as_int(static_chunk, "static_chunk", 0)
        if can_pack and packets is not False and not static_chunk:
            call = lambda: self._lib.sg_trace_packets(*args)
        else:
            call = lambda: self._lib.sg_trace(*args, static_chunk)
        _run_cancellable(call, cancel,
                         (lambda: progress(int(cnt["done"][0]), n)) if progress else None)
        st = status_names(status)
        return Result(q=qo, p=po, evaluations=cnt["grad"] + cnt["hess"],
                      gradient_evaluations=cnt["grad"], hessian_evaluations=cnt["hess"],
                      newton_iterations=cnt["newton"], steps=cnt["steps"], status=st,
                      info={"scheme": self.scheme.name, "mode": self.mode, "dt": dt, "event": event})

    @property
    def openmp(self):
        return bool(self._lib.sg_openmp())

    def __repr__(self):
        return f"<symgen.Kernel scheme={self.scheme.name} mode={self.mode} dim={self.dim}>"


_workers = threading.local()


_openmp_started = False   # a kernel ran with more than one thread in this process
_forked_after_openmp = False


def _after_fork_in_child():
    """A forked child has none of its parent's threads: forget the helper
    threads, and if OpenMP ran in the parent, run single-threaded (libgomp
    cannot start a team in such a child: a parallel kernel there hung)."""
    global _workers, _forked_after_openmp
    _workers = threading.local()
    _forked_after_openmp = _openmp_started


os.register_at_fork(after_in_child=_after_fork_in_child)


def _worker():
    """This thread's helper thread for C calls, kept for the next call. OpenMP
    keeps a team of threads per calling thread: with a new helper thread per
    call each call got a new team, and 2-thread traces of the 2000 rays of
    benchmarks/peers.py were 1.16-1.3x faster than 1 thread in median (1.84x
    at best); with the helper kept, 1.84-1.87x in median."""
    ex = getattr(_workers, "executor", None)
    if ex is None:
        from concurrent.futures import ThreadPoolExecutor
        ex = _workers.executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="symgen-kernel")
    return ex


def _run_cancellable(call, cancel, poll):
    """Run a long C call in a helper thread (cffi releases the GIL) so that this
    thread can report progress and turn Ctrl-C into the kernel's cancel flag."""
    from concurrent.futures import TimeoutError as FutureTimeout
    fut = _worker().submit(call)
    try:
        while True:
            try:
                fut.result(timeout=0.1)
                break
            except FutureTimeout:
                if poll:
                    poll()
    except KeyboardInterrupt:
        cancel[0] = 1
        try:
            fut.result()
        except BaseException:   # pragma: no cover - the interrupt is what the caller sees
            pass
        raise
    if poll:
        poll()


def _check_separable(ham, name):
    """The explicit splitting schemes drift with dT/dp of part 1 and kick with
    dV/dq of part 2: both must be what Hamiltonian.parts() returns."""
    ha, hb = ham.parts()
    if not (ham.structure.separable and not ha.has(*ham.q) and not hb.has(*ham.p)):
        raise InputError(
            f"scheme {name!r} is explicit and needs a separable H = T(p) + V(q), split as "
            f"(T, V) with both parts nonzero; {ham.name} is not: use gl4 or s4-sym, "
            f"which work for any H")


def generate(ham, parts, mode, hessian=True):
    """The generated header for a Hamiltonian: (C source, flops per part)."""
    if mode == "symbolic":
        return cprint.symbolic_header(ham, parts, hessian=hessian)
    from . import autodiff
    return autodiff.autodiff_header(ham, parts, hessian=hessian)


def compile(ham, scheme="gl4", mode="symbolic", events=None, hessian=True, fold_params=False):
    """Generate, compile (or fetch from the cache) and load a kernel. events: sympy
    expressions of the objects a ray can meet (see Kernel.trace). hessian=False
    skips the Hessian code (fixed-point iteration and explicit schemes only).
    fold_params=True prints the parameters' values into the code as constants
    (then they cannot be changed without recompiling)."""
    from .hamiltonian import Hamiltonian
    if not isinstance(ham, Hamiltonian):
        raise InputError(f"compile() takes a symgen.Hamiltonian, got {type(ham).__name__}")
    if fold_params:
        ham = ham.with_params_folded()
    return Kernel(ham, scheme=scheme, mode=mode, events=events, hessian=hessian)
