"""Events: surfaces g(q, p) = 0 that a trajectory or a ray can cross
(docs/guide/events.md). An Event only describes the surface and what a crossing
does; the kernels detect and locate the crossings."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
import sympy as sp

from symgen.errors import InputError, UnsupportedFunctionError

DIRECTIONS = (-1, 0, 1)


@dataclass(frozen=True)
class Event:
    """A surface g(q, p) = 0 whose crossings a kernel detects and locates.

    Args:
        expr: g, a sympy expression in the Hamiltonian's coordinates, momenta
            and parameters, or a string such as ``"x**2 + y**2 - R**2"`` read by
            the whitelisting parser of scene files (never evaluated as Python).
        direction: +1 only rising crossings (from g <= 0 to g > 0), -1 only
            falling ones (from g > 0 to g <= 0), 0 both.
        terminal: True: the trajectory (ray) ends on the first counted
            crossing (an opaque object); False: the crossing is recorded and
            the trajectory goes on unchanged (a transparent object).
        mask: m(q, p) in the same forms, or None: a crossing counts only
            where m > 0 at the crossing.
        name: a label for results (default ``event<k>``).

    Example:
        >>> import sympy as sp
        >>> from symgen import Event
        >>> x, y = sp.symbols("x y")
        >>> section = Event(x, direction=+1)                  # x = 0 upwards
        >>> ring = Event(y, mask=(x**2 - 4) * (36 - x**2))    # y = 0 for 2 < |x| < 6
        >>> stop = Event("x**2 + y**2 - 4", terminal=True)
    """

    expr: object
    direction: int = 0
    terminal: bool = False
    mask: object = None
    name: str | None = None

    def __post_init__(self):
        _check_form(self.expr, "expr")
        if self.mask is not None:
            _check_form(self.mask, "mask")
        if (
            isinstance(self.direction, bool)
            or not isinstance(self.direction, numbers.Integral)
            or int(self.direction) not in DIRECTIONS
        ):
            raise InputError(f"Event direction must be +1, -1 or 0, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        if not isinstance(self.terminal, (bool, np.bool_)):
            raise InputError(f"Event terminal must be True or False, got {self.terminal!r}")
        object.__setattr__(self, "terminal", bool(self.terminal))
        if self.name is not None and not isinstance(self.name, str):
            raise InputError(f"Event name must be a string, got {self.name!r}")


def _check_form(e, what):
    if isinstance(e, str):
        return
    if isinstance(e, bool) or not isinstance(e, (sp.Expr, numbers.Real)) or getattr(e, "is_Relational", False):
        raise InputError(f"Event {what} must be a sympy expression or a string, got {type(e).__name__} {e!r}")


def as_event(item, object_default=False) -> Event:
    """An Event from an Event or a bare expression. A bare expression means
    Event(expr) (both directions, not terminal), or with object_default the
    objects of Kernel.trace: Event(expr, direction=-1, terminal=True)."""
    if isinstance(item, Event):
        return item
    return Event(item, direction=-1, terminal=True) if object_default else Event(item)


def _symbols(ham):
    syms = list(ham.q) + list(ham.p) + list(ham.params)
    return {str(s): s for s in syms}


def _resolve_one(ham, e, what):
    from symgen.model.expressions import parse_expression

    if isinstance(e, str):
        return parse_expression(e, _symbols(ham))
    e = sp.sympify(e) if isinstance(e, numbers.Real) else e  # a number, never a string
    known = set(ham.q) | set(ham.p) | set(ham.params)
    unknown = e.free_symbols - known
    if unknown:
        raise UnsupportedFunctionError(
            f"{what} uses symbols {', '.join(sorted(map(str, unknown)))} that are not coordinates, momenta or "
            f"parameters of the Hamiltonian {ham.name} (those are: {', '.join(str(s) for s in sorted(known, key=str))})"
        )
    return e


def resolve(ham, events) -> tuple:
    """((g, mask or None), ...) as sympy expressions in ham's symbols."""
    out = []
    for k, ev in enumerate(events):
        label = f"object {k}" + (f" ({ev.name})" if ev.name else "")
        g = _resolve_one(ham, ev.expr, label)
        m = None if ev.mask is None else _resolve_one(ham, ev.mask, f"the mask of {label}")
        out.append((g, m))
    return tuple(out)


def names(events) -> tuple:
    return tuple(ev.name or f"event{k}" for k, ev in enumerate(events))
