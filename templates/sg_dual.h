/* symgen: forward-mode dual numbers for autodiff mode (paper section 3.1).
 *
 * The generated header defines SG_DIM and then includes this file. The
 * independent variables are the SG_NV = 2 SG_DIM phase-space coordinates,
 * q[0..SG_DIM-1] first, then p[0..SG_DIM-1]. Parameters are constants (plain
 * doubles), never dual variables.
 *
 *   sg_d1   value and the SG_NV first partials: gradients (sg_grad)
 *   sg_d2   value, first partials and the SG_NV x SG_NV Hessian, of which only
 *           the upper triangle is stored and computed (SG_NH = SG_NV (SG_NV + 1) / 2
 *           entries, row-major, index SG_HIDX(i, j) for i <= j): the Newton
 *           Jacobian. With SG_DUAL_FULL defined, the whole square instead.
 *
 * Every operation is `static inline`, takes its dual operands by const pointer
 * and returns the result by value; the generated code is a sequence of
 *     const sg_d2 t7 = sg_d2_mul(&t3, &t6);
 * so every temporary is assigned once and the compiler keeps what it can in
 * registers.
 *
 * A unary function f is applied through its Taylor coefficients
 * (f(x), f'(x), f''(x)) at the value (sg_tc_<name>) and the chain rule
 * (sg_d1_chain, sg_d2_chain):
 *     y.d[i]  = f'(x) x.d[i]
 *     y.h[ij] = f'(x) x.h[ij] + f''(x) x.d[i] x.d[j]
 * and a binary function (atan2, dual ^ dual) likewise through its partials
 * (sg_tc2, sg_d1_chain2, sg_d2_chain2).
 *
 * Flop counts (symgen/codegen/autodiff.py OP_FLOPS and TC_FLOPS repeat them; keep both in
 * sync). Counting rule: every +, -, *, /, negation and libm call on a double is
 * one flop; comparisons, copies, seeds and branch selection are free; products
 * with the literals 1 and 0 do not exist in the code. With n = SG_NV and
 * m = SG_NH (n (n + 1) / 2, or n^2 with SG_DUAL_FULL) the costs are written
 * next to each function as
 *     "flops: <sg_d1 cost> | <sg_d2 cost>".
 * The Taylor-coefficient functions are written "flops: c1 + c2": c1 to get f
 * and f', c2 more for f''. In sg_d1 code f'' is dead and removed by the
 * compiler (the libm functions are pure with -fno-math-errno), so a sg_d1
 * function costs c1 + (its chain rule), a sg_d2 one c1 + c2 + (its chain rule).
 */
#ifndef SG_DUAL_H
#define SG_DUAL_H

#include <math.h>

#ifndef SG_DIM
#error "define SG_DIM before including sg_dual.h"
#endif

#define SG_NV (2 * SG_DIM)
#ifndef SG_DUAL_FULL
/* the packed upper triangle: position of the entry (i, j), i <= j */
#define SG_NH (SG_NV * (SG_NV + 1) / 2)
#define SG_HIDX(i, j) ((i) * SG_NV - ((i) * ((i) - 1)) / 2 + (j) - (i))
#define SG_J0(i) (i)
#else
/* SG_DUAL_FULL: the whole square, row-major. Every entry is computed (almost
 * twice the flops), but each row is a regular loop of SG_NV doubles, which
 * the compiler vectorises well when SG_NV is the vector width (see
 * symgen/codegen/autodiff.py FULL_HESSIAN_NV). */
#define SG_NH (SG_NV * SG_NV)
#define SG_HIDX(i, j) ((i) * SG_NV + (j))
#define SG_J0(i) 0
#endif

typedef struct { double v; double d[SG_NV]; } sg_d1;
typedef struct { double v; double d[SG_NV]; double h[SG_NH]; } sg_d2;

/* Taylor coefficients of a unary function at a point: f, f', f'' */
typedef struct { double f0, f1, f2; } sg_tc;
/* a binary function f(a, b) and its partials up to second order */
typedef struct { double f, fa, fb, faa, fab, fbb; } sg_tc2;

/* ------------------------------------------------------------------------ */
/* constants and independent variables                         flops: 0 | 0 */

static inline sg_d1 sg_d1_const(double c)
{
    sg_d1 y;
    y.v = c;
    for (int i = 0; i < SG_NV; i++) y.d[i] = 0.0;
    return y;
}

static inline sg_d2 sg_d2_const(double c)
{
    sg_d2 y;
    y.v = c;
    for (int i = 0; i < SG_NV; i++) y.d[i] = 0.0;
    for (int k = 0; k < SG_NH; k++) y.h[k] = 0.0;
    return y;
}

/* the k-th independent variable (k < SG_DIM: q[k]; else p[k - SG_DIM]) at value x */
static inline sg_d1 sg_d1_var(double x, int k)
{
    sg_d1 y = sg_d1_const(x);
    y.d[k] = 1.0;
    return y;
}

static inline sg_d2 sg_d2_var(double x, int k)
{
    sg_d2 y = sg_d2_const(x);
    y.d[k] = 1.0;
    return y;
}

/* ------------------------------------------------------------------------ */
/* linear operations                                                        */

/* a + b                                              flops: 1+n | 1+n+m */
static inline sg_d1 sg_d1_add(const sg_d1 *a, const sg_d1 *b)
{
    sg_d1 y;
    y.v = a->v + b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->d[i] + b->d[i];
    return y;
}

static inline sg_d2 sg_d2_add(const sg_d2 *a, const sg_d2 *b)
{
    sg_d2 y;
    y.v = a->v + b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->d[i] + b->d[i];
    for (int k = 0; k < SG_NH; k++) y.h[k] = a->h[k] + b->h[k];
    return y;
}

/* a - b                                              flops: 1+n | 1+n+m */
static inline sg_d1 sg_d1_sub(const sg_d1 *a, const sg_d1 *b)
{
    sg_d1 y;
    y.v = a->v - b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->d[i] - b->d[i];
    return y;
}

static inline sg_d2 sg_d2_sub(const sg_d2 *a, const sg_d2 *b)
{
    sg_d2 y;
    y.v = a->v - b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->d[i] - b->d[i];
    for (int k = 0; k < SG_NH; k++) y.h[k] = a->h[k] - b->h[k];
    return y;
}

/* -a                                                 flops: 1+n | 1+n+m */
static inline sg_d1 sg_d1_neg(const sg_d1 *a)
{
    sg_d1 y;
    y.v = -a->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = -a->d[i];
    return y;
}

static inline sg_d2 sg_d2_neg(const sg_d2 *a)
{
    sg_d2 y;
    y.v = -a->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = -a->d[i];
    for (int k = 0; k < SG_NH; k++) y.h[k] = -a->h[k];
    return y;
}

/* a + c, c a constant                                      flops: 1 | 1 */
static inline sg_d1 sg_d1_addc(const sg_d1 *a, double c)
{
    sg_d1 y = *a;
    y.v += c;
    return y;
}

static inline sg_d2 sg_d2_addc(const sg_d2 *a, double c)
{
    sg_d2 y = *a;
    y.v += c;
    return y;
}

/* c - a                                              flops: 1+n | 1+n+m */
static inline sg_d1 sg_d1_csub(double c, const sg_d1 *a)
{
    sg_d1 y = sg_d1_neg(a);
    y.v = c - a->v;
    return y;
}

static inline sg_d2 sg_d2_csub(double c, const sg_d2 *a)
{
    sg_d2 y = sg_d2_neg(a);
    y.v = c - a->v;
    return y;
}

/* c a                                                flops: 1+n | 1+n+m */
static inline sg_d1 sg_d1_scale(const sg_d1 *a, double c)
{
    sg_d1 y;
    y.v = c * a->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = c * a->d[i];
    return y;
}

static inline sg_d2 sg_d2_scale(const sg_d2 *a, double c)
{
    sg_d2 y;
    y.v = c * a->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = c * a->d[i];
    for (int k = 0; k < SG_NH; k++) y.h[k] = c * a->h[k];
    return y;
}

/* ------------------------------------------------------------------------ */
/* products and quotients                                                   */

/* a b: the paper's ret.value = value*a.value; ret.diff = value*a.diff + diff*a.value
 *                                                  flops: 1+3n | 1+3n+7m */
static inline sg_d1 sg_d1_mul(const sg_d1 *a, const sg_d1 *b)
{
    sg_d1 y;
    y.v = a->v * b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->v * b->d[i] + b->v * a->d[i];
    return y;
}

static inline sg_d2 sg_d2_mul(const sg_d2 *a, const sg_d2 *b)
{
    sg_d2 y;
    y.v = a->v * b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = a->v * b->d[i] + b->v * a->d[i];
    for (int i = 0, k = 0; i < SG_NV; i++)
        for (int j = SG_J0(i); j < SG_NV; j++, k++)
            y.h[k] = a->v * b->h[k] + b->v * a->h[k] + a->d[i] * b->d[j] + a->d[j] * b->d[i];
    return y;
}

/* a / b, from y b = a differentiated once and twice:
 *   y' = (a' - y b') / b,   y'' = (a'' - y b'' - y'_i b'_j - y'_j b'_i) / b
 *                                                  flops: 2+3n | 2+3n+7m */
static inline sg_d1 sg_d1_div(const sg_d1 *a, const sg_d1 *b)
{
    sg_d1 y;
    const double inv = 1.0 / b->v;
    y.v = a->v / b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = (a->d[i] - y.v * b->d[i]) * inv;
    return y;
}

static inline sg_d2 sg_d2_div(const sg_d2 *a, const sg_d2 *b)
{
    sg_d2 y;
    const double inv = 1.0 / b->v;
    y.v = a->v / b->v;
    for (int i = 0; i < SG_NV; i++) y.d[i] = (a->d[i] - y.v * b->d[i]) * inv;
    for (int i = 0, k = 0; i < SG_NV; i++)
        for (int j = SG_J0(i); j < SG_NV; j++, k++)
            y.h[k] = (a->h[k] - y.v * b->h[k] - y.d[i] * b->d[j] - y.d[j] * b->d[i]) * inv;
    return y;
}

/* ------------------------------------------------------------------------ */
/* the chain rule                                                           */

/* f(x) from f's Taylor coefficients at x.v       flops: tc + n | tc + 2n+3m */
static inline sg_d1 sg_d1_chain(const sg_d1 *x, sg_tc f)
{
    sg_d1 y;
    y.v = f.f0;
    for (int i = 0; i < SG_NV; i++) y.d[i] = f.f1 * x->d[i];
    return y;
}

static inline sg_d2 sg_d2_chain(const sg_d2 *x, sg_tc f)
{
    sg_d2 y;
    double g[SG_NV];                   /* f'' x.d[i] */
    y.v = f.f0;
    for (int i = 0; i < SG_NV; i++) {
        y.d[i] = f.f1 * x->d[i];
        g[i] = f.f2 * x->d[i];
    }
    for (int i = 0, k = 0; i < SG_NV; i++)
        for (int j = SG_J0(i); j < SG_NV; j++, k++)
            y.h[k] = f.f1 * x->h[k] + g[i] * x->d[j];
    return y;
}

/* f(a, b) from its partials at (a.v, b.v):
 *   y.d  = fa a.d + fb b.d
 *   y.h  = fa a.h + fb b.h + faa a.d a.d + fab (a.d b.d + b.d a.d) + fbb b.d b.d
 *                                               flops: tc + 3n | tc + 9n+7m */
static inline sg_d1 sg_d1_chain2(const sg_d1 *a, const sg_d1 *b, sg_tc2 f)
{
    sg_d1 y;
    y.v = f.f;
    for (int i = 0; i < SG_NV; i++) y.d[i] = f.fa * a->d[i] + f.fb * b->d[i];
    return y;
}

static inline sg_d2 sg_d2_chain2(const sg_d2 *a, const sg_d2 *b, sg_tc2 f)
{
    sg_d2 y;
    double ga[SG_NV], gb[SG_NV];       /* faa a.d + fab b.d,  fab a.d + fbb b.d */
    y.v = f.f;
    for (int i = 0; i < SG_NV; i++) {
        y.d[i] = f.fa * a->d[i] + f.fb * b->d[i];
        ga[i] = f.faa * a->d[i] + f.fab * b->d[i];
        gb[i] = f.fab * a->d[i] + f.fbb * b->d[i];
    }
    for (int i = 0, k = 0; i < SG_NV; i++)
        for (int j = SG_J0(i); j < SG_NV; j++, k++)
            y.h[k] = f.fa * a->h[k] + f.fb * b->h[k] + ga[i] * a->d[j] + gb[i] * b->d[j];
    return y;
}

/* ------------------------------------------------------------------------ */
/* Taylor coefficients of the elementary functions                          */

/* x^k for an integer k by repeated squaring; after inlining k is a constant,
 * the loop unrolls and the multiplication by the initial 1.0 folds away:
 * floor(log2 |k|) + popcount(|k|) - 1 multiplications, one division if k < 0 */
static inline double sg_ipow(double x, int k)
{
    unsigned int n = k < 0 ? (unsigned int)(-k) : (unsigned int)k;
    double r = 1.0, b = x;
    while (n) {
        if (n & 1u) r *= b;
        n >>= 1;
        if (n) b *= b;
    }
    return k < 0 ? 1.0 / r : r;
}

/* x^k, k integer >= 2 or < 0:   flops: ipow(k-2) + 3 + 1   (k = 2: 2 + 0) */
static inline sg_tc sg_tc_powi(double x, int k)
{
    const double x2 = sg_ipow(x, k - 2), x1 = x2 * x;
    return (sg_tc){x1 * x, k * x1, (double)k * (k - 1) * x2};
}

/* c / x:                        flops: 3 + 2 */
static inline sg_tc sg_tc_cdiv(double x, double c)
{
    const double f0 = c / x, f1 = -f0 / x;
    return (sg_tc){f0, f1, -2.0 * f1 / x};
}

/* x^(m/2), m odd, from s = sqrt(x):   flops: 1 + ipow(m) + ipow(m-2) + 1 + ipow(m-4) + 1 */
static inline sg_tc sg_tc_powh(double x, int m)
{
    const double s = sqrt(x), c = 0.5 * m;
    return (sg_tc){sg_ipow(s, m), c * sg_ipow(s, m - 2), c * (c - 1.0) * sg_ipow(s, m - 4)};
}

/* x^c, c a real constant (a literal or an expression of parameters; the
 * arithmetic on c is counted as if c were a runtime value):  flops: 4 + 4 */
static inline sg_tc sg_tc_powr(double x, double c)
{
    return (sg_tc){pow(x, c), c * pow(x, c - 1.0), c * (c - 1.0) * pow(x, c - 2.0)};
}

/* c^x, c > 0 a constant:        flops: 3 + 1 */
static inline sg_tc sg_tc_cpow(double x, double c)
{
    const double f0 = pow(c, x), l = log(c), f1 = l * f0;
    return (sg_tc){f0, f1, l * f1};
}

/* the Taylor coefficients of c f: folds a constant factor into a chain rule,
 * sg_d2_chain(&x, sg_tc_scale(sg_tc_sin(x.v), c)) = c sin(x)   flops: 2 + 1 */
static inline sg_tc sg_tc_scale(sg_tc f, double c)
{
    return (sg_tc){c * f.f0, c * f.f1, c * f.f2};
}

/* sqrt:                         flops: 2 + 2 */
static inline sg_tc sg_tc_sqrt(double x)
{
    const double s = sqrt(x), f1 = 0.5 / s;
    return (sg_tc){s, f1, -0.5 * f1 / x};
}

/* exp:                          flops: 1 + 0 */
static inline sg_tc sg_tc_exp(double x)
{
    const double e = exp(x);
    return (sg_tc){e, e, e};
}

/* log:                          flops: 2 + 2 */
static inline sg_tc sg_tc_log(double x)
{
    const double f1 = 1.0 / x;
    return (sg_tc){log(x), f1, -(f1 * f1)};
}

/* sin:                          flops: 2 + 1 */
static inline sg_tc sg_tc_sin(double x)
{
    const double s = sin(x);
    return (sg_tc){s, cos(x), -s};
}

/* cos:                          flops: 3 + 1 */
static inline sg_tc sg_tc_cos(double x)
{
    const double c = cos(x);
    return (sg_tc){c, -sin(x), -c};
}

/* tan: f' = 1 + tan^2           flops: 3 + 2 */
static inline sg_tc sg_tc_tan(double x)
{
    const double t = tan(x), f1 = 1.0 + t * t;
    return (sg_tc){t, f1, 2.0 * t * f1};
}

/* asin: f' = (1 - x^2)^(-1/2), f'' = x (1 - x^2)^(-3/2)     flops: 5 + 2 */
static inline sg_tc sg_tc_asin(double x)
{
    const double w = 1.0 - x * x, r = 1.0 / sqrt(w);
    return (sg_tc){asin(x), r, x * r / w};
}

/* acos: minus the derivatives of asin                        flops: 6 + 3 */
static inline sg_tc sg_tc_acos(double x)
{
    const double w = 1.0 - x * x, r = 1.0 / sqrt(w);
    return (sg_tc){acos(x), -r, -(x * r / w)};
}

/* atan: f' = 1/(1 + x^2), f'' = -2x f'^2                     flops: 4 + 3 */
static inline sg_tc sg_tc_atan(double x)
{
    const double f1 = 1.0 / (1.0 + x * x);
    return (sg_tc){atan(x), f1, -2.0 * x * f1 * f1};
}

/* sinh:                         flops: 2 + 0 */
static inline sg_tc sg_tc_sinh(double x)
{
    const double s = sinh(x);
    return (sg_tc){s, cosh(x), s};
}

/* cosh:                         flops: 2 + 0 */
static inline sg_tc sg_tc_cosh(double x)
{
    const double c = cosh(x);
    return (sg_tc){c, sinh(x), c};
}

/* tanh: f' = 1 - tanh^2, f'' = -2 tanh f'                     flops: 3 + 2 */
static inline sg_tc sg_tc_tanh(double x)
{
    const double t = tanh(x), f1 = 1.0 - t * t;
    return (sg_tc){t, f1, -2.0 * t * f1};
}

/* asinh: f' = (1 + x^2)^(-1/2), f'' = -x (1 + x^2)^(-3/2)    flops: 5 + 3 */
static inline sg_tc sg_tc_asinh(double x)
{
    const double w = 1.0 + x * x, r = 1.0 / sqrt(w);
    return (sg_tc){asinh(x), r, -(x * r) / w};
}

/* acosh: f' = (x^2 - 1)^(-1/2), f'' = -x (x^2 - 1)^(-3/2)    flops: 5 + 3 */
static inline sg_tc sg_tc_acosh(double x)
{
    const double w = x * x - 1.0, r = 1.0 / sqrt(w);
    return (sg_tc){acosh(x), r, -(x * r) / w};
}

/* atanh: f' = 1/(1 - x^2), f'' = 2x f'^2                     flops: 4 + 3 */
static inline sg_tc sg_tc_atanh(double x)
{
    const double f1 = 1.0 / (1.0 - x * x);
    return (sg_tc){atanh(x), f1, 2.0 * x * f1 * f1};
}

/* erf: f' = 2/sqrt(pi) exp(-x^2), f'' = -2x f'                flops: 5 + 2 */
static inline sg_tc sg_tc_erf(double x)
{
    const double f1 = 1.1283791670955126 * exp(-(x * x));
    return (sg_tc){erf(x), f1, -2.0 * x * f1};
}

/* sign(x) in {-1, 0, 1}, as sympy's sign and the symbolic printer */
static inline double sg_sign(double x)
{
    return (double)((x > 0.0) - (x < 0.0));
}

/* Abs: f' = sign(x), f'' = 0 (the delta at 0 is dropped)      flops: 2 + 0 */
static inline sg_tc sg_tc_abs(double x)
{
    return (sg_tc){fabs(x), sg_sign(x), 0.0};
}

/* sign: piecewise constant, derivative 0                      flops: 1 + 0 */
static inline sg_tc sg_tc_sign(double x)
{
    return (sg_tc){sg_sign(x), 0.0, 0.0};
}

/* atan2(a, b) with r2 = a^2 + b^2:
 *   fa = b/r2, fb = -a/r2, faa = -2ab/r2^2 = -fbb, fab = (a^2 - b^2)/r2^2
 *                                                             flops: 8 + 9 */
static inline sg_tc2 sg_tc2_atan2(double a, double b)
{
    const double i = 1.0 / (a * a + b * b), i2 = i * i, faa = -2.0 * a * b * i2;
    return (sg_tc2){atan2(a, b), b * i, -a * i, faa, (a - b) * (a + b) * i2, -faa};
}

/* a^b for two duals, a > 0:  fa = b a^b/a, fb = a^b log a,
 *   faa = (b - 1) fa / a, fab = fa log a + a^b / a, fbb = fb log a
 *                                                             flops: 6 + 7 */
static inline sg_tc2 sg_tc2_pow(double a, double b)
{
    const double f = pow(a, b), la = log(a), ia = 1.0 / a;
    const double fa = b * f * ia, fb = f * la;
    return (sg_tc2){f, fa, fb, (b - 1.0) * fa * ia, fa * la + f * ia, fb * la};
}

/* ------------------------------------------------------------------------ */
/* the dual versions                                                        */

/* f(x) for the unary functions: sg_d1_<name>(&x), sg_d2_<name>(&x) */
#define SG_DUAL_UNARY(name)                                                              \
    static inline sg_d1 sg_d1_##name(const sg_d1 *x) { return sg_d1_chain(x, sg_tc_##name(x->v)); } \
    static inline sg_d2 sg_d2_##name(const sg_d2 *x) { return sg_d2_chain(x, sg_tc_##name(x->v)); }

SG_DUAL_UNARY(sqrt)
SG_DUAL_UNARY(exp)
SG_DUAL_UNARY(log)
SG_DUAL_UNARY(sin)
SG_DUAL_UNARY(cos)
SG_DUAL_UNARY(tan)
SG_DUAL_UNARY(asin)
SG_DUAL_UNARY(acos)
SG_DUAL_UNARY(atan)
SG_DUAL_UNARY(sinh)
SG_DUAL_UNARY(cosh)
SG_DUAL_UNARY(tanh)
SG_DUAL_UNARY(asinh)
SG_DUAL_UNARY(acosh)
SG_DUAL_UNARY(atanh)
SG_DUAL_UNARY(erf)
SG_DUAL_UNARY(abs)
SG_DUAL_UNARY(sign)

/* with a constant second argument: x^k (integer), x^(m/2) (m odd), x^c (real),
 * c^x, c/x */
#define SG_DUAL_UNARY_ARG(name, argtype)                                                 \
    static inline sg_d1 sg_d1_##name(const sg_d1 *x, argtype c) { return sg_d1_chain(x, sg_tc_##name(x->v, c)); } \
    static inline sg_d2 sg_d2_##name(const sg_d2 *x, argtype c) { return sg_d2_chain(x, sg_tc_##name(x->v, c)); }

SG_DUAL_UNARY_ARG(powi, int)
SG_DUAL_UNARY_ARG(powh, int)
SG_DUAL_UNARY_ARG(powr, double)
SG_DUAL_UNARY_ARG(cpow, double)
SG_DUAL_UNARY_ARG(cdiv, double)

/* binary functions of two duals */
#define SG_DUAL_BINARY(name)                                                             \
    static inline sg_d1 sg_d1_##name(const sg_d1 *a, const sg_d1 *b) { return sg_d1_chain2(a, b, sg_tc2_##name(a->v, b->v)); } \
    static inline sg_d2 sg_d2_##name(const sg_d2 *a, const sg_d2 *b) { return sg_d2_chain2(a, b, sg_tc2_##name(a->v, b->v)); }

SG_DUAL_BINARY(atan2)
SG_DUAL_BINARY(pow)

/* Min and Max select the argument by its value (ties: the first); Piecewise
 * is a conditional expression on values in the generated code.  flops: 0 | 0 */
static inline sg_d1 sg_d1_min(const sg_d1 *a, const sg_d1 *b) { return b->v < a->v ? *b : *a; }
static inline sg_d2 sg_d2_min(const sg_d2 *a, const sg_d2 *b) { return b->v < a->v ? *b : *a; }
static inline sg_d1 sg_d1_max(const sg_d1 *a, const sg_d1 *b) { return b->v > a->v ? *b : *a; }
static inline sg_d2 sg_d2_max(const sg_d2 *a, const sg_d2 *b) { return b->v > a->v ? *b : *a; }

/* ------------------------------------------------------------------------ */
/* duals off the stack                                                      */

/* When a function's duals would take more than symgen/autodiff.py STACK_BUDGET
 * of stack (many variables: a sg_d2 of 2d = 100 variables is 41 kB), the
 * generated code keeps them in an array from here instead: one per thread and
 * type, allocated on first use and grown as needed, kept for the next call.
 * NULL when memory runs out (the caller then returns NaN: non_finite). */
#include <stdlib.h>
#define SG_DUAL_ARENA(T)                                                               \
    static inline T *T##_arena(long count)                                             \
    {                                                                                  \
        static __thread T *a = NULL;                                                   \
        static __thread long cap = 0;                                                  \
        if (count > cap) {                                                             \
            T *b = (T *)realloc(a, (size_t)count * sizeof(T));                         \
            if (!b) return NULL;                                                       \
            a = b;                                                                     \
            cap = count;                                                               \
        }                                                                              \
        return a;                                                                      \
    }
SG_DUAL_ARENA(sg_d1)
SG_DUAL_ARENA(sg_d2)

static inline void sg_nan_fill(double *x, int n)
{
    for (int i = 0; i < n; i++) x[i] = __builtin_nan("");
}

/* ------------------------------------------------------------------------ */
/* results in the layout of sg_grad and sg_hess                             */

static inline void sg_d1_gradient(const sg_d1 *r, double *dq, double *dp)
{
    for (int i = 0; i < SG_DIM; i++) {
        dq[i] = r->d[i];
        dp[i] = r->d[SG_DIM + i];
    }
}

/* hqq[i*d+j] = d2H/dq_i dq_j, hqp[i*d+j] = d2H/dq_i dp_j, hpp[i*d+j] = d2H/dp_i dp_j */
static inline void sg_d2_hessian(const sg_d2 *r, double *hqq, double *hqp, double *hpp)
{
    enum { D = SG_DIM };
    for (int i = 0; i < D; i++)
        for (int j = 0; j < D; j++) {
            const int lo = i < j ? i : j, hi = i < j ? j : i;
            hqq[i * D + j] = r->h[SG_HIDX(lo, hi)];
            hpp[i * D + j] = r->h[SG_HIDX(D + lo, D + hi)];
            hqp[i * D + j] = r->h[SG_HIDX(i, D + j)];
        }
}

#endif
