"""A bottom-up fold over an expression's distinct subexpressions, without
recursion: shared subtrees are visited once, so deep DAGs are cheap."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def fold(expr, leaf: Callable[[object], T], node: Callable[[object, list[T]], T]) -> T:
    """leaf(atom) for every atom, node(e, [values of e.args]) for every other
    subexpression once its arguments have values; returns expr's value."""
    memo: dict = {}
    stack = [(expr, False)]
    while stack:
        e, ready = stack.pop()
        if e in memo:
            continue
        if e.is_Atom:
            memo[e] = leaf(e)
            continue
        if not ready:
            stack.append((e, True))
            stack.extend((a, False) for a in e.args if a not in memo)
            continue
        memo[e] = node(e, [memo[a] for a in e.args])
    return memo[expr]
