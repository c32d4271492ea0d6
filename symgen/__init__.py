"""symgen: symbolic code generation of symplectic integrators for Hamiltonian
systems, and symplectic ray tracing through the generated kernels.

The pipeline, one subpackage per stage (each imports only from stages below it):
model (the Hamiltonian) -> integrators (the schemes) -> codegen (derivatives, C
printing; ``generate``) -> build (compiler, cache) -> runtime (``Kernel``) ->
tracing (scenes, ``trace``) -> render (images, Dask) -> tools (cost, bench) -> cli.
"""

from symgen._version import __version__
from symgen.codegen.generate import Generated, generate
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
from symgen.model import builtin as models
from symgen.model.events import Event
from symgen.model.hamiltonian import Hamiltonian
from symgen.outcomes import Outcome
from symgen.render.distributed import SceneRecipe, render_many
from symgen.render.render import render
from symgen.runtime.kernel import Kernel, compile
from symgen.runtime.result import Result
from symgen.tools.cost import cost_report
from symgen.tracing import scenes
from symgen.tracing.camera import Camera
from symgen.tracing.scenefile import load_scene
from symgen.tracing.trace import trace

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
