"""The cost counter report (symgen.tools.cost, `symgen cost`) and the work-precision
benchmark (symgen.tools.bench, `symgen bench`): counts against the formulas, the
flagging of a mismatch, the outputs, and the benchmark's references."""

import argparse
import csv
import dataclasses
import json

import numpy as np
import pytest
import sympy as sp

import symgen
from symgen import models
from symgen.integrators.registry import REGISTRY
from symgen.tools import bench, exact
from symgen.tools.cost import PAPER_COST, cost_report

FEW = ["euler", "s2", "s4-sym", "gl4", "rk4"]


@pytest.fixture(scope="module")
def pendulum_report():
    return cost_report("pendulum", schemes=FEW + ["s4", "s4-9", "gl2", "gl6", "sv"], repeats=1)


def test_counts_equal_the_formulas_in_both_units(pendulum_report):
    rep = pendulum_report
    assert rep.mismatches == []
    rows = {r["scheme"]: r for r in rep.rows}
    for name, r in rows.items():
        for n in (1, 2, 3, 4):
            assert r[f"evals_n{n}"] == REGISTRY[name].cost(n)
            assert r[f"check_n{n}"] == "ok"
    # the paper's formulas, in the paper's units (gl4: dH/dq and dH/dp counted apart)
    for name in ("euler", "s2", "s4", "s4-9", "gl4"):
        assert [rows[name][f"paper_units_n{n}"] for n in (1, 2, 3, 4)] == [PAPER_COST[name](n) for n in (1, 2, 3, 4)]
    assert [rows["gl4"][f"evals_n{n}"] for n in (1, 2, 3, 4)] == [6, 10, 14, 18]
    assert [rows["gl4"][f"paper_units_n{n}"] for n in (1, 2, 3, 4)] == [12, 20, 28, 36]
    assert "paper_units_n1" not in rows["gl6"]


def test_converged_columns(pendulum_report):
    rows = {r["scheme"]: r for r in pendulum_report.rows}
    for name, r in rows.items():
        assert r["status"] == "ok:1"
        assert r["us_per_step"] > 0 and r["timing_repeats"] >= 1
        if REGISTRY[name].implicit:
            assert 1 <= r["newton_min"] <= r["newton_mean"] <= r["newton_max"] + 1e-12
            assert r["newton_std"] >= 0
            # real evaluations per step follow from the mean iterations
            s = REGISTRY[name]
            if s.family == "gauss":
                st = s.stages
                assert r["evals_per_step"] == pytest.approx(2 * st * r["newton_mean"] + st, rel=1e-12)
            else:
                assert r["evals_per_step"] == pytest.approx(2 * s.newton_solves * r["newton_mean"], rel=1e-12)
        else:
            assert "newton_mean" not in r
            assert r["evals_per_step"] == REGISTRY[name].cost(1)
    # errors against the exact pendulum after 500 steps of one period (k = 0.9)
    assert rows["gl6"]["error"] < 1e-12 and rows["gl4"]["error"] < 1e-8
    assert rows["euler"]["error"] > 1e-4  # order 1
    assert rows["gl4"]["energy_error"] < 1e-9


def test_text_table(pendulum_report):
    text = pendulum_report.text()
    assert "8n+4" in text and "4n+2" in text and "MISMATCH" not in text
    assert "All counts equal their formulas" in text
    line = next(l for l in text.splitlines() if l.startswith("gl4 ") and "|" in l)
    assert "6    10    14    18" in line and "12    20    28    36" in line


def test_a_wrong_formula_is_flagged(monkeypatch):
    """Pretend the registry said 8n+4 for gl4 (the paper's number in the paper's
    units): the report flags every n, and strict=True raises."""
    wrong = dataclasses.replace(REGISTRY["gl4"], cost=lambda n: 8 * n + 4, cost_formula="8n+4")
    monkeypatch.setitem(REGISTRY, "gl4", wrong)
    rep = cost_report("harmonic", schemes=["gl4"], repeats=1, steps=20)
    assert len(rep.mismatches) == 4 and rep.rows[0]["check"] == "MISMATCH"
    assert "MISMATCH" in rep.text() and "formula 8n+4 = 12" in rep.mismatches[0]
    with pytest.raises(AssertionError, match="differ from the cost formulas"):
        cost_report("harmonic", schemes=["gl4"], repeats=1, steps=20, strict=True)


def test_users_hamiltonian_csv_and_json(tmp_path):
    q, p, a = sp.symbols("q p a")
    H = symgen.Hamiltonian(p**2 / 2 + a * q**4 / 4, [q], [p], params={a: 1.0}, name="quartic")
    rep = cost_report(H, [0.5], [0.0], dt=0.05, steps=200, schemes=["s2", "gl4"], repeats=1)
    assert rep.case.reference == "gl6 with dt/8" and rep.mismatches == []
    rows = {r["scheme"]: r for r in rep.rows}
    assert rows["gl4"]["error"] < 1e-6 < rows["s2"]["error"]
    rep.save(tmp_path / "c.csv")
    rep.save(tmp_path / "c.json")
    with open(tmp_path / "c.csv") as fh:
        got = list(csv.DictReader(fh))
    assert [g["scheme"] for g in got] == ["s2", "gl4"] and got[1]["evals_n3"] == "14"
    js = json.loads((tmp_path / "c.json").read_text())
    assert js["case"]["steps"] == 200 and js["rows"][1]["paper_units_n1"] == 12 and js["mismatches"] == []
    with pytest.raises(ValueError):
        rep.save(tmp_path / "c.txt")


def test_explicit_splitting_needs_a_separable_h():
    rep = cost_report("nonseparable_product", schemes=["sv", "gl4"], repeats=1, steps=50)
    assert [r["scheme"] for r in rep.rows] == ["gl4"]
    assert "sv" in rep.skipped and "T(p) + V(q)" in rep.skipped["sv"]
    assert rep.case.reference.startswith("exact")


def test_scene_report():
    """A built-in scene: rays from the camera's border pixels, integrated for a
    number of steps that keeps them in the scene."""
    rep = cost_report("mirage", schemes=["gl4", "rk4"], repeats=1)
    c = rep.case
    assert c.q0.shape == (c.info["rays"], 3) and c.info["rays"] >= 4
    assert set(c.info["outcomes"]) <= {"ground", "sky"}
    rows = {r["scheme"]: r for r in rep.rows}
    assert rep.mismatches == [] and rows["gl4"]["status"] == f"ok:{c.info['rays']}"
    assert rows["gl4"]["error"] < 2e-5  # measured 6.7e-6 at the scene dt = 0.1


def _run_cli(add, argv):
    ap = argparse.ArgumentParser(prog="symgen")
    sub = ap.add_subparsers(dest="command", required=True)
    add(sub)
    args = ap.parse_args(argv)
    return args.func(args)


def test_cost_cli(tmp_path, capsys):
    from symgen.tools.cost import add_cost_parser

    out = tmp_path / "r.json"
    rc = _run_cli(
        add_cost_parser,
        [
            "cost",
            "--hamiltonian",
            "p^2/2 + w^2*q^2/2",
            "--q",
            "q",
            "--p",
            "p",
            "--param",
            "w=2",
            "--q0",
            "1",
            "--p0",
            "0",
            "--dt",
            "0.01",
            "--steps",
            "100",
            "--schemes",
            "euler",
            "gl4",
            "--repeats",
            "1",
            "--out",
            str(out),
        ],
    )
    text = capsys.readouterr().out
    assert rc == 0 and "gl4" in text and "All counts equal" in text
    assert json.loads(out.read_text())["rows"][0]["scheme"] == "euler"
    with pytest.raises(symgen.InputError):
        _run_cli(add_cost_parser, ["cost", "--hamiltonian", "p^2", "--q", "q"])
    with pytest.raises(symgen.InputError):
        _run_cli(add_cost_parser, ["cost", "no_such_model", "--repeats", "1"])


# --- the benchmark -----------------------------------------------------------------


def test_nonseparable_exact_solution_against_gl6():
    """The benchmark's reference for H = (q^2+1)(p^2+1)/2 is exact (a pendulum in
    disguise); gl6 at a small step agrees to round-off, and H is conserved."""
    T = exact.nonseparable_product_period(0.0, 2.0)
    ts = np.linspace(0, 1.37 * T, 9)
    qe, pe = exact.nonseparable_product_state(0.0, 2.0, ts)
    k = symgen.compile(models.nonseparable_product(), "gl6")
    n = 8000
    r = k.integrate([0.0], [2.0], dt=ts[-1] / n, steps=n, save_every=n // 8)
    assert np.max(np.abs(r.q_traj[:, 0] - qe)) < 1e-12 and np.max(np.abs(r.p_traj[:, 0] - pe)) < 1e-12
    np.testing.assert_allclose((qe**2 + 1) * (pe**2 + 1) / 2, 2.5, rtol=1e-13)
    # one period brings it back
    q1, p1 = exact.nonseparable_product_state(0.0, 2.0, T)
    assert abs(q1) < 1e-12 and abs(p1 - 2.0) < 1e-12


def test_orbit_angle_and_schwarzschild_rays_converge():
    """The black-hole problem: exit azimuths against the exact sweep, order 4
    for gl4 (fixed-point, as symgen.trace uses it), the timed C loop gives the
    result symgen.trace gave."""
    prob = bench.PROBLEMS["schwarzschild-rays"](True)
    kern = bench._Kernels()
    rows = [bench.measure_rays(prob, bench.Series("gl4", "fixed_point"), dt, kern, repeats=1) for dt in (0.32, 0.16)]
    assert all(r["mismatched"] == 0 and r["timed_equals_trace"] for r in rows)
    assert rows[0]["error"] < 1e-4 and 10 < rows[0]["error"] / rows[1]["error"] < 25
    assert rows[1]["evaluations"] > rows[0]["evaluations"] > 0
    assert abs(bench.wrap(3 * np.pi) - np.pi) < 1e-15 and abs(bench.wrap(-3.5 * np.pi) - 0.5 * np.pi) < 1e-15


def test_bench_run_writes_csv_summary_and_plots(tmp_path):
    rows, summary, meta = bench.run(
        quick=True,
        out=tmp_path,
        problems=["kepler-e0.6", "nonseparable"],
        schemes=["s2", "gl4"],
        modes=["symbolic"],
        repeats=1,
        jobs=1,
        log=None,
        budget=1.0,  # points stop at round-off or max_points, not at the machine's load
    )
    for f in ("bench.csv", "summary.csv", "meta.json", "kepler-e0.6.png", "nonseparable.png"):
        assert (tmp_path / f).stat().st_size > 100, f
    with open(tmp_path / "bench.csv") as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == len(rows) and {g["series"] for g in got} == {"s2", "gl4"}
    kep = [r for r in rows if r["problem"] == "kepler-e0.6" and r["series"] == "gl4"]
    errs = [r["error"] for r in kep]
    assert all(b < a for a, b in zip(errs, errs[1:]))  # refining helps
    assert all(r["evaluations"] > 0 and r["seconds"] > 0 for r in rows)
    # orders on the non-separable H: gl4 4; s2 2 here (measured ratio 4.00), not 1 as for
    # H = n(q)|p|^2/2, because the default split leaves HB = (q^2 + 1)/2, whose Euler
    # substep is its exact flow
    for series, lo, hi in (("gl4", 12, 20), ("s2", 3.5, 4.5)):
        ns = [r for r in rows if r["problem"] == "nonseparable" and r["series"] == series and np.isfinite(r["error"])]
        ratio = ns[-2]["error"] / ns[-1]["error"]
        assert lo < ratio < hi, (series, ratio)
    assert meta["problems"]["nonseparable"]["reference"].startswith("exact")
    assert {s["target"] for s in summary} == set(bench.TARGETS)


def test_bench_cli_parser():
    ap = argparse.ArgumentParser(prog="symgen")
    sub = ap.add_subparsers(dest="command", required=True)
    bench.add_bench_parser(sub)
    args = ap.parse_args(["bench", "--quick", "--out", "x", "--problems", "kepler-e0.6", "--schemes", "gl4"])
    assert args.quick and args.out == "x" and args.problems == ["kepler-e0.6"] and args.func is bench.cmd_bench
    with pytest.raises(SystemExit):
        ap.parse_args(["bench", "--problems", "nope"])


def test_scene_cost_report_runs_every_scheme_at_gl4s_step():
    """The black hole's own step (gl8's 0.75) is far too long for the split
    schemes: the report integrates every scheme at gl4's step (0.04) instead.
    At 0.75, s4's fixed-count runs failed and the report flagged a mismatch."""
    rep = cost_report("schwarzschild", schemes=["s4", "gl4"], repeats=1, steps=20)
    assert rep.case.dt == 0.04 and rep.mismatches == []
    rows = {r["scheme"]: r for r in rep.rows}
    n = rep.case.info["rays"]
    assert rows["s4"]["status"] == rows["gl4"]["status"] == f"ok:{n}", rows
    # s4 splits this non-separable H into parts that are not T(p) + V(q): order 1 (docs: schemes)
    assert rows["gl4"]["error"] < 1e-4 < rows["s4"]["error"], rows
