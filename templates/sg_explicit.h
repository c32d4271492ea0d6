/* Explicit symplectic splitting methods for a separable H = T(p) + V(q): no
 * Newton iteration, no Hessian. For a separable H, Hamiltonian.parts() is
 * (T, V), so part 1 (HA) is T(p) and part 2 (HB) is V(q):
 *   drift  q += a h dT/dp(p)     (sg_grad(1, ...) puts dT/dp in dp)
 *   kick   p -= b h dV/dq(q)     (sg_grad(2, ...) puts dV/dq in dq)
 * Both are exact flows of their part, so every method below is symplectic;
 * for a non-separable H they would be neither accurate nor symplectic, and
 * symgen refuses to compile them (the scheme's requires_separable).
 *
 * A method is its table of drifts and kicks, executed left to right (the
 * leftmost entry acts first; every table here is symmetric). Each entry whose
 * coefficient is not exactly 0 costs one evaluation (sg_eval_grad: c->grad++);
 * nothing is merged at run time, in particular not the last drift of a step
 * with the first drift of the next one (FSAL), so the evaluations per step
 * are the number of nonzero entries: symgen/integrators/registry.py's cost. */
#ifndef SG_EXPLICIT_H
#define SG_EXPLICIT_H

enum { SG_DRIFT = 1, SG_KICK = 2 };   /* = the part whose flow the entry applies */
typedef struct { int part; double coef; } sg_flow;

#if defined(SG_SCHEME_SV)
/* Stormer-Verlet (leapfrog), drift-kick-drift: the s = 1 composition of
 * Leimkuhler & Reich, Simulating Hamiltonian Dynamics (2004), eq. (6.3), with
 * T and V exchanged (their c0 = c1 = 1/2, d1 = 1). Order 2. On a separable H
 * it is the map of s2 (SA(h/2) SB(h) SA(h/2)) without the Newton solves. */
static const sg_flow sg_flows[] = {{SG_DRIFT, 0.5}, {SG_KICK, 1.0}, {SG_DRIFT, 0.5}};

#elif defined(SG_SCHEME_YOSHIDA4)
/* Triple jump of Stormer-Verlet, order 4: Forest & Ruth, Physica D 43 (1990)
 * 105; Yoshida, Phys. Lett. A 150 (1990) 262, in the drift/kick form
 * c1 = c4 = w1/2, c2 = c3 = (w0 + w1)/2, d1 = d3 = w1, d2 = w0 with the closed
 * form w1 = 1/(2 - 2^(1/3)), w0 = -2^(1/3)/(2 - 2^(1/3)). Digits evaluated
 * from the closed form with mpmath at 40 digits. */
#define SG_Y4_W1 1.3512071919596576340476878089715
#define SG_Y4_W0 -1.7024143839193152680953756179429
#define SG_Y4_C1 0.67560359597982881702384390448573    /*  w1/2        */
#define SG_Y4_C2 -0.17560359597982881702384390448573   /* (w0 + w1)/2  */
static const sg_flow sg_flows[] = {
    {SG_DRIFT, SG_Y4_C1}, {SG_KICK, SG_Y4_W1}, {SG_DRIFT, SG_Y4_C2}, {SG_KICK, SG_Y4_W0},
    {SG_DRIFT, SG_Y4_C2}, {SG_KICK, SG_Y4_W1}, {SG_DRIFT, SG_Y4_C1}};

#elif defined(SG_SCHEME_BM4)
/* Blanes & Moan, "Practical symplectic partitioned Runge-Kutta and
 * Runge-Kutta-Nystrom methods", J. Comput. Appl. Math. 142 (2002) 313-330,
 * the 6-stage order-4 PRK method S6:
 *   e^{a1 h A} e^{b1 h B} e^{a2 h A} e^{b2 h B} e^{a3 h A} e^{b3 h B} e^{a4 h A}
 *   e^{b3 h B} e^{a3 h A} e^{b2 h B} e^{a2 h A} e^{b1 h B} e^{a1 h A},
 *   a1 = 0.0792036964311957, a2 = 0.353172906049774, a3 = -0.0420650803577195,
 *   a4 = 1 - 2 (a1 + a2 + a3), b1 = 0.209515106613362, b2 = -0.143851773179818,
 *   b3 = 1/2 - (b1 + b2)
 * (the same digits in Leimkuhler & Reich (2004), Table 6.1). The method is of
 * order 4 for any A, B; here A = T (drifts) and B = V (kicks). */
#define SG_BM_A1 0.0792036964311957
#define SG_BM_A2 0.353172906049774
#define SG_BM_A3 -0.0420650803577195
#define SG_BM_A4 (1.0 - 2.0 * (SG_BM_A1 + SG_BM_A2 + SG_BM_A3))
#define SG_BM_B1 0.209515106613362
#define SG_BM_B2 -0.143851773179818
#define SG_BM_B3 (0.5 - (SG_BM_B1 + SG_BM_B2))
static const sg_flow sg_flows[] = {
    {SG_DRIFT, SG_BM_A1}, {SG_KICK, SG_BM_B1}, {SG_DRIFT, SG_BM_A2}, {SG_KICK, SG_BM_B2},
    {SG_DRIFT, SG_BM_A3}, {SG_KICK, SG_BM_B3}, {SG_DRIFT, SG_BM_A4}, {SG_KICK, SG_BM_B3},
    {SG_DRIFT, SG_BM_A3}, {SG_KICK, SG_BM_B2}, {SG_DRIFT, SG_BM_A2}, {SG_KICK, SG_BM_B1},
    {SG_DRIFT, SG_BM_A1}};

#elif defined(SG_SCHEME_YOSHIDA6) || defined(SG_SCHEME_KL6)
/* Symmetric compositions of Stormer-Verlet V(g h) = D(g h/2) K(g h) D(g h/2):
 * prod_i V(g_i h) written as its drifts and kicks, drift coefficients
 * (g_i + g_{i+1})/2 between the kicks g_i (Yoshida's 1990 c_i, d_i form). */
#  if defined(SG_SCHEME_YOSHIDA6)
/* Yoshida, "Construction of higher order symplectic integrators", Phys. Lett.
 * A 150 (1990) 262-268, Table 1, 7-stage order-6 solution A, w1..w3 (w0 =
 * 1 - 2 (w1 + w2 + w3)); full digits as given by Hairer, Lubich & Wanner,
 * Geometric Numerical Integration (2006), Sec. V.3.2, and Leimkuhler & Reich
 * (2004), Table 6.2. The composition is V(w3) V(w2) V(w1) V(w0) V(w1) V(w2) V(w3). */
#    define SG_G1 0.78451361047755726381949763     /* Yoshida's w3 */
#    define SG_G2 0.23557321335935813368479318     /* w2 */
#    define SG_G3 -1.17767998417887100694641568    /* w1 */
#    define SG_G4 (1.0 - 2.0 * (SG_G1 + SG_G2 + SG_G3))   /* w0 = 1.31518632068391121888424973 */
static const sg_flow sg_flows[] = {
    {SG_DRIFT, 0.5 * SG_G1},
    {SG_KICK, SG_G1}, {SG_DRIFT, 0.5 * (SG_G1 + SG_G2)},
    {SG_KICK, SG_G2}, {SG_DRIFT, 0.5 * (SG_G2 + SG_G3)},
    {SG_KICK, SG_G3}, {SG_DRIFT, 0.5 * (SG_G3 + SG_G4)},
    {SG_KICK, SG_G4}, {SG_DRIFT, 0.5 * (SG_G4 + SG_G3)},
    {SG_KICK, SG_G3}, {SG_DRIFT, 0.5 * (SG_G3 + SG_G2)},
    {SG_KICK, SG_G2}, {SG_DRIFT, 0.5 * (SG_G2 + SG_G1)},
    {SG_KICK, SG_G1}, {SG_DRIFT, 0.5 * SG_G1}};
#  else
/* Kahan & Li, "Composition constants for raising the orders of unconventional
 * schemes for ordinary differential equations", Math. Comp. 66 (1997)
 * 1089-1099, s9odr6a: 9 stages, order 6, g1..g4 and g5 = 1 - 2 (g1 + ... + g4)
 * (published: 0.79854399093482996339895035); digits as given by Hairer,
 * Lubich & Wanner (2006), Sec. V.3.2, eq. (3.12), and Leimkuhler & Reich
 * (2004), Table 6.2. */
#    define SG_G1 0.39216144400731413927925056
#    define SG_G2 0.33259913678935943859974864
#    define SG_G3 -0.70624617255763935980996482
#    define SG_G4 0.08221359629355080023149045
#    define SG_G5 (1.0 - 2.0 * (SG_G1 + SG_G2 + SG_G3 + SG_G4))
static const sg_flow sg_flows[] = {
    {SG_DRIFT, 0.5 * SG_G1},
    {SG_KICK, SG_G1}, {SG_DRIFT, 0.5 * (SG_G1 + SG_G2)},
    {SG_KICK, SG_G2}, {SG_DRIFT, 0.5 * (SG_G2 + SG_G3)},
    {SG_KICK, SG_G3}, {SG_DRIFT, 0.5 * (SG_G3 + SG_G4)},
    {SG_KICK, SG_G4}, {SG_DRIFT, 0.5 * (SG_G4 + SG_G5)},
    {SG_KICK, SG_G5}, {SG_DRIFT, 0.5 * (SG_G5 + SG_G4)},
    {SG_KICK, SG_G4}, {SG_DRIFT, 0.5 * (SG_G4 + SG_G3)},
    {SG_KICK, SG_G3}, {SG_DRIFT, 0.5 * (SG_G3 + SG_G2)},
    {SG_KICK, SG_G2}, {SG_DRIFT, 0.5 * (SG_G2 + SG_G1)},
    {SG_KICK, SG_G1}, {SG_DRIFT, 0.5 * SG_G1}};
#  endif
#else
#  error "sg_explicit.h: no explicit scheme selected"
#endif

#define SG_MEM 1

static inline int sg_explicit_step(double *q, double *p, const double *par, double h,
                                   sg_counters *c)
{
    enum { D = SG_DIM };
    const int n = (int)(sizeof sg_flows / sizeof sg_flows[0]);
    double dq[D], dp[D];
    for (int s = 0; s < n; s++) {
        const double a = sg_flows[s].coef;
        if (a == 0.0) continue;
        const double ah = a * h;
        sg_eval_grad(c, sg_flows[s].part, q, p, par, dq, dp);
        if (sg_flows[s].part == SG_DRIFT)
            for (int i = 0; i < D; i++) q[i] += ah * dp[i];
        else
            for (int i = 0; i < D; i++) p[i] -= ah * dq[i];
    }
    return SG_OK;
}

#endif
