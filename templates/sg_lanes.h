/* Structure-of-arrays helpers for packets of W trajectories, one per SIMD
 * lane: component i of lane l is x[i * W + l]. */
#ifndef SG_LANES_H
#define SG_LANES_H

#ifndef SG_HAVE_GRAD_LANES
/* headers without a lane routine (autodiff): gather, call the scalar one, scatter.
 * Parameter k of point l is par[k * nl + l], like q and p. */
static inline void sg_grad_lanes(int part, int nl, const double *q, const double *p, const double *par,
                                 double *dq, double *dp)
{
    for (int l = 0; l < nl; l++) {
        double qs[SG_DIM], ps[SG_DIM], a[SG_DIM], b[SG_DIM], pr[SG_NPAR];
        for (int i = 0; i < SG_DIM; i++) { qs[i] = q[i * nl + l]; ps[i] = p[i * nl + l]; }
        for (int k = 0; k < SG_NPAR; k++) pr[k] = par[k * nl + l];
        sg_grad(part, qs, ps, pr, a, b);
        for (int i = 0; i < SG_DIM; i++) { dq[i * nl + l] = a[i]; dp[i * nl + l] = b[i]; }
    }
}
#endif

/* n entries of lane l of a W-lane array (stride W) to a plain array, and back */
static inline void sg_lane_get(const double *x, int W, int l, int n, double *out)
{
    for (int i = 0; i < n; i++) out[i] = x[i * W + l];
}

static inline void sg_lane_put(double *x, int W, int l, int n, const double *in)
{
    for (int i = 0; i < n; i++) x[i * W + l] = in[i];
}

#endif
