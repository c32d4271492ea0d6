"""symgen: symbolic code generation of symplectic integrators for Hamiltonian
systems, and symplectic ray tracing through the generated kernels."""
from .errors import (BuildError, CompilerNotFoundError, ExpressionTooLargeError,
                     HamiltonianError, InputError, SymgenError, UnsupportedFunctionError)
from .hamiltonian import Hamiltonian
from .kernel import Kernel, Result, compile
from .schemes import schemes

__version__ = "0.1.0"
from . import scenes
from .render.camera import Camera
from .render.render import render
from .distributed import SceneRecipe, render_many
from .report import cost_report
from .tracing import trace
