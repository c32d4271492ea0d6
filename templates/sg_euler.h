/* Semi-implicit (symplectic) Euler, paper eq. 3, and its adjoint, for one part
 * of H. Both lines of eq. 3 are solved together by Newton's method: the p line
 * is implicit, the q line is linear in the new q and is updated by the same
 * linearisation, so one iteration costs one gradient and one Hessian. */
#ifndef SG_EULER_H
#define SG_EULER_H

/* p' = p - h dH/dq(q, p'),  q' = q + h dH/dp(q, p')   (implicit in p) */
static inline int sg_euler_p(int part, double *q, double *p, const double *par, double h,
                             const sg_options *o, sg_counters *c)
{
    enum { D = SG_DIM };
    double x[D], qn[D], r[D], dq[D], dp[D], hqq[D * D], hqp[D * D], hpp[D * D], jac[D * D];
    memcpy(x, p, sizeof x);
    double prev = INFINITY;
    for (int it = 1;; it++) {
        sg_eval_grad(c, part, q, x, par, dq, dp);
        sg_eval_hess(c, part, q, x, par, hqq, hqp, hpp);
        c->newton++;
        for (int i = 0; i < D; i++) {
            r[i] = -(x[i] - p[i] + h * dq[i]);
            for (int j = 0; j < D; j++) jac[i * D + j] = (i == j) + h * hqp[i * D + j];
        }
        if (!sg_lu_solve(D, jac, r)) return SG_NEWTON_FAILED;
        for (int i = 0; i < D; i++) {
            double s = dp[i];
            for (int j = 0; j < D; j++) s += hpp[i * D + j] * r[j];
            qn[i] = q[i] + h * s;
            x[i] += r[i];
        }
        double nrm = sg_scaled_norm(r, x, D);
        int v = sg_newton_verdict(o, it, nrm, prev);
        if (v < 0) return sg_verdict_status(v);
        if (v > 0) break;
        prev = nrm;
    }
    memcpy(p, x, sizeof x);
    memcpy(q, qn, sizeof qn);
    return SG_OK;
}

/* The adjoint: q' = q + h dH/dp(q', p),  p' = p - h dH/dq(q', p)   (implicit in q) */
static inline int sg_euler_q(int part, double *q, double *p, const double *par, double h,
                             const sg_options *o, sg_counters *c)
{
    enum { D = SG_DIM };
    double y[D], pn[D], r[D], dq[D], dp[D], hqq[D * D], hqp[D * D], hpp[D * D], jac[D * D];
    memcpy(y, q, sizeof y);
    double prev = INFINITY;
    for (int it = 1;; it++) {
        sg_eval_grad(c, part, y, p, par, dq, dp);
        sg_eval_hess(c, part, y, p, par, hqq, hqp, hpp);
        c->newton++;
        for (int i = 0; i < D; i++) {
            r[i] = -(y[i] - q[i] - h * dp[i]);
            /* d(dH/dp_i)/dq_j = hqp[j][i] */
            for (int j = 0; j < D; j++) jac[i * D + j] = (i == j) - h * hqp[j * D + i];
        }
        if (!sg_lu_solve(D, jac, r)) return SG_NEWTON_FAILED;
        for (int i = 0; i < D; i++) {
            double s = dq[i];
            for (int j = 0; j < D; j++) s += hqq[i * D + j] * r[j];
            pn[i] = p[i] - h * s;
            y[i] += r[i];
        }
        double nrm = sg_scaled_norm(r, y, D);
        int v = sg_newton_verdict(o, it, nrm, prev);
        if (v < 0) return sg_verdict_status(v);
        if (v > 0) break;
        prev = nrm;
    }
    memcpy(q, y, sizeof y);
    memcpy(p, pn, sizeof pn);
    return SG_OK;
}

#endif
