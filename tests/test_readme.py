"""The README's examples run and do what their comments say; the README stays an
introduction; the documentation speaks to users (no development history)."""

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)


def _run(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    ns = {}
    exec(compile(block, "README.md", "exec"), ns)
    return ns


def test_readme_has_the_two_examples():
    assert len(BLOCKS) == 2
    assert len(README.splitlines()) <= 200


def test_readme_integration_example(tmp_path, monkeypatch):
    ns = _run(BLOCKS[0], tmp_path, monkeypatch)
    res = ns["res"]
    assert list(res.status) == ["ok", "ok"]
    # gl4 with Newton to convergence: 4n + 2 evaluations per step, n >= 2 iterations
    assert np.all(res.evaluations >= 1000 * 10)
    assert float(np.max(np.abs(ns["drift"]))) < 1e-12
    assert not np.allclose(ns["res2"].q, res.q)  # the parameter changed the motion


def test_readme_render_example(tmp_path, monkeypatch):
    ns = _run(BLOCKS[1], tmp_path, monkeypatch)
    img = ns["img"]
    counts = img.counts()
    assert img.rgb.shape == (48, 48, 3)
    assert set(counts) == {"captured", "sky"}  # no failed pixel
    assert sum(counts.values()) == 48 * 48


def test_readme_links_exist():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if target.startswith("http"):
            continue
        assert (ROOT / target).exists(), target


HISTORY = [
    r"this machine",
    r"How this changed",
    r"[Ee]arlier (sessions|machine|version)",
    r"the brief",
    r"issue's targets",
    r"this session",
    r"\bwe measured\b",
    r"the git history of this file",
]


@pytest.mark.parametrize(
    "path", [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))], ids=lambda p: str(p.relative_to(ROOT))
)
def test_documentation_has_no_development_history(path):
    text = path.read_text()
    for pattern in HISTORY:
        assert not re.search(pattern, text), f"{path.name}: {pattern!r}"


def test_api_reference_lists_every_export():
    """docs/reference/api.md documents every name symgen exports (mkdocstrings renders
    them from the docstrings; a missing one would silently vanish from the reference)."""
    import symgen

    api = (ROOT / "docs" / "reference" / "api.md").read_text()
    listed = set(re.findall(r"^::: symgen\.([A-Za-z_]+)", api, re.M))
    missing = [n for n in symgen.__all__ if n != "__version__" and n not in listed]
    assert not missing, missing


@pytest.mark.parametrize("path", sorted((ROOT / "docs" / "performance").glob("*.md")), ids=lambda p: p.name)
def test_performance_pages_state_machine_date_and_commit(path):
    """Every measured figure says where, when and on what code it was measured."""
    text = path.read_text()
    assert re.search(r"`[0-9a-f]{7,40}`", text), "no commit"
    assert re.search(r"20\d\d-\d\d-\d\d", text), "no date"
    assert re.search(r"(?i)measured on|machine", text), "no machine"


def test_scheme_table_of_the_docs_matches_the_registry():
    """docs/guide/schemes.md lists every scheme with the orders and costs the registry
    declares (and tests/test_schemes.py measures)."""
    import symgen

    rows = {}
    for line in (ROOT / "docs" / "guide" / "schemes.md").read_text().splitlines():
        m = re.match(r"\| `([a-z0-9-]+)` \|", line)
        if m:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[m.group(1)] = cells
    reg = {s["name"]: s for s in symgen.schemes()}
    assert set(rows) == set(reg)
    for name, (_, _, _nominal, sep, general, evals, paper) in rows.items():
        s = reg[name]
        assert round(float(sep)) == s["order_separable"], name
        if general == "-":
            assert s["order"] == s["order_separable"] and s["separable_only"], name
        else:
            assert round(float(general.strip("*"))) == s["order"], name
        assert evals == s["cost_formula"], name
        assert paper == (s["paper_formula"] or "-"), name
