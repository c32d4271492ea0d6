"""The package's layers: a module imports only from its own layer or lower ones,
so the pipeline reads bottom-up and there are no import cycles."""

import ast
from pathlib import Path

import symgen

PACKAGE = Path(symgen.__file__).parent
# lowest first; a module of layer i may import symgen modules of layers <= i
LAYERS = [
    {"symgen._version", "symgen.errors", "symgen.outcomes", "symgen.files"},
    {"symgen.model"},
    {"symgen.integrators"},
    {"symgen.codegen"},
    {"symgen.build"},
    {"symgen.runtime"},
    {"symgen.tracing"},
    {"symgen.render"},
    {"symgen.tools"},
    {"symgen.cli", "symgen.__main__", "symgen"},
]


def layer_of(module: str) -> int:
    best = None
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and (best is None or len(n) > len(best[1])):
                best = (i, n)
    assert best is not None, f"{module} belongs to no layer: add it to LAYERS"
    return best[0]


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("symgen"):
                yield node.module, node.lineno
                for a in node.names:  # "from symgen.tools import exact" imports symgen.tools.exact
                    yield f"{node.module}.{a.name}", node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level:
            yield "(relative)", node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("symgen"):
                    yield a.name, node.lineno


def known(module: str) -> str:
    """The longest prefix of module that is a real module or package of symgen."""
    parts = module.split(".")
    while parts:
        cand = PACKAGE.parent.joinpath(*parts)
        if cand.with_suffix(".py").exists() or (cand / "__init__.py").exists():
            return ".".join(parts)
        parts.pop()
    return module


def test_no_module_imports_a_higher_layer():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = module_name(path)
        mine = layer_of(me)
        for target, line in imports(path):
            if target == "(relative)":
                bad.append(f"{me}:{line} uses a relative import (write symgen.<stage>...)")
                continue
            if me == "symgen":
                continue  # the package's front door re-exports every layer
            t = known(target)
            if layer_of(t) > mine:
                bad.append(f"{me}:{line} imports {t} (layer {layer_of(t)} above {mine})")
    assert not bad, "\n".join(bad)


def test_every_module_is_in_a_layer():
    for path in PACKAGE.rglob("*.py"):
        layer_of(module_name(path))


def test_every_subpackage_is_installed():
    """pyproject.toml lists the packages a non-editable install copies."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    checkout = Path(__file__).resolve().parents[1]  # the source tree, also when symgen is installed
    conf = tomllib.loads((checkout / "pyproject.toml").read_text())
    listed = set(conf["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(checkout).parts) for p in (checkout / "symgen").rglob("__init__.py")}
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"


def test_no_import_cycles():
    """Not even through imports inside functions: every module's symgen imports,
    resolved to modules, form an acyclic graph."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        me = module_name(path)
        if me == "symgen":
            continue
        deps = set()
        for target, _ in imports(path):
            if target != "(relative)":
                t = known(target)
                if t != me and t != "symgen" and not me.startswith(t + "."):
                    deps.add(t)
        graph[me] = deps
    # a package's __init__ is a module too: importing symgen.x.y runs symgen.x first
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == "open":
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d) :] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)
