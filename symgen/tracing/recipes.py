"""The sympy parts of a built-in scene, built on first use, and the recipe that
finds its kernel in the cache without them.

A built-in scene (symgen.scenes.kerr, schwarzschild) is set up from numbers: its
camera, objects' names and looks, runtime parameters, numpy start rule and energy.
Its Hamiltonians and object expressions (sympy) are built only when something reads
them (`ScenePart`). Its kernel is found through a recipe key: a hash of the
builder's name, the arguments that reach the generated C, and everything else the
kernel depends on (symgen's version and sources, the toolchain, the scheme, mode and
Hessians). Under that key the cache keeps a signed manifest (symgen.build.manifest):
what a Kernel needs at run time. A process that finds it loads the library without
importing sympy; one that does not builds the kernel with sympy and stores it.
"""

from __future__ import annotations

import functools
import hashlib
import json
import threading
from collections.abc import Callable
from pathlib import Path

_lock = threading.Lock()  # one build of a scene's parts at a time (render's threads)


class _Pending:
    """The value of a scene field that its builder makes on first use."""

    __slots__ = ()

    def __repr__(self):
        return "<built on first use>"

    def __reduce__(self):
        return "PENDING"  # one object, also after pickling (the module attribute)


PENDING = _Pending()


class SceneParts:
    """The sympy parts of one built-in scene: made once by make(**arguments) and
    shared by every copy of the scene (with_params, with_camera).

    builder     the scene builder's name ("kerr", "schwarzschild")
    make        the function that builds the parts (a module-level function: it pickles by name)
    arguments   what make takes (numbers, a ThinDisk)
    recipe      the arguments that reach the generated C (part of the recipe key)
    defaults    {name: value} of the traced Hamiltonian's parameters, in its order
    """

    def __init__(self, builder: str, make: Callable[..., dict], arguments: dict, recipe: dict, defaults: dict) -> None:
        self.builder = builder
        self.make = make
        self.arguments = dict(arguments)
        self.recipe = dict(recipe)
        self.defaults = {str(k): float(v) for k, v in defaults.items()}
        self.texts = None  # Scene.texts() as a manifest stored it (the parts as text, without sympy)
        self._built = None

    def get(self) -> dict:
        """{"hamiltonian", "traced", "time_transform", "objects": {name: {"expr", "mask"}}}."""
        with _lock:
            if self._built is None:
                self._built = self.make(**self.arguments)
            return self._built

    @property
    def built(self) -> bool:
        return self._built is not None

    def __getstate__(self):
        # a worker that unpickles the scene finds its kernel by the recipe; it builds
        # the sympy parts itself only if it needs them
        return {k: v for k, v in self.__dict__.items() if k != "_built"} | {"_built": None}

    def key(self, scheme: str, mode: str, hessian: bool, trace_only: bool = True) -> str:
        """The recipe key of this scene's kernel for one scheme, mode and Hessian choice."""
        text = json.dumps(
            {
                "builder": self.builder,
                "recipe": {k: repr(v) for k, v in sorted(self.recipe.items())},
                "scheme": scheme,
                "mode": mode,
                "hessian": bool(hessian),
                "trace_only": bool(trace_only),
                "sources": sources_digest(),
            },
            sort_keys=True,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:24]


PACKAGE = Path(__file__).resolve().parent.parent


def recipe_files() -> list[Path]:
    """symgen's Python sources below the renderer: the model, the schemes, the code
    generator, the build, the kernel and the scene builders."""
    files = [PACKAGE / "outcomes.py", PACKAGE / "errors.py", PACKAGE / "_version.py"]
    for sub in ("model", "integrators", "codegen", "build", "runtime", "tracing"):
        files += sorted((PACKAGE / sub).glob("*.py"))
    return files


@functools.cache
def sources_digest() -> str:
    """A hash of everything a scene's kernel depends on besides the builder's
    arguments: recipe_files(), and symgen's version, the toolchain (compiler,
    version, flags, SIMD width) and the C templates (build_context). Any change to
    them makes every recipe key new, so that a manifest never outlives its code."""
    from symgen.build.cache import build_context

    h = hashlib.sha256(build_context().encode() + b"\0")
    for f in recipe_files():
        h.update(str(f.relative_to(PACKAGE)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def kernel(key: str, parts: SceneParts, build: Callable, texts: Callable[[], dict]):
    """The kernel stored under recipe `key`: loaded from its manifest if the cache has
    it (no sympy; build() makes its sympy parts on first use, and the manifest gives
    the scene's texts), else build() (sympy), and its manifest stored for the next
    process with the scene's texts()."""
    from symgen.build.manifest import load_manifest, store_manifest
    from symgen.runtime.kernel import Kernel

    manifest = load_manifest(key)
    if manifest is not None and isinstance(manifest.get("scene"), dict):
        k = Kernel.from_manifest(manifest, parts.defaults, build)
        if k is not None:
            parts.texts = manifest["scene"]
            return k
    k = build()
    store_manifest(key, {**k.manifest(), "scene": texts()})
    return k
