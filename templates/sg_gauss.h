/* Gauss-Legendre collocation with SG_GAUSS_S stages. The tableau (sg_gl_a,
 * sg_gl_b, sg_gl_c and the extrapolation weights sg_gl_e) is generated from
 * the scheme's declaration in symgen/integrators/ into the kernel's header.
 * Two solvers of the stage equations:
 *   Newton with the exact Jacobian, one trajectory at a time (sg_gauss_step);
 *   fixed-point iteration z <- h A f(y0 + z) on W lanes at once
 *   (sg_gauss_fp_lanes: W = 1 for one trajectory, W = SG_W for a packet).
 * The starting guess extrapolates the previous step's collocation polynomial
 * (Hairer, Lubich & Wanner, GNI VIII.6). */
#ifndef SG_GAUSS_H
#define SG_GAUSS_H

#define SG_S SG_GAUSS_S
#define SG_N (2 * SG_DIM)          /* unknowns per stage: (P, Q) increments */
#define SG_M (SG_S * SG_N)
#define SG_NL SG_S                 /* gradient points per lane in one call: the stages */

/* a and b as double-double pairs (hi + lo): rounded to doubles, they miss
 * the symplecticity conditions b_i a_ij + b_j a_ji = b_i b_j by ~1e-17, a
 * systematic error of every step that made the energy drift linearly (by an
 * amount that depends on how each coefficient happens to round); with the lo
 * parts the method is Gauss-Legendre to ~1e-32 and the energy error is
 * round-off only, growing like sqrt(t). */
typedef struct {
    double a[SG_S][SG_S], alo[SG_S][SG_S], b[SG_S], blo[SG_S], c[SG_S];
    double e[SG_S][SG_S];            /* extrapolation: L_j(1 + c_i) */
} sg_tableau;

static void sg_tableau_init(sg_tableau *t)
{
    memcpy(t->a, sg_gl_a, sizeof t->a);
    memcpy(t->alo, sg_gl_alo, sizeof t->alo);
    memcpy(t->b, sg_gl_b, sizeof t->b);
    memcpy(t->blo, sg_gl_blo, sizeof t->blo);
    memcpy(t->c, sg_gl_c, sizeof t->c);
    memcpy(t->e, sg_gl_e, sizeof t->e);
}

/* Scheme memory of a trajectory (in a packet: entry x of lane l at x * W + l):
 * the next step's starting guess (component-major: component k of stage i at
 * k * SG_S + i), a flag (guess valid), the compensation terms of the state
 * update (Kahan summation: the state is p - comp, q - comp) and the last
 * step's stage increments Z (its collocation polynomial), same layout. */
#define SG_MEM_FLAG SG_M
#define SG_MEM_COMP (SG_M + 1)
#define SG_MEM_Z (SG_M + 1 + SG_N)
#define SG_MEM (2 * SG_M + 1 + SG_N)
/* the part of the memory a step re-taken from the same start needs: comp */
#define SG_MEM_KEEP SG_MEM_COMP
#define SG_MEM_NKEEP SG_N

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
            dp += L[j] * Z[k * SG_S + j];
            dq += L[j] * Z[(SG_DIM + k) * SG_S + j];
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
            for (int j = 0; j < SG_S; j++) s += L[j] * Z[k * SG_S + j];
            guess[k * SG_S + i] = s;
        }
    }
}

/* One step of size h on W lanes (lane l runs when run[l]), by fixed-point
 * iteration. h[l] = rel_l dt: h a_ij is formed as (dt a_ij) rel_l, the same
 * constants for every lane, times a per-lane factor (exactly 1 for a full
 * step). Every lane iterates until its own update passes the stopping rule;
 * a converged lane is frozen (its values and counts are exactly those it
 * would have alone: no operation mixes lanes) while the others go on. Its
 * update h b.f takes the derivatives of its last iteration (no extra
 * evaluations), summed in double-double and added with Kahan compensation
 * (round-off then grows like sqrt(t), Brouwer's law, instead of drifting).
 * parl: the parameters per gradient point (par[k * S W + i W + l]). */
SG_ALWAYS void sg_gauss_fp_lanes(const int W, double *q, double *p, const double *parl, double dt,
                                 const double *h, const sg_options *o, const sg_tableau *t,
                                 double *mem, const int *run, int *st, sg_counters *c)
{
    enum { D = SG_DIM, N = SG_N, S = SG_S, M = SG_M };
    const int SW = S * W;
#define SG_ZI(k, i, l) ((k) * SW + (i) * W + (l))
    /* f: dH/dq (D components) then dH/dp (D) at y0 + z, same layout as z */
    double z[M * SG_W], f[M * SG_W], yq[D * S * SG_W], yp[D * S * SG_W], isc[N * SG_W];
    double ha[S][S], hl[S][S], rel[2][SG_W], prev[SG_W], nrm[SG_W], bad[SG_W], live[SG_W], step[N * SG_W];
    const double *comp = mem + SG_MEM_COMP * W;
    double hc[S], hcl[S];           /* dt c_i = dt sum_j a_ij = hc + hcl */
    for (int i = 0; i < S; i++) {   /* dt a_ij = ha + hl to ~1e-32 */
        for (int j = 0; j < S; j++) {
            ha[i][j] = dt * t->a[i][j];
            hl[i][j] = fma(dt, t->a[i][j], -ha[i][j]) + dt * t->alo[i][j];
        }
        sg_dd cs = {0.0, 0.0};
        for (int j = 0; j < S; j++) sg_dd_madd(&cs, t->a[i][j], t->alo[i][j], 1.0);
        hc[i] = dt * cs.hi;
        hcl[i] = fma(dt, cs.hi, -hc[i]) + dt * cs.lo;
    }
    for (int l = 0; l < W; l++) { rel[1][l] = h[l] / dt; rel[0][l] = -rel[1][l]; }
    for (int l = 0; l < W; l++) {
        live[l] = run[l] ? 1.0 : 0.0;
        st[l] = SG_OK;
        prev[l] = INFINITY;
        const int guess = o->guess && mem[SG_MEM_FLAG * W + l] != 0.0;
        for (int k = 0; k < M; k++) z[k * W + l] = guess ? mem[k * W + l] : 0.0;
    }
    /* the scale of the stopping rule, max(1, |y0|), once per step */
    for (int k = 0; k < D; k++)
#pragma omp simd
        for (int l = 0; l < W; l++) {
            const double a = fabs(p[k * W + l]), b = fabs(q[k * W + l]);
            isc[k * W + l] = 1.0 / (a > 1.0 ? a : 1.0);
            isc[(D + k) * W + l] = 1.0 / (b > 1.0 ? b : 1.0);
        }
    for (int it = 1;; it++) {
        for (int k = 0; k < D; k++)
            for (int i = 0; i < S; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) {
                    yp[SG_ZI(k, i, l)] = p[k * W + l] + (z[SG_ZI(k, i, l)] - comp[k * W + l]);
                    yq[SG_ZI(k, i, l)] = q[k * W + l] + (z[SG_ZI(D + k, i, l)] - comp[(D + k) * W + l]);
                }
        sg_grad_lanes(0, SW, yq, yp, parl, f, f + D * SW);
        for (int l = 0; l < W; l++) { nrm[l] = 0.0; bad[l] = 0.0; }
        for (int k = 0; k < N; k++) {
            const double *rk = rel[k < D ? 0 : 1];   /* P' = -dH/dq, Q' = dH/dp */
#pragma omp simd
            for (int l = 0; l < W; l++) {
                /* h sum_j a_ij f_j in difference form, h c_i f_1 + sum_j h a_ij (f_j - f_1):
                 * the stage derivatives are nearly equal, and summing them
                 * directly leaves a rounding error proportional to f_1, the
                 * same from step to step (it made the energy drift). The
                 * differences are formed once for all i. */
                const double f0 = f[SG_ZI(k, 0, l)];
                double d[S];
                for (int j = 1; j < S; j++) d[j] = f[SG_ZI(k, j, l)] - f0;
                for (int i = 0; i < S; i++) {
                    double s = hc[i] * f0, sl = fma(hc[i], f0, -s) + hcl[i] * f0;
                    for (int j = 1; j < S; j++) sl += ha[i][j] * d[j] + hl[i][j] * d[j];
                    s = (s + sl) * rk[l];
                    double *zk = z + SG_ZI(k, i, l);
                    const double e = fabs(s - *zk) * isc[k * W + l];
                    *zk = live[l] != 0.0 ? s : *zk;
                    nrm[l] = e > nrm[l] ? e : nrm[l];
                    bad[l] += e;   /* NaN or inf reaches the verdict through this sum */
                }
            }
        }
        int any = 0;
        for (int l = 0; l < W; l++) {
            if (live[l] == 0.0) continue;
            c[l].grad += S;
            c[l].newton += 1;
            const int v = sg_newton_verdict(o, it, isfinite(bad[l]) ? nrm[l] : NAN, prev[l]);
            if (v < 0) { st[l] = sg_verdict_status(v); live[l] = 0.0; }
            else if (v > 0) {   /* eq. 10's last lines with this iteration's derivatives */
                live[l] = 0.0;
                for (int k = 0; k < N; k++) {
                    sg_dd s = {0.0, 0.0};
                    for (int i = 0; i < S; i++) sg_dd_madd(&s, t->b[i], t->blo[i], f[SG_ZI(k, i, l)]);
                    const double hk = k < D ? -h[l] : h[l];
                    step[k * W + l] = fma(hk, s.hi, hk * s.lo);
                }
            }
            else { prev[l] = nrm[l]; any = 1; }
        }
        if (!any) break;
    }
    for (int l = 0; l < W; l++) {
        if (!run[l] || st[l] != SG_OK) continue;
        double *cp = mem + SG_MEM_COMP * W;
        for (int k = 0; k < D; k++) {   /* compensated (Kahan) state update */
            double y = step[k * W + l] - cp[k * W + l], sum = p[k * W + l] + y;
            cp[k * W + l] = (sum - p[k * W + l]) - y; p[k * W + l] = sum;
            y = step[(D + k) * W + l] - cp[(D + k) * W + l]; sum = q[k * W + l] + y;
            cp[(D + k) * W + l] = (sum - q[k * W + l]) - y; q[k * W + l] = sum;
        }
        /* next guess: the collocation polynomial u(1 + c_i) - u(1); and Z */
        for (int k = 0; k < N; k++)
            for (int i = 0; i < S; i++) {
                double s = -step[k * W + l];
                for (int j = 0; j < S; j++) s += t->e[i][j] * z[SG_ZI(k, j, l)];
                mem[(k * S + i) * W + l] = s;
                mem[(SG_MEM_Z + k * S + i) * W + l] = z[SG_ZI(k, i, l)];
            }
        mem[SG_MEM_FLAG * W + l] = 1.0;
    }
#undef SG_ZI
}

#ifdef SG_HAVE_HESS   /* Newton's method needs the Hessian: left out of headers without it */
/* A per-thread work array of at least n doubles (the Newton Jacobians of a
 * packet, too large for the stack at many degrees of freedom); NULL if out of memory. */
static double *sg_workspace(size_t n)
{
    static _Thread_local double *w = NULL;
    static _Thread_local size_t cap = 0;
    if (n > cap) {
        free(w);
        w = malloc(n * sizeof *w);
        cap = w ? n : 0;
    }
    return w;
}

/* Solve A x = b on W lanes at once, each lane its own system (A: a[(i n + j) W + l],
 * b: b[i W + l]) with its own partial pivoting: on every lane the operations of
 * sg_lu_solve (rows a lane would skip, f = 0, subtract 0 and change nothing),
 * the elimination vectorised across the lanes. ok[l] = 0 where A is singular. */
SG_ALWAYS void sg_lu_solve_lanes(const int W, const int n, double *a, double *b, int *ok)
{
    if (W == 1) { ok[0] = sg_lu_solve(n, a, b); return; }   /* one lane: vectorised along the rows */
    for (int l = 0; l < W; l++) ok[l] = 1;
    for (int k = 0; k < n; k++) {
        for (int l = 0; l < W; l++) {   /* each lane's pivot and row swap */
            int piv = k;
            double best = fabs(a[(k * n + k) * W + l]);
            for (int i = k + 1; i < n; i++)
                if (fabs(a[(i * n + k) * W + l]) > best) { best = fabs(a[(i * n + k) * W + l]); piv = i; }
            if (!(best > 0.0)) ok[l] = 0;
            if (piv != k) {
                for (int j = 0; j < n; j++) {
                    double tt = a[(k * n + j) * W + l];
                    a[(k * n + j) * W + l] = a[(piv * n + j) * W + l]; a[(piv * n + j) * W + l] = tt;
                }
                double tt = b[k * W + l]; b[k * W + l] = b[piv * W + l]; b[piv * W + l] = tt;
            }
        }
        for (int i = k + 1; i < n; i++) {
            double f[SG_W];
            int any = 0;
            for (int l = 0; l < W; l++) {
                f[l] = a[(i * n + k) * W + l] / a[(k * n + k) * W + l];
                any |= f[l] != 0.0;
            }
            if (!any) continue;
            double *ai = a + (size_t)i * n * W;
            const double *ak = a + (size_t)k * n * W;
            for (int j = k + 1; j < n; j++)
#pragma omp simd
                for (int l = 0; l < W; l++) ai[j * W + l] -= f[l] * ak[j * W + l];
#pragma omp simd
            for (int l = 0; l < W; l++) b[i * W + l] -= f[l] * b[k * W + l];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double sm[SG_W];
        for (int l = 0; l < W; l++) sm[l] = b[i * W + l];
        for (int j = i + 1; j < n; j++)
#pragma omp simd
            for (int l = 0; l < W; l++) sm[l] -= a[(i * n + j) * W + l] * b[j * W + l];
        for (int l = 0; l < W; l++) b[i * W + l] = sm[l] / a[(i * n + i) * W + l];
    }
}

/* The stages Y_i = y0 + z_i of W lanes (unknown u = i N + k of lane l at
 * z[u W + l]), from the compensated state p - comp, and the gradient there
 * (component k of stage i of lane l at [k S W + i W + l]) */
SG_ALWAYS void sg_newton_stage_grads(const int W, const double *q, const double *p, const double *comp,
                                     const double *z, const double *parl, double *yq, double *yp, double *gq,
                                     double *gp)
{
    enum { D = SG_DIM, N = SG_N, S = SG_S };
    for (int k = 0; k < D; k++)
        for (int i = 0; i < S; i++)
#pragma omp simd
            for (int l = 0; l < W; l++) {
                yp[(k * S + i) * W + l] = p[k * W + l] + (z[(i * N + k) * W + l] - comp[k * W + l]);
                yq[(k * S + i) * W + l] = q[k * W + l] + (z[(i * N + D + k) * W + l] - comp[(D + k) * W + l]);
            }
    sg_grad_lanes(0, S * W, yq, yp, parl, gq, gp);
}

/* Newton's method with the exact Jacobian (needs the Hessian) on W lanes at
 * once (W = 1: one trajectory), same memory layout and state update as the
 * fixed-point lanes. Unknown u = i N + k (stage i, component k: P then Q) of
 * lane l at [u W + l]. Every lane iterates until its own update passes the
 * stopping rule and is then frozen (values and counts as alone); the stage
 * gradients and the LU run across the lanes, the Hessians lane by lane. The
 * update h b.f takes S more gradients at the converged stages. */
SG_ALWAYS void sg_gauss_newton_lanes(const int W, double *q, double *p, const double *parl, const double *h,
                                     const sg_options *o, const sg_tableau *t, double *mem, const int *run,
                                     int *st, sg_counters *c)
{
    enum { D = SG_DIM, N = SG_N, S = SG_S, M = SG_M };
    const int SW = S * W;
#define SG_U(u, l) ((u) * W + (l))
#define SG_PT(k, i, l) ((k) * SW + (i) * W + (l))   /* gradient points: component k of stage i */
    double z[M * SG_W], r[M * SG_W], yq[D * S * SG_W], yp[D * S * SG_W], gq[D * S * SG_W], gp[D * S * SG_W];
    double hah[S][S][SG_W], hal[S][S][SG_W], prev[SG_W], nrm[SG_W];
    int live[SG_W], ok[SG_W];
    const double *comp = mem + SG_MEM_COMP * W;
    double jac1[W == 1 ? M * M : 1];   /* one lane: on the stack, as before packets */
    double *jac = W == 1 ? jac1 : sg_workspace((size_t)M * M * W);
    for (int l = 0; l < W; l++) {
        st[l] = SG_OK;
        live[l] = run[l] && jac;
        if (run[l] && !jac) st[l] = SG_NEWTON_FAILED;
        prev[l] = INFINITY;
        const int guess = o->guess && mem[SG_MEM_FLAG * W + l] != 0.0;
        for (int i = 0; i < S; i++)
            for (int k = 0; k < N; k++) z[SG_U(i * N + k, l)] = guess ? mem[(k * S + i) * W + l] : 0.0;
        for (int i = 0; i < S; i++)   /* h a_ij, exactly: its rounding would perturb the method's coefficients */
            for (int j = 0; j < S; j++) {
                sg_dd x = sg_dd_prod(h[l], t->a[i][j]);
                hah[i][j][l] = x.hi;
                hal[i][j][l] = x.lo + h[l] * t->alo[i][j];
            }
    }
    if (!jac) return;
    for (int it = 1;; it++) {
        sg_newton_stage_grads(W, q, p, comp, z, parl, yq, yp, gq, gp);
        /* residual r = -(z - h A f), f = (-dH/dq, dH/dp) */
        for (int i = 0; i < S; i++)
            for (int k = 0; k < N; k++)
                for (int l = 0; l < W; l++) {
                    sg_dd s = {z[SG_U(i * N + k, l)], 0.0};
                    for (int j = 0; j < S; j++) {
                        const double fj = k < D ? -gq[SG_PT(k, j, l)] : gp[SG_PT(k - D, j, l)];
                        sg_dd_madd(&s, hah[i][j][l], hal[i][j][l], -fj);
                    }
                    r[SG_U(i * N + k, l)] = -(s.hi + s.lo);
                }
        /* Jacobian I - h A (x) df/dy, lane by lane (a frozen lane: the identity) */
        for (int l = 0; l < W; l++) {
            if (!live[l]) {
                for (int u = 0; u < M; u++)
                    for (int v = 0; v < M; v++) jac[SG_U(u * M + v, l)] = u == v;
                continue;
            }
            double hqq[S][D * D], hqp[S][D * D], hpp[S][D * D], par[SG_NPAR > 0 ? SG_NPAR : 1];
            for (int a = 0; a < SG_NPAR; a++) par[a] = parl[a * SW + l];
            for (int i = 0; i < S; i++) {
                double qs[D], ps[D];
                for (int k = 0; k < D; k++) { qs[k] = yq[SG_PT(k, i, l)]; ps[k] = yp[SG_PT(k, i, l)]; }
                sg_eval_hess(&c[l], 0, qs, ps, par, hqq[i], hqp[i], hpp[i]);
            }
            c[l].grad += S;
            c[l].newton++;
            for (int i = 0; i < S; i++)
                for (int j = 0; j < S; j++) {
                    const double w = h[l] * t->a[i][j];
                    for (int k = 0; k < D; k++)
                        for (int m = 0; m < D; m++) {
                            /* rows P: d(-dH/dq_k)/dP_m = -hqp[k][m], /dQ_m = -hqq[k][m]
                             * rows Q: d(dH/dp_k)/dP_m = hpp[k][m],  /dQ_m = hqp[m][k] */
                            const int rp = (i * N + k) * M + j * N, rq = (i * N + D + k) * M + j * N;
                            jac[SG_U(rp + m, l)] = w * hqp[j][k * D + m];
                            jac[SG_U(rp + D + m, l)] = w * hqq[j][k * D + m];
                            jac[SG_U(rq + m, l)] = -w * hpp[j][k * D + m];
                            jac[SG_U(rq + D + m, l)] = -w * hqp[j][m * D + k];
                        }
                }
            for (int u = 0; u < M; u++) jac[SG_U(u * M + u, l)] += 1.0;
        }
        sg_lu_solve_lanes(W, M, jac, r, ok);
        int any = 0;
        for (int l = 0; l < W; l++) {
            if (!live[l]) continue;
            if (!ok[l]) { st[l] = SG_NEWTON_FAILED; live[l] = 0; continue; }
            double e = 0.0;
            for (int i = 0; i < S; i++)
                for (int k = 0; k < N; k++) {
                    z[SG_U(i * N + k, l)] += r[SG_U(i * N + k, l)];
                    const double x = k < D ? p[k * W + l] : q[(k - D) * W + l];
                    const double sc = fabs(x) > 1.0 ? fabs(x) : 1.0;
                    const double ei = fabs(r[SG_U(i * N + k, l)]) / sc;
                    if (!(ei <= e)) e = ei;
                }
            nrm[l] = e;
            const int v = sg_newton_verdict(o, it, nrm[l], prev[l]);
            if (v < 0) { st[l] = sg_verdict_status(v); live[l] = 0; }
            else if (v > 0) live[l] = 0;
            else { prev[l] = nrm[l]; any = 1; }
        }
        if (!any) break;
    }
    /* eq. 10's last lines: p' = p - h sum b_i dH/dq(Y_i), q' = q + h sum b_i dH/dp(Y_i),
     * at the converged stages */
    sg_newton_stage_grads(W, q, p, comp, z, parl, yq, yp, gq, gp);
    for (int l = 0; l < W; l++) {
        if (!run[l] || st[l] != SG_OK) continue;
        c[l].grad += S;
        double step[N];
        for (int k = 0; k < D; k++) {
            sg_dd pn = {0.0, 0.0}, qn = {0.0, 0.0};
            for (int i = 0; i < S; i++) {
                sg_dd_madd(&pn, t->b[i], t->blo[i], -gq[SG_PT(k, i, l)]);
                sg_dd_madd(&qn, t->b[i], t->blo[i], gp[SG_PT(k, i, l)]);
            }
            step[k] = fma(h[l], pn.hi, h[l] * pn.lo);
            step[D + k] = fma(h[l], qn.hi, h[l] * qn.lo);
        }
        double *cp = mem + SG_MEM_COMP * W;
        for (int k = 0; k < D; k++) {   /* compensated (Kahan) state update */
            double y = step[k] - cp[k * W + l], sum = p[k * W + l] + y;
            cp[k * W + l] = (sum - p[k * W + l]) - y; p[k * W + l] = sum;
            y = step[D + k] - cp[(D + k) * W + l]; sum = q[k * W + l] + y;
            cp[(D + k) * W + l] = (sum - q[k * W + l]) - y; q[k * W + l] = sum;
        }
        for (int i = 0; i < S; i++)   /* next guess: u(1 + c_i) - u(1); and Z */
            for (int k = 0; k < N; k++) {
                double s = -step[k];
                for (int j = 0; j < S; j++) s += t->e[i][j] * z[SG_U(j * N + k, l)];
                mem[(k * S + i) * W + l] = s;
                mem[(SG_MEM_Z + k * S + i) * W + l] = z[SG_U(i * N + k, l)];
            }
        mem[SG_MEM_FLAG * W + l] = 1.0;
    }
#undef SG_U
#undef SG_PT
}
#endif

/* The parameters of one trajectory replicated for the S stages of a W = 1 call */
static inline void sg_gauss_par1(const double *par, double *parl)
{
    for (int k = 0; k < SG_NPAR; k++)
        for (int i = 0; i < SG_S; i++) parl[k * SG_S + i] = par[k];
}

/* One step of one trajectory. Out of line: every caller of one trajectory's step
 * (integrate's one-at-a-time loop, its output times and events, trace, the
 * variational equations) shares this one copy; each inlined copy cost gcc a
 * second or more. Without Hessians Newton's method is not compiled (Python
 * never asks for it there: Kernel._solver refuses). */
__attribute__((noinline)) static int sg_gauss_step(double *q, double *p, const double *par, double h,
                                                   const sg_options *o, sg_counters *c,
                                                   const sg_tableau *t, double *mem)
{
    double parl[SG_NPAR * SG_S];
    int run = 1, st;
    sg_gauss_par1(par, parl);
#ifdef SG_HAVE_HESS
    if (o->solver == SG_NEWTON) sg_gauss_newton_lanes(1, q, p, parl, &h, o, t, mem, &run, &st, c);
#else
    if (o->solver == SG_NEWTON) st = SG_NEWTON_FAILED;
#endif
    else sg_gauss_fp_lanes(1, q, p, parl, h, &h, o, t, mem, &run, &st, c);
    return st;
}

#endif
