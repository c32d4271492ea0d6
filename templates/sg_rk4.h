/* Classical Runge-Kutta of order 4: the non-symplectic reference (paper Fig. 2). */
#ifndef SG_RK4_H
#define SG_RK4_H

#define SG_MEM 1

static inline void sg_rk4_rhs(sg_counters *c, const double *q, const double *p, const double *par,
                              double *kq, double *kp)
{
    double dq[SG_DIM], dp[SG_DIM];
    sg_eval_grad(c, 0, q, p, par, dq, dp);
    for (int i = 0; i < SG_DIM; i++) { kq[i] = dp[i]; kp[i] = -dq[i]; }
}

static inline int sg_rk4_step(double *q, double *p, const double *par, double h, sg_counters *c)
{
    enum { D = SG_DIM };
    double kq[4][D], kp[4][D], qs[D], ps[D];
    static const double a[3] = {0.5, 0.5, 1.0};
    sg_rk4_rhs(c, q, p, par, kq[0], kp[0]);
    for (int s = 1; s < 4; s++) {
        for (int i = 0; i < D; i++) { qs[i] = q[i] + a[s - 1] * h * kq[s - 1][i]; ps[i] = p[i] + a[s - 1] * h * kp[s - 1][i]; }
        sg_rk4_rhs(c, qs, ps, par, kq[s], kp[s]);
    }
    for (int i = 0; i < D; i++) {
        q[i] += h / 6 * (kq[0][i] + 2 * kq[1][i] + 2 * kq[2][i] + kq[3][i]);
        p[i] += h / 6 * (kp[0][i] + 2 * kp[1][i] + 2 * kp[2][i] + kp[3][i]);
    }
    return SG_OK;
}

#endif
