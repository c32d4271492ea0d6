/* Ray tracing: integrate each ray until it meets an object. Objects are the
 * generated event functions sg_events(q, p, par, g): g_k > 0 while the ray is
 * free, the ray ends on the first object whose g_k crosses zero. The crossing
 * is located inside the step by re-taking the step from its start with a
 * fraction theta of dt (Illinois regula falsi on theta), so the end point is
 * a point of the numerical solution, as accurate as the scheme itself. */
#ifndef SG_TRACE_H
#define SG_TRACE_H

/* Which event fires in a step: the first k whose g_k went from > 0 to <= 0;
 * if several, the one crossed earliest (by linear interpolation). */
static inline int sg_first_crossing(const double *g0, const double *g1)
{
    int best = -1;
    double tbest = 2.0;
    for (int k = 0; k < SG_NEVENTS; k++)
        if (g0[k] > 0.0 && !(g1[k] > 0.0)) {
            double t = isfinite(g1[k]) ? g0[k] / (g0[k] - g1[k]) : 0.0;
            if (t < tbest) { tbest = t; best = k; }
        }
    return best;
}

/* Locate the crossing of event k in the step (q, p) -> (q1, p1) of size h.
 * On return q, p hold the state on the object. */
static int sg_locate(int k, double *q, double *p, const double *par, double h,
                     const sg_options *o, sg_counters *c, const sg_scheme_ctx *ctx,
                     const double *mem0, double g0k, double g1k)
{
    double lo = 0.0, hi = 1.0, glo = g0k, ghi = g1k;
    double qs[SG_DIM], ps[SG_DIM], mem[SG_MEM], g[SG_NEVENTS];
    double qbest[SG_DIM], pbest[SG_DIM], gbest = INFINITY;
    int side = 0;
    for (int it = 0; it < 60; it++) {
        double th = isfinite(ghi) ? (lo * ghi - hi * glo) / (ghi - glo) : 0.5 * (lo + hi);
        if (!(th > lo && th < hi)) th = 0.5 * (lo + hi);
        memcpy(qs, q, sizeof qs); memcpy(ps, p, sizeof ps); memcpy(mem, mem0, sizeof mem);
        int st = sg_step(qs, ps, par, th * h, o, c, ctx, mem);
        if (st != SG_OK) return st;
        sg_events(qs, ps, par, g);
        if (!isfinite(g[k])) return SG_NON_FINITE;
        if (fabs(g[k]) < gbest) {   /* keep the point closest to the object */
            gbest = fabs(g[k]);
            memcpy(qbest, qs, sizeof qs); memcpy(pbest, ps, sizeof ps);
        }
        if (g[k] > 0.0) {
            lo = th; glo = g[k];
            if (side == 1) ghi *= 0.5;   /* Illinois: halve the stale end's weight */
            side = 1;
        } else {
            hi = th; ghi = g[k];
            if (side == -1) glo *= 0.5;
            side = -1;
        }
        if (gbest <= 1e-14 * (1.0 + fabs(g0k)) || (hi - lo) <= 1e-15) break;
    }
    memcpy(q, qbest, sizeof qbest);
    memcpy(p, pbest, sizeof pbest);
    return SG_EVENT;
}

/* Trace n rays. status: SG_EVENT (event[i] = which object), SG_MAX_STEPS,
 * SG_NEWTON_FAILED, SG_NON_FINITE. *cancel != 0 stops the remaining rays
 * (their status stays -1); *done counts finished rays for a progress bar. */
void sg_trace(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done,
              long static_chunk)
{
    const sg_options opts = {tol, maxiter, fixed, solver, guess};
    sg_scheme_ctx ctx;
    sg_scheme_init(&ctx);
#ifdef _OPENMP
    if (nthreads < 1) nthreads = omp_get_max_threads();
    /* dynamic, one ray at a time (default); static_chunk > 0 hands out fixed
     * blocks of rays in order (e.g. scanlines), as the paper did */
    if (static_chunk > 0) omp_set_schedule(omp_sched_static, (int)static_chunk);
    else omp_set_schedule(omp_sched_dynamic, 1);
#pragma omp parallel for schedule(runtime) num_threads(nthreads)
#endif
    for (long i = 0; i < n; i++) {
        status[i] = -1;
        event[i] = -1;
        if (*cancel) continue;
        double q[SG_DIM], p[SG_DIM], q1[SG_DIM], p1[SG_DIM], mem[SG_MEM], mem1[SG_MEM];
        double g0[SG_NEVENTS], g1[SG_NEVENTS];
        sg_counters c = {0, 0, 0};
        int st = SG_MAX_STEPS, ev = -1;
        long k;
        memcpy(q, q0 + i * SG_DIM, sizeof q);
        memcpy(p, p0 + i * SG_DIM, sizeof p);
        memset(mem, 0, sizeof mem);
        sg_events(q, p, par, g0);
        for (k = 0; k < max_steps; k++) {
            if ((k & 255) == 255 && *cancel) break;
            memcpy(q1, q, sizeof q); memcpy(p1, p, sizeof p); memcpy(mem1, mem, sizeof mem);
            int s = sg_step(q1, p1, par, dt, &opts, &c, &ctx, mem1);
            if (s == SG_OK && !(sg_all_finite(q1, SG_DIM) && sg_all_finite(p1, SG_DIM))) s = SG_NON_FINITE;
            if (s != SG_OK) { st = s; break; }
            sg_events(q1, p1, par, g1);
            int e = sg_first_crossing(g0, g1);
            if (e >= 0) {
                st = sg_locate(e, q, p, par, dt, &opts, &c, &ctx, mem, g0[e], g1[e]);
                ev = e;
                k++;
                break;
            }
            memcpy(q, q1, sizeof q); memcpy(p, p1, sizeof p); memcpy(mem, mem1, sizeof mem);
            memcpy(g0, g1, sizeof g0);
        }
        memcpy(q_out + i * SG_DIM, q, sizeof q);
        memcpy(p_out + i * SG_DIM, p, sizeof p);
        n_grad[i] = c.grad; n_hess[i] = c.hess; n_newton[i] = c.newton;
        n_steps[i] = k;
        status[i] = st;
        event[i] = ev;
#ifdef _OPENMP
#pragma omp atomic
#endif
        (*done)++;
    }
}

#endif
