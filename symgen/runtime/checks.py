"""Checks of the arguments users pass to the kernels: numbers, counts and state
arrays, each refused with a message naming the argument."""

from __future__ import annotations

import numbers
import os

import numpy as np

from symgen.errors import InputError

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
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v


def as_states(x, name, dim):
    """(N, d) C-contiguous float64 copy of x given as (d,) or (N, d); (array, single?)."""
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of real numbers, got {type(x).__name__}") from None
    if raw.dtype.kind == "c":
        raise InputError(f"{name} must be real, got a complex array")
    if raw.dtype.kind == "O":  # e.g. sympy Floats: converted one by one; None, text, complex refused
        try:
            raw = np.array([_real(v) for v in raw.ravel()], dtype=np.float64).reshape(raw.shape)
        except (TypeError, ValueError):
            raise InputError(
                f"{name} must be an array of real numbers; it holds {type(x).__name__} "
                "with non-numbers (None, text, ...)"
            ) from None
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


def _as_nonzero_float(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v == 0:
        raise InputError(f"{name} must be finite and nonzero (negative: backward), got {value!r}")
    return v


def _as_finite_float(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


def _newton_options(newton_tol, newton_maxiter, newton_fixed):
    """(tol, maxiter, fixed) as the C kernels take them; fixed = 0: to convergence;
    newton_tol None: tol = 0, iterate until the update stops shrinking at round-off."""
    return (
        0.0 if newton_tol is None else _as_positive_float(newton_tol, "newton_tol"),
        _as_int(newton_maxiter, "newton_maxiter", 1, C_INT_MAX),
        0 if newton_fixed is None else _as_int(newton_fixed, "newton_fixed", 1, C_INT_MAX),
    )


def trajectory_bytes(n: int, n_out: int, dim: int) -> int:
    """Bytes of the saved states of an integration: q and p, n trajectories x
    n_out times x dim doubles each."""
    return 2 * 8 * int(n) * int(n_out) * int(dim)


def available_memory() -> int | None:
    """Bytes of memory the system can still give (MemAvailable), None if unknown;
    $SYMGEN_MAX_MEMORY if set."""
    if os.environ.get("SYMGEN_MAX_MEMORY"):
        return memory_limit()[0]
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(nbytes: int, what: str, fraction: float = 0.8) -> None:
    """Refuse an allocation of nbytes that would not fit in `fraction` of the
    available memory, with a message saying what it was for."""
    avail = available_memory()
    if avail is not None and nbytes > fraction * avail:
        raise InputError(
            f"{what} would need {nbytes / 2**30:.3g} GiB, more than the "
            f"{fraction * avail / 2**30:.3g} GiB that can be allocated here: "
            "save fewer states (a larger save_every, fewer t_eval times) or "
            "integrate fewer trajectories per call"
        )


# --- resources, checked before the work starts ------------------------------------------------
MEMORY_ENV = "SYMGEN_MAX_MEMORY"
_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def _parse_bytes(text: str) -> int:
    t = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = t[-1:] if t[-1:] in _UNITS else ""
    try:
        v = float(t[: len(t) - len(unit)])
    except ValueError:
        v = float("nan")
    if not (v > 0 and np.isfinite(v)):
        raise InputError(f"{MEMORY_ENV} must be a positive size such as 8G or 512M, got {text!r}")
    return int(v * _UNITS[unit])


def memory_limit() -> tuple[int | None, str]:
    """(bytes, where the figure comes from): $SYMGEN_MAX_MEMORY if set, else the
    kernel's MemAvailable (Linux), else physical memory; None if unknown."""
    env = os.environ.get(MEMORY_ENV)
    if env:
        return _parse_bytes(env), f"${MEMORY_ENV}"
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024, "available memory"
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "physical memory"
    except (ValueError, OSError, AttributeError):
        return None, "unknown"


def _size(n: float) -> str:
    for unit, f in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= f:
            return f"{n / f:.3g} {unit}"
    return f"{int(n)} bytes"


def check_memory_estimate(nbytes: float, what: str, advice: str):
    """InputError before the work starts if `what` would need more memory than there is."""
    avail, source = memory_limit()
    if avail is not None and nbytes > avail:
        raise InputError(
            f"{what} needs about {_size(nbytes)} of memory, more than the {_size(avail)} of "
            f"{source}; {advice} (or set {MEMORY_ENV} if the estimate is wrong)"
        )


MAX_THREADS_PER_CORE = 8


def thread_limit() -> int:
    """The largest thread count accepted: MAX_THREADS_PER_CORE per core this process may
    use (OpenMP aborts the process when it cannot create the threads asked for)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(64, MAX_THREADS_PER_CORE * cores)


def check_threads(threads, name="threads") -> int:
    """threads as the C kernels take it (0: OpenMP's default, itself checked when
    $OMP_NUM_THREADS sets it), refused above thread_limit()."""
    limit = thread_limit()
    if threads is None:
        env = os.environ.get("OMP_NUM_THREADS", "").split(",")[0].strip()
        if env:
            if not env.isdigit() or not 1 <= int(env) <= limit:
                raise InputError(f"OMP_NUM_THREADS must be an integer from 1 to {limit}, got {env!r}")
        return 0
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral) or not 1 <= threads <= limit:
        raise InputError(
            f"{name} must be an integer from 1 to {limit} ({MAX_THREADS_PER_CORE} per core "
            f"of this machine, at least 64), got {threads!r}"
        )
    return int(threads)


# A render keeps per-pixel results (rgb, exit, energy, evaluations, status) and, at the
# end, their conversions (status text, the 8-bit sRGB image); each tile adds per-ray
# arrays. Both measured by benchmarks/render_memory.py (docs/security.md).
RENDER_BYTES_PER_PIXEL = 150
RENDER_BYTES_PER_RAY = 580
RENDER_FIXED_BYTES = 16 << 20
DEFAULT_TILE_RAYS = 500_000


def render_memory_estimate(height: int, width: int, supersample: int, tile_rows) -> int:
    """Peak bytes of symgen.render for an image of height x width pixels."""
    s2 = supersample * supersample
    rows = tile_rows if tile_rows is not None else max(1, min(height, DEFAULT_TILE_RAYS // (width * s2)))
    return (
        RENDER_FIXED_BYTES
        + height * width * RENDER_BYTES_PER_PIXEL
        + min(rows, height) * width * s2 * RENDER_BYTES_PER_RAY
    )


def check_render_memory(height: int, width: int, supersample, tile_rows):
    if not all(
        isinstance(v, numbers.Integral) and not isinstance(v, bool) and v >= 1 for v in (height, width, supersample)
    ) or (tile_rows is not None and not (isinstance(tile_rows, numbers.Integral) and tile_rows >= 1)):
        return  # the arguments' own checks say what is wrong
    check_memory_estimate(
        render_memory_estimate(height, width, supersample, tile_rows),
        f"rendering {width}x{height} pixels" + (f" at supersample {supersample}" if supersample > 1 else ""),
        "render a smaller image (or fewer samples per pixel), or several smaller views (cameras) one after the other",
    )
