/* symgen: common definitions for the integrator templates.
 * The generated header (SG_DIM, SG_NPAR, sg_H, sg_grad, sg_hess) is included
 * before this file. */
#ifndef SG_COMMON_H
#define SG_COMMON_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef SG_W   /* rays per packet: doubles per SIMD register (build.py passes it) */
#define SG_W 4
#endif

/* Outcome codes SG_OK, SG_NEWTON_FAILED, ...: written into the generated header
 * from symgen/outcomes.py, the one list of outcomes. */

typedef struct {
    double tol;      /* stop when the scaled update falls below tol; 0: at round-off */
    int maxiter;     /* Newton: give up (SG_NEWTON_FAILED) after this many */
    int fixed;       /* > 0: exactly this many iterations per solve (cost model) */
    int solver;      /* SG_NEWTON, or SG_FIXED_POINT (Gauss-Legendre: no Hessian, no LU) */
    int guess;       /* Gauss-Legendre: 1 = extrapolate the last collocation polynomial, 0 = zero */
} sg_options;

enum { SG_NEWTON = 0, SG_FIXED_POINT = 1 };

/* Lane-generic routines take the lane count W as a parameter and are always
 * inlined, so that each caller (W = 1: one trajectory; W = SG_W: a packet)
 * gets its own specialised code from one source. */
#define SG_ALWAYS static inline __attribute__((always_inline))

/* Per-trajectory counters. One "Hamiltonian evaluation" is one call of
 * sg_grad (the whole gradient at one point) or of sg_hess (the Hessian at one
 * point); evaluations = grad + hess. */
typedef struct {
    long grad, hess, newton;
} sg_counters;

static inline void sg_eval_grad(sg_counters *c, int part, const double *q, const double *p,
                                const double *par, double *dq, double *dp)
{
    c->grad++;
    sg_grad(part, q, p, par, dq, dp);
}

static inline void sg_eval_hess(sg_counters *c, int part, const double *q, const double *p,
                                const double *par, double *hqq, double *hqp, double *hpp)
{
    c->hess++;
    sg_hess(part, q, p, par, hqq, hqp, hpp);
}

static inline int sg_all_finite(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* A state a trajectory may go on from: finite, and inside H's domain (the
 * generated sg_in_domain: log, sqrt, ... arguments, step functions > 0); a
 * state can leave the domain and stay finite (H = p^2/2 + log q for q < 0). */
static inline int sg_state_ok(const double *q, const double *p, const double *par)
{
    return sg_all_finite(q, SG_DIM) && sg_all_finite(p, SG_DIM) && sg_in_domain(q, p, par);
}

/* Solve A X = B in place (B, n x r row-major, becomes X) by LU with partial
 * pivoting; A (n x n, row-major) is overwritten. Returns 0 when A is singular. */
static inline int sg_lu_solve_many(int n, int r, double *a, double *b)
{
    for (int k = 0; k < n; k++) {
        int piv = k;
        double best = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); piv = i; }
        if (!(best > 0.0)) return 0;
        if (piv != k) {
            for (int j = 0; j < n; j++) { double t = a[k * n + j]; a[k * n + j] = a[piv * n + j]; a[piv * n + j] = t; }
            for (int j = 0; j < r; j++) { double t = b[k * r + j]; b[k * r + j] = b[piv * r + j]; b[piv * r + j] = t; }
        }
        for (int i = k + 1; i < n; i++) {
            const double f = a[i * n + k] / a[k * n + k];
            if (f == 0.0) continue;
            for (int j = k + 1; j < n; j++) a[i * n + j] -= f * a[k * n + j];
            for (int j = 0; j < r; j++) b[i * r + j] -= f * b[k * r + j];
        }
    }
    for (int i = n - 1; i >= 0; i--)
        for (int j = 0; j < r; j++) {
            double s = b[i * r + j];
            for (int k = i + 1; k < n; k++) s -= a[i * n + k] * b[k * r + j];
            b[i * r + j] = s / a[i * n + i];
        }
    return 1;
}

/* A x = b: one right-hand side */
static inline int sg_lu_solve(int n, double *a, double *b) { return sg_lu_solve_many(n, 1, a, b); }

/* Stopping rule of the implicit solves (Newton and fixed point). nrm: the
 * update's max-norm scaled by max(1, |x|). Returns 1 converged, 0 go on, -1
 * failed, -2 the update is not finite. Converged when the update falls below
 * tol, or when it stops shrinking at round-off level (further iterations
 * would only stir round-off). tol = 0 (the default of Kernel.integrate): the
 * second rule alone, i.e. iterate to round-off. Stopping earlier (a fixed tol
 * such as 1e-14, or when the next update is predicted below 2.2e-16) leaves
 * an error that is correlated from step to step: the energy of the
 * Gauss-Legendre schemes with fixed-point iteration then drifts linearly
 * (docs/engine.md has the measurements). */
static inline int sg_newton_verdict(const sg_options *o, int it, double nrm, double prev)
{
    /* not finite at once: H itself is not finite there; later: the iteration diverged */
    if (!isfinite(nrm)) return it == 1 ? -2 : -1;
    if (o->fixed > 0) return it >= o->fixed ? 1 : 0;
    if (nrm <= o->tol) return 1;
    /* Newton converges quadratically: after an update below 1e-14 the error
     * left is ~1e-28, round-off already (iterating on only stirs it) */
    if (o->tol == 0.0 && o->solver == SG_NEWTON && nrm <= 1e-14) return 1;
    if (it >= 2 && nrm >= prev && nrm < 1e-10) return 1;
    /* to round-off, a cycle after the update was already below 1e-14 (a stage
     * crossing a kink of H back and forth): take it */
    if (o->tol == 0.0 && it >= 2 && nrm >= prev && prev < 1e-14) return 1;
    /* to round-off, but still shrinking slowly at maxiter (a kink of H): as
     * converged as it gets */
    if (it >= o->maxiter) return (o->tol == 0.0 && nrm < 1e-12) ? 1 : -1;
    return 0;
}

static inline int sg_verdict_status(int v)
{
    return v == -2 ? SG_NON_FINITE : SG_NEWTON_FAILED;
}

/* Double-double accumulation (hi + lo, about 106 bits) with fma, portable:
 * `long double` is 80-bit on x86 but a software 128-bit type on aarch64,
 * where it made the Gauss-Legendre step 2-3x slower. */
typedef struct { double hi, lo; } sg_dd;

/* s += (ahi + alo) * b */
static inline void sg_dd_madd(sg_dd *s, double ahi, double alo, double b)
{
    const double p = ahi * b, e = fma(ahi, b, -p) + alo * b;
    const double t = s->hi + p, bb = t - s->hi;
    s->lo += ((s->hi - (t - bb)) + (p - bb)) + e;   /* TwoSum's error term */
    s->hi = t;
}

/* (hi, lo) with hi + lo = a * b exactly */
static inline sg_dd sg_dd_prod(double a, double b)
{
    const double p = a * b;
    return (sg_dd){p, fma(a, b, -p)};
}

static inline double sg_scaled_norm(const double *dx, const double *x, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        double s = fabs(x[i]) > 1.0 ? fabs(x[i]) : 1.0;
        double r = fabs(dx[i]) / s;
        if (!(r <= m)) m = r;   /* also propagates NaN */
    }
    return m;
}

#endif
