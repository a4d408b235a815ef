/*
 * HHT-alpha stepping loop of the coupled vehicle/track passage (the hot path of track_twin).
 *
 * This is a line-by-line transcription of the numpy reference implementation in
 * track_twin/core/passage.py (`_run_reference`); the tests hold the two together.  It is called
 * through ctypes; the module also has a trivial CPython init so that setuptools can build and
 * import it like any extension.
 *
 * Equations (downward positive, acceleration form of HHT-alpha, Hilber-Hughes-Taylor 1977):
 *   track:   M a + C v + K u = sum_k N_k F_k
 *   vehicle: Mv q'' + Cv q' + Kv q = g - E F
 *   contact: F_k = C_H max(delta_k, 0)^(3/2),  delta_k = q_wheel_k - N_k.u + eta_k
 * with A_t = M + (1+alpha) gamma dt C + (1+alpha) beta dt^2 K (Cholesky-factored, banded) and
 * A_v likewise.  Per step: one banded predictor solve for the track, the contact forces by
 * Newton on the condensed n_wheels system, then a local correction with the columns of A_t^-1
 * (stored over a window outside which they are below 1e-16 of their peak).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>
#include <stdlib.h>
#if defined(__SSE2__)
#include <xmmintrin.h>
#define TT_HAVE_MXCSR 1
#endif

#define MAXW 128
#define TT_MAXBW 16   /* generic path: bandwidths above 5 up to this (zero-padded) */

typedef struct {
    /* track */
    int n, bw;
    const double *Kd;             /* (2bw+1, n) diagonal storage of K (see ldl_solve) */
    int cnnz;                     /* C as triplets (row, col, value) */
    const int *ci, *cj;
    const double *cv;
    /* A_t = L D L^T, split in two (see split_solve): domain 1 = DOFs [0, m), separator
     * [m, m + bw), domain 2 = [m + bw, n) taken in reversed order, n2 = n - m - bw. */
    int m, n2;
    const double *Lcol1, *Lrow1, *Dinv1;   /* domain 1, layout of ldl_solve */
    const double *Lcol2, *Lrow2, *Dinv2;   /* domain 2 (reversed), same layout */
    const double *X1, *X2;        /* (bw, bw): separator rows of L against the bw DOFs of each
                                     domain next to it (domain 2 in reversed order) */
    const double *Ls, *Dsinv;     /* (bw, bw) unit lower factor of the Schur complement, (bw) */
    int W;                        /* window length of the stored A_t^-1 columns */
    const int *win_lo;            /* (n) first row of each stored column */
    const double *cols;           /* (n, W) */
    /* vehicle */
    int nv;
    const double *Avinv, *Kv, *Cv, *gv;  /* (nv, nv), (nv) */
    int nw;
    const int *wheel_dof;         /* (nw) */
    /* contact, per step 0..nsteps: element dofs and shape values, irregularity */
    int nsteps;
    const int *edof;              /* (nsteps+1, nw, 4) */
    const double *shp;            /* (nsteps+1, nw, 4) */
    const double *eta;            /* (nsteps+1, nw) */
    const double *gloc;           /* (nsteps+1, nw) local flexibility of the loaded element,
                                     m/N: rail deflection under a wheel = N.u + gloc F */
    const double *Fpresc;         /* (nsteps+1, nw) prescribed forces if nv == 0 */
    double CH, alpha, beta, gamma, dt, tol;
    int maxit;
    /* recording */
    int ns;                       /* sleepers */
    const int *sl_dof, *bl_dof, *seat_dof;  /* (ns); bl_dof -1: rigid subgrade */
    double kp, cp;
    int nn;                       /* rail nodes */
    const int *node_dof;          /* (nn), -1 constrained */
    int nmon;
    const int *mon_dof;           /* (nmon) */
    /* voided supports (see the header of the voids part below); nvd = 0: none, and the loop
     * is today's, operation for operation */
    int nvd;
    const int *vd_top, *vd_bot;   /* (nvd) sleeper and ballast DOF of each; bot -1: rigid subgrade */
    const double *vd_g;           /* (nvd) void at rest, m (> 0) */
    double kb, cb;                /* ballast spring stiffness N/m and damping N s/m */
    int Wy;                       /* window length of the stored y_j = A_t^-1 b_j */
    const int *y_lo;              /* (nvd) first row of each */
    const double *Y;              /* (nvd, Wy) */
    const double *H;              /* (nvd, nvd) H[i * nvd + j] = b_i . y_j */
    int max_set_it;               /* active-set iterations per step */
} Problem;

typedef struct {
    double *u, *v, *a;            /* (n) state in/out */
    double *q, *qd, *qdd;         /* (nv) */
    double *F;                    /* (nw) contact force at the current step, in/out */
    double *F_hist, *w_hist, *q_hist, *mon_hist;   /* (nsteps+1, nw|nw|nv|nmon) */
    double *d_max, *d_min, *bc_max, *rs_max, *rs_min;  /* (ns) */
    double *w_max, *w_min;        /* (nn) */
    int status, fail_step, newton_total, newton_max;
    int *open_steps;              /* (nvd) steps each voided support was open */
    int set_it_max, unsettled;    /* active-set iterations: most in a step, steps not settled */
} Output;

/*
 * Linear algebra of the track, laid out for speed (both built by passage.py):
 *  - K by diagonals: Kd[d * n + i] = K[i][i + d - bw], d = 0..2bw (zero outside);
 *  - C (nonzero only at the supports) as triplets;
 *  - L D L^T factors (unit lower L) of banded blocks: Lcol[j * bw + k] = L[j][j - bw + k]
 *    (row j of L, left of the diagonal), Lrow[i * bw + k] = L[i + 1 + k][i] (column i of L
 *    below the diagonal), Dinv = 1 / D.  Both triangular sweeps are then dot products; the term
 *    with the neighbouring unknown is applied last and that unknown carried in a register, so
 *    the critical path from one row to the next is a single multiply-add.
 * Work vectors are padded with bw zeros on both sides so that no loop needs a bounds test.
 */
/*
 * Solve A_t x = r with the factor split at a separator in the middle of the track:
 * with the ordering [domain 1, domain 2 reversed, separator] the L D L^T factor keeps the band
 * in each domain and couples them only through bw x bw blocks at the separator, so the two
 * triangular sweeps of the domains are independent chains run side by side (half the
 * latency of one sweep over the whole track).  Exact; built by passage.py (_split_layout).
 */
/* one row of a forward sweep: x[j] -= sum_k L[j][j-BW+k] x[j-BW+k], with the last BW values
 * of the sweep in the register window w[] (w[BW-1] the newest) */
#define SWEEP_ROW(BW, L, x, j, w)                                                           \
    do {                                                                                    \
        const double *l_ = (L) + (size_t)(j) * (BW);                                        \
        double s_ = (x)[j];                                                                 \
        for (int k_ = 0; k_ < (BW) - 1; ++k_) s_ -= l_[k_] * (w)[k_];                       \
        s_ -= l_[(BW) - 1] * (w)[(BW) - 1];                                                 \
        for (int k_ = 0; k_ < (BW) - 1; ++k_) (w)[k_] = (w)[k_ + 1];                        \
        (w)[(BW) - 1] = s_;                                                                 \
        (x)[j] = s_;                                                                        \
    } while (0)

/* one row of a backward sweep: x[i] -= sum_k L[i+1+k][i] x[i+1+k] (w[0] the newest) */
#define BACK_ROW(BW, L, x, i, w)                                                            \
    do {                                                                                    \
        const double *l_ = (L) + (size_t)(i) * (BW);                                        \
        double s_ = (x)[i];                                                                 \
        for (int k_ = (BW) - 1; k_ > 0; --k_) s_ -= l_[k_] * (w)[k_];                       \
        s_ -= l_[0] * (w)[0];                                                               \
        for (int k_ = (BW) - 1; k_ > 0; --k_) (w)[k_] = (w)[k_ - 1];                        \
        (w)[0] = s_;                                                                        \
        (x)[i] = s_;                                                                        \
    } while (0)

#define SPLIT_SOLVE_BODY(BW)                                                                \
    const int m = P->m, n2 = P->n2, n = P->n;                                               \
    const double *restrict Lc1 = P->Lcol1, *restrict Lc2 = P->Lcol2;                        \
    const double *restrict Lr1 = P->Lrow1, *restrict Lr2 = P->Lrow2;                        \
    double *restrict x1 = b1, *restrict x2 = b2;                                            \
    for (int j = 0; j < m; ++j) x1[j] = r[j];                                               \
    for (int j = 0; j < n2; ++j) x2[j] = r[n - 1 - j];                                      \
    const int nc = m < n2 ? m : n2;                                                         \
    double w1[(BW)] = {0}, w2[(BW)] = {0};                                                  \
    for (int j = 0; j < nc; ++j) {               /* forward sweeps, side by side */         \
        SWEEP_ROW(BW, Lc1, x1, j, w1);                                                      \
        SWEEP_ROW(BW, Lc2, x2, j, w2);                                                      \
    }                                                                                       \
    for (int j = nc; j < m; ++j) SWEEP_ROW(BW, Lc1, x1, j, w1);                             \
    for (int j = nc; j < n2; ++j) SWEEP_ROW(BW, Lc2, x2, j, w2);                            \
    double xs[(BW)];                                                                        \
    for (int a = 0; a < (BW); ++a) {             /* separator: forward */                   \
        double s = r[m + a];                                                                \
        for (int k = 0; k < (BW); ++k)                                                      \
            s -= P->X1[a * (BW) + k] * x1[m - (BW) + k] + P->X2[a * (BW) + k] * x2[n2 - (BW) + k]; \
        for (int c = 0; c < a; ++c) s -= P->Ls[a * (BW) + c] * xs[c];                       \
        xs[a] = s;                                                                          \
    }                                                                                       \
    for (int j = 0; j < m; ++j) x1[j] *= P->Dinv1[j];                                       \
    for (int j = 0; j < n2; ++j) x2[j] *= P->Dinv2[j];                                      \
    for (int a = 0; a < (BW); ++a) xs[a] *= P->Dsinv[a];                                    \
    for (int a = (BW) - 1; a >= 0; --a) {        /* separator: backward */                  \
        double s = xs[a];                                                                   \
        for (int c = a + 1; c < (BW); ++c) s -= P->Ls[c * (BW) + a] * xs[c];                \
        xs[a] = s;                                                                          \
    }                                                                                       \
    for (int k = 0; k < (BW); ++k) {             /* couple the domains to it */             \
        double s1 = 0.0, s2 = 0.0;                                                          \
        for (int a = 0; a < (BW); ++a) {                                                    \
            s1 += P->X1[a * (BW) + k] * xs[a];                                              \
            s2 += P->X2[a * (BW) + k] * xs[a];                                              \
        }                                                                                   \
        x1[m - (BW) + k] -= s1;                                                             \
        x2[n2 - (BW) + k] -= s2;                                                            \
    }                                                                                       \
    for (int k = 0; k < (BW); ++k) { w1[k] = 0.0; w2[k] = 0.0; }                            \
    for (int i = m - 1; i >= nc; --i) BACK_ROW(BW, Lr1, x1, i, w1);                         \
    for (int i = n2 - 1; i >= nc; --i) BACK_ROW(BW, Lr2, x2, i, w2);                        \
    for (int i = nc - 1; i >= 0; --i) {          /* backward sweeps, side by side */        \
        BACK_ROW(BW, Lr1, x1, i, w1);                                                       \
        BACK_ROW(BW, Lr2, x2, i, w2);                                                       \
    }                                                                                       \
    for (int j = 0; j < m; ++j) r[j] = x1[j];                                               \
    for (int a = 0; a < (BW); ++a) r[m + a] = xs[a];                                        \
    for (int j = 0; j < n2; ++j) r[n - 1 - j] = x2[j];

__attribute__((noinline)) static void split_solve_5(const Problem *P, double *restrict r, double *restrict b1, double *restrict b2)
{ SPLIT_SOLVE_BODY(5) }
__attribute__((noinline)) static void split_solve_4(const Problem *P, double *restrict r, double *restrict b1, double *restrict b2)
{ SPLIT_SOLVE_BODY(4) }
static void split_solve_n(const Problem *P, double *restrict r, double *restrict b1, double *restrict b2)
{ SPLIT_SOLVE_BODY(TT_MAXBW) }

static void split_solve(const Problem *P, double *r, double *b1, double *b2)
{
    if (P->bw == 5) split_solve_5(P, r, b1, b2);
    else if (P->bw == 4) split_solve_4(P, r, b1, b2);
    else split_solve_n(P, r, b1, b2);
}

/* r = -K zk, K by its 2bw+1 diagonals (zk padded by bw).  Written row by row with the diagonal
 * loop of constant length (unrolled, two interleaved accumulators), vectorised across rows. */
#define K_MATVEC_BODY(BW)                                                                   \
    for (int i = 0; i < n; ++i) {                                                           \
        double a0 = 0.0, a1 = 0.0;                                                          \
        for (int d = 0; d < 2 * (BW); d += 2) {                                             \
            a0 += Kd[(size_t)d * n + i] * zk[i + d - (BW)];                                 \
            a1 += Kd[(size_t)(d + 1) * n + i] * zk[i + d + 1 - (BW)];                       \
        }                                                                                   \
        a0 += Kd[(size_t)(2 * (BW)) * n + i] * zk[i + (BW)];                                \
        r[i] = -(a0 + a1);                                                                  \
    }

static void k_matvec_5(int n, const double *restrict Kd, const double *restrict zk, double *restrict r)
{ K_MATVEC_BODY(5) }
static void k_matvec_4(int n, const double *restrict Kd, const double *restrict zk, double *restrict r)
{ K_MATVEC_BODY(4) }
static void k_matvec_n(int n, int bw, const double *restrict Kd, const double *restrict zk,
                       double *restrict r)
{ K_MATVEC_BODY(bw) }

static void k_matvec(int n, int bw, const double *Kd, const double *zk, double *r)
{
    if (bw == 5) k_matvec_5(n, Kd, zk, r);
    else if (bw == 4) k_matvec_4(n, Kd, zk, r);
    else k_matvec_n(n, bw, Kd, zk, r);
}

/* r -= C zc with C as triplets: the damping sits at the supports only, so C is very sparse. */
static void c_submul(int nnz, const int *restrict ci, const int *restrict cj,
                     const double *restrict cv, const double *restrict zc, double *restrict r)
{
    for (int m = 0; m < nnz; ++m) r[ci[m]] -= cv[m] * zc[cj[m]];
}

#define TT_MAX(a, b) ((a) > (b) ? (a) : (b))
#define TT_MIN(a, b) ((a) < (b) ? (a) : (b))

/* solve small dense system J x = b (nw x nw) by Gaussian elimination with partial pivoting */
static int dense_solve(int m, double *J, double *b)
{
    for (int k = 0; k < m; ++k) {
        int p = k;
        double best = fabs(J[k * m + k]);
        for (int i = k + 1; i < m; ++i)
            if (fabs(J[i * m + k]) > best) { best = fabs(J[i * m + k]); p = i; }
        if (best == 0.0) return -1;
        if (p != k) {
            for (int j = 0; j < m; ++j) { double t = J[k * m + j]; J[k * m + j] = J[p * m + j]; J[p * m + j] = t; }
            double t = b[k]; b[k] = b[p]; b[p] = t;
        }
        for (int i = k + 1; i < m; ++i) {
            double f = J[i * m + k] / J[k * m + k];
            if (f == 0.0) continue;
            for (int j = k; j < m; ++j) J[i * m + j] -= f * J[k * m + j];
            b[i] -= f * b[k];
        }
    }
    for (int i = m - 1; i >= 0; --i) {
        double s = b[i];
        for (int j = i + 1; j < m; ++j) s -= J[i * m + j] * b[j];
        b[i] = s / J[i * m + i];
    }
    return 0;
}

static void record(const Problem *P, Output *O, int step, const double *wdisp)
{
    const double *u = O->u, *v = O->v;
    for (int k = 0; k < P->nw; ++k) {
        O->F_hist[(size_t)step * P->nw + k] = O->F[k];
        O->w_hist[(size_t)step * P->nw + k] = wdisp[k];
    }
    for (int i = 0; i < P->nv; ++i) O->q_hist[(size_t)step * P->nv + i] = O->q[i];
    for (int i = 0; i < P->nmon; ++i) O->mon_hist[(size_t)step * P->nmon + i] = u[P->mon_dof[i]];
    /* envelopes: initialised by the first record, then branch-free max/min */
    const int first = step == 0;
    for (int j = 0; j < P->ns; ++j) {
        double d = u[P->sl_dof[j]];
        double b = P->bl_dof[j] >= 0 ? u[P->bl_dof[j]] : 0.0;
        double w = P->seat_dof[j] >= 0 ? u[P->seat_dof[j]] : 0.0;
        double wv = P->seat_dof[j] >= 0 ? v[P->seat_dof[j]] : 0.0;
        double rs = P->kp * (w - d) + P->cp * (wv - v[P->sl_dof[j]]);
        O->d_max[j] = first ? d : TT_MAX(O->d_max[j], d);
        O->d_min[j] = first ? d : TT_MIN(O->d_min[j], d);
        O->bc_max[j] = first ? d - b : TT_MAX(O->bc_max[j], d - b);
        O->rs_max[j] = first ? rs : TT_MAX(O->rs_max[j], rs);
        O->rs_min[j] = first ? rs : TT_MIN(O->rs_min[j], rs);
    }
    for (int i = 0; i < P->nn; ++i) {
        double w = P->node_dof[i] >= 0 ? u[P->node_dof[i]] : 0.0;
        O->w_max[i] = first ? w : TT_MAX(O->w_max[i], w);
        O->w_min[i] = first ? w : TT_MIN(O->w_min[i], w);
    }
}

/*
 * Voided supports (the `voids` carry-over; the numpy reference is track_twin/core/passage/voids.py,
 * run_numpy_voids, which this follows step for step).  A voided support j pushes only once its
 * ballast spring's compression c_j = b_j.u has closed the void g_j; written as a correction of the
 * linear track, M a + C v + K u = f + sum_j r_j b_j with r_j = k_b g_j (closed) or
 * k_b c_j + c_b c_j' (open), weighted (1 + alpha) R_{n+1} - alpha R_n.  With the open set O the
 * step matrix is A_O = A_t - S sum_{j in O} b_j b_j^T, S = (1 + alpha)(k_b beta dt^2 + c_b gamma dt).
 * Instead of refactoring A_O, the kernel keeps the split factor of A_t and uses the Woodbury
 * identity with the columns y_j = A_t^-1 b_j (stored over a window, like the contact columns):
 *   A_O^-1 w = A_t^-1 w + Y_O Cap^-1 Y_O^T w,   Cap = I / S - H_OO,   H_ij = b_i . y_j,
 * Cap symmetric positive definite (A_O keeps the masses).  Per step one banded solve, as without
 * voids; the active-set iteration (the set of the previous step, solve, the set the new state
 * gives, until it repeats) then works on the small quantities only: the compressions b_i.a,
 * the wheel interpolations N_k.a, and the m x m system of the m open supports.  The state
 * vector is formed once, with the set the iteration settled on.
 */
typedef struct {
    double *R;                    /* (nvd) correction force of the previous step, N */
    int *open, *guess, *now, *olist;
    double *cu, *rstar, *cxb, *drho, *c, *beta, *gam;   /* (nvd) */
    double *Q;                    /* (nw, nvd) Q[k * nvd + j] = N_k . y_j */
    double *Cap, *CQ;             /* (nvd, nvd) factor of Cap; (nvd, nw) Cap^-1 Q_O^T */
    double *G0, *nut, *nxb, *Fin; /* (nw, nw), (nw), (nw), (nw) */
} VoidWork;

static double comp_of(const Problem *P, int j, const double *x)
{
    const int b = P->vd_bot[j];
    return x[P->vd_top[j]] - (b >= 0 ? x[b] : 0.0);
}

/* Cholesky A = L L^T of an m x m SPD matrix in place (lower triangle); -1 if not SPD */
static int small_chol(int m, double *A)
{
    for (int j = 0; j < m; ++j) {
        double d = A[j * m + j];
        for (int k = 0; k < j; ++k) d -= A[j * m + k] * A[j * m + k];
        if (!(d > 0.0)) return -1;
        d = sqrt(d);
        A[j * m + j] = d;
        for (int i = j + 1; i < m; ++i) {
            double s = A[i * m + j];
            for (int k = 0; k < j; ++k) s -= A[i * m + k] * A[j * m + k];
            A[i * m + j] = s / d;
        }
    }
    return 0;
}

static void small_chol_solve(int m, const double *L, double *b)
{
    for (int i = 0; i < m; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= L[i * m + k] * b[k];
        b[i] = s / L[i * m + i];
    }
    for (int i = m - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < m; ++k) s -= L[k * m + i] * b[k];
        b[i] = s / L[i * m + i];
    }
}

/* y_j at DOF d (zero outside its window) */
static inline double y_at(const Problem *P, int j, int d)
{
    const int off = d - P->y_lo[j];
    return (off >= 0 && off < P->Wy) ? P->Y[(size_t)j * P->Wy + off] : 0.0;
}

/* Newton on the condensed contact system, F in/out; returns 1 when converged, *it_out the
 * iterations (the loop of the void-free path, line for line) */
static int contact_newton(const Problem *P, double *F, const double *G, const double *dstar,
                          double *J, double *R, int *it_out)
{
    const int nw = P->nw;
    int it = 0, ok = 0;
    for (it = 1; it <= P->maxit; ++it) {
        double fmax = 0.0;
        for (int k = 0; k < nw; ++k) {
            double dl = dstar[k];
            for (int j = 0; j < nw; ++j) dl -= G[k * nw + j] * F[j];
            double dp = dl > 0.0 ? dl : 0.0;
            double sq = sqrt(dp);
            R[k] = -(F[k] - P->CH * dp * sq);
            double kk = 1.5 * P->CH * sq;
            for (int j = 0; j < nw; ++j) J[k * nw + j] = kk * G[k * nw + j] + (j == k ? 1.0 : 0.0);
        }
        if (dense_solve(nw, J, R) != 0) break;
        for (int k = 0; k < nw; ++k) {
            F[k] += R[k];
            if (F[k] < 0.0) F[k] = 0.0;
            if (fabs(R[k]) > fmax) fmax = fabs(R[k]);
        }
        if (fmax <= P->tol) { ok = 1; break; }
    }
    *it_out = it;
    return ok;
}

/*
 * The contact and the open set of one step over voided supports.  On entry r = x_base, the
 * solve of the right-hand side with every voided support closed (its force k_b g_j at n+1);
 * ut, vt the predictors, qt, qs the vehicle's.  On return O->F, wdisp and r = the new
 * acceleration less the contact columns' part (added by the caller as without voids), V->open
 * the settled set.  Returns 0, or 1 when the contact Newton failed (status set).
 */
__attribute__((noinline)) static int void_contact(const Problem *P, Output *O, VoidWork *V, int step, double *r,
                        const double *ut, const double *vt, const double *qt, const double *qs,
                        const int *ed1, const double *sh1, const double *eta1, const double *g1,
                        double *wdisp, double *dstar, double *G, double *J, double *R)
{
    const int nvd = P->nvd, nw = P->nw, nv = P->nv;
    const double be = P->beta, ga = P->gamma, dt = P->dt;
    const double bdt2 = be * dt * dt, opa = 1.0 + P->alpha;
    const double S = opa * (P->kb * bdt2 + P->cb * ga * dt);
    for (int j = 0; j < nvd; ++j) {
        V->cu[j] = comp_of(P, j, ut);
        V->rstar[j] = P->kb * V->cu[j] + P->cb * comp_of(P, j, vt);
        V->cxb[j] = comp_of(P, j, r);
    }
    for (int k = 0; k < nw; ++k) {
        double a = 0.0, b = 0.0;
        for (int m = 0; m < 4; ++m) {
            int d = ed1[k * 4 + m];
            a += sh1[k * 4 + m] * ut[d];
            b += sh1[k * 4 + m] * r[d];
        }
        V->nut[k] = a;
        V->nxb[k] = b;
        for (int j = 0; j < nvd; ++j) {
            double q = 0.0;
            for (int m = 0; m < 4; ++m) q += sh1[k * 4 + m] * y_at(P, j, ed1[k * 4 + m]);
            V->Q[k * nvd + j] = q;
        }
    }
    if (nv > 0) {   /* condensed flexibility over A_t, as without voids */
        for (int k = 0; k < nw; ++k)
            for (int j = 0; j < nw; ++j) {
                double t = 0.0;
                for (int l = 0; l < 4; ++l) {
                    int dj = ed1[j * 4 + l];
                    double nj = sh1[j * 4 + l];
                    if (nj == 0.0) continue;
                    const double *col = P->cols + (size_t)dj * P->W;
                    int lo = P->win_lo[dj];
                    for (int m = 0; m < 4; ++m) {
                        int off = ed1[k * 4 + m] - lo;
                        if (off >= 0 && off < P->W) t += nj * sh1[k * 4 + m] * col[off];
                    }
                }
                V->G0[k * nw + j] = opa * bdt2 * (t + P->Avinv[P->wheel_dof[k] * nv + P->wheel_dof[j]]);
            }
        for (int k = 0; k < nw; ++k) V->G0[k * nw + k] += g1[k];
    }
    for (int j = 0; j < nvd; ++j) V->guess[j] = V->open[j];
    for (int k = 0; k < nw; ++k) V->Fin[k] = O->F[k];
    int set_it, settled = 0, m = 0;
    for (set_it = 1; set_it <= P->max_set_it; ++set_it) {
        m = 0;
        for (int j = 0; j < nvd; ++j)
            if (V->guess[j]) { V->olist[m] = j; V->drho[m] = V->rstar[j] - P->kb * P->vd_g[j]; ++m; }
        /* h0 = x_base + (1+alpha) sum_O drho_j y_j: its compressions and wheel values */
        for (int i = 0; i < nvd; ++i) {
            double s = V->cxb[i];
            for (int a = 0; a < m; ++a) s += opa * V->drho[a] * P->H[(size_t)i * nvd + V->olist[a]];
            V->c[i] = s;
        }
        for (int a = 0; a < m; ++a) {
            for (int b = 0; b < m; ++b)
                V->Cap[a * m + b] = (a == b ? 1.0 / S : 0.0) - P->H[(size_t)V->olist[a] * nvd + V->olist[b]];
            V->beta[a] = V->c[V->olist[a]];
        }
        if (m && small_chol(m, V->Cap) != 0) { O->status = 2; O->fail_step = step; return 1; }
        if (m) small_chol_solve(m, V->Cap, V->beta);
        for (int k = 0; k < nw; ++k) {   /* CQ = Cap^-1 Q_O^T, column by column */
            for (int a = 0; a < m; ++a) V->CQ[a * nw + k] = V->Q[k * nvd + V->olist[a]];
        }
        if (m) {
            double *col = V->gam;   /* scratch */
            for (int k = 0; k < nw; ++k) {
                for (int a = 0; a < m; ++a) col[a] = V->CQ[a * nw + k];
                small_chol_solve(m, V->Cap, col);
                for (int a = 0; a < m; ++a) V->CQ[a * nw + k] = col[a];
            }
        }
        for (int k = 0; k < nw; ++k) {   /* N_k . a* */
            double s = V->nxb[k];
            for (int a = 0; a < m; ++a)
                s += (opa * V->drho[a] + V->beta[a]) * V->Q[k * nvd + V->olist[a]];
            double w = V->nut[k] + bdt2 * s;
            wdisp[k] = w;
            dstar[k] = nv > 0 ? qt[P->wheel_dof[k]] + bdt2 * qs[P->wheel_dof[k]] - w + eta1[k] : 0.0;
        }
        if (nv == 0) {
            for (int k = 0; k < nw; ++k) O->F[k] = P->Fpresc[(size_t)step * nw + k];
        } else {
            for (int k = 0; k < nw; ++k)
                for (int j = 0; j < nw; ++j) {
                    double t = 0.0;
                    for (int a = 0; a < m; ++a) t += V->Q[k * nvd + V->olist[a]] * V->CQ[a * nw + j];
                    G[k * nw + j] = V->G0[k * nw + j] + opa * bdt2 * t;
                }
            for (int k = 0; k < nw; ++k) O->F[k] = V->Fin[k];
            int it;
            int ok = contact_newton(P, O->F, G, dstar, J, R, &it);
            O->newton_total += it;
            if (it > O->newton_max) O->newton_max = it;
            if (!ok) { O->status = 1; O->fail_step = step; return 1; }
        }
        /* gamma = Cap^-1 (c_O + (1+alpha) Q_O^T F); the new compressions and the set they give */
        for (int a = 0; a < m; ++a) {
            double s = V->beta[a];
            for (int k = 0; k < nw; ++k) s += opa * V->CQ[a * nw + k] * O->F[k];
            V->gam[a] = s;
        }
        int same = 1;
        for (int i = 0; i < nvd; ++i) {
            double s = V->c[i];
            for (int k = 0; k < nw; ++k) s += opa * O->F[k] * V->Q[k * nvd + i];
            for (int a = 0; a < m; ++a) s += P->H[(size_t)i * nvd + V->olist[a]] * V->gam[a];
            V->now[i] = V->cu[i] + bdt2 * s < P->vd_g[i];
            if (V->now[i] != V->guess[i]) same = 0;
        }
        if (same) { settled = 1; break; }
        for (int i = 0; i < nvd; ++i) V->guess[i] = V->now[i];
    }
    if (!settled) { O->unsettled += 1; set_it = P->max_set_it; }
    if (set_it > O->set_it_max) O->set_it_max = set_it;
    for (int j = 0; j < nvd; ++j) V->open[j] = V->guess[j];
    /* the new acceleration (less the contact columns): x_base + sum_O ((1+alpha) drho + gamma) y */
    for (int a = 0; a < m; ++a) {
        const int j = V->olist[a];
        const double c = opa * V->drho[a] + V->gam[a];
        const double *y = P->Y + (size_t)j * P->Wy;
        double *ap = r + P->y_lo[j];
        for (int i = 0; i < P->Wy; ++i) ap[i] += c * y[i];
    }
    return 0;
}

int tt_passage(const Problem *P, Output *O)
{
    const int n = P->n, nv = P->nv, nw = P->nw;
    const double al = P->alpha, be = P->beta, ga = P->gamma, dt = P->dt;
    const double bdt2 = be * dt * dt, opa = 1.0 + al;
    if (nw > MAXW) return -2;
    const int bw = P->bw;
    double *ut = malloc(sizeof(double) * n), *vt = malloc(sizeof(double) * n);
    double *zbuf = calloc((size_t)n + 2 * bw, sizeof(double));
    double *rbuf = calloc((size_t)n + 2 * bw, sizeof(double));
    double *zcbuf = calloc((size_t)n + 2 * bw, sizeof(double));
    double *z = zbuf ? zbuf + bw : NULL, *r = rbuf ? rbuf + bw : NULL;
    double *zc = zcbuf ? zcbuf + bw : NULL;
    double *b1 = calloc((size_t)P->m + 2 * bw, sizeof(double));
    double *b2 = calloc((size_t)P->n2 + 2 * bw, sizeof(double));
    double *qt = malloc(sizeof(double) * (nv + 1)), *qdt = malloc(sizeof(double) * (nv + 1));
    double *rv = malloc(sizeof(double) * (nv + 1)), *qs = malloc(sizeof(double) * (nv + 1));
    double dstar[MAXW], G[MAXW * MAXW], J[MAXW * MAXW], R[MAXW], wdisp[MAXW];
    if (!ut || !vt || !z || !r || !zc || !b1 || !b2 || bw > TT_MAXBW || !qt || !qdt || !rv || !qs) return -3;
#ifdef TT_HAVE_MXCSR
    /* Flush subnormals to zero: the response decays exponentially away from the wheels and the
     * far field would otherwise be computed in subnormal arithmetic, ~100x slower.  Values below
     * 1e-308 m are physically zero; the flag is restored on return. */
    const unsigned int mxcsr = _mm_getcsr();
    _mm_setcsr(mxcsr | 0x8040);
#endif
    O->status = 0; O->fail_step = -1; O->newton_total = 0; O->newton_max = 0;
    O->set_it_max = 0; O->unsettled = 0;
    const int nvd = P->nvd;
    VoidWork V = {0};
    double *vbuf = NULL;
    int *ivbuf = NULL;
    if (nvd > 0) {
        const size_t nd = (size_t)nvd;
        vbuf = malloc(sizeof(double) * (nd * 10 + nd * nw + nd * nd + nd * nw + (size_t)nw * nw + 3 * (size_t)nw));
        ivbuf = malloc(sizeof(int) * nd * 4);
        if (!vbuf || !ivbuf) { free(vbuf); free(ivbuf); return -3; }
        double *p = vbuf;
        V.R = p; p += nd; V.cu = p; p += nd; V.rstar = p; p += nd; V.cxb = p; p += nd;
        V.drho = p; p += nd; V.c = p; p += nd; V.beta = p; p += nd; V.gam = p; p += nd;
        p += 2 * nd;   /* spare */
        V.Q = p; p += nd * nw; V.Cap = p; p += nd * nd; V.CQ = p; p += nd * nw;
        V.G0 = p; p += (size_t)nw * nw; V.nut = p; p += nw; V.nxb = p; p += nw; V.Fin = p;
        V.open = ivbuf; V.guess = ivbuf + nd; V.now = ivbuf + 2 * nd; V.olist = ivbuf + 3 * nd;
        for (int j = 0; j < nvd; ++j) {   /* the set and the correction forces at the start */
            const double cj = comp_of(P, j, O->u);
            V.open[j] = cj < P->vd_g[j];
            V.R[j] = V.open[j] ? P->kb * cj + P->cb * comp_of(P, j, O->v) : P->kb * P->vd_g[j];
            O->open_steps[j] = 0;
        }
    }

    /* rail deflection under the wheels at step 0 */
    for (int k = 0; k < nw; ++k) {
        double s = 0.0;
        for (int m = 0; m < 4; ++m) s += P->shp[k * 4 + m] * O->u[P->edof[k * 4 + m]];
        wdisp[k] = s + P->gloc[k] * O->F[k];
    }
    record(P, O, 0, wdisp);

    const double c_a = (0.5 - be) * dt * dt, c_v = (1.0 - ga) * dt;
    for (int i = 0; i < n; ++i) {   /* predictor of the first step */
        ut[i] = O->u[i] + dt * O->v[i] + c_a * O->a[i];
        vt[i] = O->v[i] + c_v * O->a[i];
        z[i] = opa * ut[i] - al * O->u[i];
        zc[i] = opa * vt[i] - al * O->v[i];
    }

    for (int step = 1; step <= P->nsteps; ++step) {
        const int *ed0 = P->edof + (size_t)(step - 1) * nw * 4, *ed1 = P->edof + (size_t)step * nw * 4;
        const double *sh0 = P->shp + (size_t)(step - 1) * nw * 4, *sh1 = P->shp + (size_t)step * nw * 4;
        const double *eta1 = P->eta + (size_t)step * nw;
        const double *g1 = P->gloc + (size_t)step * nw;
        /* ---- track predictor (ut, vt, z, zc: made by the previous step's update) ---- */
        k_matvec(n, bw, P->Kd, z, r);
        c_submul(P->cnnz, P->ci, P->cj, P->cv, zc, r);
        for (int k = 0; k < nw; ++k)
            for (int m = 0; m < 4; ++m) r[ed0[k * 4 + m]] -= al * sh0[k * 4 + m] * O->F[k];
        for (int j = 0; j < nvd; ++j) {   /* voided supports: -alpha R_n, and closed at n+1 */
            const double f = -al * V.R[j] + opa * P->kb * P->vd_g[j];
            r[P->vd_top[j]] += f;
            if (P->vd_bot[j] >= 0) r[P->vd_bot[j]] -= f;
        }
        split_solve(P, r, b1, b2);                   /* r = a* (voids: x_base, all closed) */
        /* ---- vehicle predictor ---- */
        for (int i = 0; i < nv; ++i) {
            qt[i] = O->q[i] + dt * O->qd[i] + (0.5 - be) * dt * dt * O->qdd[i];
            qdt[i] = O->qd[i] + (1.0 - ga) * dt * O->qdd[i];
        }
        for (int i = 0; i < nv; ++i) {
            double s = P->gv[i];
            for (int j = 0; j < nv; ++j)
                s -= P->Cv[i * nv + j] * (opa * qdt[j] - al * O->qd[j]) + P->Kv[i * nv + j] * (opa * qt[j] - al * O->q[j]);
            rv[i] = s;
        }
        for (int k = 0; k < nw; ++k) if (nv > 0) rv[P->wheel_dof[k]] += al * O->F[k];
        for (int i = 0; i < nv; ++i) {
            double s = 0.0;
            for (int j = 0; j < nv; ++j) s += P->Avinv[i * nv + j] * rv[j];
            qs[i] = s;                                /* q''* */
        }
        /* ---- contact ---- */
        if (nvd > 0) {
            if (void_contact(P, O, &V, step, r, ut, vt, qt, qs, ed1, sh1, eta1, g1, wdisp, dstar, G, J, R))
                break;
        } else {
        for (int k = 0; k < nw; ++k) {
            double w = 0.0;
            for (int m = 0; m < 4; ++m) {
                int d = ed1[k * 4 + m];
                w += sh1[k * 4 + m] * (ut[d] + bdt2 * r[d]);
            }
            wdisp[k] = w;
            dstar[k] = nv > 0 ? qt[P->wheel_dof[k]] + bdt2 * qs[P->wheel_dof[k]] - w + eta1[k] : 0.0;
        }
        if (nv == 0) {
            for (int k = 0; k < nw; ++k) O->F[k] = P->Fpresc[(size_t)step * nw + k];
        } else {
            /* condensed flexibility G (nw x nw) */
            for (int k = 0; k < nw; ++k)
                for (int j = 0; j < nw; ++j) {
                    double t = 0.0;
                    for (int l = 0; l < 4; ++l) {
                        int dj = ed1[j * 4 + l];
                        double nj = sh1[j * 4 + l];
                        if (nj == 0.0) continue;
                        const double *col = P->cols + (size_t)dj * P->W;
                        int lo = P->win_lo[dj];
                        for (int m = 0; m < 4; ++m) {
                            int off = ed1[k * 4 + m] - lo;
                            if (off >= 0 && off < P->W) t += nj * sh1[k * 4 + m] * col[off];
                        }
                    }
                    G[k * nw + j] = opa * bdt2 * (t + P->Avinv[P->wheel_dof[k] * nv + P->wheel_dof[j]]);
                }
            for (int k = 0; k < nw; ++k) G[k * nw + k] += g1[k];   /* local element flexibility */
            int it = 0, ok = 0;
            for (it = 1; it <= P->maxit; ++it) {
                double fmax = 0.0;
                for (int k = 0; k < nw; ++k) {
                    double dl = dstar[k];
                    for (int j = 0; j < nw; ++j) dl -= G[k * nw + j] * O->F[j];
                    double dp = dl > 0.0 ? dl : 0.0;
                    double sq = sqrt(dp);
                    R[k] = -(O->F[k] - P->CH * dp * sq);
                    double kk = 1.5 * P->CH * sq;
                    for (int j = 0; j < nw; ++j) J[k * nw + j] = kk * G[k * nw + j] + (j == k ? 1.0 : 0.0);
                }
                if (dense_solve(nw, J, R) != 0) break;
                for (int k = 0; k < nw; ++k) {
                    O->F[k] += R[k];
                    if (O->F[k] < 0.0) O->F[k] = 0.0;
                    if (fabs(R[k]) > fmax) fmax = fabs(R[k]);
                }
                if (fmax <= P->tol) { ok = 1; break; }
            }
            O->newton_total += it;
            if (it > O->newton_max) O->newton_max = it;
            if (!ok) { O->status = 1; O->fail_step = step; break; }
        }
        }
        /* ---- corrections with the contact forces at n+1 ---- */
        for (int k = 0; k < nw; ++k) {
            double fk = opa * O->F[k];
            if (fk == 0.0) continue;
            for (int l = 0; l < 4; ++l) {
                int d = ed1[k * 4 + l];
                double c = fk * sh1[k * 4 + l];
                if (c == 0.0) continue;
                const double *col = P->cols + (size_t)d * P->W;
                double *ap = r + P->win_lo[d];
                for (int m = 0; m < P->W; ++m) ap[m] += c * col[m];
            }
        }
        {   /* Newmark update, fused with the next step's predictor (one pass over the state) */
            double *restrict u = O->u, *restrict v = O->v, *restrict a = O->a;
            for (int i = 0; i < n; ++i) {
                const double ai = r[i], ui = ut[i] + bdt2 * ai, vi = vt[i] + ga * dt * ai;
                a[i] = ai; u[i] = ui; v[i] = vi;
                const double un = ui + dt * vi + c_a * ai, vn = vi + c_v * ai;
                ut[i] = un; vt[i] = vn;
                z[i] = opa * un - al * ui;
                zc[i] = opa * vn - al * vi;
            }
        }
        for (int j = 0; j < nvd; ++j) {   /* voided supports: the forces at n+1 */
            const double cj = comp_of(P, j, O->u);
            V.R[j] = V.open[j] ? P->kb * cj + P->cb * comp_of(P, j, O->v) : P->kb * P->vd_g[j];
            O->open_steps[j] += V.open[j];
        }
        for (int k = 0; k < nw; ++k) {
            double w = 0.0;
            for (int m = 0; m < 4; ++m) w += sh1[k * 4 + m] * O->u[ed1[k * 4 + m]];
            wdisp[k] = w + g1[k] * O->F[k];
        }
        if (nv > 0) {
            for (int i = 0; i < nv; ++i) {
                double s = qs[i];
                for (int k = 0; k < nw; ++k) s -= P->Avinv[i * nv + P->wheel_dof[k]] * opa * O->F[k];
                O->qdd[i] = s;
                O->q[i] = qt[i] + bdt2 * s;
                O->qd[i] = qdt[i] + ga * dt * s;
            }
        }
        record(P, O, step, wdisp);
    }
    free(ut); free(vt); free(zbuf); free(rbuf); free(zcbuf); free(b1); free(b2); free(qt); free(qdt); free(rv); free(qs);
    free(vbuf); free(ivbuf);
#ifdef TT_HAVE_MXCSR
    _mm_setcsr(mxcsr);
#endif
    return O->status;
}

/* sizes of the structs, so that the ctypes side can check its layout */
size_t tt_problem_size(void) { return sizeof(Problem); }
size_t tt_output_size(void) { return sizeof(Output); }

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "HHT-alpha passage kernel (called through ctypes; see track_twin.core.passage).", -1, NULL,
};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&kernel_module); }

/*
 * A_t x = r in place with the split factor alone: the banded solve of the 3D passage
 * (track_twin.core.passage3d), which runs its step in numpy and calls this through ctypes
 * once per decoupled track and step.  P needs n, bw, m, n2 and the factor fields only; w is a
 * work vector of n + 4 bw doubles.  Subnormals are flushed to zero as in tt_passage (the far
 * field decays below 1e-308 and would be computed ~100x slower).  Returns 0, or -1 for a
 * bandwidth without a fast path (the caller then uses LAPACK).
 */
int tt_split_solve(const Problem *P, double *r, double *w)
{
    if (P->bw != 5 && P->bw != 4) return -1;
#ifdef TT_HAVE_MXCSR
    const unsigned int mxcsr = _mm_getcsr();
    _mm_setcsr(mxcsr | 0x8040);
#endif
    split_solve(P, r, w, w + P->m + 2 * P->bw);
#ifdef TT_HAVE_MXCSR
    _mm_setcsr(mxcsr);
#endif
    return 0;
}

/*
 * The contact Newton of one step alone (contact_newton: the 2D law F = C_H max(d* - G F, 0)^1.5
 * on P->nw contacts, P->CH, P->tol, P->maxit), F in/out, for the 3D passage's numpy step.
 * Returns 1 when converged, 0 when not, -2 when nw > MAXW; *it_out the iterations.
 */
int tt_contact_newton(const Problem *P, double *F, const double *G, const double *dstar, int *it_out)
{
    double J[MAXW * MAXW], R[MAXW];
    if (P->nw > MAXW || P->nw < 1) return -2;
    return contact_newton(P, F, G, dstar, J, R, it_out);
}

/*
 * r = -(K zk + C zc) for one track (K by its 2bw+1 diagonals as in k_matvec, C as triplets),
 * on unpadded vectors (the diagonal loop is clipped at the ends): the HHT residual of the 3D
 * passage's numpy step, one call per decoupled track.  Returns 0.
 */
int tt_track_residual(const Problem *P, const double *zk, const double *zc, double *r)
{
    const int n = P->n, bw = P->bw;
    const double *restrict Kd = P->Kd;
#ifdef TT_HAVE_MXCSR
    const unsigned int mxcsr = _mm_getcsr();  /* subnormals to zero, as in tt_passage */
    _mm_setcsr(mxcsr | 0x8040);
#endif
    /* interior rows: every diagonal, diagonal by diagonal (vectorised across the rows) */
    const int lo = bw < n ? bw : n, hi = n - bw > lo ? n - bw : lo;
    for (int i = lo; i < hi; ++i) r[i] = 0.0;
    for (int d = 0; d <= 2 * bw; ++d) {
        const double *restrict kd = Kd + (size_t)d * n;
        const double *restrict z = zk + d - bw;
        for (int i = lo; i < hi; ++i) r[i] -= kd[i] * z[i];
    }
    /* the bw rows at each end: the diagonals clipped at the matrix */
    for (int i = 0; i < n; ++i) {
        if (i == lo && hi > lo) i = hi;
        if (i >= n) break;
        const int d0 = i < bw ? bw - i : 0;                       /* column i + d - bw >= 0 */
        const int d1 = i + bw > n - 1 ? n - 1 - i + bw : 2 * bw;  /* column <= n - 1 */
        double s = 0.0;
        for (int d = d0; d <= d1; ++d) s += Kd[(size_t)d * n + i] * zk[i + d - bw];
        r[i] = -s;
    }
    c_submul(P->cnnz, P->ci, P->cj, P->cv, zc, r);
#ifdef TT_HAVE_MXCSR
    _mm_setcsr(mxcsr);
#endif
    return 0;
}
