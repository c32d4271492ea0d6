"""The square roots of a lanes loop, computed in a loop of their own.

sg_grad_lanes runs the gradient's straight-line code in an `omp simd` loop,
one vector of lanes per iteration. A square root takes about 20 cycles, a
root of a root (the Kerr-Schild r) twice that, and most of the gradient waits
for it. The processor's reorder window (a few hundred instructions) holds
little more than one iteration of a large gradient, so the next vector's roots
start only when this one's are nearly done: the loop runs at the latency of
its chain of roots, not at the throughput of the units. Computed for all lanes
first, in a loop of a few instructions per iteration whose roots overlap, and
read by the loop that does the rest, the same arithmetic ran the Kerr
gradient at 7.8 instead of 11.3 ns per point and the Schwarzschild one at 5.0
instead of 6.7 (AMD Zen 2, AVX2, 16 points per call), with bit-identical
results. Only the first level moves: also moving the divisions by
expressions of the roots (the second level) made the Kerr gradient slower
(8.4 ns), the stores and loads costing more than the overlap gains.
"""

from __future__ import annotations

import sympy as sp


def _has_root(expr) -> bool:
    for node in sp.preorder_traversal(expr):
        if node.is_Pow and node.exp.is_Rational and node.exp.q == 2:
            return True
        if isinstance(node, sp.Function) and getattr(type(node), "symgen_implicit", False):
            return True  # printed as its explicit form: nested square roots
    return False


def first_roots(temps):
    """For CSE temporaries temps = [(symbol, value), ...] in order of
    definition: (heads, needed), the indices of the temporaries whose value
    has a square root and depends on no other such temporary, and the indices
    of the temporaries those need (their cheap inputs, which a first loop
    recomputes)."""
    index = {t: i for i, (t, _) in enumerate(temps)}
    deps = [[index[s] for s in v.free_symbols if s in index] for _, v in temps]
    rooted = [False] * len(temps)  # is or depends on a temporary with a root
    heads = []
    for i, (_, v) in enumerate(temps):
        below = any(rooted[j] for j in deps[i])
        if _has_root(v) and not below:
            heads.append(i)
        rooted[i] = below or _has_root(v)
    needed, stack = set(), [j for i in heads for j in deps[i]]
    while stack:
        j = stack.pop()
        if j not in needed:
            needed.add(j)
            stack.extend(deps[j])
    return heads, sorted(needed)
