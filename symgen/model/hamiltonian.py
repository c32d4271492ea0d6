"""The Hamiltonian object: validation of the user's sympy expression and the
structure analysis that decides what code has to be generated."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from symgen.errors import ExpressionTooLargeError, HamiltonianError, InputError
from symgen.model import structure as _structure
from symgen.model.structure import Structure
from symgen.model.validate import check_constants as _free_of_complex  # noqa: F401  (scene files)
from symgen.model.validate import scan


def _as_symbol_list(items, what):
    if isinstance(items, sp.Symbol):
        items = [items]
    try:
        items = list(items)
    except TypeError:
        raise HamiltonianError(f"{what} must be a list of sympy Symbols, got {type(items).__name__}") from None
    for s in items:
        if not isinstance(s, sp.Symbol):
            raise HamiltonianError(
                f"{what} must contain sympy Symbols only; {s!r} is a {type(s).__name__}. "
                "Create them with sympy.symbols(...)"
            )
    return items


# Operations of H written out as a tree above which Hamiltonian() refuses it: every
# pass over H is linear in its distinct subexpressions, but sympy's own steps
# (differentiation, printing) grow with the tree. What code generation accepts is
# bounded separately, by symgen.codegen.budget.
MAX_OPS = 2_000_000


def _check_size(info, what):
    if info.operations > MAX_OPS:
        raise ExpressionTooLargeError(
            f"{what} has {info.operations} operations, more than the limit of {MAX_OPS}; "
            "Simplify H, introduce parameters for repeated sub-terms, "
            "or raise symgen.model.hamiltonian.MAX_OPS"
        )


def _as_expr(e, what):
    """A sympy expression given as one (or a Python number); text is refused, never
    passed to sympify (which evaluates it as Python)."""
    if isinstance(e, (bool, str, bytes)) or not isinstance(e, (int, float, sp.Expr)):
        raise HamiltonianError(
            f"{what} must be a sympy expression built from the Hamiltonian's symbols, got {type(e).__name__} {e!r:.60}"
        )
    return sp.sympify(e, strict=True)


class Hamiltonian:
    """H(q, p; params) given as a sympy expression.

    q, p     lists of sympy Symbols of equal length (the degrees of freedom)
    params   {Symbol or name: default value}; runtime arguments of the kernel
    split    optional [HA, HB] with HA + HB == H, used by the splitting schemes
             (s2, s4, s4-9, s2-sym, s4-sym); default: see `default_split`.
    """

    def __init__(
        self,
        expr: sp.Expr | float,
        q: Sequence[sp.Symbol],
        p: Sequence[sp.Symbol],
        params: Mapping[sp.Symbol | str, float] | None = None,
        split: Sequence[sp.Expr] | None = None,
        name: str = "H",
    ) -> None:
        if isinstance(expr, (int, float)):
            expr = sp.sympify(expr)
        if not isinstance(expr, sp.Basic) or not isinstance(expr, sp.Expr):
            raise HamiltonianError(
                f"H must be a sympy expression, got {type(expr).__name__}; "
                "build it from sympy Symbols (e.g. sympy.symbols('q p'))"
            )
        if isinstance(expr, (sp.MatrixBase,)) or getattr(expr, "is_Relational", False):
            raise HamiltonianError("H must be a scalar sympy expression")
        self.q = tuple(_as_symbol_list(q, "q"))
        self.p = tuple(_as_symbol_list(p, "p"))
        if len(self.q) == 0:
            raise HamiltonianError("q is empty: a Hamiltonian needs at least one degree of freedom")
        if len(self.q) != len(self.p):
            raise HamiltonianError(
                f"q has {len(self.q)} coordinates but p has {len(self.p)} momenta; "
                "give exactly one momentum per coordinate"
            )
        allvars = self.q + self.p
        if len(set(allvars)) != len(allvars):
            dup = sorted({str(s) for s in allvars if allvars.count(s) > 1})
            raise HamiltonianError(f"symbols appear more than once in q and p: {', '.join(dup)}")
        names = [str(s) for s in allvars]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise HamiltonianError(
                f"different symbols share the name {', '.join(dup)} in q and p (e.g. with different "
                "assumptions); give every coordinate and momentum its own name"
            )
        self.params = self._check_params(params or {})
        self.dim = len(self.q)
        # one linear pass: constants, functions, size (before anything that can be slow)
        self.scan = scan(expr, "H")
        _check_size(self.scan, "H")
        self.expr = expr
        self._check_free_symbols(self.scan.symbols, "H")
        self.name = str(name)
        self.split = self._check_split(split)
        self._structure = None

    # --- validation -----------------------------------------------------------
    def _check_params(self, params):
        if not isinstance(params, dict):
            raise HamiltonianError("params must be a dict {Symbol: value}")
        out = {}
        taken = set(self.q + self.p)
        taken_names = {str(s) for s in taken}
        for k, v in params.items():
            if isinstance(k, str) and not k.isidentifier():
                raise HamiltonianError(
                    f"parameter name {k!r} is not an identifier; use a sympy Symbol or a name such as 'omega' or 'r_g'"
                )
            sym = sp.Symbol(k) if isinstance(k, str) else k
            if not isinstance(sym, sp.Symbol):
                raise HamiltonianError(f"parameter key {k!r} is not a sympy Symbol or a name")
            if sym in taken or str(sym) in taken_names:
                raise HamiltonianError(f"parameter {sym} is also a coordinate or momentum; rename one of them")
            if str(sym) in {str(s) for s in out}:
                raise HamiltonianError(f"parameter {sym} is given twice")
            try:
                val = float(v)
            except (TypeError, ValueError):
                raise HamiltonianError(f"parameter {sym} has non-numeric value {v!r}") from None
            if val != val or val in (float("inf"), float("-inf")):
                raise HamiltonianError(f"parameter {sym} has non-finite value {v!r}")
            out[sym] = val
        return out

    def _check_free_symbols(self, symbols, what):
        known = set(self.q) | set(self.p) | set(self.params)
        unknown = set(symbols) - known
        if unknown:
            names = ", ".join(sorted(str(s) for s in unknown))
            raise HamiltonianError(
                f"{what} has free symbols {names} that are neither in q, p nor params; "
                "declare them as params={symbol: value} or substitute numbers"
            )

    def _check_split(self, split):
        if split is None:
            return None
        try:
            ha, hb = split
        except (TypeError, ValueError):
            raise HamiltonianError("split must be a pair [HA, HB]") from None
        ha, hb = _as_expr(ha, "split HA"), _as_expr(hb, "split HB")
        for part, nm in ((ha, "split HA"), (hb, "split HB")):
            if not isinstance(part, sp.Expr):
                raise HamiltonianError(f"{nm} must be a sympy expression, got {type(part).__name__}")
            info = scan(part, nm)
            _check_size(info, nm)
            self._check_free_symbols(info.symbols, nm)
        where = _structure.nonzero_witness(ha + hb - self.expr, self.q + self.p, self.params)
        if where is not None:
            raise HamiltonianError(f"split parts do not add up to H: HA + HB - H is not zero {where}")
        return (ha, hb)

    # --- structure ------------------------------------------------------------
    @property
    def structure(self) -> Structure:
        """What the code generator may exploit (separable? cyclic coordinates?),
        decided in bounded time on first use (symgen.model.structure)."""
        if self._structure is None:
            self._structure = _structure.analyse(self.expr, self.q, self.p, self.params, self.scan.symbols)
        return self._structure

    def parts(self) -> tuple[sp.Expr, sp.Expr]:
        """(HA, HB) used by the splitting schemes.

        Default split: if H = T(p) + V(q), HA = T and HB = V (then s2 is
        Stormer-Verlet). Otherwise the additive terms of H (after distributing
        constant factors, and expanded where symgen.model.structure allows it)
        are grouped by the momentum they contain first: HA holds the terms with
        p[0] (the paper's splitting "in momentum components"), HB the rest; if
        that leaves HB empty, H is split as (H/2, H/2)."""
        if self.split is not None:
            return self.split
        st = self.structure
        if st.separable and st.kinetic != 0 and st.potential != 0:
            return (st.kinetic, st.potential)
        terms = _structure.terms_of(self.expr, frozenset(self.q + self.p))
        if self.expr.is_polynomial(*self.p) and _structure.expansion_terms(self.expr) <= _structure.EXPAND_TERMS:
            terms = sp.Add.make_args(sp.expand(self.expr))
        ha = [t for t in terms if t.has(self.p[0])]
        hb = [t for t in terms if not t.has(self.p[0])]
        if ha and hb:
            return (sp.Add(*ha), sp.Add(*hb))
        return (self.expr / 2, self.expr / 2)

    def with_params_folded(self) -> Hamiltonian:
        """The same H with its parameters replaced by their values (constants in C)."""
        sub = {s: sp.Float(v, 17) for s, v in self.params.items()}
        split = None if self.split is None else [e.xreplace(sub) for e in self.split]
        return Hamiltonian(self.expr.xreplace(sub), self.q, self.p, split=split, name=self.name)

    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.params)

    def param_vector(self, overrides: Mapping[sp.Symbol | str, float] | None = None) -> list[float]:
        """Parameter values in declaration order, with overrides by Symbol or name."""
        vals = dict(self.params)
        if overrides is not None and not isinstance(overrides, dict):
            raise InputError(f"params must be a dict {{name or Symbol: value}}, got {type(overrides).__name__}")
        # names only when overridden: printing every symbol cost 0.1 ms per integrate call
        by_name = {str(s): s for s in self.params} if overrides else {}
        for k, v in (overrides or {}).items():
            sym = by_name.get(k) if isinstance(k, str) else k
            if sym not in vals:
                known = ", ".join(str(s) for s in self.params) or "none"
                raise InputError(f"unknown parameter {k!r}; this Hamiltonian has: {known}")
            if isinstance(v, (str, bytes, complex)):
                raise InputError(f"parameter {k} must be a real number, got {v!r}")
            try:
                vals[sym] = float(v)
            except (TypeError, ValueError):
                raise InputError(f"parameter {k} must be a real number, got {v!r}") from None
            if vals[sym] != vals[sym] or abs(vals[sym]) == float("inf"):
                raise InputError(f"parameter {k} has non-finite value {v!r}; give a finite number")
        return [vals[s] for s in self.params]

    def __repr__(self):
        return f"Hamiltonian({self.expr}, dim={self.dim}, params={ {str(k): v for k, v in self.params.items()} })"


def reduce_cyclic(ham, momenta, keep_name=True):
    """Drop cyclic coordinates: their momenta are constants of motion, so they
    become parameters with the given values {index: value}, and the coordinates
    (which nothing else depends on) are not integrated. Returns (reduced
    Hamiltonian, kept indices)."""
    for i in momenta:
        if i not in ham.structure.cyclic:
            raise HamiltonianError(f"coordinate {ham.q[i]} is not cyclic: H depends on it")
    keep = [i for i in range(ham.dim) if i not in momenta]
    params = dict(ham.params)
    params.update({ham.p[i]: float(v) for i, v in momenta.items()})
    split = ham.split
    return Hamiltonian(
        ham.expr,
        [ham.q[i] for i in keep],
        [ham.p[i] for i in keep],
        params=params,
        split=split,
        name=ham.name if keep_name else ham.name + "_reduced",
    ), keep
