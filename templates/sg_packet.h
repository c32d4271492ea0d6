/* Ray tracing on packets of SG_W rays, one ray per SIMD lane (the paper's
 * Fig. 5b: vectorise across rays, not within one). Structure-of-arrays
 * layout: component i of lane l is x[i * SG_W + l]. Gauss-Legendre with
 * fixed-point iteration: every lane iterates until its own update stops
 * shrinking; a converged lane is frozen (its values and counts are exactly
 * those of a ray traced alone) while the packet goes on for the others.
 * When a lane's ray ends, the lane takes the next ray: threads pull rays one
 * at a time from a shared counter, so the work is balanced dynamically. */
#ifndef SG_PACKET_H
#define SG_PACKET_H

#ifndef SG_HAVE_GRAD_LANES
/* autodiff headers have no lane routine: gather, call the scalar one, scatter */
static inline void sg_grad_lanes(int nl, const double *q, const double *p, const double *par,
                                 double *dq, double *dp)
{
    for (int l = 0; l < nl; l++) {
        double qs[SG_DIM], ps[SG_DIM], a[SG_DIM], b[SG_DIM];
        for (int i = 0; i < SG_DIM; i++) { qs[i] = q[i * nl + l]; ps[i] = p[i * nl + l]; }
        sg_grad(0, qs, ps, par, a, b);
        for (int i = 0; i < SG_DIM; i++) { dq[i * nl + l] = a[i]; dp[i * nl + l] = b[i]; }
    }
}
#endif

/* Stage values of a packet: component k (P then Q) of stage i in lane l is
 * x[k * SG_S * SG_W + i * SG_W + l], so that the gradient runs on all stages
 * and lanes of a component at once. The scheme memory (next step's guess)
 * has the same layout, then one flag per lane. */
#define SG_SW (SG_S * SG_W)
#define SG_ZI(k, i, l) ((k) * SG_SW + (i) * SG_W + (l))

/* One Gauss-Legendre step of size h[l] on the lanes with run[l]; st[l] gets
 * each lane's outcome, z the converged stage increments. Fixed-point
 * iteration z <- h A f(y0 + z); a lane that converges takes its update
 * h b.f from the derivatives of its last iteration (no extra evaluations, as
 * in sg_gauss_step) and is frozen while the packet goes on for the others. */
static void sg_gauss_lanes(double *q, double *p, const double *par, double dt, const double *h,
                           const sg_options *o, const sg_tableau *t, double *mem, const int *run,
                           int *st, long *ngrad, long *niter, double *z)
{
    enum { D = SG_DIM, N = SG_N, S = SG_S, M = SG_S * SG_N, W = SG_W, SW = SG_SW };
    /* f: dH/dq (D components) then dH/dp (D) at y0 + z, same layout as z */
    double f[N * SW], yq[D * SW], yp[D * SW], isc[N * W], ha[S][S], rel[2][W];
    double prev[W], nrm[W], bad[W], live[W], step[N * W];
    /* h a_ij = (h / dt) (dt a_ij): the same dt a_ij for every lane (constants
     * the multiply-adds take from registers), times a per-lane factor that is
     * exactly 1 except for lanes re-taking part of a step; the sign of
     * P' = -dH/dq goes into the factor */
    for (int i = 0; i < S; i++)
        for (int j = 0; j < S; j++) ha[i][j] = dt * t->a[i][j];
    for (int l = 0; l < W; l++) { rel[1][l] = h[l] / dt; rel[0][l] = -rel[1][l]; }
    for (int l = 0; l < W; l++) {
        live[l] = run[l] ? 1.0 : 0.0;
        st[l] = SG_OK;
        prev[l] = INFINITY;
        const int guess = o->guess && mem[M * W + l] != 0.0;
        for (int k = 0; k < N; k++)
            for (int i = 0; i < S; i++) z[SG_ZI(k, i, l)] = guess ? mem[SG_ZI(k, i, l)] : 0.0;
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
                    yp[SG_ZI(k, i, l)] = p[k * W + l] + z[SG_ZI(k, i, l)];
                    yq[SG_ZI(k, i, l)] = q[k * W + l] + z[SG_ZI(D + k, i, l)];
                }
        sg_grad_lanes(SW, yq, yp, par, f, f + D * SW);
        for (int l = 0; l < W; l++) { nrm[l] = 0.0; bad[l] = 0.0; }
        for (int k = 0; k < N; k++) {
            const double *rk = rel[k < D ? 0 : 1];   /* P' = -dH/dq, Q' = dH/dp */
            for (int i = 0; i < S; i++)
#pragma omp simd
                for (int l = 0; l < W; l++) {
                    double s = 0.0;
                    for (int j = 0; j < S; j++) s += ha[i][j] * f[SG_ZI(k, j, l)];
                    s *= rk[l];
                    double *zk = z + SG_ZI(k, i, l);
                    const double e = fabs(s - *zk) * isc[k * W + l];
                    *zk = live[l] != 0.0 ? s : *zk;
                    nrm[l] = e > nrm[l] ? e : nrm[l];
                    bad[l] += e;   /* NaN or inf reaches the verdict through this sum */
                }
        }
        int any = 0;
        for (int l = 0; l < W; l++) {
            if (live[l] == 0.0) continue;
            ngrad[l] += S;
            niter[l] += 1;
            int v = sg_newton_verdict(o, it, isfinite(bad[l]) ? nrm[l] : NAN, prev[l]);
            if (v < 0) { st[l] = sg_verdict_status(v); live[l] = 0.0; }
            else if (v > 0) {   /* eq. 10's last lines with this iteration's derivatives */
                live[l] = 0.0;
                for (int k = 0; k < N; k++) {
                    const double sgn = k < D ? -1.0 : 1.0;
                    double s = 0.0;
                    for (int i = 0; i < S; i++) s += t->b[i] * f[SG_ZI(k, i, l)];
                    step[k * W + l] = sgn * h[l] * s;
                }
            }
            else { prev[l] = nrm[l]; any = 1; }
        }
        if (!any) break;
    }
    for (int l = 0; l < W; l++) {
        if (!run[l] || st[l] != SG_OK) continue;
        for (int k = 0; k < D; k++) {
            p[k * W + l] += step[k * W + l];
            q[k * W + l] += step[(D + k) * W + l];
        }
        /* next guess: the collocation polynomial u(1 + c_i) - u(1) */
        for (int k = 0; k < N; k++)
            for (int i = 0; i < S; i++) {
                double s = -step[k * W + l];
                for (int j = 0; j < S; j++) s += t->e[i][j] * z[SG_ZI(k, j, l)];
                mem[SG_ZI(k, i, l)] = s;
            }
        mem[M * W + l] = 1.0;
    }
}

/* Lane l's increments in the scalar layout Z[i * SG_N + k] (or back) */
static inline void sg_lane_get_z(const double *x, int l, double *Z)
{
    for (int k = 0; k < SG_N; k++)
        for (int i = 0; i < SG_S; i++) Z[i * SG_N + k] = x[SG_ZI(k, i, l)];
}

static inline void sg_lane_put_z(double *x, int l, const double *Z)
{
    for (int k = 0; k < SG_N; k++)
        for (int i = 0; i < SG_S; i++) x[SG_ZI(k, i, l)] = Z[i * SG_N + k];
}

static inline void sg_lane_get(const double *x, int l, double *out)
{
    for (int i = 0; i < SG_DIM; i++) out[i] = x[i * SG_W + l];
}

static inline void sg_lane_put(double *x, int l, const double *in)
{
    for (int i = 0; i < SG_DIM; i++) x[i * SG_W + l] = in[i];
}

/* Same contract as sg_trace, for the Gauss-Legendre schemes with fixed-point
 * iteration. A lane whose step crosses objects locates each crossing in the
 * packet (sg_locator: its next steps are the real steps of theta dt from the
 * step's start, one crossing after the other), so the location is vectorised
 * with the other lanes' steps; then it records them (sg_finish_crossings) and
 * either ends on an opaque one or goes on from the step's end. */
void sg_trace_packets(long n, const double *q0, const double *p0, const double *par,
                      double dt, long max_steps, double tol, int maxiter, int fixed, int solver,
                      int guess, int nthreads, double *q_out, double *p_out, long *n_grad, long *n_hess,
                      long *n_newton, long *n_steps, int *status, int *event, volatile int *cancel,
                      long *done, const int *ev_dir, const int *ev_term, long cap, long *x_count,
                      int *x_index, int *x_dir, double *x_s, double *x_q, double *x_p)
{
    enum { D = SG_DIM, M = SG_S * SG_N, W = SG_W, NE = SG_NEVENTS };
    const sg_options opts = {tol, maxiter, fixed, solver, guess};
    const sg_event_cfg E = {ev_dir, ev_term};
    sg_tableau tab;
    sg_tableau_init(&tab);
    long next = 0;
    for (long i = 0; i < n; i++) { status[i] = -1; event[i] = -1; x_count[i] = 0; }
#ifdef _OPENMP
    if (nthreads < 1) nthreads = omp_get_max_threads();
#pragma omp parallel num_threads(nthreads)
#endif
    {
        double q[D * W], p[D * W], q1[D * W], p1[D * W], mem[(M + 1) * W], mem1[(M + 1) * W];
        double z[M * W], h[W], g0[NE * W];
        long ray[W], steps[W], ngrad[W], niter[W];
        int run[W], st[W], locating[W];
        sg_locator loc[W];
        double Zloc[W][M];   /* a locating lane's crossing step: its polynomial's increments */
        /* a locating lane: its candidates, the crossings located so far, and
         * the step's end, where it goes on if no opaque object ends it */
        int ncand[W], icand[W], cand[W][NE];
        double csgn[W][NE], qe[W][D], pe[W][D], me[W][M + 1], ge[W][NE];
        signed char side[W][NE];
        sg_crossing X[W][NE];
        sg_event_rec R[W];
        for (int l = 0; l < W; l++) { ray[l] = -1; run[l] = 0; }
        for (;;) {
            int active = 0;
            for (int l = 0; l < W; l++) {
                if (!run[l] && !*cancel) {   /* refill the lane with the next ray */
                    long i;
#ifdef _OPENMP
#pragma omp atomic capture
#endif
                    i = next++;
                    if (i < n) {
                        ray[l] = i; run[l] = 1; steps[l] = 0; ngrad[l] = 0; niter[l] = 0;
                        locating[l] = 0; h[l] = dt;
                        R[l] = sg_rec_of(i, cap, x_count, x_index, x_dir, x_s, x_q, x_p);
                        sg_lane_put(q, l, q0 + i * D);
                        sg_lane_put(p, l, p0 + i * D);
                        for (int k = 0; k <= M; k++) mem[k * W + l] = 0.0;
                        double gs[NE];
                        sg_events(q0 + i * D, p0 + i * D, par, gs);
                        sg_init_sides(q0 + i * D, p0 + i * D, par, gs, side[l]);
                        for (int k = 0; k < NE; k++) g0[k * W + l] = gs[k];
                    }
                }
                active += run[l];
            }
            if (!active) break;
            memcpy(q1, q, sizeof q); memcpy(p1, p, sizeof p); memcpy(mem1, mem, sizeof mem);
            sg_gauss_lanes(q1, p1, par, dt, h, &opts, &tab, mem1, run, st, ngrad, niter, z);
            for (int l = 0; l < W; l++) {
                if (!run[l]) continue;
                double qa[D], pa[D], qb[D], pb[D], g1[NE], ga[NE];
                int fin = -2, evk = -1;
                sg_lane_get(q1, l, qb); sg_lane_get(p1, l, pb);
                for (int k = 0; k < NE; k++) ga[k] = g0[k * W + l];
                if (st[l] == SG_OK && !(sg_all_finite(qb, D) && sg_all_finite(pb, D))) st[l] = SG_NON_FINITE;
                if (st[l] != SG_OK) {
                    fin = st[l];
                    sg_lane_get(q, l, qa); sg_lane_get(p, l, pa);
                } else if (locating[l]) {   /* a real step of theta dt towards the object */
                    sg_locator *L = &loc[l];
                    sg_events(qb, pb, par, g1);
                    if (!isfinite(g1[L->k])) {
                        fin = SG_NON_FINITE;
                        memcpy(qa, L->q0, sizeof qa); memcpy(pa, L->p0, sizeof pa);
                    } else if (sg_loc_next(L, par, qb, pb, g1[L->k], &ngrad[l])) {
                        sg_crossing *x = &X[l][icand[l]];
                        x->k = L->k; x->dir = L->sgn > 0 ? -1 : 1; x->theta = L->thbest;
                        memcpy(x->q, L->qbest, sizeof x->q); memcpy(x->p, L->pbest, sizeof x->p);
                        if (++icand[l] < ncand[l]) {   /* the next crossing of the same step */
                            const int c = icand[l], k = cand[l][c];
                            sg_loc_init(L, &tab, k, csgn[l][c], L->q0, L->p0, Zloc[l], par, ga[k], ge[l][k], dt);
                        } else {
                            const int t = sg_finish_crossings(&E, &R[l], X[l], ncand[l], par,
                                                              (double)(steps[l] - 1) * dt, dt);
                            if (t >= 0) {
                                fin = SG_EVENT; evk = X[l][t].k;
                                memcpy(qa, X[l][t].q, sizeof qa); memcpy(pa, X[l][t].p, sizeof pa);
                            } else {   /* transparent only: on from the step's end */
                                locating[l] = 0; h[l] = dt;
                                sg_lane_put(q, l, qe[l]); sg_lane_put(p, l, pe[l]);
                                for (int k = 0; k <= M; k++) mem[k * W + l] = me[l][k];
                                for (int k = 0; k < NE; k++) g0[k * W + l] = ge[l][k];
                                memcpy(qa, qe[l], sizeof qa); memcpy(pa, pe[l], sizeof pa);
                                if (steps[l] >= max_steps) fin = SG_MAX_STEPS;
                            }
                        }
                    }
                } else {
                    sg_events(qb, pb, par, g1);
                    steps[l]++;
                    ncand[l] = sg_candidates(&E, side[l], g1, cand[l], csgn[l]);
                    sg_update_sides(side[l], g1);
                    if (ncand[l] > 0) {   /* stay at the step's start; locate from its polynomial */
                        memcpy(qe[l], qb, sizeof qb); memcpy(pe[l], pb, sizeof pb);
                        for (int k = 0; k <= M; k++) me[l][k] = mem1[k * W + l];
                        memcpy(ge[l], g1, sizeof g1);
                        sg_lane_get_z(z, l, Zloc[l]);
                        sg_lane_get(q, l, qa); sg_lane_get(p, l, pa);
                        const int k = cand[l][0];
                        icand[l] = 0;
                        sg_loc_init(&loc[l], &tab, k, csgn[l][0], qa, pa, Zloc[l], par, ga[k], g1[k], dt);
                        locating[l] = 1;
                    } else {
                        sg_lane_put(q, l, qb); sg_lane_put(p, l, pb);
                        for (int k = 0; k <= M; k++) mem[k * W + l] = mem1[k * W + l];
                        for (int k = 0; k < NE; k++) g0[k * W + l] = g1[k];
                        memcpy(qa, qb, sizeof qa); memcpy(pa, pb, sizeof pa);
                        if (steps[l] >= max_steps) fin = SG_MAX_STEPS;
                        else if ((steps[l] & 255) == 0 && *cancel) fin = -1;
                    }
                }
                if (fin == -2 && locating[l]) {   /* the next real step: theta dt from the start */
                    double m[M + 1];
                    sg_lane_get_z(mem, l, m);
                    m[M] = mem[M * W + l];
                    sg_loc_guess(&loc[l], &tab, &opts, Zloc[l], m);
                    sg_lane_put_z(mem, l, m);
                    mem[M * W + l] = m[M];
                    h[l] = loc[l].theta * dt;
                }
                if (fin != -2) {   /* the ray is finished: write it out, free the lane */
                    const long i = ray[l];
                    memcpy(q_out + i * D, qa, sizeof qa);
                    memcpy(p_out + i * D, pa, sizeof pa);
                    n_grad[i] = ngrad[l]; n_hess[i] = 0; n_newton[i] = niter[l];
                    n_steps[i] = steps[l];
                    status[i] = fin;
                    event[i] = evk;
                    run[l] = 0;
#ifdef _OPENMP
#pragma omp atomic
#endif
                    (*done)++;
                }
            }
        }
    }
}

#endif
