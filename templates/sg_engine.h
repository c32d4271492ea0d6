/* The integration engine of Kernel.integrate: n trajectories, `steps` steps
 * of dt each (dt < 0: backward) from t0, on W lanes at once (W = 1: one
 * trajectory at a time; W = SG_W: SIMD packets, for the families with lane
 * steps). Threads pull trajectories from a shared counter one at a time; when
 * a lane's trajectory ends (all steps done, an event, or failed) the lane
 * takes the next one. Lanes never mix: each trajectory's numbers and counts
 * are those it has alone.
 *
 * Outputs: the states at the times t0 + (out_k[j] + out_theta[j]) dt,
 * j < n_out, sorted, 0 <= out_theta < 1 (out_theta = 0 only when out_k <= steps).
 * A time on the grid (theta = 0) is the state after out_k steps; a time inside
 * step k is a real step of theta dt from the state after k steps (for
 * Gauss-Legendre started from the collocation polynomial of step k), so it
 * has the order of the scheme; it costs one step's evaluations, which are
 * counted. The trajectory itself goes on from the full step.
 *
 * Events (a kernel with SG_NEVENTS, run with events = 1; sg_events.h): after
 * every step each lane compares the sides of its event functions at the
 * step's ends and locates its own crossings inside the step with real steps
 * of theta dt from the step's start, one trajectory's code (W = 1), so a lane
 * records what its trajectory records alone. A terminal crossing ends the
 * trajectory on the surface (status SG_EVENT); the output times of that step
 * after the crossing, and all later ones, stay unwritten. */
#ifndef SG_ENGINE_H
#define SG_ENGINE_H

typedef struct {
    long n;
    const double *q0, *p0, *par;
    long par_stride;           /* 0: one parameter vector for all; SG_NPAR: one per trajectory */
    double t0, dt;
    long steps;
    long n_out;
    const long *out_k;
    const double *out_theta;
    double tol;
    int maxiter, fixed, solver, guess, nthreads, packets;
    double *q_out, *p_out, *traj_q, *traj_p;   /* traj: n x n_out x SG_DIM */
    long *n_grad, *n_hess, *n_newton, *n_steps;
    int *status;
    /* events (used when events != 0 and the kernel has SG_NEVENTS) */
    int events;
    const int *ev_dir, *ev_term;   /* per event: direction (+1, -1, 0), terminal (1, 0) */
    long cap;                      /* crossings stored per trajectory */
    long *x_count;                 /* n: crossings counted (also beyond cap) */
    int *x_index, *x_dir;          /* n x cap */
    double *x_t, *x_q, *x_p;       /* n x cap (x SG_DIM) */
    int *ev_stop;                  /* n: the terminal event that ended it, -1 if none */
    double *t_end;                 /* n: the time where it ended */
} sg_run;

/* lane l's state to output slot j of its trajectory */
static inline void sg_engine_out(const sg_run *r, long i, long j, const double *q, const double *p,
                                 int W, int l)
{
    double *tq = r->traj_q + (i * r->n_out + j) * SG_DIM, *tp = r->traj_p + (i * r->n_out + j) * SG_DIM;
    for (int d = 0; d < SG_DIM; d++) { tq[d] = q[d * W + l]; tp[d] = p[d * W + l]; }
}

/* The scheme memory of a step re-taken from lane l's step start: zero but
 * the part the scheme keeps from step to step (keep: SG_MEM_NKEEP per lane). */
static inline void sg_engine_mem0(const double *keep, int W, int l, double *m)
{
    for (int a = 0; a < SG_MEM; a++) m[a] = 0.0;
    sg_lane_get(keep, W, l, SG_MEM_NKEEP, m + SG_MEM_KEEP);
}

#ifdef SG_NEVENTS
/* A lane's events: the side of each surface, g at the step's start, the record */
typedef struct {
    signed char side[SG_NEVENTS];
    double g0[SG_NEVENTS];
    sg_event_rec R;
} sg_lane_events;
#endif

/* One thread's share of the run on W lanes; W is a compile-time constant at
 * each call (the loops over lanes are unrolled and vectorised for it: inside
 * the OpenMP region a W passed through would be a run-time value, which made
 * every lane loop generic and one trajectory 2x slower). */
SG_ALWAYS void sg_engine_thread(const int W, const sg_run *r, const sg_options *o, const sg_scheme_ctx *cx,
                                long *next_traj)
{
    enum { D = SG_DIM };
    const sg_options opts = *o;
    const sg_scheme_ctx ctx = *cx;
#ifdef SG_NEVENTS
    const sg_event_cfg E = {r->ev_dir, r->ev_term};
#endif
    const double dt = r->dt;
    {
        double q[D * SG_W], p[D * SG_W], qb[D * SG_W], pb[D * SG_W], mem[SG_MEM * SG_W];
        double keep[(SG_MEM_NKEEP + 1) * SG_W], parl[SG_NPAR * SG_NL * SG_W], h[SG_W];
        const double *par_s[SG_W];
        long traj[SG_W], k[SG_W], io[SG_W];
        int run[SG_W], st[SG_W];
        sg_counters c[SG_W];
#ifdef SG_NEVENTS
        sg_lane_events ev[SG_W];
#endif
        for (int l = 0; l < W; l++) { run[l] = 0; traj[l] = -1; h[l] = dt; }
        for (;;) {
            int active = 0;
            for (int l = 0; l < W; l++) {
                while (!run[l]) {   /* refill the lane with the next trajectory */
                    long i;
#ifdef _OPENMP
#pragma omp atomic capture
#endif
                    i = (*next_traj)++;
                    if (i >= r->n) break;
                    traj[l] = i; k[l] = 0; io[l] = 0;
                    c[l] = (sg_counters){0, 0, 0};
                    par_s[l] = r->par + i * r->par_stride;
                    for (int a = 0; a < SG_NPAR; a++)
                        for (int s = 0; s < SG_NL; s++) parl[(a * SG_NL + s) * W + l] = par_s[l][a];
                    sg_lane_put(q, W, l, D, r->q0 + i * D);
                    sg_lane_put(p, W, l, D, r->p0 + i * D);
                    for (int m = 0; m < SG_MEM; m++) mem[m * W + l] = 0.0;
                    if (r->events) { r->ev_stop[i] = -1; r->t_end[i] = r->t0; }
#ifdef SG_NEVENTS
                    if (r->events) {
                        sg_lane_events *V = &ev[l];
                        V->R = sg_rec_of(i, r->cap, r->x_count, r->x_index, r->x_dir, r->x_t, r->x_q, r->x_p);
                        sg_events(r->q0 + i * D, r->p0 + i * D, par_s[l], V->g0);
                        sg_init_sides(r->q0 + i * D, r->p0 + i * D, par_s[l], V->g0, V->side);
                    }
#endif
                    while (io[l] < r->n_out && r->out_k[io[l]] == 0 && r->out_theta[io[l]] == 0.0)
                        sg_engine_out(r, i, io[l]++, q, p, W, l);
                    if (r->steps > 0) { run[l] = 1; break; }
                    sg_lane_get(q, W, l, D, r->q_out + i * D);   /* no steps: done at once */
                    sg_lane_get(p, W, l, D, r->p_out + i * D);
                    r->n_grad[i] = r->n_hess[i] = r->n_newton[i] = r->n_steps[i] = 0;
                    r->status[i] = SG_OK;
                }
                active += run[l];
            }
            if (!active) break;
            memcpy(qb, q, sizeof(double) * D * W);
            memcpy(pb, p, sizeof(double) * D * W);
            memcpy(keep, mem + SG_MEM_KEEP * W, sizeof(double) * SG_MEM_NKEEP * W);
#ifdef SG_LANES
            if (W > 1) sg_lanes_step(W, q, p, parl, dt, h, &opts, &ctx, mem, run, st, c);
            else
#endif
            /* one trajectory: the scheme's one copy of its step (Gauss-Legendre: out of
             * line, shared with the output times, events, trace and variational code),
             * the same numbers as its lane step on one lane */
            st[0] = sg_step(q, p, par_s[0], dt, &opts, &c[0], &ctx, mem);
            for (int l = 0; l < W; l++) {
                if (!run[l]) continue;
                const long i = traj[l];
                const double *pr = par_s[l];
                int s = st[l];
                double ql[D], pl[D], qa[D], pa[D], ma[SG_MEM];
                sg_lane_get(q, W, l, D, ql);
                sg_lane_get(p, W, l, D, pl);
                if (s == SG_OK && !sg_state_ok(ql, pl, pr)) s = SG_NON_FINITE;   /* finite, in H's domain */
                int cross = 0;         /* a surface changed side in this step */
                int stop = 0;          /* a terminal event ended it inside this step */
                double th_stop = 1.0;  /* ... at this fraction of the step */
                double qt[D], pt[D];
#ifdef SG_NEVENTS
                double g1[SG_NEVENTS];
                if (s == SG_OK && r->events) {
                    sg_events(ql, pl, pr, g1);
                    cross = sg_side_changed(ev[l].side, g1);
                    if (!cross) memcpy(ev[l].g0, g1, sizeof g1);
                }
#endif
                /* the step's start, from where the located and partial steps are
                 * taken (and where a failed trajectory stops) */
                if (s != SG_OK || cross || (io[l] < r->n_out && r->out_k[io[l]] == k[l])) {
                    sg_lane_get(qb, W, l, D, qa);
                    sg_lane_get(pb, W, l, D, pa);
                    sg_engine_mem0(keep, W, l, ma);
                }
#ifdef SG_NEVENTS
                if (cross) {
                    double m1[SG_MEM];
                    sg_lane_get(mem, W, l, SG_MEM, m1);
                    /* t0 + k dt, not a running sum: no accumulated round-off in the times */
                    s = sg_step_events(&E, &ev[l].R, ev[l].side, qa, pa, ma, m1, ev[l].g0, g1, pr, dt,
                                       r->t0 + (double)k[l] * dt, &opts, &c[l], &ctx, qt, pt,
                                       &r->ev_stop[i], &th_stop);
                    if (s == SG_EVENT) { stop = 1; s = SG_OK; }
                    memcpy(ev[l].g0, g1, sizeof g1);
                }
#endif
                /* output times inside this step (up to a terminal crossing): a real
                 * step of theta dt from its start */
                while (s == SG_OK && io[l] < r->n_out && r->out_k[io[l]] == k[l] &&
                       (!stop || r->out_theta[io[l]] <= th_stop)) {
                    const double theta = r->out_theta[io[l]];
                    double qo[D], po[D], mo[SG_MEM];
                    memcpy(qo, qa, sizeof qo); memcpy(po, pa, sizeof po); memcpy(mo, ma, sizeof mo);
#ifdef SG_FAMILY_GAUSS
                    if (opts.guess) {
                        double Z[SG_M];
                        sg_lane_get(mem + SG_MEM_Z * W, W, l, SG_M, Z);
                        sg_gauss_partial_guess(&ctx, theta, Z, mo);
                        mo[SG_MEM_FLAG] = 1.0;
                    }
#endif
                    s = sg_step(qo, po, pr, theta * dt, &opts, &c[l], &ctx, mo);
                    if (s == SG_OK && !sg_state_ok(qo, po, pr)) s = SG_NON_FINITE;
                    if (s == SG_OK) sg_engine_out(r, i, io[l]++, qo, po, 1, 0);
                }
                if (s != SG_OK) {   /* stop at the last good state */
                    memcpy(ql, qa, sizeof ql); memcpy(pl, pa, sizeof pl);
                } else if (stop) {  /* on the surface of the terminal event */
                    memcpy(ql, qt, sizeof ql); memcpy(pl, pt, sizeof pl);
                    s = SG_EVENT;
                    k[l]++;   /* the crossing step counts */
                } else {
                    k[l]++;
                    while (io[l] < r->n_out && r->out_k[io[l]] == k[l] && r->out_theta[io[l]] == 0.0)
                        sg_engine_out(r, i, io[l]++, q, p, W, l);
                    if (k[l] < r->steps) continue;
                }
                memcpy(r->q_out + i * D, ql, sizeof ql);
                memcpy(r->p_out + i * D, pl, sizeof pl);
                r->n_grad[i] = c[l].grad; r->n_hess[i] = c[l].hess; r->n_newton[i] = c[l].newton;
                r->n_steps[i] = k[l];
                r->status[i] = s;
                if (r->events)
                    r->t_end[i] = stop ? r->t0 + (double)(k[l] - 1) * dt + th_stop * dt
                                       : r->t0 + (double)k[l] * dt;
                run[l] = 0;
            }
        }
    }
}

SG_ALWAYS void sg_engine(const int W, const sg_run *r)
{
    const sg_options opts = {r->tol, r->maxiter, r->fixed, r->solver, r->guess};
    sg_scheme_ctx ctx;
    sg_scheme_init(&ctx);
    long next = 0;
    int nthreads = r->nthreads;
#ifdef _OPENMP
    if (nthreads < 1) nthreads = omp_get_max_threads();
    /* no more threads than packets: an idle thread's start and join cost
     * milliseconds on a busy machine, more than a short run itself */
    const long units = (r->n + W - 1) / W;
    if (units < nthreads) nthreads = units > 0 ? (int)units : 1;
#pragma omp parallel num_threads(nthreads)
#endif
    {
#ifdef SG_LANES   /* packets: only the families with lane steps (sg_integrate) */
        if (W > 1) sg_engine_thread(SG_W, r, &opts, &ctx, &next);
        else
#endif
        sg_engine_thread(1, r, &opts, &ctx, &next);
    }
}

#endif
