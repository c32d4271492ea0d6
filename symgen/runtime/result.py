"""What the kernels return: per-trajectory final states, counts and outcomes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Result:
    """What integrate() returns. Arrays are per trajectory; for a single (d,)
    initial state the per-trajectory values are scalars."""

    q: np.ndarray
    p: np.ndarray
    evaluations: np.ndarray  # gradient + Hessian evaluations (see symgen.schemes)
    gradient_evaluations: np.ndarray
    hessian_evaluations: np.ndarray
    newton_iterations: np.ndarray  # total over all implicit solves
    steps: np.ndarray  # steps completed (less than asked when status != ok)
    status: np.ndarray  # "ok", "newton_failed", "non_finite"
    t: np.ndarray | None = None  # with save_every: times of the saved states
    q_traj: np.ndarray | None = None  # (N, len(t), d), or (len(t), d) for one trajectory
    p_traj: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    events: object = None  # with events (trace: always): an EventRecord (docs/guide/events.md)
    event: np.ndarray | None = None  # with events: the terminal event that ended it, -1 if none
    t_end: np.ndarray | None = None  # with events: the time at which it ended

    @property
    def ok(self) -> np.ndarray:
        return np.asarray(self.status) == "ok"


def counted(counts: dict, status, single: bool = False) -> dict:
    """The count and outcome fields every kernel result carries, from the C
    counters (grad, hess, newton, steps) and status codes; scalars for a single state."""
    from symgen.outcomes import status_names

    one = (lambda a: a[0]) if single else (lambda a: a)
    return {
        "evaluations": one(counts["grad"] + counts["hess"]),
        "gradient_evaluations": one(counts["grad"]),
        "hessian_evaluations": one(counts["hess"]),
        "newton_iterations": one(counts["newton"]),
        "steps": one(counts["steps"]),
        "status": one(status_names(status)),
    }
