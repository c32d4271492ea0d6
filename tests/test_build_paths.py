"""A checkout compiles its own templates, and the source cache key follows the code generator."""

from pathlib import Path

import symgen
from symgen.build import cache, probe


def test_templates_of_a_checkout_are_its_own():
    checkout = Path(symgen.__file__).resolve().parent.parent / "templates"
    if (checkout / "sg_kernel.c").exists():
        assert probe.templates_dir() == checkout


def test_source_key_reads_the_code_generator(monkeypatch):
    ham = symgen.models.harmonic()
    before = cache.source_key(ham, (0,), "symbolic", ())
    real = Path.read_text

    def patched(self, *a, **k):
        text = real(self, *a, **k)
        return text + "# changed" if self.name == "cprint.py" else text

    monkeypatch.setattr(Path, "read_text", patched)
    assert cache.source_key(ham, (0,), "symbolic", ()) != before
