/* Events: crossings of the surfaces g_k(q, p) = 0 (the generated sg_events),
 * detected between the ends of every step and located inside it by the
 * locator of sg_trace.h (real steps of theta h from the step's start, so every
 * recorded state is a point of the numerical solution, as accurate as the
 * scheme). Used by the engine of Kernel.integrate (sg_engine.h) and by both trace loops.
 *
 * Each event has a side, g_k > 0 or g_k <= 0; a crossing is a change of side
 * between the two ends of a step: rising (to g_k > 0, direction +1) or falling
 * (to g_k <= 0, direction -1). An event watches one direction or both; a
 * located crossing counts only where the event's mask m_k(q, p) > 0
 * (sg_event_mask: 1 when the event has no mask). A counted crossing is
 * recorded; a terminal event also ends the trajectory there, a non-terminal
 * one leaves it untouched (it goes on from the end of the step, so recording
 * events never changes the trajectory). Crossings inside one step are recorded
 * in the order of their times. A double crossing within one step (g_k back on
 * its side at the step's end) is not seen: the step must resolve g_k. */
#ifndef SG_EVENTS_H
#define SG_EVENTS_H

typedef struct {
    const int *dir;    /* per event: +1 rising, -1 falling, 0 both */
    const int *term;   /* per event: 1 terminal (opaque), 0 not (transparent) */
} sg_event_cfg;

/* One trajectory's record: room for cap crossings; *count counts all crossings
 * that occurred, also those beyond cap (which are not stored). */
typedef struct {
    long cap, *count;
    int *index, *dir;
    double *t, *q, *p;
} sg_event_rec;

static inline sg_event_rec sg_rec_of(long i, long cap, long *count, int *index, int *dir, double *t,
                                     double *q, double *p)
{
    sg_event_rec R = {cap, count + i, NULL, NULL, NULL, NULL, NULL};
    if (cap > 0) {
        R.index = index + i * cap; R.dir = dir + i * cap; R.t = t + i * cap;
        R.q = q + i * cap * SG_DIM; R.p = p + i * cap * SG_DIM;
    }
    *R.count = 0;
    return R;
}

static inline void sg_record(sg_event_rec *R, int k, int d, double t, const double *q, const double *p)
{
    const long n = (*R->count)++;
    if (n >= R->cap) return;
    R->index[n] = k; R->dir[n] = d; R->t[n] = t;
    memcpy(R->q + n * SG_DIM, q, SG_DIM * sizeof *q);
    memcpy(R->p + n * SG_DIM, p, SG_DIM * sizeof *p);
}

/* The sides at the start. A trajectory that starts exactly on a surface
 * (g_k = 0: a Poincare section started on the section) takes the side it
 * moves into, so that the start itself is not reported as a crossing. */
static void sg_init_sides(const double *q, const double *p, const double *par, const double *g,
                          signed char *side)
{
    for (int k = 0; k < SG_NEVENTS; k++)
        side[k] = g[k] == 0.0 ? sg_event_rate(k, q, p, par) > 0.0 : g[k] > 0.0;
}

/* Events whose side changed in the step, in a direction they watch. */
static int sg_candidates(const sg_event_cfg *E, const signed char *side, const double *g1,
                         int *cand, double *sgn)
{
    int nc = 0;
    for (int k = 0; k < SG_NEVENTS; k++) {
        const int s1 = g1[k] > 0.0;
        if (s1 == side[k]) continue;
        const int d = s1 ? 1 : -1;
        if (E->dir[k] == 0 || E->dir[k] == d) { cand[nc] = k; sgn[nc] = -d; nc++; }
    }
    return nc;
}

/* Whether any surface changed side (before locating anything) */
static inline int sg_side_changed(const signed char *side, const double *g1)
{
    int any = 0;
    for (int k = 0; k < SG_NEVENTS; k++) any |= (g1[k] > 0.0) != side[k];
    return any;
}

static inline void sg_update_sides(signed char *side, const double *g1)
{
    for (int k = 0; k < SG_NEVENTS; k++) side[k] = g1[k] > 0.0;
}

typedef struct {
    int k, dir;
    double theta, q[SG_DIM], p[SG_DIM];
} sg_crossing;

/* Record the located crossings X of a step that started at parameter s0 with
 * size h: those with mask > 0, in order of time, up to and including the
 * first terminal one. Returns the index in X of that terminal crossing, or -1. */
/* noinline: see sg_loc_next (sg_trace.h) */
__attribute__((noinline)) static int sg_finish_crossings(const sg_event_cfg *E, sg_event_rec *R, sg_crossing *X, int nx,
                               const double *par, double s0, double h)
{
    int m = 0;
    for (int i = 0; i < nx; i++)
        if (sg_event_mask(X[i].k, X[i].q, X[i].p, par) > 0.0) {
            if (m != i) X[m] = X[i];
            m++;
        }
    for (int i = 1; i < m; i++)   /* insertion sort: a handful at most */
        for (int j = i; j > 0 && X[j].theta < X[j - 1].theta; j--) {
            sg_crossing tmp = X[j]; X[j] = X[j - 1]; X[j - 1] = tmp;
        }
    for (int i = 0; i < m; i++) {
        sg_record(R, X[i].k, X[i].dir, s0 + X[i].theta * h, X[i].q, X[i].p);
        if (E->term[X[i].k]) return i;
    }
    return -1;
}

/* The events of one step (q, p, mem0) -> (q1, p1, mem1) of size h that
 * started at parameter s0; g0, g1: the event functions at its ends. Returns
 * SG_OK (the trajectory goes on from the step's end), SG_EVENT (a terminal
 * crossing: (qt, pt) is the state on it, *kt the event, *theta_t the fraction
 * of the step where it lies) or the failure of a located step. */
static int sg_step_events(const sg_event_cfg *E, sg_event_rec *R, signed char *side,
                          const double *q, const double *p, const double *mem0, const double *mem1,
                          const double *g0, const double *g1, const double *par, double h, double s0,
                          const sg_options *o, sg_counters *c, const sg_scheme_ctx *ctx,
                          double *qt, double *pt, int *kt, double *theta_t)
{
    int cand[SG_NEVENTS];
    double sgn[SG_NEVENTS];
    const int nc = sg_candidates(E, side, g1, cand, sgn);
    sg_update_sides(side, g1);
    if (nc == 0) return SG_OK;
    sg_crossing X[SG_NEVENTS];
    for (int i = 0; i < nc; i++) {
        const int k = cand[i];
        X[i].k = k; X[i].dir = sgn[i] > 0 ? -1 : 1;
        memcpy(X[i].q, q, sizeof X[i].q); memcpy(X[i].p, p, sizeof X[i].p);
        int st = sg_locate(k, sgn[i], X[i].q, X[i].p, par, h, o, c, ctx, mem0, mem1, g0[k], g1[k], &X[i].theta);
        if (st != SG_EVENT) return st;
    }
    const int t = sg_finish_crossings(E, R, X, nc, par, s0, h);
    if (t < 0) return SG_OK;
    memcpy(qt, X[t].q, sizeof X[t].q); memcpy(pt, X[t].p, sizeof X[t].p);
    *kt = X[t].k;
    *theta_t = X[t].theta;
    return SG_EVENT;
}

#endif
