/* "The kernel one would write by hand": classical RK4 on Hamilton's equations
 * of the paper's eq. 11 with t removed (p_t = 1, rays traced into the past),
 * in the affine parameter, with a step proportional to r. No code generation,
 * no time transformation, no symplectic scheme: the derivatives are written
 * out by hand. Used by benchmarks/peers.py, which compiles it with
 *     cc -O3 -march=native -fopenmp -shared -fPIC
 * and calls it through cffi.
 *
 * With s = x.p and p_t = 1, eq. 11 reads
 *     H = -(1 + rg/r)/2 + |p|^2/2 - rg s^2 / (2 r^3) - rg s / r^2
 * so, with c = rg (s/r^3 + 1/r^2),
 *     dH/dp_i = p_i - c x_i
 *     dH/dx_i = rg x_i (1/(2 r^3) + 3 s^2/(2 r^5) + 2 s/r^4) - c p_i
 * and dx/dl = dH/dp, dp/dl = -dH/dx.
 *
 * A ray ends when r reaches the sky sphere R (status 1) or the horizon rg
 * (status 2); the crossing is located by re-taking the last step from its
 * start with a fraction of its length (Illinois regula falsi on the fraction,
 * until |r - r_object| < 1e-12 r_object), so the ray ends on the sphere, at a
 * point of the RK4 solution. Status 0: max_steps reached. */
#include <math.h>

/* flops counted by hand (an add, mul, div or sqrt is one; rg * ir2 shared by c and a):
 * one rhs 39; per step besides its 4 rhs: stage arithmetic 72, h = eps r and
 * the event test 13 */
#define PEER_FLOPS_RHS 39
#define PEER_FLOPS_STEP_EXTRA 85

static inline void rhs(const double *restrict y, double rg, double *restrict f)
{
    const double x = y[0], yy = y[1], z = y[2], px = y[3], py = y[4], pz = y[5];
    const double r2 = x * x + yy * yy + z * z;          /* 5 */
    const double s = x * px + yy * py + z * pz;         /* 5 */
    const double ir = 1.0 / sqrt(r2);                   /* 2 */
    const double ir2 = ir * ir;                         /* 1 */
    const double sr = s * ir;                           /* 1 */
    const double c = rg * ir2 * (sr + 1.0);             /* 3 */
    const double a = rg * ir2 * ir * (0.5 + 1.5 * sr * sr + 2.0 * sr);   /* 7 */
    f[0] = px - c * x;                                  /* 6 for the three */
    f[1] = py - c * yy;
    f[2] = pz - c * z;
    f[3] = c * px - a * x;                              /* 9 for the three */
    f[4] = c * py - a * yy;
    f[5] = c * pz - a * z;
}

/* one RK4 step of size h: y -> out */
static inline void rk4_step(const double *restrict y, double h, double rg, double *restrict out)
{
    double k1[6], k2[6], k3[6], k4[6], t[6];
    rhs(y, rg, k1);
    for (int i = 0; i < 6; i++) t[i] = y[i] + 0.5 * h * k1[i];
    rhs(t, rg, k2);
    for (int i = 0; i < 6; i++) t[i] = y[i] + 0.5 * h * k2[i];
    rhs(t, rg, k3);
    for (int i = 0; i < 6; i++) t[i] = y[i] + h * k3[i];
    rhs(t, rg, k4);
    for (int i = 0; i < 6; i++) out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

static inline double radius(const double *y)
{
    return sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
}

/* g > 0 while the ray is free: min(R - r, r - rg) decides which object is met */
static int locate(const double *y, double h, double rg, double target, double *out, long *nrhs)
{
    double lo = 0.0, hi = 1.0;
    double glo = radius(y) - target, ghi;
    double t[6];
    rk4_step(y, h, rg, t);
    ghi = radius(t) - target;
    *nrhs += 4;
    int side = 0;
    double best = INFINITY;
    for (int it = 0; it < 60; it++) {
        double th = (lo * ghi - hi * glo) / (ghi - glo);
        if (!(th > lo && th < hi)) th = 0.5 * (lo + hi);
        rk4_step(y, th * h, rg, t);
        *nrhs += 4;
        const double g = radius(t) - target;
        if (fabs(g) < best) {
            best = fabs(g);
            for (int i = 0; i < 6; i++) out[i] = t[i];
        }
        if (best <= 1e-12 * target) break;
        if ((g < 0) == (glo < 0)) {
            lo = th; glo = g;
            if (side == 1) ghi *= 0.5;
            side = 1;
        } else {
            hi = th; ghi = g;
            if (side == -1) glo *= 0.5;
            side = -1;
        }
    }
    return 0;
}

int peer_rk4_openmp(void)
{
#ifdef _OPENMP
    return 1;
#else
    return 0;
#endif
}

int peer_rk4_flops_rhs(void) { return PEER_FLOPS_RHS; }
int peer_rk4_flops_step_extra(void) { return PEER_FLOPS_STEP_EXTRA; }

/* Trace n rays: y0 (n x 6: x, y, z, px, py, pz), step h = eps * r at the
 * start of each step. Outputs the final states, steps taken, right-hand side
 * evaluations, and the status (1 sky, 2 horizon, 0 max_steps). */
void peer_rk4_trace(long n, const double *y0, double rg, double R, double eps, long max_steps,
                    int nthreads, double *y_out, long *steps, long *nrhs, int *status)
{
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 8) num_threads(nthreads)
#endif
    for (long i = 0; i < n; i++) {
        double y[6], y1[6];
        long k, ev = 4;
        int st = 0;
        for (int j = 0; j < 6; j++) y[j] = y0[6 * i + j];
        for (k = 0; k < max_steps; k++) {
            const double h = eps * radius(y);
            rk4_step(y, h, rg, y1);
            ev += 4;
            const double r1 = radius(y1);
            if (r1 >= R) { locate(y, h, rg, R, y1, &ev); st = 1; k++; }
            else if (r1 <= rg) { locate(y, h, rg, rg, y1, &ev); st = 2; k++; }
            for (int j = 0; j < 6; j++) y[j] = y1[j];
            if (st) break;
        }
        for (int j = 0; j < 6; j++) y_out[6 * i + j] = y[j];
        steps[i] = k;
        nrhs[i] = ev - 4;
        status[i] = st;
    }
}

/* n dependent integer adds, one per cycle on any core that retires an add a
 * cycle (the asm keeps the compiler from folding the loop): timed from Python
 * to estimate the clock where /proc/cpuinfo does not give it. */
long peer_clock_loop(long n)
{
    long s = 0;
    for (long i = 0; i < n; i++) {
        s += i;
        __asm__ volatile("" : "+r"(s));
    }
    return s;
}
