/* Ray tracing: integrate each ray until it meets an opaque object. Objects are
 * the generated event functions sg_events(q, p, par, g) (sg_events.h: sides,
 * directions, masks, opaque and transparent objects, the record of crossings).
 * A crossing is located inside the step by re-taking the step from its start
 * with a fraction theta of dt (sg_locator), so the located point is a point of
 * the numerical solution, as accurate as the scheme itself. */
#ifndef SG_TRACE_H
#define SG_TRACE_H

/* Event location inside a step of size h from (q0, p0) in which event k went
 * from g0 > 0 to g1 <= 0 (or, with sgn = -1, the other way). Every iterate is a real step of theta h from the
 * start, so the end point is a point of the numerical solution, as accurate as
 * the scheme. The first theta: where the step's dense output meets the object
 * (Gauss-Legendre: the collocation polynomial, whose increments also start the
 * real step), else regula falsi. Then Newton on theta, with the rate at which
 * the ray approaches the object at the real point (one gradient): 2-3 real
 * steps. Safeguarded by the bracket: Illinois regula falsi when Newton leaves
 * it. */
typedef struct {
    double lo, hi, glo, ghi;   /* g_k > 0 at lo, <= 0 at hi */
    int side;                  /* which end moved last (Illinois) */
} sg_bracket;

/* Move the end of the bracket that (x, gx) replaces; Illinois: halve the
 * stale end's weight when the same end moves twice. */
static inline void sg_bracket_update(sg_bracket *B, double x, double gx)
{
    if (gx > 0.0) { B->lo = x; B->glo = gx; if (B->side == 1) B->ghi *= 0.5; B->side = 1; }
    else          { B->hi = x; B->ghi = gx; if (B->side == -1) B->glo *= 0.5; B->side = -1; }
}

static inline double sg_bracket_falsi(const sg_bracket *B)
{
    double x = isfinite(B->ghi) ? (B->lo * B->ghi - B->hi * B->glo) / (B->ghi - B->glo) : 0.5 * (B->lo + B->hi);
    return (x > B->lo && x < B->hi) ? x : 0.5 * (B->lo + B->hi);
}

/* sgn: +1 for a falling crossing (g from > 0 to <= 0), -1 for a rising one;
 * the bracket and Newton work on sgn g, which falls in both cases. */
typedef struct {
    int k, it;
    sg_bracket b;
    double tol, theta, gbest, thbest, h, sgn;
    double q0[SG_DIM], p0[SG_DIM], qbest[SG_DIM], pbest[SG_DIM];
} sg_locator;

#ifdef SG_GAUSS_S
static double sg_dense_event(const sg_locator *L, const sg_tableau *t, const double *Z,
                             const double *par, double tau)
{
    double q[SG_DIM], p[SG_DIM], g[SG_NEVENTS];
    sg_gauss_dense(t, tau, L->q0, L->p0, Z, q, p);
    sg_events(q, p, par, g);
    return L->sgn * g[L->k];
}

/* theta in (0, 1) where the polynomial meets the object (Illinois on the
 * polynomial: event functions only, no gradients); NAN if it keeps its sign. */
static double sg_dense_root(const sg_locator *L, const sg_tableau *t, const double *Z, const double *par)
{
    sg_bracket B = {0.0, 1.0, sg_dense_event(L, t, Z, par, 0.0), sg_dense_event(L, t, Z, par, 1.0), 0};
    if (!(B.glo > 0.0 && B.ghi <= 0.0)) return NAN;
    double x = NAN;
    for (int it = 0; it < 100; it++) {
        x = sg_bracket_falsi(&B);
        const double gx = sg_dense_event(L, t, Z, par, x);
        if (!isfinite(gx)) return NAN;
        sg_bracket_update(&B, x, gx);
        if (fabs(gx) <= 0.1 * L->tol || B.hi - B.lo <= 1e-16) break;
    }
    return x;
}
#endif

/* dg_k/dtau along the flow of H at (q, p): grad g . (dH/dp, -dH/dq) */
static double sg_event_rate(int k, const double *q, const double *p, const double *par)
{
    double dq[SG_DIM], dp[SG_DIM], gq[SG_DIM], gp[SG_DIM], r = 0.0;
    sg_grad(0, q, p, par, dq, dp);
    sg_event_grad(k, q, p, par, gq, gp);
    for (int i = 0; i < SG_DIM; i++) r += gq[i] * dp[i] - gp[i] * dq[i];
    return r;
}

/* Z: the step's stage increments (dense output), or NULL; h: the step;
 * sgn: +1 falling, -1 rising crossing; g0k, g1k: g_k at the step's ends. */
static void sg_loc_init(sg_locator *L, const sg_scheme_ctx *ctx, int k, double sgn, const double *q0,
                        const double *p0, const double *Z, const double *par, double g0k, double g1k, double h)
{
    L->k = k; L->it = 0; L->h = h; L->sgn = sgn; L->thbest = 1.0;
    g0k *= sgn; g1k *= sgn;
    L->b = (sg_bracket){0.0, 1.0, g0k, g1k, 0};
    L->tol = 1e-14 * (1.0 + fabs(g0k));
    L->gbest = INFINITY;
    memcpy(L->q0, q0, sizeof L->q0); memcpy(L->p0, p0, sizeof L->p0);
    double th = NAN;
#ifdef SG_GAUSS_S
    if (Z) th = sg_dense_root(L, ctx, Z, par);
#else
    (void)ctx; (void)Z; (void)par;
#endif
    L->theta = (th > 0.0 && th < 1.0) ? th : sg_bracket_falsi(&L->b);
}

/* The start of the real step of theta h: the polynomial's increments Z (into
 * mem, the scheme memory) when the scheme has them and uses a guess. */
static void sg_loc_guess(const sg_locator *L, const sg_scheme_ctx *ctx, const sg_options *o,
                         const double *Z, double *mem)
{
#ifdef SG_GAUSS_S
    if (o->guess && Z) {
        sg_gauss_partial_guess(ctx, L->theta, Z, mem);
        mem[SG_S * SG_N] = 1.0;
    }
#else
    (void)L; (void)ctx; (void)o; (void)Z; (void)mem;
#endif
}

/* Take the real step's result (q, p) with g_k = gk; returns 1 when done (the
 * point closest to the object is in qbest, pbest), else sets the next theta
 * (counting the gradient that Newton's rate takes in *ngrad). */
/* noinline: out of line in every build, as when both trace loops call it; inlined into
 * the packet loop (its only caller under SG_PACKETS_ONLY) it made that loop 2x slower */
__attribute__((noinline)) static int sg_loc_next(sg_locator *L, const double *par, const double *q, const double *p,
                       double gk, long *ngrad)
{
    L->it++;
    gk *= L->sgn;
    if (fabs(gk) < L->gbest) {
        L->gbest = fabs(gk);
        L->thbest = L->theta;
        memcpy(L->qbest, q, sizeof L->qbest); memcpy(L->pbest, p, sizeof L->pbest);
    }
    sg_bracket_update(&L->b, L->theta, gk);
    if (L->gbest <= L->tol || L->b.hi - L->b.lo <= 1e-15 || L->it >= 60) return 1;
    /* Newton: d theta = -g / (dg/dtheta), dg/dtheta = h dg/dtau at the real point
     * (the numerical flow's rate, not the polynomial's, which is off by O(h^(s+1))) */
    const double rate = L->sgn * L->h * sg_event_rate(L->k, q, p, par);
    (*ngrad)++;
    const double th = rate != 0.0 ? L->theta - gk / rate : NAN;
    L->theta = (th > L->b.lo && th < L->b.hi) ? th : sg_bracket_falsi(&L->b);
    return 0;
}

/* Locate the crossing of event k (sgn: +1 falling, -1 rising) in the step
 * (q, p) -> (q1, p1) of size h; mem0, mem1: the scheme memory before and after
 * that step. On return q, p hold the state on the object and *theta the
 * fraction of the step at which the ray meets it. */
static int sg_locate(int k, double sgn, double *q, double *p, const double *par, double h,
                     const sg_options *o, sg_counters *c, const sg_scheme_ctx *ctx,
                     const double *mem0, const double *mem1, double g0k, double g1k, double *theta)
{
    double qs[SG_DIM], ps[SG_DIM], mem[SG_MEM], g[SG_NEVENTS];
    const double *Z = NULL;
#ifdef SG_GAUSS_S
    Z = mem1 + SG_MEM_Z;
#else
    (void)mem1;
#endif
    sg_locator L;
    sg_loc_init(&L, ctx, k, sgn, q, p, Z, par, g0k, g1k, h);
    for (;;) {
        memcpy(qs, q, sizeof qs); memcpy(ps, p, sizeof ps); memcpy(mem, mem0, sizeof mem);
        sg_loc_guess(&L, ctx, o, Z, mem);
        int st = sg_step(qs, ps, par, L.theta * h, o, c, ctx, mem);
        if (st != SG_OK) return st;
        sg_events(qs, ps, par, g);
        if (!isfinite(g[k])) return SG_NON_FINITE;
        if (sg_loc_next(&L, par, qs, ps, g[k], &c->grad)) break;
    }
    memcpy(q, L.qbest, sizeof L.qbest);
    memcpy(p, L.pbest, sizeof L.pbest);
    *theta = L.thbest;
    return SG_EVENT;
}

#include "sg_events.h"

/* A ray that starts where it may not go: in the stop region of an opaque object
 * (g_k < 0 for an object that stops rays where g falls, its mask > 0: the ray
 * ends on that object at step 0, *st = SG_EVENT, returns k); with a non-finite
 * g or outside H's domain (*st = SG_NON_FINITE, returns -2); else -1. Traced on,
 * such a ray would be reported as whatever it met next (a ray started outside
 * the sky sphere was "captured"). */
static inline int sg_start_inside(const sg_event_cfg *E, const double *q, const double *p, const double *par,
                                  const double *g0, int *st)
{
    for (int k = 0; k < SG_NEVENTS; k++)
        if (!isfinite(g0[k])) { *st = SG_NON_FINITE; return -2; }
    if (!sg_state_ok(q, p, par)) { *st = SG_NON_FINITE; return -2; }
    for (int k = 0; k < SG_NEVENTS; k++)
        if (E->term[k] && E->dir[k] == -1 && g0[k] < 0.0 && sg_event_mask(k, q, p, par) > 0.0) {
            *st = SG_EVENT;
            return k;
        }
    return -1;
}

/* Trace n rays. status: SG_EVENT (event[i] = the terminal object that ended
 * it), SG_MAX_STEPS, SG_NEWTON_FAILED, SG_NON_FINITE. ev_dir, ev_term: each
 * object's direction and whether it is opaque (sg_events.h); every counted
 * crossing goes to the record x_* (cap per ray, x_count[i] all crossings),
 * with x_s the evolution parameter at the crossing. *cancel != 0 stops the
 * remaining rays (their status stays -1); *done counts finished rays for a
 * progress bar. Left out with -DSG_PACKETS_ONLY (a scene's Gauss-Legendre kernel for
 * fixed-point iteration, which traces in packets: this loop takes 60% of gcc's time
 * there; symgen compiles the full kernel when one ray at a time is asked for). */
#ifndef SG_PACKETS_ONLY
void sg_trace(long n, const double *q0, const double *p0, const double *par,
              double dt, long max_steps, double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
              double *q_out, double *p_out, long *n_grad, long *n_hess, long *n_newton,
              long *n_steps, int *status, int *event, volatile int *cancel, long *done,
              const int *ev_dir, const int *ev_term, long cap, long *x_count, int *x_index, int *x_dir,
              double *x_s, double *x_q, double *x_p, long static_chunk)
{
    const sg_options opts = {tol, maxiter, fixed, solver, guess};
    const sg_event_cfg E = {ev_dir, ev_term};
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
        x_count[i] = 0;
        if (*cancel) continue;
        double q[SG_DIM], p[SG_DIM], q1[SG_DIM], p1[SG_DIM], mem[SG_MEM], mem1[SG_MEM];
        double g0[SG_NEVENTS], g1[SG_NEVENTS];
        signed char side[SG_NEVENTS];
        sg_counters c = {0, 0, 0};
        sg_event_rec R = sg_rec_of(i, cap, x_count, x_index, x_dir, x_s, x_q, x_p);
        int st = SG_MAX_STEPS, ev = -1;
        long k;
        memcpy(q, q0 + i * SG_DIM, sizeof q);
        memcpy(p, p0 + i * SG_DIM, sizeof p);
        memset(mem, 0, sizeof mem);
        sg_events(q, p, par, g0);
        sg_init_sides(q, p, par, g0, side);
        const int inside = sg_start_inside(&E, q, p, par, g0, &st); /* ends at step 0 */
        if (inside >= 0) ev = inside;
        for (k = 0; inside == -1 && k < max_steps; k++) {
            if ((k & 255) == 255 && *cancel) break;
            memcpy(q1, q, sizeof q); memcpy(p1, p, sizeof p); memcpy(mem1, mem, sizeof mem);
            int s = sg_step(q1, p1, par, dt, &opts, &c, &ctx, mem1);
            if (s == SG_OK && !sg_state_ok(q1, p1, par)) s = SG_NON_FINITE;
            if (s != SG_OK) { st = s; break; }
            sg_events(q1, p1, par, g1);
            double qt[SG_DIM], pt[SG_DIM], th;
            s = sg_step_events(&E, &R, side, q, p, mem, mem1, g0, g1, par, dt, (double)k * dt,
                               &opts, &c, &ctx, qt, pt, &ev, &th);
            if (s == SG_EVENT) { memcpy(q, qt, sizeof q); memcpy(p, pt, sizeof p); st = s; k++; break; }
            if (s != SG_OK) { st = s; break; }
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

#endif
