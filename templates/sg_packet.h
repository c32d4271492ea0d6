/* Ray tracing on packets of SG_W rays, one ray per SIMD lane (the paper's
 * Fig. 5b: vectorise across rays, not within one), with the lane step of
 * Kernel.integrate's engine (sg_gauss_fp_lanes; layout of sg_lanes.h).
 * Gauss-Legendre with fixed-point iteration: every lane iterates until its own
 * update passes the stopping rule; a converged lane is frozen while the packet
 * goes on for the others.
 * When a lane's ray ends, the lane takes the next ray: threads pull rays one
 * at a time from a shared counter, so the work is balanced dynamically. */
#ifndef SG_PACKET_H
#define SG_PACKET_H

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
    enum { D = SG_DIM, M = SG_M, W = SG_W, NE = SG_NEVENTS };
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
        double q[D * W], p[D * W], q1[D * W], p1[D * W], mem[SG_MEM * W], mem1[SG_MEM * W];
        double h[W], g0[NE * W], parl[SG_NPAR * SG_NL * W];
        long ray[W], steps[W];
        sg_counters cnt[W];
        int run[W], st[W], locating[W];
        sg_locator loc[W];
        double Zloc[W][M];   /* a locating lane's crossing step: its polynomial's increments */
        /* a locating lane: its candidates, the crossings located so far, and
         * the step's end, where it goes on if no opaque object ends it */
        int ncand[W], icand[W], cand[W][NE];
        double csgn[W][NE], qe[W][D], pe[W][D], me[W][SG_MEM], ge[W][NE];
        signed char side[W][NE];
        sg_crossing X[W][NE];
        sg_event_rec R[W];
        for (int a = 0; a < SG_NPAR * SG_NL; a++)
            for (int l = 0; l < W; l++) parl[a * W + l] = par[a / SG_NL];
        for (int l = 0; l < W; l++) { ray[l] = -1; run[l] = 0; }
        for (;;) {
            int active = 0;
            for (int l = 0; l < W; l++) {
                while (!run[l] && !*cancel) {   /* refill the lane with the next ray */
                    long i;
#ifdef _OPENMP
#pragma omp atomic capture
#endif
                    i = next++;
                    if (i >= n) break;
                    {
                        ray[l] = i; run[l] = 1; steps[l] = 0; cnt[l] = (sg_counters){0, 0, 0};
                        locating[l] = 0; h[l] = dt;
                        R[l] = sg_rec_of(i, cap, x_count, x_index, x_dir, x_s, x_q, x_p);
                        sg_lane_put(q, W, l, D, q0 + i * D);
                        sg_lane_put(p, W, l, D, p0 + i * D);
                        for (int k = 0; k < SG_MEM; k++) mem[k * W + l] = 0.0;
                        double gs[NE];
                        sg_events(q0 + i * D, p0 + i * D, par, gs);
                        sg_init_sides(q0 + i * D, p0 + i * D, par, gs, side[l]);
                        for (int k = 0; k < NE; k++) g0[k * W + l] = gs[k];
                        int s0, e0 = sg_start_inside(&E, q0 + i * D, p0 + i * D, par, gs, &s0);
                        if (e0 != -1) {   /* it ends where it starts, at step 0: the lane stays free */
                            memcpy(q_out + i * D, q0 + i * D, D * sizeof(double));
                            memcpy(p_out + i * D, p0 + i * D, D * sizeof(double));
                            n_grad[i] = n_hess[i] = n_newton[i] = n_steps[i] = 0;
                            status[i] = s0;
                            event[i] = e0 >= 0 ? e0 : -1;
                            run[l] = 0;
#ifdef _OPENMP
#pragma omp atomic
#endif
                            (*done)++;
                        }
                    }
                }
                active += run[l];
            }
            if (!active) break;
            memcpy(q1, q, sizeof q); memcpy(p1, p, sizeof p); memcpy(mem1, mem, sizeof mem);
            sg_gauss_fp_lanes(W, q1, p1, parl, dt, h, &opts, &tab, mem1, run, st, cnt);
            for (int l = 0; l < W; l++) {
                if (!run[l]) continue;
                double qa[D], pa[D], qb[D], pb[D], g1[NE], ga[NE];
                int fin = -2, evk = -1;
                sg_lane_get(q1, W, l, D, qb); sg_lane_get(p1, W, l, D, pb);
                for (int k = 0; k < NE; k++) ga[k] = g0[k * W + l];
                if (st[l] == SG_OK && !sg_state_ok(qb, pb, par)) st[l] = SG_NON_FINITE;
                if (st[l] != SG_OK) {
                    fin = st[l];
                    sg_lane_get(q, W, l, D, qa); sg_lane_get(p, W, l, D, pa);
                } else if (locating[l]) {   /* a real step of theta dt towards the object */
                    sg_locator *L = &loc[l];
                    sg_events(qb, pb, par, g1);
                    if (!isfinite(g1[L->k])) {
                        fin = SG_NON_FINITE;
                        memcpy(qa, L->q0, sizeof qa); memcpy(pa, L->p0, sizeof pa);
                    } else if (sg_loc_next(L, par, qb, pb, g1[L->k], &cnt[l].grad)) {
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
                                sg_lane_put(q, W, l, D, qe[l]); sg_lane_put(p, W, l, D, pe[l]);
                                for (int k = 0; k < SG_MEM; k++) mem[k * W + l] = me[l][k];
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
                        for (int k = 0; k < SG_MEM; k++) me[l][k] = mem1[k * W + l];
                        memcpy(ge[l], g1, sizeof g1);
                        sg_lane_get(mem1 + SG_MEM_Z * W, W, l, M, Zloc[l]);
                        sg_lane_get(q, W, l, D, qa); sg_lane_get(p, W, l, D, pa);
                        const int k = cand[l][0];
                        icand[l] = 0;
                        sg_loc_init(&loc[l], &tab, k, csgn[l][0], qa, pa, Zloc[l], par, ga[k], g1[k], dt);
                        locating[l] = 1;
                    } else {
                        sg_lane_put(q, W, l, D, qb); sg_lane_put(p, W, l, D, pb);
                        for (int k = 0; k < SG_MEM; k++) mem[k * W + l] = mem1[k * W + l];
                        for (int k = 0; k < NE; k++) g0[k * W + l] = g1[k];
                        memcpy(qa, qb, sizeof qa); memcpy(pa, pb, sizeof pa);
                        if (steps[l] >= max_steps) fin = SG_MAX_STEPS;
                        else if ((steps[l] & 255) == 0 && *cancel) fin = -1;
                    }
                }
                if (fin == -2 && locating[l]) {   /* the next real step: theta dt from the start */
                    double m[SG_MEM];
                    sg_lane_get(mem, W, l, SG_MEM, m);
                    sg_loc_guess(&loc[l], &tab, &opts, Zloc[l], m);
                    sg_lane_put(mem, W, l, SG_MEM, m);
                    h[l] = loc[l].theta * dt;
                }
                if (fin != -2) {   /* the ray is finished: write it out, free the lane */
                    const long i = ray[l];
                    memcpy(q_out + i * D, qa, sizeof qa);
                    memcpy(p_out + i * D, pa, sizeof pa);
                    n_grad[i] = cnt[l].grad; n_hess[i] = 0; n_newton[i] = cnt[l].newton;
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
