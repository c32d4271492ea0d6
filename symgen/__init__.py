"""symgen: symbolic code generation of symplectic integrators for Hamiltonian
systems, and symplectic ray tracing through the generated kernels.

The pipeline, one subpackage per stage (each imports only from stages below it):
model (the Hamiltonian) -> integrators (the schemes) -> codegen (derivatives, C
printing; ``generate``) -> build (compiler, cache) -> runtime (``Kernel``) ->
tracing (scenes, ``trace``) -> render (images, Dask) -> tools (cost, bench) -> cli.
"""

from typing import TYPE_CHECKING

from symgen._version import __version__
from symgen.errors import (
    BuildError,
    CacheError,
    CompilerNotFoundError,
    ExpressionTooLargeError,
    HamiltonianError,
    InputError,
    SymgenError,
    UnsupportedFunctionError,
)
from symgen.integrators.registry import schemes
from symgen.outcomes import Outcome
from symgen.render.distributed import SceneRecipe, render_many
from symgen.render.render import render
from symgen.runtime.kernel import Kernel, compile
from symgen.runtime.result import Result
from symgen.tracing.camera import Camera
from symgen.tracing.trace import trace

if TYPE_CHECKING:  # for static tools (type checkers, the API reference); at run time: __getattr__
    from symgen.codegen.generate import Generated, generate
    from symgen.model import builtin as models
    from symgen.model.events import Event
    from symgen.model.hamiltonian import Hamiltonian
    from symgen.tools.cost import cost_report
    from symgen.tracing import scenes
    from symgen.tracing.scenefile import load_scene

# imported on first use (sympy, code generation's printers, the cost report, the TOML
# reader): a process that loads its kernels from the cache does not pay for them at
# `import symgen`. {name: (module, attribute or None for the module itself)}
_LAZY = {
    "generate": ("symgen.codegen.generate", "generate"),
    "Generated": ("symgen.codegen.generate", "Generated"),
    "cost_report": ("symgen.tools.cost", "cost_report"),
    "load_scene": ("symgen.tracing.scenefile", "load_scene"),
    "models": ("symgen.model.builtin", None),
    "Event": ("symgen.model.events", "Event"),
    "Hamiltonian": ("symgen.model.hamiltonian", "Hamiltonian"),
    "scenes": ("symgen.tracing.scenes", None),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name]
        value = importlib.import_module(module)
        value = value if attribute is None else getattr(value, attribute)
        globals()[name] = value  # later lookups are plain attribute reads
        return value
    raise AttributeError(f"module 'symgen' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BuildError",
    "CacheError",
    "Camera",
    "Event",
    "CompilerNotFoundError",
    "ExpressionTooLargeError",
    "Generated",
    "Hamiltonian",
    "HamiltonianError",
    "InputError",
    "Kernel",
    "load_scene",
    "Outcome",
    "Result",
    "SceneRecipe",
    "SymgenError",
    "UnsupportedFunctionError",
    "__version__",
    "compile",
    "cost_report",
    "generate",
    "models",
    "render",
    "render_many",
    "scenes",
    "schemes",
    "trace",
]
