"""How much straight-line code symgen generates before refusing.

The cost of code generation grows with the operations that are printed
unrolled: sympy differentiates, shares subexpressions (sympy.cse) and prints
every one of them, and the C compiler then optimises one long function. What
symgen can print as loops (families of repeated terms, symgen.codegen.repeated)
costs its template once, not once per term. MAX_UNROLLED_OPS bounds the rest,
in operations of H written out as a tree (sympy.count_ops-like, counted over
distinct subexpressions so that the count itself is fast); the figures it was
chosen from are in docs/codegen.md."""

from __future__ import annotations

from symgen.errors import ExpressionTooLargeError

MAX_UNROLLED_OPS = 20000


def check(ops: int, what: str = "H") -> None:
    """Refuse code generation for `ops` unrolled operations above the budget."""
    if ops > MAX_UNROLLED_OPS:
        raise ExpressionTooLargeError(
            f"{what} has {ops} operations to print unrolled, more than the code-generation budget "
            f"of {MAX_UNROLLED_OPS} (symgen.codegen.budget.MAX_UNROLLED_OPS); compiling it would take "
            "minutes. Simplify H, introduce parameters for repeated sub-terms, write repeated terms "
            "with one shape (they are then generated as loops), or raise the budget"
        )
