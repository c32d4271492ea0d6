/* Explicit Runge-Kutta methods (the classical rk4: the non-symplectic
 * reference of the paper's Fig. 2), on W lanes at once. The tableau
 * (SG_ERK_S stages, sg_erk_a strictly lower triangular, sg_erk_b) is
 * generated from the scheme's declaration in symgen/integrators/. */
#ifndef SG_RK4_H
#define SG_RK4_H

#define SG_MEM 1
#define SG_MEM_KEEP 0
#define SG_MEM_NKEEP 0
#define SG_NL 1
#define SG_LANES 1   /* sg_lanes_step exists */

SG_ALWAYS void sg_erk_lanes(const int W, double *q, double *p, const double *parl, const double *h,
                            double *mem, const int *run, sg_counters *c)
{
    (void)mem;
    enum { D = SG_DIM, S = SG_ERK_S };
    double kq[S][D * SG_W], kp[S][D * SG_W], qs[D * SG_W], ps[D * SG_W];
    for (int s = 0; s < S; s++) {
        for (int i = 0; i < D; i++)
#pragma omp simd
            for (int l = 0; l < W; l++) {
                double aq = 0.0, ap = 0.0;
                for (int j = 0; j < s; j++) {
                    aq += sg_erk_a[s][j] * kq[j][i * W + l];
                    ap += sg_erk_a[s][j] * kp[j][i * W + l];
                }
                qs[i * W + l] = q[i * W + l] + h[l] * aq;
                ps[i * W + l] = p[i * W + l] + h[l] * ap;
            }
        sg_grad_lanes(0, W, qs, ps, parl, kp[s], kq[s]);   /* kq = dH/dp, kp = dH/dq (sign below) */
        for (int i = 0; i < D; i++)
#pragma omp simd
            for (int l = 0; l < W; l++) kp[s][i * W + l] = -kp[s][i * W + l];
    }
    for (int i = 0; i < D; i++)
#pragma omp simd
        for (int l = 0; l < W; l++) {
            double bq = 0.0, bp = 0.0;
            for (int s = 0; s < S; s++) { bq += sg_erk_b[s] * kq[s][i * W + l]; bp += sg_erk_b[s] * kp[s][i * W + l]; }
            q[i * W + l] += h[l] * bq;
            p[i * W + l] += h[l] * bp;
        }
    for (int l = 0; l < W; l++)
        if (run[l]) c[l].grad += S;
}

#endif
