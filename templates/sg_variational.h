/* Variational equations of the discrete map: the Jacobian M = d y1 / d y0 of
 * each step (state order y = (q, p)), so that the state-transition matrix of
 * n steps is M_n ... M_1, and from it the largest Lyapunov exponent and MEGNO.
 *
 * Gauss-Legendre: the derivative of the collocation map itself. With the
 * stages Y_i = y0 + Z_i and F_i = Df(Y_i) = J Hess H(Y_i), differentiating
 * Z_i = h sum_j a_ij f(Y_j) gives for K_i = dY_i/dy0
 *     K_i - h sum_j a_ij F_j K_j = I       ((I - h A (x) F) K = 1 (x) I)
 *     M = I + h sum_i b_i F_i K_i,
 * one LU of the (s 2d) x (s 2d) matrix and 2d right-hand sides per step. The
 * map is symplectic, so M is symplectic up to round-off and the stages'
 * convergence.
 * Explicit splittings: the product of the stages' shears (a drift
 * q += a h dT/dp(p) has the tangent dq += a h T_pp dp, a kick dp -= b h V_qq dq),
 * exactly symplectic as well. Compositions of semi-implicit Euler substeps:
 * the product of the substeps' tangents (implicit, one D x D LU each),
 * symplectic too. rk4: the tangent of each stage (not symplectic). */
#ifndef SG_VARIATIONAL_H
#define SG_VARIATIONAL_H

#define SG_VN (2 * SG_DIM)   /* the state (q, p) */

/* F = Df at (q, p) in the order (q, p): dq/dt = H_p, dp/dt = -H_q */
static void sg_flow_jacobian(sg_counters *c, int part, const double *q, const double *p, const double *par,
                             double *F)
{
    enum { D = SG_DIM, N = SG_VN };
    double hqq[D * D], hqp[D * D], hpp[D * D];
    sg_eval_hess(c, part, q, p, par, hqq, hqp, hpp);
    for (int a = 0; a < D; a++)
        for (int b = 0; b < D; b++) {
            F[a * N + b] = hqp[b * D + a];              /* d(H_p_a)/dq_b */
            F[a * N + D + b] = hpp[a * D + b];          /* d(H_p_a)/dp_b */
            F[(D + a) * N + b] = -hqq[a * D + b];       /* -d(H_q_a)/dq_b */
            F[(D + a) * N + D + b] = -hqp[a * D + b];   /* -d(H_q_a)/dp_b */
        }
}

/* C = A B for n x n row-major matrices (C distinct from A and B) */
static void sg_matmul(int n, const double *A, const double *B, double *C)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += A[i * n + k] * B[k * n + j];
            C[i * n + j] = s;
        }
}

#ifdef SG_GAUSS_S
/* The Jacobian of the Gauss-Legendre step from (q0, p0) whose stage
 * increments are Z (sg_gauss_step's, kept in its memory at SG_MEM_Z). */
static int sg_gauss_tangent(const double *q0, const double *p0, const double *Z, const double *par, double h,
                            const sg_tableau *t, sg_counters *c, double *M)
{
    enum { D = SG_DIM, N = SG_VN, S = SG_S, SN = SG_S * SG_VN };
    double F[S][N * N], A[SN * SN], K[SN * N];
    for (int i = 0; i < S; i++) {
        double yq[D], yp[D];
        /* the stage Y_i = y0 + Z_i: the polynomial at its node c_i (the
         * Lagrange weights there are exactly 1 and 0) */
        sg_gauss_dense(t, t->c[i], q0, p0, Z, yq, yp);
        sg_flow_jacobian(c, 0, yq, yp, par, F[i]);
    }
    for (int i = 0; i < S; i++)
        for (int a = 0; a < N; a++) {
            for (int j = 0; j < S; j++) {
                const double w = h * t->a[i][j];
                for (int b = 0; b < N; b++)
                    A[(i * N + a) * SN + j * N + b] = (i == j && a == b) - w * F[j][a * N + b];
            }
            for (int b = 0; b < N; b++) K[(i * N + a) * N + b] = a == b;
        }
    if (!sg_lu_solve_many(SN, N, A, K)) return SG_NEWTON_FAILED;
    for (int a = 0; a < N; a++)
        for (int b = 0; b < N; b++) {
            double s = 0.0;
            for (int i = 0; i < S; i++) {
                double fk = 0.0;
                for (int m = 0; m < N; m++) fk += F[i][a * N + m] * K[(i * N + m) * N + b];
                s += t->b[i] * fk;
            }
            M[a * N + b] = (a == b) + h * s;
        }
    return SG_OK;
}
#endif

#ifdef SG_FAMILY_SPLIT
/* The splitting step with the tangent of each drift and kick applied to M */
static int sg_split_tangent_step(double *q, double *p, const double *par, double h, sg_counters *c,
                                 double *mem, double *M)
{
    enum { D = SG_DIM, N = SG_VN };
    double dq[D], dp[D], hqq[D * D], hqp[D * D], hpp[D * D];
    for (int i = 0; i < N * N; i++) M[i] = (i / N) == (i % N);
    for (int s = 0; s < SG_NFLOWS; s++) {
        const double a = sg_flow_coef[s];
        if (a == 0.0) continue;
        const double ah = a * h;
        const int part = sg_flow_part[s];
        sg_eval_grad(c, part, q, p, par, dq, dp);
        sg_eval_hess(c, part, q, p, par, hqq, hqp, hpp);
        if (part == SG_DRIFT) {   /* rows q of M += ah T_pp (rows p of M) */
            for (int i = 0; i < D; i++) sg_kahan_add(&q[i], &mem[i], ah * dp[i]);   /* as integrate */
            for (int i = 0; i < D; i++)
                for (int j = 0; j < N; j++) {
                    double s2 = 0.0;
                    for (int k = 0; k < D; k++) s2 += hpp[i * D + k] * M[(D + k) * N + j];
                    M[i * N + j] += ah * s2;
                }
        } else {                  /* rows p of M -= ah V_qq (rows q of M) */
            for (int i = 0; i < D; i++) sg_kahan_add(&p[i], &mem[D + i], -ah * dq[i]);
            for (int i = 0; i < D; i++)
                for (int j = 0; j < N; j++) {
                    double s2 = 0.0;
                    for (int k = 0; k < D; k++) s2 += hqq[i * D + k] * M[k * N + j];
                    M[(D + i) * N + j] -= ah * s2;
                }
        }
    }
    return SG_OK;
}
#endif

#ifdef SG_FAMILY_ERK
/* Explicit Runge-Kutta with the tangent of each stage:
 * dk_s = F(Y_s) (I + h sum_j a_sj dk_j), M = I + h sum_s b_s dk_s */
static int sg_erk_tangent_step(double *q, double *p, const double *par, double h, sg_counters *c, double *M)
{
    enum { D = SG_DIM, N = SG_VN, S = SG_ERK_S };
    double kq[S][D], kp[S][D], qs[D], ps[D], F[N * N], dk[S][N * N], Y[N * N], dq[D], dp[D];
    for (int s = 0; s < S; s++) {
        for (int i = 0; i < D; i++) {
            double aq = 0.0, ap = 0.0;
            for (int j = 0; j < s; j++) { aq += sg_erk_a[s][j] * kq[j][i]; ap += sg_erk_a[s][j] * kp[j][i]; }
            qs[i] = q[i] + h * aq; ps[i] = p[i] + h * ap;
        }
        sg_eval_grad(c, 0, qs, ps, par, dq, dp);
        for (int i = 0; i < D; i++) { kq[s][i] = dp[i]; kp[s][i] = -dq[i]; }
        sg_flow_jacobian(c, 0, qs, ps, par, F);
        for (int i = 0; i < N * N; i++) {
            double a = 0.0;
            for (int j = 0; j < s; j++) a += sg_erk_a[s][j] * dk[j][i];
            Y[i] = ((i / N) == (i % N)) + h * a;
        }
        sg_matmul(N, F, Y, dk[s]);
    }
    for (int i = 0; i < D; i++) {
        double bq = 0.0, bp = 0.0;
        for (int s = 0; s < S; s++) { bq += sg_erk_b[s] * kq[s][i]; bp += sg_erk_b[s] * kp[s][i]; }
        q[i] += h * bq; p[i] += h * bp;
    }
    for (int i = 0; i < N * N; i++) {
        double b = 0.0;
        for (int s = 0; s < S; s++) b += sg_erk_b[s] * dk[s][i];
        M[i] = ((i / N) == (i % N)) + h * b;
    }
    return SG_OK;
}
#endif

#ifdef SG_FAMILY_COMPOSE
/* The tangent of a semi-implicit Euler substep of part `part` applied to M
 * (M <- T M), with the part's Hessian at the substep's implicit point: for
 * sg_euler_p, p' = p - h H_q(q, p'), q' = q + h H_p(q, p') at (q, p'):
 *     (I + h H_qp) dp' = dp - h H_qq dq,   dq' = dq + h (H_pq dq + H_pp dp');
 * for the adjoint sg_euler_q at (q', p):
 *     (I - h H_pq) dq' = dq + h H_pp dp,   dp' = dp - h (H_qq dq' + H_qp dp).
 * Both are the substep applied to the quadratic Hamiltonian of the Hessian,
 * a symplectic map, so T is symplectic for any symmetric Hessian. */
static int sg_euler_tangent(int adjoint, int part, const double *q, const double *p, const double *par,
                            double h, sg_counters *c, double *M)
{
    enum { D = SG_DIM, N = SG_VN };
    double hqq[D * D], hqp[D * D], hpp[D * D], A[D * D], X[D * N], Y[D * N];
    sg_eval_hess(c, part, q, p, par, hqq, hqp, hpp);
    const double *Mq = M, *Mp = M + D * N;   /* rows q, rows p of M */
    const double sg = adjoint ? -1.0 : 1.0;
    for (int i = 0; i < D; i++)
        for (int k = 0; k < D; k++)   /* euler_p: I + h H_qp; adjoint: I - h H_pq */
            A[i * D + k] = (i == k) + sg * h * (adjoint ? hqp[k * D + i] : hqp[i * D + k]);
    for (int i = 0; i < D; i++)
        for (int j = 0; j < N; j++) {   /* the right-hand side */
            double s = 0.0;
            for (int k = 0; k < D; k++) s += (adjoint ? hpp[i * D + k] * Mp[k * N + j] : hqq[i * D + k] * Mq[k * N + j]);
            X[i * N + j] = adjoint ? Mq[i * N + j] + h * s : Mp[i * N + j] - h * s;
        }
    if (!sg_lu_solve_many(D, N, A, X)) return SG_NEWTON_FAILED;
    /* the explicit line: euler_p: dq' = dq + h (H_pq dq + H_pp dp'), X = dp';
     * adjoint: dp' = dp - h (H_qq dq' + H_qp dp), X = dq' */
    for (int i = 0; i < D; i++)
        for (int j = 0; j < N; j++) {
            double s = 0.0;
            for (int k = 0; k < D; k++)
                s += adjoint ? hqq[i * D + k] * X[k * N + j] + hqp[i * D + k] * Mp[k * N + j]
                             : hqp[k * D + i] * Mq[k * N + j] + hpp[i * D + k] * X[k * N + j];
            Y[i * N + j] = adjoint ? Mp[i * N + j] - h * s : Mq[i * N + j] + h * s;
        }
    /* adjoint: rows q <- X, rows p <- Y; else rows q <- Y, rows p <- X */
    memcpy(M, adjoint ? X : Y, sizeof X);
    memcpy(M + D * N, adjoint ? Y : X, sizeof X);
    return SG_OK;
}

/* The composition's step (sg_compose_step's substeps, the same states) with
 * each substep's tangent applied to M */
static int sg_compose_tangent_step(double *q, double *p, const double *par, double h, const sg_options *o,
                                   sg_counters *c, double *M)
{
    enum { D = SG_DIM, N = SG_VN };
    for (int i = 0; i < N * N; i++) M[i] = (i / N) == (i % N);
    for (int g = 0; g < SG_NGAMMA; g++)
        for (int s = 0; s < SG_NBASE; s++) {
            const double hs = h * sg_gamma[g] * sg_base_frac[s];
            const int adj = sg_base_adjoint[s], part = sg_base_part[s];
            double q0[D], p0[D];
            memcpy(q0, q, sizeof q0); memcpy(p0, p, sizeof p0);
            int st = adj ? sg_euler_q(part, q, p, par, hs, o, c) : sg_euler_p(part, q, p, par, hs, o, c);
            if (st != SG_OK) return st;
            /* the implicit point: (q, p') for euler_p, (q', p) for the adjoint */
            st = sg_euler_tangent(adj, part, adj ? q : q0, adj ? p0 : p, par, hs, c, M);
            if (st != SG_OK) return st;
        }
    return SG_OK;
}
#endif

/* One step (q, p) -> its end, with its Jacobian in M. */
static int sg_tangent_step(double *q, double *p, const double *par, double h, const sg_options *o,
                           sg_counters *c, const sg_scheme_ctx *ctx, double *mem, double *M)
{
#if defined(SG_FAMILY_GAUSS)
    double q0[SG_DIM], p0[SG_DIM];
    memcpy(q0, q, sizeof q0); memcpy(p0, p, sizeof p0);
    int st = sg_step(q, p, par, h, o, c, ctx, mem);
    if (st != SG_OK) return st;
    return sg_gauss_tangent(q0, p0, mem + SG_MEM_Z, par, h, ctx, c, M);
#elif defined(SG_FAMILY_ERK)
    (void)o; (void)ctx; (void)mem;
    return sg_erk_tangent_step(q, p, par, h, c, M);
#elif defined(SG_FAMILY_SPLIT)
    (void)o; (void)ctx;
    return sg_split_tangent_step(q, p, par, h, c, mem, M);
#else
    (void)ctx; (void)mem;
    return sg_compose_tangent_step(q, p, par, h, o, c, M);
#endif
}

/* Integrate n trajectories with their variational equations for `steps`
 * steps of size dt. w0 (n x 2d): each trajectory's initial tangent vector
 * (unit length). Per step: w <- M w, renormalised to unit length, its growth
 * r = |M w| summed as log r (the largest Lyapunov exponent lyap = sum log r /
 * t) and into MEGNO for a map (Cincotta & Simo 2000):
 *     Y_k = (k - 1)/k Y_{k-1} + 2 log r_k,   <Y>_k = ((k - 1) <Y>_{k-1} + Y_k) / k.
 * With stm != NULL also the state-transition matrix (n x 2d x 2d, (q, p)
 * order) M_steps ... M_1. save_every > 0: the states, lyap and <Y> at steps
 * 0, save_every, ... (n x nsave). A trajectory that fails stops there. */
void sg_variational(long n, const double *q0, const double *p0, const double *par, long par_stride,
                    double dt, long steps, long save_every,
                    double tol, int maxiter, int fixed, int solver, int guess, int nthreads,
                    const double *w0, double *q_out, double *p_out, double *stm, double *w_out,
                    double *lyap, double *megno_y, double *megno, double *traj_q, double *traj_p,
                    double *traj_lyap, double *traj_megno,
                    long *n_grad, long *n_hess, long *n_newton, long *n_steps, int *status)
{
    enum { D = SG_DIM, N = SG_VN };
    const sg_options opts = {tol, maxiter, fixed, solver, guess};
    sg_scheme_ctx ctx;
    sg_scheme_init(&ctx);
    const long nsave = save_every > 0 ? steps / save_every + 1 : 0;
#ifdef _OPENMP
    if (nthreads < 1) nthreads = omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads)
#endif
    for (long i = 0; i < n; i++) {
        double q[D], p[D], qt[D], pt[D], mem[SG_MEM], memt[SG_MEM], M[N * N], Phi[N * N], T[N * N], w[N], v[N];
        const double *pr = par + i * par_stride;
        sg_counters c = {0, 0, 0};
        int st = SG_OK;
        long k;
        double logsum = 0.0, Y = 0.0, Ybar = 0.0;
        memcpy(q, q0 + i * D, sizeof q);
        memcpy(p, p0 + i * D, sizeof p);
        memcpy(w, w0 + i * N, sizeof w);
        memset(mem, 0, sizeof mem);
        for (int a = 0; a < N * N; a++) Phi[a] = (a / N) == (a % N);
        if (nsave) {
            memcpy(traj_q + i * nsave * D, q, sizeof q);
            memcpy(traj_p + i * nsave * D, p, sizeof p);
            traj_lyap[i * nsave] = 0.0;
            traj_megno[i * nsave] = 0.0;
        }
        for (k = 0; k < steps; k++) {
            memcpy(qt, q, sizeof q); memcpy(pt, p, sizeof p); memcpy(memt, mem, sizeof mem);
            st = sg_tangent_step(qt, pt, pr, dt, &opts, &c, &ctx, memt, M);
            if (st == SG_OK && !(sg_state_ok(qt, pt, par) && sg_all_finite(M, N * N)))
                st = SG_NON_FINITE;
            if (st != SG_OK) break;
            double r = 0.0;
            for (int a = 0; a < N; a++) {
                double s = 0.0;
                for (int b = 0; b < N; b++) s += M[a * N + b] * w[b];
                v[a] = s; r += s * s;
            }
            r = sqrt(r);
            if (!(r > 0.0 && isfinite(r))) { st = SG_NON_FINITE; break; }
            for (int a = 0; a < N; a++) w[a] = v[a] / r;
            const double lr = log(r), kk = (double)(k + 1);
            logsum += lr;
            Y = (kk - 1.0) / kk * Y + 2.0 * lr;
            Ybar = ((kk - 1.0) * Ybar + Y) / kk;
            if (stm) { sg_matmul(N, M, Phi, T); memcpy(Phi, T, sizeof Phi); }
            memcpy(q, qt, sizeof q); memcpy(p, pt, sizeof p); memcpy(mem, memt, sizeof mem);
            if (nsave && (k + 1) % save_every == 0) {
                const long s = (k + 1) / save_every;
                memcpy(traj_q + (i * nsave + s) * D, q, sizeof q);
                memcpy(traj_p + (i * nsave + s) * D, p, sizeof p);
                traj_lyap[i * nsave + s] = logsum / (kk * fabs(dt));
                traj_megno[i * nsave + s] = Ybar;
            }
        }
        memcpy(q_out + i * D, q, sizeof q);
        memcpy(p_out + i * D, p, sizeof p);
        memcpy(w_out + i * N, w, sizeof w);
        if (stm) memcpy(stm + i * N * N, Phi, sizeof Phi);
        lyap[i] = k > 0 ? logsum / ((double)k * fabs(dt)) : 0.0;
        megno_y[i] = Y;
        megno[i] = Ybar;
        n_grad[i] = c.grad; n_hess[i] = c.hess; n_newton[i] = c.newton;
        n_steps[i] = k;
        status[i] = st;
    }
}

#endif
