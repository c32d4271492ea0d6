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
    """Bytes of memory the system can still give (MemAvailable), None if unknown."""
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
