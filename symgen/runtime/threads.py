"""Threads around the C calls: a kept helper thread per calling thread (so that
progress and Ctrl-C are handled while a kernel runs) and OpenMP after fork()."""

from __future__ import annotations

import os
import threading
import warnings

from symgen.runtime.checks import check_threads

_workers = threading.local()

_openmp_started = False  # a kernel ran with more than one thread in this process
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
    thread can report progress and turn Ctrl-C, or an exception raised by the
    progress callback, into the kernel's cancel flag (and wait for it to stop)."""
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
    except BaseException:  # Ctrl-C, or an exception from the progress callback:
        cancel[0] = 1  # the kernel stops within a fraction of a second
        try:
            fut.result()
        except BaseException:  # pragma: no cover - the first exception is what the caller sees
            pass
        raise
    if poll:
        poll()


def thread_count(threads) -> int:
    """The nthreads argument of the C kernels (0: OpenMP's default), refused above
    what OpenMP can start (it aborts the process instead of failing)."""
    global _openmp_started
    n = check_threads(threads)
    if _forked_after_openmp and n != 1:
        warnings.warn(
            "this process was forked after OpenMP had run in its parent, where "
            "OpenMP cannot start threads: symgen's kernels run single-threaded here "
            "(use the 'spawn' or 'forkserver' start method for parallel children)",
            RuntimeWarning,
            stacklevel=4,
        )
        return 1
    if n != 1:
        _openmp_started = True
    return n
