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

/* Scheme memory: the compensation terms of the state update (Kahan
 * summation, entry i of q at i, of p at SG_DIM + i). A step adds ~2 SG_NFLOWS
 * small increments to q and p; summed plainly, their round-off (~1e-16 of |q|
 * each) grew like the number of flows and set the error floor of the order-6
 * to order-10 methods on long runs (1.1e-12 relative for the outer solar
 * system over 2e5 days at any step); compensated, it is round-off once. */
#define SG_MEM (2 * SG_DIM)
#define SG_MEM_KEEP 0
#define SG_MEM_NKEEP (2 * SG_DIM)
#define SG_NL 1
#define SG_LANES 1   /* sg_lanes_step exists */

/* x += d with the compensation term e of x (Kahan: e holds what x lost) */
static inline void sg_kahan_add(double *x, double *e, double d)
{
    const double y = d - *e, t = *x + y;
    *e = (t - *x) - y;
    *x = t;
}

SG_ALWAYS void sg_split_lanes(const int W, double *q, double *p, const double *parl, const double *h,
                              double *mem, const int *run, sg_counters *c)
{
    enum { D = SG_DIM };
    double dq[D * SG_W], dp[D * SG_W];
    double *eq = mem, *ep = mem + D * W;
    for (int s = 0; s < SG_NFLOWS; s++) {
        const double a = sg_flow_coef[s];
        sg_grad_lanes(sg_flow_part[s], W, q, p, parl, dq, dp);
        if (sg_flow_part[s] == SG_DRIFT) {
            for (int i = 0; i < D; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) sg_kahan_add(&q[i * W + l], &eq[i * W + l], (a * h[l]) * dp[i * W + l]);
        } else {
            for (int i = 0; i < D; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) sg_kahan_add(&p[i * W + l], &ep[i * W + l], -(a * h[l]) * dq[i * W + l]);
        }
    }
    for (int l = 0; l < W; l++)
        if (run[l]) c[l].grad += SG_NFLOWS;
}

#endif
