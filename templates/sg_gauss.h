/* Gauss-Legendre collocation with SG_GAUSS_S stages (1: implicit midpoint,
 * 2: paper eq. 10, 3: order 6). The stage equations are solved by Newton's
 * method with the exact Jacobian; the starting guess extrapolates the previous
 * step's collocation polynomial (Hairer, Lubich & Wanner, GNI VIII.6). */
#ifndef SG_GAUSS_H
#define SG_GAUSS_H

#define SG_S SG_GAUSS_S
#define SG_N (2 * SG_DIM)          /* unknowns per stage: (P, Q) increments */

typedef struct {
    double a[SG_S][SG_S], b[SG_S], c[SG_S];
    double e[SG_S][SG_S];            /* extrapolation: L_j(1 + c_i) */
} sg_tableau;

static void sg_gauss_basis(const sg_tableau *t, double tau, double *L);

static void sg_tableau_init(sg_tableau *t)
{
#if SG_S == 1
    t->a[0][0] = 0.5; t->b[0] = 1.0; t->c[0] = 0.5;
#elif SG_S == 2
    const double r3 = sqrt(3.0) / 6.0;
    t->a[0][0] = 0.25;      t->a[0][1] = 0.25 - r3;
    t->a[1][0] = 0.25 + r3; t->a[1][1] = 0.25;
    t->b[0] = t->b[1] = 0.5;
    t->c[0] = 0.5 - r3; t->c[1] = 0.5 + r3;
#elif SG_S == 3
    const double r = sqrt(15.0);
    t->a[0][0] = 5.0 / 36;          t->a[0][1] = 2.0 / 9 - r / 15; t->a[0][2] = 5.0 / 36 - r / 30;
    t->a[1][0] = 5.0 / 36 + r / 24; t->a[1][1] = 2.0 / 9;          t->a[1][2] = 5.0 / 36 - r / 24;
    t->a[2][0] = 5.0 / 36 + r / 30; t->a[2][1] = 2.0 / 9 + r / 15; t->a[2][2] = 5.0 / 36;
    t->b[0] = t->b[2] = 5.0 / 18; t->b[1] = 4.0 / 9;
    t->c[0] = 0.5 - r / 10; t->c[1] = 0.5; t->c[2] = 0.5 + r / 10;
#elif SG_S == 4
    /* order 8: the Gauss nodes and weights on [0, 1]; a_ij = int_0^c_i L_j,
     * by the same quadrature (exact: L_j has degree 3) */
    const double u = sqrt(3.0 / 7 - 2.0 / 7 * sqrt(6.0 / 5)), v = sqrt(3.0 / 7 + 2.0 / 7 * sqrt(6.0 / 5));
    const double wu = (18.0 + sqrt(30.0)) / 72, wv = (18.0 - sqrt(30.0)) / 72;
    t->c[0] = 0.5 - v / 2; t->c[1] = 0.5 - u / 2; t->c[2] = 0.5 + u / 2; t->c[3] = 0.5 + v / 2;
    t->b[0] = t->b[3] = wv; t->b[1] = t->b[2] = wu;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double sum = 0.0;
            for (int m = 0; m < 4; m++) {
                const double x = t->c[i] * t->c[m];
                double l = 1.0;
                for (int n = 0; n < 4; n++)
                    if (n != j) l *= (x - t->c[n]) / (t->c[j] - t->c[n]);
                sum += t->b[m] * l;
            }
            t->a[i][j] = t->c[i] * sum;
        }
#else
#error "SG_GAUSS_S must be 1, 2, 3 or 4"
#endif
    for (int i = 0; i < SG_S; i++) sg_gauss_basis(t, 1.0 + t->c[i], t->e[i]);
}

/* The step's collocation polynomial is u(tau) = y0 + sum_j L_j(tau) Z_j, with
 * L_j the Lagrange basis on the nodes {0, c_1..c_s} (u(0) = y0) and Z_j the
 * stage increments; u(1) is the step's end point. */
static void sg_gauss_basis(const sg_tableau *t, double tau, double *L)
{
    for (int j = 0; j < SG_S; j++) {
        double l = tau / t->c[j];
        for (int m = 0; m < SG_S; m++)
            if (m != j) l *= (tau - t->c[m]) / (t->c[j] - t->c[m]);
        L[j] = l;
    }
}

/* Dense output: the state u(tau) of a step from (q0, p0) with increments Z. */
static void sg_gauss_dense(const sg_tableau *t, double tau, const double *q0, const double *p0,
                           const double *Z, double *q, double *p)
{
    double L[SG_S];
    sg_gauss_basis(t, tau, L);
    for (int k = 0; k < SG_DIM; k++) {
        double dp = 0.0, dq = 0.0;
        for (int j = 0; j < SG_S; j++) {
            dp += L[j] * Z[j * SG_N + k];
            dq += L[j] * Z[j * SG_N + SG_DIM + k];
        }
        p[k] = p0[k] + dp; q[k] = q0[k] + dq;
    }
}

/* Starting guess for a step of theta h from the same start: the increments
 * u(theta c_i) - y0 read off the full step's polynomial. */
static void sg_gauss_partial_guess(const sg_tableau *t, double theta, const double *Z, double *guess)
{
    for (int i = 0; i < SG_S; i++) {
        double L[SG_S];
        sg_gauss_basis(t, theta * t->c[i], L);
        for (int k = 0; k < SG_N; k++) {
            double s = 0.0;
            for (int j = 0; j < SG_S; j++) s += L[j] * Z[j * SG_N + k];
            guess[i * SG_N + k] = s;
        }
    }
}

/* Scheme memory per trajectory: the next step's starting guess, a flag, the
 * compensation terms of the state update (Kahan summation), and the last
 * step's stage increments (its collocation polynomial, for event location). */
#define SG_MEM (SG_S * SG_N + 1 + SG_N + SG_S * SG_N)
#define SG_MEM_Z (SG_S * SG_N + 1 + SG_N)

static inline int sg_gauss_step(double *q, double *p, const double *par, double h,
                                const sg_options *o, sg_counters *c,
                                const sg_tableau *t, double *mem)
{
    enum { D = SG_DIM, N = SG_N, S = SG_S, M = SG_S * SG_N };
    double z[M], f[S][N], r[M], jac[M * M], y[S][N];
    double hqq[S][D * D], hqp[S][D * D], hpp[S][D * D], dq[D], dp[D];
    double scale[N];
    const int have_guess = o->guess && mem[M] != 0.0;
    double *comp = mem + M + 1;   /* Kahan compensation of the state: it is p - comp, q - comp */
    for (int k = 0; k < M; k++) z[k] = have_guess ? mem[k] : 0.0;
    for (int k = 0; k < D; k++) { scale[k] = p[k]; scale[D + k] = q[k]; }

    sg_dd ha[S][S];   /* h a_ij, exactly: its rounding would perturb the method's coefficients */
    for (int i = 0; i < S; i++)
        for (int j = 0; j < S; j++) ha[i][j] = sg_dd_prod(h, t->a[i][j]);

    double prev = INFINITY;
    for (int it = 1;; it++) {
        const int newton = o->solver == SG_NEWTON;
        for (int i = 0; i < S; i++) {
            for (int k = 0; k < D; k++) {   /* the compensated state: p - comp */
                y[i][k] = p[k] + (z[i * N + k] - comp[k]);
                y[i][D + k] = q[k] + (z[i * N + D + k] - comp[D + k]);
            }
            sg_eval_grad(c, 0, y[i] + D, y[i], par, dq, dp);
            if (newton) sg_eval_hess(c, 0, y[i] + D, y[i], par, hqq[i], hqp[i], hpp[i]);
            for (int k = 0; k < D; k++) { f[i][k] = -dq[k]; f[i][D + k] = dp[k]; }
        }
        c->newton++;
        /* residual r = -(z - h A f); fixed point: z <- z + r = h A f */
        for (int i = 0; i < S; i++)
            for (int k = 0; k < N; k++) {
                /* extended precision: the round-off of these sums is correlated
                 * from step to step and would make the energy drift */
                sg_dd s = {z[i * N + k], 0.0};
                for (int j = 0; j < S; j++) sg_dd_madd(&s, ha[i][j].hi, ha[i][j].lo, -f[j][k]);
                r[i * N + k] = -(s.hi + s.lo);
            }
        if (newton) {
            /* Jacobian I - h A (x) df/dy */
            for (int i = 0; i < S; i++)
                for (int j = 0; j < S; j++) {
                    const double w = h * t->a[i][j];
                    for (int k = 0; k < D; k++)
                        for (int l = 0; l < D; l++) {
                            /* rows P: d(-dH/dq_k)/dP_l = -hqp[k][l], /dQ_l = -hqq[k][l]
                             * rows Q: d(dH/dp_k)/dP_l = hpp[k][l],  /dQ_l = hqp[l][k] */
                            double *row_p = jac + (i * N + k) * M + j * N;
                            double *row_q = jac + (i * N + D + k) * M + j * N;
                            row_p[l]     = w * hqp[j][k * D + l];
                            row_p[D + l] = w * hqq[j][k * D + l];
                            row_q[l]     = -w * hpp[j][k * D + l];
                            row_q[D + l] = -w * hqp[j][l * D + k];
                        }
                }
            for (int k = 0; k < M; k++) jac[k * M + k] += 1.0;
            if (!sg_lu_solve(M, jac, r)) return SG_NEWTON_FAILED;
        }
        double nrm = 0.0;
        for (int i = 0; i < S; i++)
            for (int k = 0; k < N; k++) {
                z[i * N + k] += r[i * N + k];
                double sc = fabs(scale[k]) > 1.0 ? fabs(scale[k]) : 1.0;
                double e = fabs(r[i * N + k]) / sc;
                if (!(e <= nrm)) nrm = e;
            }
        int v = sg_newton_verdict(o, it, nrm, prev);
        if (v < 0) return sg_verdict_status(v);
        if (v > 0) break;
        prev = nrm;
    }
    /* eq. 10's last lines: p' = p - h sum b_i dH/dq(Y_i), q' = q + h sum b_i dH/dp(Y_i).
     * Newton: at the converged stages (S more evaluations). Fixed point: with
     * the last iteration's derivatives, from which z = h A f was just formed,
     * so the update needs no evaluations (the difference is below the tolerance). */
    sg_dd pn[D], qn[D];
    for (int k = 0; k < D; k++) { pn[k] = (sg_dd){0.0, 0.0}; qn[k] = (sg_dd){0.0, 0.0}; }
    for (int i = 0; i < S; i++) {
        if (o->solver == SG_NEWTON) {
            double yp[D], yq[D];
            for (int k = 0; k < D; k++) {
                yp[k] = p[k] + (z[i * N + k] - comp[k]);
                yq[k] = q[k] + (z[i * N + D + k] - comp[D + k]);
            }
            sg_eval_grad(c, 0, yq, yp, par, dq, dp);
            for (int k = 0; k < D; k++) { f[i][k] = -dq[k]; f[i][D + k] = dp[k]; }
        }
        for (int k = 0; k < D; k++) {
            sg_dd_madd(&pn[k], t->b[i], 0.0, f[i][k]);
            sg_dd_madd(&qn[k], t->b[i], 0.0, f[i][D + k]);
        }
    }
    double step[N];
    for (int k = 0; k < D; k++) {
        step[k] = fma(h, pn[k].hi, h * pn[k].lo);
        step[D + k] = fma(h, qn[k].hi, h * qn[k].lo);
    }
    /* compensated (Kahan) state update: with the sums above, round-off grows
     * like sqrt(t) (Brouwer's law) instead of drifting linearly */
    for (int k = 0; k < D; k++) {
        double y = step[k] - comp[k], sum = p[k] + y;
        comp[k] = (sum - p[k]) - y; p[k] = sum;
        y = step[D + k] - comp[D + k]; sum = q[k] + y;
        comp[D + k] = (sum - q[k]) - y; q[k] = sum;
    }
    /* next guess: the collocation polynomial u(1 + c_i) - u(1) */
    for (int i = 0; i < S; i++)
        for (int k = 0; k < N; k++) {
            double s = -step[k];
            for (int j = 0; j < S; j++) s += t->e[i][j] * z[j * N + k];
            mem[i * N + k] = s;
        }
    mem[M] = 1.0;
    memcpy(mem + SG_MEM_Z, z, sizeof z);
    return SG_OK;
}

#endif
