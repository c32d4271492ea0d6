/* symgen kernel: the OpenMP loop over trajectories and the entry points called
 * from Python through cffi. Compiled as
 *     #include "sg_generated.h"   (the Hamiltonian, printed by symgen)
 *     #include "sg_kernel.c"      (this file)
 * with the defines of the kernel's contents (symgen/runtime/contents.py says
 * when each is given; what is left out, symgen compiles when first asked for):
 * -DSG_TRACE_ONLY (the kernels of scenes): only tracing, derivatives and energy;
 *     integrate and the variational equations are left out;
 * -DSG_VARIATIONAL: the variational equations (sg_variational; needs Hessians);
 * -DSG_NEWTON_PACKETS: Newton's method in SIMD packets (sg_scheme.h). */
#include "sg_common.h"
#include "sg_scheme.h"
#ifdef _OPENMP
#include <omp.h>
#endif
#ifdef SG_VARIATIONAL
#  ifndef SG_HAVE_HESS
#    error "SG_VARIATIONAL needs a header with Hessians"
#  endif
#include "sg_variational.h"
#endif
#ifdef SG_NEVENTS
#include "sg_trace.h"
#ifdef SG_FAMILY_GAUSS
#include "sg_packet.h"
#endif
#endif
#ifndef SG_TRACE_ONLY
#include "sg_engine.h"
#endif

/* entry points declared for cffi in symgen/runtime/ffi.py (which reads sg_run from sg_engine.h) */
int sg_dim(void) { return SG_DIM; }

int sg_openmp(void)
{
#ifdef _OPENMP
    return 1;
#else
    return 0;
#endif
}

void sg_energy(long n, const double *q, const double *p, const double *par, double *out)
{
    for (long i = 0; i < n; i++) out[i] = sg_H(0, q + i * SG_DIM, p + i * SG_DIM, par);
}

void sg_derivatives(int part, long n, const double *q, const double *p, const double *par,
                    double *dq, double *dp, double *hqq, double *hqp, double *hpp)
{
    for (long i = 0; i < n; i++) {
        const long o = i * SG_DIM, o2 = i * SG_DIM * SG_DIM;
        sg_grad(part, q + o, p + o, par, dq + o, dp + o);
        if (hqq) sg_hess(part, q + o, p + o, par, hqq + o2, hqp + o2, hpp + o2);
    }
}

#ifndef SG_TRACE_ONLY
/* Integrate (templates/sg_engine.h): packets when asked for and the scheme
 * has lane steps with these options, else one trajectory at a time. */
void sg_integrate(const sg_run *r)
{
#ifdef SG_LANES
    const sg_options o = {r->tol, r->maxiter, r->fixed, r->solver, r->guess};
    if (r->packets && sg_lanes_usable(&o)) { sg_engine(SG_W, r); return; }
#endif
    sg_engine(1, r);
}
#endif
