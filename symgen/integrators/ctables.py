"""The C tables of a scheme, written from its declaration into the kernel's
generated header (after the Hamiltonian): the SG_FAMILY_* macro that selects
the integrator in templates/sg_scheme.h and the coefficients, each a double
literal of 17 significant digits (the nearest double to the declared value)."""

from __future__ import annotations

from symgen.integrators.scheme import Scheme, value


def _d(v) -> str:
    """The double nearest to the declared value v, printed exactly."""
    import mpmath  # only when a kernel's source is assembled: not for a kernel from a manifest

    with mpmath.workdps(60):
        return repr(float(value(v)))


def _lo(v) -> str:
    """v minus its nearest double, to 17 digits: the lo part of a double-double."""
    import mpmath

    with mpmath.workdps(60):
        x = value(v)
        return repr(float(x - mpmath.mpf(float(x))))


def _array(name, values):
    return f"static const double {name}[{len(values)}] = {{{', '.join(_d(v) for v in values)}}};"


def _matrix(name, rows, n):
    body = ", ".join("{" + ", ".join(_d(v) for v in (list(r) + ["0"] * (n - len(r)))) + "}" for r in rows)
    return f"static const double {name}[{len(rows)}][{n}] = {{{body}}};"


def _loarray(name, values):
    return f"static const double {name}[{len(values)}] = {{{', '.join(_lo(v) for v in values)}}};"


def _lomatrix(name, rows, n):
    body = ", ".join("{" + ", ".join(_lo(v) for v in r) + "}" for r in rows)
    return f"static const double {name}[{len(rows)}][{n}] = {{{body}}};"


def c_tables(s: Scheme) -> str:
    co = s.coefficients
    out = [f"/* scheme {s.name} ({s.family}): tables generated from symgen/integrators/ */"]
    if s.family == "gauss":
        n = len(co["c"])
        out += [
            "#define SG_FAMILY_GAUSS 1",
            f"#define SG_GAUSS_S {n}",
            _matrix("sg_gl_a", co["a"], n),
            _array("sg_gl_b", co["b"]),
            _array("sg_gl_c", co["c"]),
            _lomatrix("sg_gl_alo", co["a"], n),
            _loarray("sg_gl_blo", co["b"]),
            _matrix("sg_gl_e", co["e"], n),
        ]
    elif s.family == "split":
        flows = co["flows"]
        out += [
            "#define SG_FAMILY_SPLIT 1",
            f"#define SG_NFLOWS {len(flows)}",
            f"static const int sg_flow_part[{len(flows)}] = {{{', '.join(str(p) for p, _ in flows)}}};",
            _array("sg_flow_coef", [c for _, c in flows]),
        ]
    elif s.family == "erk":
        n = len(co["b"])
        out += [
            "#define SG_FAMILY_ERK 1",
            f"#define SG_ERK_S {n}",
            _matrix("sg_erk_a", co["a"], n),
            _array("sg_erk_b", co["b"]),
        ]
    elif s.family == "compose":
        base, gam = co["base"], co["gamma"]
        out += [
            "#define SG_FAMILY_COMPOSE 1",
            f"#define SG_NBASE {len(base)}",
            f"#define SG_NGAMMA {len(gam)}",
            f"static const int sg_base_adjoint[{len(base)}] = {{{', '.join(str(a) for a, _, _ in base)}}};",
            f"static const int sg_base_part[{len(base)}] = {{{', '.join(str(p) for _, p, _ in base)}}};",
            _array("sg_base_frac", [f for _, _, f in base]),
            _array("sg_gamma", gam),
        ]
    return "\n".join(out) + "\n"
