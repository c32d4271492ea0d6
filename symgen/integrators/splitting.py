"""Explicit symplectic splitting methods for a separable H = T(p) + V(q): a
table of drifts (part 1, q += a h dT/dp) and kicks (part 2, p -= b h dV/dq),
executed left to right. Coefficients in closed form or as published, the
entries fixed by consistency computed from them, all to 50 digits."""

from __future__ import annotations

import mpmath

from symgen.integrators.scheme import Scheme

DRIFT, KICK = 1, 2
DIGITS = 50


def _fmt(v):
    return mpmath.nstr(v, DIGITS, min_fixed=-1, max_fixed=1)


def _sv_composition(g):
    """prod_i V(g_i h), V(g h) = D(g h/2) K(g h) D(g h/2) (Stormer-Verlet),
    written as its drifts and kicks: drifts (g_i + g_{i+1})/2 between the
    kicks g_i (Yoshida's 1990 c_i, d_i form)."""
    flows = [(DRIFT, g[0] / 2)]
    for i, gi in enumerate(g):
        flows.append((KICK, gi))
        flows.append((DRIFT, (gi + (g[i + 1] if i + 1 < len(g) else 0)) / 2))
    return flows


def _symmetric(half):
    """g_1..g_m and the middle one from consistency: g_1..g_m, g_mid, g_m..g_1."""
    mid = 1 - 2 * sum(half)
    return list(half) + [mid] + list(reversed(half))


def _scheme(name, order, flows, description, citation):
    flows = [(part, _fmt(c)) for part, c in flows]
    n = len(flows)
    kicks = sum(1 for part, _ in flows if part == KICK)
    return Scheme(
        name=name,
        family="split",
        order=order,
        order_separable=order,
        stages=kicks,
        symplectic=True,
        description=description,
        citation=citation,
        coefficients={"flows": flows},
        cost=lambda _n, n=n: n,
        cost_formula=str(n),
        parts=(0, 1, 2),
        separable_only=True,
    )


with mpmath.workdps(DIGITS + 10):
    mp = mpmath.mpf
    _cbrt2 = mpmath.cbrt(2)
    _w1 = 1 / (2 - _cbrt2)
    _w0 = -_cbrt2 / (2 - _cbrt2)
    # Blanes & Moan S6, digits as published (a4, b3 by consistency)
    _a = [mp("0.0792036964311957"), mp("0.353172906049774"), mp("-0.0420650803577195")]
    _b = [mp("0.209515106613362"), mp("-0.143851773179818")]
    _a4, _b3 = 1 - 2 * sum(_a), mp(1) / 2 - sum(_b)
    _bm4 = [
        (DRIFT, _a[0]),
        (KICK, _b[0]),
        (DRIFT, _a[1]),
        (KICK, _b[1]),
        (DRIFT, _a[2]),
        (KICK, _b3),
        (DRIFT, _a4),
        (KICK, _b3),
        (DRIFT, _a[2]),
        (KICK, _b[1]),
        (DRIFT, _a[1]),
        (KICK, _b[0]),
        (DRIFT, _a[0]),
    ]
    # Sofroniou & Spaletta's gamma_1..gamma_17 as printed (gamma_18, the middle one, by consistency)
    _SS10 = [
        "0.078795722521686419263907679337684",
        "0.31309610341510852776481247192647",
        "0.027918383235078066109520273275299",
        "-0.22959284159390709415121339679655",
        "0.13096206107716486317465685927961",
        "-0.26973340565451071434460973222411",
        "0.074973343155891435666137105641410",
        "0.11199342399981020488957508073640",
        "0.36613344954622675119314812353150",
        "-0.39910563013603589787862981058340",
        "0.10308739852747107731580277001372",
        "0.41143087395589023782070411897608",
        "-0.0048663605831352617621956593099771",
        "-0.39203335370863990644808193642610",
        "0.051942502962449647037182904015976",
        "0.050665090759924496335874344156866",
        "0.049674370639729879054568800279461",
    ]
    SCHEMES = [
        _scheme(
            "sv",
            2,
            [(DRIFT, mp(1) / 2), (KICK, mp(1)), (DRIFT, mp(1) / 2)],
            "Stormer-Verlet (leapfrog) drift-kick-drift; explicit, needs H = T(p) + V(q)",
            "Leimkuhler & Reich, Simulating Hamiltonian Dynamics (2004), eq. (6.3)",
        ),
        _scheme(
            "yoshida4",
            4,
            _sv_composition([_w1, _w0, _w1]),
            "Forest-Ruth/Yoshida (1990) triple jump of Stormer-Verlet; explicit, needs H = T(p) + V(q)",
            "Forest & Ruth, Physica D 43 (1990) 105; Yoshida, Phys. Lett. A 150 (1990) 262: "
            "w1 = 1/(2 - 2^(1/3)), w0 = -2^(1/3)/(2 - 2^(1/3))",
        ),
        _scheme(
            "bm4",
            4,
            _bm4,
            "Blanes-Moan (2002) 6-stage order-4 PRK S6; explicit, needs H = T(p) + V(q)",
            "Blanes & Moan, J. Comput. Appl. Math. 142 (2002) 313-330, method S6 "
            "(also Leimkuhler & Reich (2004), Table 6.1)",
        ),
        # w3, w2, w1 of Yoshida's Table 1 solution A, w0 by consistency
        _scheme(
            "yoshida6",
            6,
            _sv_composition(
                _symmetric(
                    [
                        mp("0.78451361047755726381949763"),
                        mp("0.23557321335935813368479318"),
                        mp("-1.17767998417887100694641568"),
                    ]
                )
            ),
            "Yoshida (1990) 7-stage order-6 solution A over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
            "Yoshida, Phys. Lett. A 150 (1990) 262-268, Table 1, solution A; digits of Hairer, Lubich "
            "& Wanner (2006), Sec. V.3.2",
        ),
        _scheme(
            "kl6",
            6,
            _sv_composition(
                _symmetric(
                    [
                        mp("0.39216144400731413927925056"),
                        mp("0.33259913678935943859974864"),
                        mp("-0.70624617255763935980996482"),
                        mp("0.08221359629355080023149045"),
                    ]
                )
            ),
            "Kahan-Li (1997) s9odr6a, 9-stage order 6 over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
            "Kahan & Li, Math. Comp. 66 (1997) 1089-1099, s9odr6a; digits of Hairer, Lubich & Wanner "
            "(2006), Sec. V.3.2, eq. (3.12)",
        ),
        _scheme(
            "kl8",
            8,
            _sv_composition(
                _symmetric(
                    [
                        mp("0.13020248308889008087881763"),
                        mp("0.56116298177510838456196441"),
                        mp("-0.38947496264484728640807860"),
                        mp("0.15884190655515560089621075"),
                        mp("-0.39590389413323757733623154"),
                        mp("0.18453964097831570709183254"),
                        mp("0.25837438768632204729397911"),
                        mp("0.29501172360931029887096624"),
                    ]
                )
            ),
            "Kahan-Li (1997) s17odr8a, 17-stage order 8 over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
            "Kahan & Li, Math. Comp. 66 (1997) 1089-1099, s17odr8a; Hairer, Lubich & Wanner (2006), "
            "Sec. V.3.2, eq. (3.14)",
        ),
        _scheme(
            "ss10",
            10,
            _sv_composition(_symmetric([mp(g) for g in _SS10])),
            "Sofroniou-Spaletta (2005) 35-stage order 10 over Stormer-Verlet; explicit, needs H = T(p) + V(q)",
            "Sofroniou & Spaletta, Optim. Methods Softw. 20 (2005) 597-613, eq. (17); Hairer, Lubich & "
            "Wanner (2006), Sec. V.3.2, eq. (3.15)",
        ),
    ]
