"""The generated C of the built-in models, kept in generated/ so that a change
in code generation shows up in review (tests/test_pipeline.py fails when stale)."""

from __future__ import annotations

from pathlib import Path

from symgen.codegen.generate import generate
from symgen.model import builtin as models

# (model, parts): the paper's two scenes and the fish-eye, with the parts the
# default render scheme (gl4) and the splitting schemes need.
EXAMPLES = [("schwarzschild", (0,)), ("mirage", (0, 1, 2)), ("fisheye", (0,)), ("kepler", (0,))]


def generated_files(modes=("symbolic", "autodiff")) -> dict:
    out = {}
    for name, parts in EXAMPLES:
        for mode in modes:
            out[f"{name}_{mode}.h"] = generate(models.BUILTIN[name](), parts, mode).source
    return out


def write_generated(directory="generated", modes=("symbolic", "autodiff")) -> list:
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in generated_files(modes).items():
        (d / name).write_text(text)
        written.append(str(d / name))
    return written
