/* Explicit symplectic splitting methods for a separable H = T(p) + V(q): no
 * Newton iteration, no Hessian. For a separable H, Hamiltonian.parts() is
 * (T, V), so part 1 (HA) is T(p) and part 2 (HB) is V(q):
 *   drift  q += a h dT/dp(p)     (sg_grad(1, ...) puts dT/dp in dp)
 *   kick   p -= b h dV/dq(q)     (sg_grad(2, ...) puts dV/dq in dq)
 * Both are exact flows of their part, so every method is symplectic; for a
 * non-separable H they would be neither accurate nor symplectic, and symgen
 * refuses to compile them (the scheme's declaration: separable_only).
 *
 * A method is its table of drifts and kicks (sg_flow_part, sg_flow_coef,
 * SG_NFLOWS entries, generated from the declaration in symgen/integrators/),
 * executed left to right. Each entry costs one evaluation; nothing is merged
 * at run time, in particular not the last drift of a step with the first
 * drift of the next one (FSAL), so the evaluations per step are the number
 * of entries: the declaration's cost. */
#ifndef SG_EXPLICIT_H
#define SG_EXPLICIT_H

enum { SG_DRIFT = 1, SG_KICK = 2 };   /* = the part whose flow the entry applies */

#define SG_MEM 1
#define SG_MEM_KEEP 0
#define SG_MEM_NKEEP 0
#define SG_NL 1
#define SG_LANES 1   /* sg_lanes_step exists */

SG_ALWAYS void sg_split_lanes(const int W, double *q, double *p, const double *parl, const double *h,
                              const int *run, sg_counters *c)
{
    enum { D = SG_DIM };
    double dq[D * SG_W], dp[D * SG_W];
    for (int s = 0; s < SG_NFLOWS; s++) {
        const double a = sg_flow_coef[s];
        sg_grad_lanes(sg_flow_part[s], W, q, p, parl, dq, dp);
        if (sg_flow_part[s] == SG_DRIFT) {
            for (int i = 0; i < D; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) q[i * W + l] += (a * h[l]) * dp[i * W + l];
        } else {
            for (int i = 0; i < D; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) p[i * W + l] -= (a * h[l]) * dq[i * W + l];
        }
    }
    for (int l = 0; l < W; l++)
        if (run[l]) c[l].grad += SG_NFLOWS;
}

static inline int sg_explicit_step(double *q, double *p, const double *par, double h, sg_counters *c)
{
    int run = 1;
    sg_split_lanes(1, q, p, par, &h, &run, c);
    return SG_OK;
}

#endif
