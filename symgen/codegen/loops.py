"""C of a part's routines when H has families of repeated terms
(symgen.codegen.repeated): straight-line code for the other terms, then one loop
per family over its index table.

The index table of a family is column-major, tab[j][k] = the index (into q, p or
par) of slot j of term k, so that a loop over k loads indices contiguously."""

from __future__ import annotations

import sympy as sp

from symgen.codegen import derivatives


def _table(name, fam):
    """Column j holds slot j's index for every term: the loop loads indices contiguously."""
    cols = ",\n".join("    {" + ", ".join(str(r[j]) for r in fam.rows) + "}" for j in range(len(fam.slots)))
    return f"static const int {name}[{len(fam.slots)}][{len(fam.rows)}] = {{\n{cols}\n}};\n"


def _loads(fam, ref, par_ref, k="k"):
    """Lines loading a family's slots of term k from q, p, par (table column j)."""
    nq, np_ = len(fam.q_slots), len(fam.p_slots)
    out = []
    for j, s in enumerate(fam.slots):
        src = "q" if j < nq else "p" if j < nq + np_ else "par"
        idx = f"tab[{j}][{k}]"
        out.append(f"const double {s} = {ref(src, idx) if src != 'par' else par_ref(idx)};")
    return out


def _grad_outputs(fam, ref):
    nq = len(fam.q_slots)
    outs = []
    for j, s in enumerate(fam.q_slots + fam.p_slots):
        d = derivatives._clean(sp.diff(fam.template, s))
        if d != 0:
            outs.append((ref("dq" if j < nq else "dp", f"tab[{j}][k]"), d))
    return outs


def _hess_outputs(fam, d):
    nq = len(fam.q_slots)
    var = fam.q_slots + fam.p_slots
    outs = []
    grads = [derivatives._clean(sp.diff(fam.template, s)) for s in var]
    for a in range(len(var)):
        for b in range(a, len(var)):
            h = derivatives._clean(sp.diff(grads[a], var[b]))
            if h == 0:
                continue
            ia, ib = f"tab[{a}][k]", f"tab[{b}][k]"
            if a < nq and b < nq:
                lhs = [f"hqq[{ia} * {d} + {ib}]"] + ([f"hqq[{ib} * {d} + {ia}]"] if a != b else [])
            elif a >= nq and b >= nq:
                lhs = [f"hpp[{ia} * {d} + {ib}]"] + ([f"hpp[{ib} * {d} + {ia}]"] if a != b else [])
            else:
                lhs = [f"hqp[{ia} * {d} + {ib}]"]
            outs.append((lhs, h))
    return outs


BLOCK = 64  # terms per block of the scalar loops (the block's results live on the stack)


def _loop(body, table, fam, outputs, ref, indent="    ", lanes=False, par_lanes=False):
    """The family's contributions, accumulated (+=) into the outputs' lvalues.
    outputs: (lvalue or list of lvalues, expr), lvalues written with tab[j][k].

    Scalar code (one point): blocks of BLOCK terms; the terms of a block are
    evaluated in an `omp simd` loop (independent: vectorised across terms) into
    a buffer, then added to their entries one by one (entries shared by terms of
    a block are what stops the first loop from accumulating directly).
    Lane code (nl points, structure of arrays): one term at a time, the `omp
    simd` loop over the lanes; the entries of different lanes are distinct."""
    inner = indent + "        "
    code, flops = body([(f"acc_{n}", e) for n, (_, e) in enumerate(outputs)], indent=inner)
    temps, assign = code[: len(code) - len(outputs)], code[len(code) - len(outputs) :]
    rhs = [line.split(" = ", 1)[1][:-1] for line in assign]
    par_ref = (lambda idx: ref("par", idx)) if lanes and par_lanes else (lambda idx: f"par[{idx}]")
    loads = [inner + x for x in _loads(fam, ref, par_ref)]
    lhss = [lhs if isinstance(lhs, list) else [lhs] for lhs, _ in outputs]
    n_acc = sum(map(len, lhss))
    K, n = len(fam.rows), len(outputs)
    tab = f"{indent}    const int (*tab)[{K}] = {table};\n"
    if lanes:
        acc = [
            f"{inner}{{ const double h_ = {r}; " + " ".join(f"{m} += h_;" for m in ls) + " }"
            if len(ls) > 1
            else f"{inner}{ls[0]} += {r};"
            for ls, r in zip(lhss, rhs)
        ]
        src = (
            f"{indent}{{\n{tab}{indent}    for (int k = 0; k < {K}; k++) {{\n"
            f"#pragma omp simd\n{indent}    for (int l = 0; l < nl; l++) {{\n"
            + "\n".join(loads + temps + acc)
            + f"\n{indent}    }}\n{indent}    }}\n{indent}}}\n"
        )
        return src, K * (flops + n_acc)
    if outputs[0][0] == "return_value":  # H: a sum, reduced in the simd loop
        src = (
            f"{indent}{{\n{tab}{indent}    double s_ = 0.0;\n"
            f"#pragma omp simd reduction(+:s_)\n{indent}    for (int k = 0; k < {K}; k++) {{\n"
            + "\n".join(loads + temps + [f"{inner}s_ += {rhs[0]};"])
            + f"\n{indent}    }}\n{indent}    return_value += s_;\n{indent}}}\n"
        )
        return src, K * (flops + 1) + 1
    blk = min(BLOCK, K)
    store = [f"{inner}buf[{i}][k - k0] = {r};" for i, r in enumerate(rhs)]
    scatter = [f"{inner}" + " ".join(f"{m} += buf[{i}][k - k0];" for m in ls) for i, ls in enumerate(lhss)]
    src = (
        f"{indent}{{\n{tab}{indent}    double buf[{n}][{blk}];\n"
        f"{indent}    for (int k0 = 0; k0 < {K}; k0 += {blk}) {{\n"
        f"{indent}    const int k1 = k0 + {blk} < {K} ? k0 + {blk} : {K};\n"
        f"#pragma omp simd\n{indent}    for (int k = k0; k < k1; k++) {{\n"
        + "\n".join(loads + temps + store)
        + f"\n{indent}    }}\n{indent}    for (int k = k0; k < k1; k++) {{\n"
        + "\n".join(scatter)
        + f"\n{indent}    }}\n{indent}    }}\n{indent}}}\n"
    )
    return src, K * (flops + n_acc)


def _scalar_ref(arr, idx):
    return f"{arr}[{idx}]"


def _lane_ref(arr, idx):
    return f"{arr}[{idx} * nl + l]"


def part_functions(fams, rest, q, p, tag, printer, hessian=True):
    """cprint.part_functions for a part of H = sum(rest) + the families' terms.
    printer: symgen.codegen.cprint's straight-line kit (body, signature, lane
    references). Returns (source, flops dict)."""
    body, SIGNATURE, UNUSED, lane = printer.body, printer.signature, printer.unused, printer.lane
    d = len(q)
    rest_e = sp.Add(*rest)
    tables = [f"sg_fam{tag}_{n}" for n in range(len(fams))]
    out = [
        f"/* part {tag}: {len(rest)} terms unrolled, {len(fams)} families of repeated terms "
        f"({', '.join(str(len(f.rows)) for f in fams)} terms) as loops */"
    ]
    out += [_table(t, f) for t, f in zip(tables, fams)]
    flops = {}

    def function(header, unrolled, outputs, tail="}\n"):
        """A scalar routine: the unrolled rest, then a loop per family; its flops."""
        lines, fl = body(unrolled)
        out.append(header)
        out.extend(lines)
        for t, f in zip(tables, fams):
            src, f2 = _loop(body, t, f, outputs(f), _scalar_ref)
            out.append(src)
            fl += f2
        out.append(tail)
        return fl, lines

    flops["H"], _ = function(
        f"static inline double sg_H_{tag}({SIGNATURE})\n{{\n{UNUSED}\n    double return_value;",
        [("return_value", rest_e)],
        lambda f: [("return_value", f.template)],
        "    return return_value;\n}\n",
    )
    # gradient: rest (nonzero entries), then the families
    dq, dp = derivatives.gradient(rest_e, q, p)
    rest_out = [(f"dq[{i}]", e) for i, e in enumerate(dq) if e != 0] + [
        (f"dp[{i}]", e) for i, e in enumerate(dp) if e != 0
    ]
    flops["grad"], grad_lines = function(
        f"static inline void sg_grad_{tag}({SIGNATURE},\n"
        f"    double *restrict dq, double *restrict dp)\n{{\n{UNUSED}\n"
        f"    for (int i = 0; i < {d}; i++) dq[i] = dp[i] = 0.0;",
        rest_out,
        lambda f: _grad_outputs(f, _scalar_ref),
    )
    # the same at nl points in structure-of-arrays layout (the templates' packets;
    # symgen.codegen.cprint.lanes_dispatcher calls sg_grad_lanes_<tag>)
    src = (
        f"static inline void sg_grad_lanes_{tag}(int nl, {SIGNATURE},\n"
        "    double *restrict dq, double *restrict dp)\n{\n    (void)par;\n"
        f"    for (int i = 0; i < {d} * nl; i++) dq[i] = dp[i] = 0.0;\n"
    )
    if grad_lines:
        src += (
            "#pragma omp simd\n    for (int l = 0; l < nl; l++) {\n"
            + "\n".join("    " + lane(x) for x in grad_lines)
            + "\n    }\n"
        )
    for t, f in zip(tables, fams):
        loop, _ = _loop(body, t, f, _grad_outputs(f, _lane_ref), _lane_ref, lanes=True, par_lanes=printer.par_lanes)
        src += loop
    out.append(src + "}\n")
    if hessian:
        hqq, hqp, hpp = derivatives.hessian_blocks(rest_e, q, p)
        rest_h = []
        for i in range(d):
            for j in range(i, d):
                for blk, name in ((hqq, "hqq"), (hpp, "hpp")):
                    if blk[i][j] != 0:
                        rest_h.append(
                            (
                                [f"{name}[{i * d + j}]", f"{name}[{j * d + i}]"] if i != j else f"{name}[{i * d + j}]",
                                blk[i][j],
                            )
                        )
            for j in range(d):
                if hqp[i][j] != 0:
                    rest_h.append((f"hqp[{i * d + j}]", hqp[i][j]))
        flops["hess"], _ = function(
            f"static inline void sg_hess_{tag}({SIGNATURE},\n"
            f"    double *restrict hqq, double *restrict hqp, double *restrict hpp)\n{{\n{UNUSED}\n"
            f"    for (int i = 0; i < {d * d}; i++) hqq[i] = hqp[i] = hpp[i] = 0.0;",
            rest_h,
            lambda f: _hess_outputs(f, d),
        )
    return "\n".join(out), flops
