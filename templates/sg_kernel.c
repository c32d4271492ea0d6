/* symgen kernel: the OpenMP loop over trajectories and the entry points called
 * from Python through cffi. Compiled as
 *     #include "sg_generated.h"   (the Hamiltonian, printed by symgen)
 *     #include "sg_kernel.c"      (this file) with -DSG_SCHEME_<NAME>        */
#include "sg_common.h"
#include "sg_scheme.h"
#ifdef _OPENMP
#include <omp.h>
#endif
#include "sg_variational.h"
#ifdef SG_NEVENTS
#include "sg_trace.h"
#ifdef SG_GAUSS_S
#include "sg_packet.h"
#endif
#endif

/* cffi declarations: keep in sync with symgen/runtime/kernel.py CDEF */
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

/* Integrate n trajectories for `steps` steps of size dt. With save_every > 0
 * the states at steps 0, save_every, 2 save_every, ... go to traj_q/traj_p
 * (n x (steps/save_every + 1) x SG_DIM). A trajectory that fails stops there:
 * its status says why, its state is the last good one, n_steps how far it got. */
void sg_integrate(long n, const double *q0, const double *p0, const double *par,
                  double dt, long steps, long save_every,
                  double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
                  double *q_out, double *p_out, double *traj_q, double *traj_p,
                  long *n_grad, long *n_hess, long *n_newton, long *n_steps, int *status)
{
    const sg_options opts = {tol, maxiter, fixed, solver, guess};
    sg_scheme_ctx ctx;
    sg_scheme_init(&ctx);
    const long nsave = save_every > 0 ? steps / save_every + 1 : 0;
#ifdef _OPENMP
    if (nthreads < 1) nthreads = omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads)
#endif
    for (long i = 0; i < n; i++) {
        double q[SG_DIM], p[SG_DIM], qt[SG_DIM], pt[SG_DIM], mem[SG_MEM];
        sg_counters c = {0, 0, 0};
        int st = SG_OK;
        long k = 0;
        memcpy(q, q0 + i * SG_DIM, sizeof q);
        memcpy(p, p0 + i * SG_DIM, sizeof p);
        memset(mem, 0, sizeof mem);
        if (nsave) {
            memcpy(traj_q + i * nsave * SG_DIM, q, sizeof q);
            memcpy(traj_p + i * nsave * SG_DIM, p, sizeof p);
        }
        for (k = 0; k < steps; k++) {
            memcpy(qt, q, sizeof q);
            memcpy(pt, p, sizeof p);
            st = sg_step(qt, pt, par, dt, &opts, &c, &ctx, mem);
            if (st == SG_OK && !(sg_all_finite(qt, SG_DIM) && sg_all_finite(pt, SG_DIM)))
                st = SG_NON_FINITE;
            if (st != SG_OK) break;
            memcpy(q, qt, sizeof q);
            memcpy(p, pt, sizeof p);
            if (nsave && (k + 1) % save_every == 0) {
                const long s = (k + 1) / save_every;
                memcpy(traj_q + (i * nsave + s) * SG_DIM, q, sizeof q);
                memcpy(traj_p + (i * nsave + s) * SG_DIM, p, sizeof p);
            }
        }
        memcpy(q_out + i * SG_DIM, q, sizeof q);
        memcpy(p_out + i * SG_DIM, p, sizeof p);
        n_grad[i] = c.grad;
        n_hess[i] = c.hess;
        n_newton[i] = c.newton;
        n_steps[i] = k;
        status[i] = st;
    }
}
