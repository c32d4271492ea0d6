/* The integrator of the kernel, selected by the SG_FAMILY_* macro of the
 * scheme's generated tables (symgen/integrators/ writes them into the
 * kernel's header). Every family defines
 *   sg_scheme_ctx, sg_scheme_init(ctx),
 *   sg_step(q, p, par, h, opts, counters, ctx, mem): one step of one trajectory,
 *   SG_MEM: doubles of scheme memory per trajectory,
 *   SG_NL: gradient points per lane in one lane call (the parameters' layout),
 * and the families that run packets (SG_LANES) also
 *   sg_lanes_step(W, q, p, parl, dt, h, opts, ctx, mem, run, st, counters),
 *   sg_lanes_usable(opts): whether packets apply with these options.
 * sg_step is sg_lanes_step on one lane where both exist, so a trajectory
 * gives the same numbers alone and in a packet. */
#ifndef SG_SCHEME_H
#define SG_SCHEME_H

#include "sg_lanes.h"
#include "sg_euler.h"

#if defined(SG_FAMILY_GAUSS)
#  include "sg_gauss.h"
#  define SG_LANES 1
typedef sg_tableau sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { sg_tableau_init(t); }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    return sg_gauss_step(q, p, par, h, o, c, t, mem);
}
/* Fixed-point iteration runs in packets in every kernel; Newton's method only
 * with -DSG_NEWTON_PACKETS (not the default: symgen/integrators/scheme.py,
 * Scheme.packets; symgen compiles it on first use, symgen/runtime/kernel.py) */
#if defined(SG_NEWTON_PACKETS) && !defined(SG_HAVE_HESS)
#  error "SG_NEWTON_PACKETS needs a header with Hessians"
#endif
static inline int sg_lanes_usable(const sg_options *o)
{
#ifdef SG_NEWTON_PACKETS
    (void)o;
    return 1;
#else
    return o->solver != SG_NEWTON;
#endif
}
SG_ALWAYS void sg_lanes_step(const int W, double *q, double *p, const double *parl, double dt,
                             const double *h, const sg_options *o, const sg_scheme_ctx *t,
                             double *mem, const int *run, int *st, sg_counters *c)
{
#ifdef SG_NEWTON_PACKETS
    if (o->solver == SG_NEWTON) sg_gauss_newton_lanes(W, q, p, parl, h, o, t, mem, run, st, c);
    else
#endif
    sg_gauss_fp_lanes(W, q, p, parl, dt, h, o, t, mem, run, st, c);
}
#elif defined(SG_FAMILY_ERK) || defined(SG_FAMILY_SPLIT)
#  if defined(SG_FAMILY_ERK)
#    include "sg_rk4.h"
#    define SG_LANE_FN sg_erk_lanes
#  else
#    include "sg_explicit.h"
#    define SG_LANE_FN sg_split_lanes
#  endif
typedef int sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { *t = 0; }
static inline int sg_lanes_usable(const sg_options *o) { (void)o; return 1; }
SG_ALWAYS void sg_lanes_step(const int W, double *q, double *p, const double *parl, double dt,
                             const double *h, const sg_options *o, const sg_scheme_ctx *t,
                             double *mem, const int *run, int *st, sg_counters *c)
{
    (void)dt; (void)o; (void)t;
    SG_LANE_FN(W, q, p, parl, h, mem, run, c);
    for (int l = 0; l < W; l++) st[l] = SG_OK;
}
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    int run = 1, st;
    sg_lanes_step(1, q, p, par, h, &h, o, t, mem, &run, &st, c);
    return st;
}
#elif defined(SG_FAMILY_COMPOSE)
#  include "sg_compose.h"
#  define SG_NL 1
typedef int sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { *t = 0; }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    (void)t; (void)mem;
    return sg_compose_step(q, p, par, h, o, c);
}
#else
#  error "no SG_FAMILY_* macro: the kernel's header lacks the scheme's tables"
#endif

#endif
