/* Splitting and composition schemes built from semi-implicit Euler substeps.
 * A substep applies sg_euler_p (adjoint = 0) or its adjoint sg_euler_q
 * (adjoint = 1) to part 1 (HA) or 2 (HB) with a fraction of the step.
 * The scheme is a base sequence repeated for each outer coefficient gamma. */
#ifndef SG_COMPOSE_H
#define SG_COMPOSE_H

/* The tables (generated from the declaration in symgen/integrators/):
 * SG_NBASE substeps sg_base_adjoint, sg_base_part, sg_base_frac, repeated for
 * each of the SG_NGAMMA outer coefficients sg_gamma. */
#define SG_MEM 1
#define SG_MEM_KEEP 0
#define SG_MEM_NKEEP 0

static inline int sg_compose_step(double *q, double *p, const double *par, double h,
                                  const sg_options *o, sg_counters *c)
{
    for (int g = 0; g < SG_NGAMMA; g++)
        for (int s = 0; s < SG_NBASE; s++) {
            const double hs = h * sg_gamma[g] * sg_base_frac[s];
            int st = sg_base_adjoint[s]
                ? sg_euler_q(sg_base_part[s], q, p, par, hs, o, c)
                : sg_euler_p(sg_base_part[s], q, p, par, hs, o, c);
            if (st != SG_OK) return st;
        }
    return SG_OK;
}

#endif
