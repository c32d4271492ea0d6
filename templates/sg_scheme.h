/* Selects the integrator named by the SG_SCHEME_* macro and defines
 *   sg_scheme_ctx, sg_scheme_init(ctx), sg_step(q, p, par, h, opts, counters, ctx, mem)
 * with SG_MEM doubles of per-trajectory memory. */
#ifndef SG_SCHEME_H
#define SG_SCHEME_H

#include "sg_euler.h"

#if defined(SG_SCHEME_GL2) || defined(SG_SCHEME_GL4) || defined(SG_SCHEME_GL6) || defined(SG_SCHEME_GL8)
#  if defined(SG_SCHEME_GL2)
#    define SG_GAUSS_S 1
#  elif defined(SG_SCHEME_GL4)
#    define SG_GAUSS_S 2
#  elif defined(SG_SCHEME_GL6)
#    define SG_GAUSS_S 3
#  else
#    define SG_GAUSS_S 4
#  endif
#  include "sg_gauss.h"
typedef sg_tableau sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { sg_tableau_init(t); }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    return sg_gauss_step(q, p, par, h, o, c, t, mem);
}
#elif defined(SG_SCHEME_RK4)
#  include "sg_rk4.h"
typedef int sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { *t = 0; }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    (void)o; (void)t; (void)mem;
    return sg_rk4_step(q, p, par, h, c);
}
#elif defined(SG_SCHEME_SV) || defined(SG_SCHEME_YOSHIDA4) || defined(SG_SCHEME_BM4) || \
      defined(SG_SCHEME_YOSHIDA6) || defined(SG_SCHEME_KL6)
#  include "sg_explicit.h"
typedef int sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { *t = 0; }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    (void)o; (void)t; (void)mem;
    return sg_explicit_step(q, p, par, h, c);
}
#else
#  include "sg_compose.h"
typedef int sg_scheme_ctx;
static void sg_scheme_init(sg_scheme_ctx *t) { *t = 0; }
static inline int sg_step(double *q, double *p, const double *par, double h, const sg_options *o,
                          sg_counters *c, const sg_scheme_ctx *t, double *mem)
{
    (void)t; (void)mem;
    return sg_compose_step(q, p, par, h, o, c);
}
#endif

#endif
