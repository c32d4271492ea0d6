"""The cost counter report (`symgen cost`, symgen.cost_report): for each scheme and
mode, the paper's formula (section 4.3) against the evaluations the kernels
count, and what iterating Newton to convergence really costs.

    report = cost_report("pendulum")                     # a built-in model
    report = cost_report("schwarzschild")                # a built-in scene
    report = cost_report(H, q0, p0, dt=0.01, steps=1000) # your Hamiltonian
    print(report.text()); report.save("cost.csv")        # or .json

Counting unit (symgen.schemes): one evaluation is one gradient of H (or of a
split part HA, HB) at one point, or one Hessian at one point. The paper's
formulas for the Euler-based schemes (2n, 6n, 18n, 54n) are in the same unit;
for Gauss-Legendre it counts dH/dq and dH/dp at a stage point as two, so its
8n + 4 for gl4 is twice symgen's 4n + 2: the "paper units" columns multiply
the Gauss-Legendre counts by 2 and compare them with the paper's formula.

Per scheme and mode the report measures:

* with newton_fixed = n (n = 1..4): evaluations per step, checked against the
  registry's formula and, where the paper gives one, against the paper's
  formula in its units. A difference is flagged (report.mismatches, the
  "check" columns, and AssertionError with strict=True).
* iterating to convergence (newton_tol, the kernel's stopping rule): Newton
  iterations per implicit solve, mean over the whole run and spread (standard
  deviation, min and max over the steps of the mean per solve in that step),
  real evaluations per step, wall time per step (median of repeats, threads=1),
  the error reached at the end against the exact solution where one is known,
  else against gl6 with dt/8, and the largest energy error along the run.

The spread is measured without changing the kernels: every state X_k of the
run is integrated again for one step and for two (a batch of trajectories
each); iterations(two) - iterations(one) is the cost of the step from X_{k+1}
with the starting guess the run itself would have had (Gauss-Legendre
extrapolates the previous step), so it is the run's own per-step count up to
the Newton tolerance.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from symgen.integrators.registry import REGISTRY
from symgen.runtime.kernel import compile as compile_kernel
from symgen.tools.args import finite_float, int_range, positive_float
from symgen.tracing.trace import trace

if TYPE_CHECKING:
    from symgen.model.hamiltonian import Hamiltonian
    from symgen.tracing.scenes import Scene

# The paper's section 4.3, in its own units (None: the paper gives no formula).
PAPER_COST = {
    "euler": lambda n: 2 * n,
    "s2": lambda n: 6 * n,
    "s4": lambda n: 18 * n,
    "s4-9": lambda n: 54 * n,
    "gl4": lambda n: 8 * n + 4,
}
PAPER_FORMULA = {"euler": "2n", "s2": "6n", "s4": "18n", "s4-9": "54n (9 x 6n)", "gl4": "8n+4"}


def applicable(scheme, ham):
    """(True, "") if the scheme can integrate ham; the explicit splitting methods
    (no Newton solve, split parts HA, HB) need a separable H = T(p) + V(q)."""
    s = REGISTRY[scheme]
    if not s.implicit and tuple(s.parts) != (0,) and not ham.structure.separable:
        return False, "needs H = T(p) + V(q)"
    return True, ""


def paper_units(scheme):
    """Factor from symgen's count to the paper's unit: 2 for Gauss-Legendre
    (dH/dq and dH/dp at a point counted apart), 1 for the Euler-based schemes."""
    return 2 if REGISTRY[scheme].family == "gauss" else 1


@dataclass
class Case:
    """What the report integrates: N trajectories of one Hamiltonian."""

    name: str
    ham: object
    q0: np.ndarray
    p0: np.ndarray
    dt: float
    steps: int
    params: dict | None = None
    exact: object = None  # callable(t) -> (q (N, d), p (N, d)), or None
    reference: str = ""
    info: dict = field(default_factory=dict)


@dataclass
class CostReport:
    case: Case
    rows: list
    mismatches: list
    fixed: tuple
    skipped: dict = field(default_factory=dict)  # scheme -> why it was not run

    def text(self) -> str:
        return format_report(self)

    def __str__(self):
        return self.text()

    def to_dict(self) -> dict:
        c = self.case
        return {
            "case": {
                "name": c.name,
                "hamiltonian": str(c.ham.expr),
                "q0": c.q0.tolist(),
                "p0": c.p0.tolist(),
                "dt": c.dt,
                "steps": c.steps,
                "trajectories": int(c.q0.shape[0]),
                "reference": c.reference,
                **c.info,
            },
            "counting": "one evaluation = the gradient or the Hessian of H (or HA, HB) at one point; "
            "paper units: Gauss-Legendre x 2 (dH/dq and dH/dp counted apart)",
            "rows": self.rows,
            "mismatches": self.mismatches,
            "skipped": self.skipped,
        }

    def save(self, path: str | Path) -> None:
        """Write CSV (one row per scheme and mode) or JSON, by the file's suffix."""
        path = Path(path)
        if path.suffix.lower() == ".json":
            path.write_text(json.dumps(self.to_dict(), indent=1, default=_json_default) + "\n")
        elif path.suffix.lower() == ".csv":
            cols = list(dict.fromkeys(k for r in self.rows for k in r))
            with open(path, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=cols)
                w.writeheader()
                for r in self.rows:
                    w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
        else:
            raise ValueError(f"--out must end in .csv or .json, got {path.name}")
        return path


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# --------------------------------------------------------------------------
# what to integrate
# --------------------------------------------------------------------------


def _model_case(name):
    from symgen.model import builtin as models
    from symgen.tools import exact
    from symgen.tools.exact import nonseparable_product_period, nonseparable_product_state

    if name == "harmonic":
        H = models.harmonic()
        q0, p0 = np.array([[1.0]]), np.array([[0.5]])
        return Case(
            name,
            H,
            q0,
            p0,
            0.01,
            1000,
            exact=lambda t: exact.harmonic(q0, p0, t),
            reference="exact (harmonic oscillator)",
        )
    if name == "kepler":
        q0, p0 = exact.kepler_initial(0.6)
        T = 2 * math.pi
        return Case(
            "kepler e=0.6",
            models.kepler(),
            q0[None],
            p0[None],
            T / 500,
            500,
            exact=lambda t: tuple(a[None] for a in exact.kepler_state(q0, p0, t)),
            reference="exact (Kepler's equation)",
            info={"T": T},
        )
    if name == "pendulum":
        q0, p0 = exact.pendulum_initial(0.9)
        T = exact.pendulum_period(0.9)
        return Case(
            "pendulum k=0.9",
            models.pendulum(),
            np.array([[q0]]),
            np.array([[p0]]),
            T / 500,
            500,
            exact=lambda t: tuple(np.array([[a]]) for a in exact.pendulum_state(q0, p0, t)),
            reference="exact (Jacobi elliptic functions)",
            info={"T": T},
        )
    if name == "nonseparable_product":
        T = nonseparable_product_period(0.0, 2.0)
        return Case(
            name,
            models.nonseparable_product(),
            np.array([[0.0]]),
            np.array([[2.0]]),
            T / 500,
            500,
            exact=lambda t: tuple(np.array([[float(a)]]) for a in nonseparable_product_state(0.0, 2.0, t)),
            reference="exact (mapped to a pendulum, symgen.tools.exact.nonseparable_product_state)",
            info={"T": T},
        )
    if name in ("henon_heiles", "optical"):
        H = models.BUILTIN[name]()
        return Case(name, H, np.array([[0.3, 0.2]]), np.array([[0.5, -0.4]]), 0.01, 500)
    raise ValueError(f"no default initial state for the model {name!r}; pass a Hamiltonian with q0, p0")


def _scene_case(scene, steps=None, rays=8):
    """Rays of a scene from its camera: pixels on the image border (corners and
    edge midpoints), integrated for a fixed number of steps that keeps every
    one inside the scene (90% of the fewest steps any of them needs to meet an
    object with gl4), all at gl4's step."""
    cam = scene.camera
    h, w = cam.height, cam.width
    pix = [(0, 0), (0, w // 2), (0, w - 1), (h // 2, 0), (h // 2, w - 1), (h - 1, 0), (h - 1, w // 2), (h - 1, w - 1)]
    pix = pix[:rays]
    d = np.array([cam.pixel_direction(r, c) for r, c in pix])
    o = np.repeat(np.array(cam.position, dtype=float)[None], len(d), axis=0)
    traced = trace(scene, o, d, scheme="gl4")
    free = np.isin(traced.status, [obj.name for obj in scene.objects])
    if not np.any(free):
        raise ValueError(f"no border ray of the scene {scene.name} meets an object")
    o, d = o[free], d[free]
    q0, p0 = scene.start(scene, o, d)
    n = int(steps or max(10, min(2000, int(0.9 * traced.steps[free].min()))))
    # every scheme at gl4's step (the paper's scheme): the scene's own step may be
    # that of a high-order scheme (the black hole: gl8 at 0.75), far too long for the rest
    dt = scene.integration("gl4")[1]
    return Case(
        scene.name,
        scene.traced,
        q0,
        p0,
        dt,
        n,
        reference="gl6 with dt/8",
        info={
            "rays": int(len(d)),
            "pixels": [p for p, f in zip(pix, free) if f],
            "outcomes": list(map(str, traced.status[free])),
        },
    )


def resolve(target, q0=None, p0=None, dt=None, steps=None, params=None):
    """A Case from a Hamiltonian (with q0, p0), a Scene, a built-in scene or
    model name, or a path to a .toml scene file."""
    from symgen.model import builtin as models
    from symgen.model.hamiltonian import Hamiltonian
    from symgen.tracing import scenes

    if isinstance(target, Hamiltonian):
        if q0 is None or p0 is None:
            raise ValueError("a Hamiltonian needs initial states q0 and p0")
        q = np.atleast_2d(np.asarray(q0, dtype=float))
        p = np.atleast_2d(np.asarray(p0, dtype=float))
        case = Case(target.name, target, q, p, 0.01, 1000, params=params)
    elif isinstance(target, scenes.Scene):
        case = _scene_case(target, steps)
    elif isinstance(target, (str, Path)) and str(target).endswith(".toml"):
        from symgen.tracing.scenefile import load_scene

        case = _scene_case(load_scene(target), steps)
    elif isinstance(target, str) and target in scenes.BUILTIN:
        case = _scene_case(scenes.BUILTIN[target](), steps)
    elif isinstance(target, str) and target in models.BUILTIN:
        case = _model_case(target)
    else:
        raise ValueError(
            f"unknown target {target!r}: a symgen.Hamiltonian, a Scene, a built-in scene "
            f"({', '.join(scenes.BUILTIN)}), a model ({', '.join(models.BUILTIN)}) or a .toml file"
        )
    if q0 is not None and not isinstance(target, Hamiltonian):
        case.q0 = np.atleast_2d(np.asarray(q0, dtype=float))
        case.p0 = np.atleast_2d(np.asarray(p0 if p0 is not None else case.p0, dtype=float))
        case.exact, case.reference = None, ""
    if dt is not None or steps is not None:  # exact(t) takes any end time
        from symgen.runtime.checks import _as_int, _as_positive_float

        case.dt = case.dt if dt is None else _as_positive_float(dt, "dt")  # dt=0 is refused, not the default
        case.steps = case.steps if steps is None else _as_int(steps, "steps", 1)
    if params is not None:
        case.params = params
    if not case.reference:
        case.reference = "gl6 with dt/8"
    return case


# --------------------------------------------------------------------------
# measuring
# --------------------------------------------------------------------------


def _reference(case, kernels):
    if case.exact is not None:
        q, p = case.exact(case.dt * case.steps)
        return np.asarray(q, dtype=float).reshape(case.q0.shape), np.asarray(p, dtype=float).reshape(case.p0.shape)
    k = kernels("gl6", "symbolic")
    r = k.integrate(case.q0, case.p0, dt=case.dt / 8, steps=8 * case.steps, params=case.params, threads=1)
    if not np.all(r.status == "ok"):
        raise RuntimeError(f"the gl6 reference failed: {set(r.status)}")
    return r.q, r.p


def _fixed_counts(case, s, mode, kernel, fixed, threads, row, flags):
    """newton_fixed = n: evaluations (and Newton iterations) per step against the formulas."""
    k_steps = min(case.steps, 50)
    tag = f"{s.name} [{mode}]"
    for n in fixed:
        r = kernel.integrate(
            case.q0, case.p0, dt=case.dt, steps=k_steps, newton_fixed=n, params=case.params, threads=threads
        )
        ok = r.status == "ok"
        if not np.any(ok):
            row[f"evals_n{n}"] = math.nan
            row[f"check_n{n}"] = "failed"
            flags.append(f"{tag} newton_fixed={n}: no trajectory completed a step ({sorted(set(r.status))})")
            continue
        measured = r.evaluations[ok] / np.maximum(r.steps[ok], 1)
        same = bool(np.all(measured == measured[0]))
        value = float(measured[0]) if same else float(np.mean(measured))
        want = s.cost(n)
        row[f"evals_n{n}"] = int(value) if value == int(value) else value
        row[f"expected_n{n}"] = want
        good = same and value == want
        if s.implicit:
            it = r.newton_iterations[ok] / np.maximum(r.steps[ok], 1)
            good = good and bool(np.all(it == n * s.newton_solves))
        row[f"check_n{n}"] = "ok" if good else "MISMATCH"
        if not good:
            flags.append(
                f"{tag} newton_fixed={n}: measured {value:g} evaluations per step, formula {s.cost_formula} = {want}"
            )
        if s.name in PAPER_COST:
            pu = value * paper_units(s.name)
            pw = PAPER_COST[s.name](n)
            row[f"paper_units_n{n}"] = int(pu) if pu == int(pu) else pu
            row[f"paper_n{n}"] = pw
            row[f"paper_check_n{n}"] = "ok" if pu == pw else "MISMATCH"
            if pu != pw:
                flags.append(
                    f"{tag} newton_fixed={n}: {pu:g} in the paper's units, paper {PAPER_FORMULA[s.name]} = {pw}"
                )


def _measure(case, scheme, mode, kernel, fixed, newton_tol, repeats, threads, ref):
    from symgen.tools.timing import timed

    s = REGISTRY[scheme]
    n_traj = case.q0.shape[0]
    row = dict(
        scheme=scheme,
        mode=mode,
        formula=s.cost_formula,
        paper_formula=PAPER_FORMULA.get(scheme, ""),
        implicit=s.implicit,
        solves_per_step=s.newton_solves,
    )
    flags = []
    _fixed_counts(case, s, mode, kernel, fixed, threads, row, flags)
    # --- iterating to convergence ------------------------------------------------------
    kw = dict(dt=case.dt, newton_tol=newton_tol, params=case.params, threads=threads)
    run = kernel.integrate(case.q0, case.p0, steps=case.steps, save_every=1, **kw)
    st = np.atleast_1d(run.status)
    row["status"] = ";".join(f"{v}:{c}" for v, c in zip(*np.unique(st, return_counts=True)))
    done = np.atleast_1d(run.steps)
    total = int(done.sum())
    row["evals_per_step"] = float(np.sum(run.evaluations) / max(total, 1))
    row["grad_per_step"] = float(np.sum(run.gradient_evaluations) / max(total, 1))
    row["hess_per_step"] = float(np.sum(run.hessian_evaluations) / max(total, 1))
    if s.implicit:
        row["newton_mean"] = float(np.sum(run.newton_iterations) / max(total * s.newton_solves, 1))
        # per step: every state X_k of the run once for one step and once for two;
        # step 1 costs one(X_0) (the run starts cold too), step k + 1 >= 2 costs
        # two(X_{k-1}) - one(X_{k-1}) (started from the guess step k left)
        Xq = np.concatenate([run.q_traj[i, : done[i]] for i in range(n_traj)])
        Xp = np.concatenate([run.p_traj[i, : done[i]] for i in range(n_traj)])
        if len(Xq):
            one = kernel.integrate(Xq, Xp, steps=1, **kw)
            two = kernel.integrate(Xq, Xp, steps=2, **kw)
            per, off = [], 0
            for i in range(n_traj):
                m = int(done[i])
                if m:
                    if one.status[off] == "ok":
                        per.append(one.newton_iterations[off : off + 1])
                    sl = slice(off, off + m - 1)
                    good = (one.status[sl] == "ok") & (two.status[sl] == "ok")
                    per.append((two.newton_iterations[sl] - one.newton_iterations[sl])[good])
                off += m
            per = np.concatenate(per) / s.newton_solves if per else np.array([])
            if per.size:
                row["newton_std"] = float(np.std(per))
                row["newton_min"] = float(np.min(per))
                row["newton_max"] = float(np.max(per))
                row["newton_per_step_mean"] = float(np.mean(per))
    # --- time per step: the whole run, median of repeats ---------------------------------
    call = lambda: kernel.integrate(case.q0, case.p0, steps=case.steps, **kw)
    t0 = time.perf_counter()
    call()
    med, mn, reps = timed(call, time.perf_counter() - t0, repeats)
    row["us_per_step"] = med / (case.steps * n_traj) * 1e6
    row["us_per_step_min"] = mn / (case.steps * n_traj) * 1e6
    row["timing_repeats"] = reps
    # --- the error reached ----------------------------------------------------------------
    ok = st == "ok"
    if np.any(ok):
        qr, pr = ref
        rq, rp = np.atleast_2d(run.q), np.atleast_2d(run.p)
        row["error"] = float(np.max(np.abs(np.c_[rq[ok] - qr[ok], rp[ok] - pr[ok]])))
        qt = run.q_traj if run.q_traj.ndim == 3 else run.q_traj[None]
        pt = run.p_traj if run.p_traj.ndim == 3 else run.p_traj[None]
        e = 0.0
        for i in np.nonzero(ok)[0]:
            H = kernel.energy(qt[i], pt[i], params=case.params)
            e = max(e, float(np.max(np.abs(H - H[0]))))
        row["energy_error"] = e
    else:
        row["error"] = row["energy_error"] = math.nan
    row["check"] = "ok" if not flags else "MISMATCH"
    return row, flags


def cost_report(
    target: Hamiltonian | Scene | str,
    q0: ArrayLike | None = None,
    p0: ArrayLike | None = None,
    dt: float | None = None,
    steps: int | None = None,
    schemes: Sequence[str] | None = None,
    modes: Sequence[str] = ("symbolic",),
    params: Mapping[object, float] | None = None,
    fixed: Sequence[int] = (1, 2, 3, 4),
    newton_tol: float = 1e-14,
    repeats: int = 5,
    threads: int = 1,
    strict: bool = False,
    log: Callable[[str], None] | None = None,
) -> CostReport:
    """The cost counter report for a Hamiltonian (with q0, p0 of shape (d,) or
    (N, d)), a Scene, a built-in scene or model name, or a .toml scene file.
    Returns a CostReport (.rows, .mismatches, .text(), .save(path)). With
    strict=True a count that differs from its formula raises AssertionError."""
    case = resolve(target, q0, p0, dt, steps, params)
    names = list(schemes or REGISTRY)
    for s in names:
        if s not in REGISTRY:
            raise ValueError(f"unknown scheme {s!r}; available: {', '.join(REGISTRY)}")
    kern = {}

    def kernels(scheme, mode):
        if (scheme, mode) not in kern:
            kern[scheme, mode] = compile_kernel(case.ham, scheme=scheme, mode=mode)
        return kern[scheme, mode]

    ref = _reference(case, kernels)
    rows, mismatches, skipped = [], [], {}
    for mode in modes:
        for s in names:
            ok, why = applicable(s, case.ham)
            if not ok:
                skipped[s] = why
                continue
            if log:
                log(f"{s} [{mode}] ...")
            row, flags = _measure(case, s, mode, kernels(s, mode), tuple(fixed), newton_tol, repeats, threads, ref)
            rows.append(row)
            mismatches.extend(flags)
    report = CostReport(case, rows, mismatches, tuple(fixed), skipped)
    if strict and mismatches:
        raise AssertionError("evaluation counts differ from the cost formulas:\n" + "\n".join(mismatches))
    return report


# --------------------------------------------------------------------------
# text
# --------------------------------------------------------------------------


def _fmt(v, spec=""):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, spec)


def format_report(rep):
    c = rep.case
    ns = rep.fixed
    nn = " ".join(f"{'n=' + str(n):>5s}" for n in ns)
    w = max([7] + [len(r["scheme"]) for r in rep.rows])
    lines = [
        f"symgen cost: {c.name}   H = {c.ham.expr}",
        f"{c.q0.shape[0]} trajectories, dt = {c.dt:.6g}, {c.steps} steps; error against: {c.reference}",
        "unit: one evaluation = the gradient or the Hessian of H (or of HA, HB) at one point. The paper "
        "counts dH/dq and dH/dp",
        "apart for Gauss-Legendre (not for Euler): its units are 2x symgen's there.",
        "",
        "Evaluations per step with newton_fixed = n, as counted by the kernels:",
    ]
    head = f"{'scheme':{w}s} {'mode':9s} {'symgen':7s} {nn} {'check':8s} | {'paper':13s} {nn}  check"
    lines += [head, "-" * len(head)]
    for r in rep.rows:
        ev = " ".join(f"{_fmt(r.get(f'evals_n{n}')):>5s}" for n in ns)
        chk = "ok" if all(r.get(f"check_n{n}") == "ok" for n in ns) else "MISMATCH"
        if r["scheme"] in PAPER_COST:
            pu = " ".join(f"{_fmt(r.get(f'paper_units_n{n}')):>5s}" for n in ns)
            pchk = "ok" if all(r.get(f"paper_check_n{n}") == "ok" for n in ns) else "MISMATCH"
        else:
            pu, pchk = " ".join(f"{'':>5s}" for _ in ns), "(not in the paper)"
        lines.append(
            f"{r['scheme']:{w}s} {r['mode']:9s} {r['formula']:7s} {ev} {chk:8s} | "
            f"{r['paper_formula'] or '-':13s} {pu}  {pchk}"
        )
    lines += [
        "(paper columns: symgen's count in the paper's units, checked against the paper's formula)",
        "",
        "Iterating Newton to convergence (newton_tol):",
    ]
    head = (
        f"{'scheme':{w}s} {'mode':9s} {'mean':>6s} {'std':>6s} {'min':>5s} {'max':>5s} {'solves':>6s} "
        f"{'evals':>7s} {'us/step':>8s} {'error':>9s} {'energy err':>10s}  status"
    )
    lines += [f"{'':{w + 10}s} {'Newton iterations/solve':^25s} {'/step':>6s} {'/step':>7s}", head, "-" * len(head)]
    for r in rep.rows:
        if r["implicit"]:
            it = (
                f"{_fmt(r.get('newton_mean'), '6.3f'):>6s} {_fmt(r.get('newton_std'), '6.3f'):>6s} "
                f"{_fmt(r.get('newton_min'), '5.2f'):>5s} {_fmt(r.get('newton_max'), '5.2f'):>5s}"
            )
        else:
            it = f"{'explicit':^25s}"
        lines.append(
            f"{r['scheme']:{w}s} {r['mode']:9s} {it} {r['solves_per_step']:6d} "
            f"{_fmt(r.get('evals_per_step'), '7.2f'):>7s} {_fmt(r.get('us_per_step'), '8.3f'):>8s} "
            f"{_fmt(r.get('error'), '9.2e'):>9s} {_fmt(r.get('energy_error'), '10.2e'):>10s}  "
            f"{r.get('status', '')}"
        )
    lines += [
        "(mean: over every solve of the run; std, min, max: over the steps, of the mean per solve in a "
        "step; times: median of repeats, threads=1)",
        "",
    ]
    for name, why in rep.skipped.items():
        lines.append(f"not run: {name} ({why})")
    if rep.mismatches:
        lines.append("MISMATCH between the counted evaluations and the formulas:")
        lines += ["  " + m for m in rep.mismatches]
    else:
        lines.append(
            f"All counts equal their formulas for n = {', '.join(map(str, ns))}: symgen's everywhere, "
            "and the paper's (in its units) where it gives one."
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------


def _param(text):
    import argparse

    if "=" not in text:
        raise argparse.ArgumentTypeError(f"parameters look like name=value, got {text!r}")
    k, v = text.split("=", 1)
    try:
        return k.strip(), float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"parameter {k} has non-numeric value {v!r}") from None


def add_cost_parser(subparsers):
    """Register `symgen cost` on an argparse subparsers object (symgen.cli.main)."""
    c = subparsers.add_parser(
        "cost",
        help="the cost counter report: the paper's formulas against the counted evaluations",
        description="For each scheme and mode: evaluations per step with newton_fixed = 1..4 against the "
        "formulas (symgen's and the paper's), Newton iterations to convergence, time per step "
        "and the error reached. Exit status 3 when a count differs from its formula.",
    )
    c.add_argument(
        "target",
        nargs="?",
        help="a built-in scene (schwarzschild, mirage, fisheye), a model "
        "(kepler, pendulum, harmonic, nonseparable_product, henon_heiles, optical) or a .toml "
        "scene file; omit it with --hamiltonian",
    )
    c.add_argument("--hamiltonian", metavar="EXPR", help="your H, e.g. 'p^2/2 - cos(q)' (with --q, --p, --q0, --p0)")
    c.add_argument("--q", nargs="+", metavar="NAME", help="coordinate names of --hamiltonian")
    c.add_argument("--p", nargs="+", metavar="NAME", help="momentum names of --hamiltonian")
    c.add_argument("--param", nargs="+", type=_param, default=[], metavar="NAME=VALUE")
    c.add_argument("--q0", nargs="+", type=finite_float, help="initial coordinates (one trajectory)")
    c.add_argument("--p0", nargs="+", type=finite_float, help="initial momenta")
    c.add_argument("--dt", type=positive_float)
    c.add_argument("--steps", type=int_range(1))
    c.add_argument("--schemes", nargs="+", choices=list(REGISTRY), help="default: all")
    c.add_argument("--modes", nargs="+", default=["symbolic"], choices=["symbolic", "autodiff"])
    c.add_argument("--repeats", type=int_range(1, 1000), default=5, help="timing repeats (median)")
    c.add_argument("--out", help="also write the table to FILE.csv or FILE.json")
    c.set_defaults(func=cmd_cost)
    return c


def cmd_cost(args):
    """`symgen cost`: print the report; 3 if a count differs from its formula."""
    import sympy as sp

    from symgen.errors import InputError
    from symgen.model.hamiltonian import Hamiltonian

    if args.out and Path(args.out).suffix.lower() not in (".csv", ".json"):
        raise InputError(f"--out must end in .csv or .json, got {args.out}")
    if args.hamiltonian:
        if not (args.q and args.p and args.q0 and args.p0):
            raise InputError("--hamiltonian needs --q, --p, --q0 and --p0")
        from symgen.tracing.scenefile import parse_expression

        names = list(args.q) + list(args.p) + [k for k, _ in args.param]
        syms = {n: sp.Symbol(n) for n in names}
        target = Hamiltonian(
            parse_expression(args.hamiltonian, syms),
            [syms[n] for n in args.q],
            [syms[n] for n in args.p],
            params={syms[k]: v for k, v in args.param},
            name="H",
        )
    elif args.target:
        target = args.target
    else:
        raise InputError("give a target (a scene, a model or a .toml file) or --hamiltonian")
    try:
        rep = cost_report(
            target,
            q0=args.q0,
            p0=args.p0,
            dt=args.dt,
            steps=args.steps,
            schemes=args.schemes,
            modes=args.modes,
            repeats=args.repeats,
        )
    except ValueError as e:
        raise InputError(str(e)) from e
    print(rep.text())
    if args.out:
        print(f"wrote {rep.save(args.out)}")
    return 3 if rep.mismatches else 0


def main(argv=None):
    """python -m symgen.report ... (the same as `symgen cost ...`)."""
    import argparse
    import sys

    from symgen.errors import SymgenError

    ap = argparse.ArgumentParser(prog="python -m symgen.report")
    sub = ap.add_subparsers(dest="command")
    p = add_cost_parser(sub)
    args = p.parse_args(argv)
    try:
        return cmd_cost(args)
    except SymgenError as e:
        print(f"symgen: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    import sys

    sys.exit(main())
