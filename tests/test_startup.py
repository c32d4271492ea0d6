"""A new process that finds its kernels in the cache: `import symgen` loads no sympy,
and the built-in black-hole scenes trace from the cache without it (their kernels'
manifests, symgen/tracing/recipes.py)."""

from helpers import run_python


def test_import_symgen_loads_no_sympy():
    """The names that need sympy resolve on first use, to the same objects as their modules'."""
    code = """if True:
        import sys, symgen
        print('sympy' in sys.modules)
        from symgen import Hamiltonian, models, scenes
        import symgen.model.hamiltonian as h, symgen.tracing.scenes as s
        print(Hamiltonian is h.Hamiltonian, scenes is s, symgen.Event.__module__, models.kerr_schild.__module__)
        print('sympy' in sys.modules, sorted({'Hamiltonian', 'models', 'Event', 'scenes'} - set(dir(symgen))))
    """
    out = run_python("-c", code)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split("\n")[:3] == [
        "False",
        "True True symgen.model.events symgen.model.builtin",
        "True []",
    ], out.stdout
