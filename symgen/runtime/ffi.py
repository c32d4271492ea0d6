"""The C entry points of the kernels as cffi declarations, and the FFI object that
calls them.

Parsing C declarations (cffi with pycparser) took 0.1-0.2 s in every new process,
as much as the rest of loading a cached scene. cffi's out-of-line ABI mode keeps
the parsed declarations in a generated module, symgen/runtime/_ffi_tables.py, which
loads in about a millisecond without pycparser. After a change of the declarations,
``python -c "from symgen.runtime import ffi; ffi.write()"`` writes it again
(tests/test_startup.py checks that it is current); if it cannot be loaded (another
cffi), the declarations are parsed here.
"""

from __future__ import annotations

import re
import threading
from pathlib import Path

from symgen.runtime.variational import C_VARIATIONAL

CDEF = """
int sg_dim(void);
int sg_openmp(void);
void sg_energy(long n, const double *q, const double *p, const double *par, double *out);
void sg_derivatives(int part, long n, const double *q, const double *p, const double *par,
                    double *dq, double *dp, double *hqq, double *hqp, double *hpp);
void sg_integrate(const sg_run *r);
"""
CDEF_TRACE = """
void sg_trace(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done,
              const int *ev_dir, const int *ev_term, long cap, long *x_count, int *x_index, int *x_dir,
              double *x_s, double *x_q, double *x_p, long static_chunk);
void sg_trace_packets(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done,
              const int *ev_dir, const int *ev_term, long cap, long *x_count, int *x_index, int *x_dir,
              double *x_s, double *x_q, double *x_p);
"""

TABLES = Path(__file__).with_name("_ffi_tables.py")


def engine_struct() -> str:
    """The engine's argument struct sg_run as templates/sg_engine.h declares it (its
    comments removed): one declaration for the C and for cffi, whose ABI mode would
    not notice a field that differs."""
    from symgen.build.probe import templates_dir

    text = (templates_dir() / "sg_engine.h").read_text()
    block = text[text.index("typedef struct {") : text.index("} sg_run;") + len("} sg_run;")]
    return re.sub(r"/\*.*?\*/", "", block, flags=re.S) + "\n"


def declarations() -> str:
    head, tail = CDEF.split("void sg_integrate(")
    return head + engine_struct() + "void sg_integrate(" + tail + CDEF_TRACE + C_VARIATIONAL


def parsed():
    """An FFI object from the declarations, parsed now (pycparser)."""
    import cffi

    f = cffi.FFI()
    f.cdef(declarations())
    return f


def load():
    """The FFI object of the generated tables, else of the parsed declarations."""
    try:
        from symgen.runtime._ffi_tables import ffi
    except Exception:  # a cffi that cannot read the tables: parse instead
        return parsed()
    return ffi


FFI = load()
_opened = {}  # path -> library, for the life of the process
_opened_lock = threading.Lock()


def open_library(path) -> object:
    """The kernel library at path, loaded once per process and never unloaded: the
    tables' FFI unloads a library whose object is collected, and unloading one whose
    OpenMP threads ran crashes the process later (the parsed FFI kept every library)."""
    path = str(path)
    with _opened_lock:
        if path not in _opened:
            _opened[path] = _Library(FFI.dlopen(path))
        return _opened[path]


class _Library:
    """A loaded library whose missing entry points raise AttributeError, as the parsed
    FFI's do (the tables' FFI raises ffi.error); each function is looked up once."""

    def __init__(self, lib):
        self._lib = lib

    def __getattr__(self, name):
        try:
            value = getattr(self._lib, name)
        except FFI.error as e:
            raise AttributeError(str(e)) from None
        self.__dict__[name] = value
        return value


def tables_text() -> str:
    """The generated module's text, as cffi writes it for the declarations."""
    import tempfile

    f = parsed()
    f.set_source("symgen.runtime._ffi_tables", None)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "tables.py"
        f.emit_python_code(str(out))
        return out.read_text()


def write() -> Path:
    """Write the generated module for the current declarations."""
    TABLES.write_text(tables_text())
    return TABLES
