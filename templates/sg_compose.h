/* Splitting and composition schemes built from semi-implicit Euler substeps.
 * A substep applies sg_euler_p (adjoint = 0) or its adjoint sg_euler_q
 * (adjoint = 1) to part 1 (HA) or 2 (HB) with a fraction of the step.
 * The scheme is a base sequence repeated for each outer coefficient gamma. */
#ifndef SG_COMPOSE_H
#define SG_COMPOSE_H

typedef struct { int adjoint, part; double frac; } sg_substep;

/* triple jump, paper eq. 7: d1 = 1/(2 - 2^(1/3)), d2 = 1 - 2 d1 */
#define SG_D1 1.35120719195965763404768780897
#define SG_D2 -1.70241438391931526809537561794

#if defined(SG_SCHEME_EULER)
static const sg_substep sg_base[] = {{0, 0, 1.0}};
#elif defined(SG_SCHEME_S2) || defined(SG_SCHEME_S4) || defined(SG_SCHEME_S4_9)
/* paper eq. 5: SA(h/2) SB(h) SA(h/2) */
static const sg_substep sg_base[] = {{0, 1, 0.5}, {0, 2, 1.0}, {0, 1, 0.5}};
#elif defined(SG_SCHEME_S2_SYM) || defined(SG_SCHEME_S4_SYM)
/* Psi*(h/2) Psi(h/2) with Psi = Euler_B o Euler_A and Psi* its adjoint:
 * symmetric, hence of order 2 whatever HA and HB are. */
static const sg_substep sg_base[] = {{0, 1, 0.5}, {0, 2, 0.5}, {1, 2, 0.5}, {1, 1, 0.5}};
#endif

#if defined(SG_SCHEME_S4) || defined(SG_SCHEME_S4_SYM)
static const double sg_gamma[] = {SG_D1, SG_D2, SG_D1};
#elif defined(SG_SCHEME_S4_9)
/* paper eq. 8-9: S2(h/6)^4 S2(-h/3) S2(h/6)^4 */
static const double sg_gamma[] = {1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6, -1.0 / 3,
                                  1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6};
#else
static const double sg_gamma[] = {1.0};
#endif

#define SG_MEM 1

static inline int sg_compose_step(double *q, double *p, const double *par, double h,
                                  const sg_options *o, sg_counters *c)
{
    const int ng = (int)(sizeof sg_gamma / sizeof sg_gamma[0]);
    const int nb = (int)(sizeof sg_base / sizeof sg_base[0]);
    for (int g = 0; g < ng; g++)
        for (int s = 0; s < nb; s++) {
            const double hs = h * sg_gamma[g] * sg_base[s].frac;
            int st = sg_base[s].adjoint
                ? sg_euler_q(sg_base[s].part, q, p, par, hs, o, c)
                : sg_euler_p(sg_base[s].part, q, p, par, hs, o, c);
            if (st != SG_OK) return st;
        }
    return SG_OK;
}

#endif
