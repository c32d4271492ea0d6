"""Exceptions raised by symgen. Each names the problem and, where possible, the fix."""


class SymgenError(Exception):
    """Base class of all symgen errors."""


class HamiltonianError(SymgenError, ValueError):
    """The Hamiltonian expression or its declaration is unusable."""


class UnsupportedFunctionError(HamiltonianError):
    """H contains a function that the C printer (or dual arithmetic) cannot emit."""


class ExpressionTooLargeError(HamiltonianError):
    """The expression is so large that generating or compiling it would take too long."""


class CompilerNotFoundError(SymgenError, RuntimeError):
    """No working C compiler."""


class BuildError(SymgenError, RuntimeError):
    """The C compiler rejected the generated code; the message names the saved log."""


class InputError(SymgenError, ValueError):
    """Bad arguments to a kernel call: shapes, dtypes, non-finite values, dt, steps..."""


class CacheError(SymgenError, RuntimeError):
    """The kernel cache directory (or its key) is not safe to use; the message names it
    and the override $SYMGEN_CACHE_DIR."""
