"""Every public function and method (what symgen/__init__.py exports, the modules it
exports, and the classes they return) has type hints on all its parameters and its
return value: the API reference shows them, and editors and type checkers use them."""

import importlib
import inspect
import types

import symgen

RETURNED = ["symgen.tracing.scenes.Scene", "symgen.render.image.RenderImage", "symgen.tracing.trace.Rays",
            "symgen.tools.cost.CostReport"]  # fmt: skip


def _missing(fn, name):
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    out = [p.name for p in sig.parameters.values() if p.name not in ("self", "cls") and p.annotation is p.empty]
    if sig.return_annotation is sig.empty and name != "__init__":
        out.append("return")
    return out


def _methods(cls):
    for name, f in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        f = f.fget if isinstance(f, property) else getattr(f, "__func__", f)
        if inspect.isfunction(f):
            yield name, f


def _public_api():
    classes = [importlib.import_module(path.rsplit(".", 1)[0]).__dict__[path.rsplit(".", 1)[1]] for path in RETURNED]
    for name in symgen.__all__:
        obj = getattr(symgen, name)
        if isinstance(obj, types.ModuleType):
            for n, f in vars(obj).items():
                if not n.startswith("_") and inspect.isfunction(f) and f.__module__ == obj.__name__:
                    yield f"{name}.{n}", f, n
        elif inspect.isclass(obj) and not issubclass(obj, Exception):
            classes.append(obj)
        elif inspect.isfunction(obj):
            yield name, obj, name
    for cls in classes:
        for n, f in _methods(cls):
            yield f"{cls.__name__}.{n}", f, n


def test_public_api_is_annotated():
    missing = {label: m for label, f, n in _public_api() if (m := _missing(f, n))}
    assert not missing, missing


def test_the_check_sees_the_api():
    labels = {label for label, _, _ in _public_api()}
    assert {"compile", "trace", "render", "Kernel.integrate", "Hamiltonian.__init__", "scenes.schwarzschild"} <= labels
    assert len(labels) > 40
