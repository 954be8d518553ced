/* Matrix products, an LU solve with partial pivoting and the matrix exponential.
 *
 * Matrix-vector products run on row panels: GR_PANEL rows stored column by column (zero rows pad
 * the last panel), so that the compiler vectorises y[i..i+31] += P[j] x[j] across rows while every
 * row still sums its terms in column order j, without fused multiply-adds: the same rounding with
 * any vector width, compiler or platform. On x86-64 with AVX2 (GCC, Clang) gr_panel_kernel picks
 * that loop compiled for AVX2, else the baseline (SSE2) build of it: the same operations. The loop
 * runs over the columns whose entry of x is not exactly zero only (gr_nonzero): a skipped term
 * p x_j = +-0 would leave every nonzero sum as it is, so the skip changes at most the sign of a zero.
 *
 * exp(M) by scaling and squaring with the [13/13] Pade approximant (Higham, SIAM J. Matrix
 * Anal. Appl. 26 (2005) 1179, Algorithm 2.3 for a 1-norm above theta_13), the algorithm of
 * gustrom.core.discretisation.expm: with A = M / 2^s, ||A||_1 <= theta_13,
 *   U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I],
 *   V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I,
 *   r13(A) = (V - U)^-1 (V + U),   exp(M) = r13(A)^(2^s),
 * for M in the Van Loan form (gustrom_linalg.h), which every matrix of the algorithm keeps: a product
 * costs 3 k^3 multiply-adds instead of (3k)^3, the LU solve factors the k x 3k strip of the first rows
 * only (the pivots of the other columns are alpha, gamma, with zeros below). Every entry is the dense
 * algorithm's sum in its order (gr_lu_solve, a row-by-row product) less the terms with a factor from a
 * zero block, so exactly its rounding (zeros may differ in sign).
 */
#include "gustrom_linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__) && defined(__x86_64__)
#define GR_X86_AVX2 1
#define GR_INLINE __attribute__((always_inline)) inline
#include <cpuid.h>
#else
#define GR_X86_AVX2 0
#define GR_INLINE
#endif

static const double PADE13[14] = {
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0};
static const double THETA13 = 5.371920351148152;

size_t gr_panel_rows(size_t n) { return (n + GR_PANEL - 1) / GR_PANEL * GR_PANEL; }

void gr_pack_panels(size_t n, size_t m, const double *a, size_t width, size_t col, double *p)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < m; j++)
            p[(i / GR_PANEL) * GR_PANEL * width + (col + j) * GR_PANEL + i % GR_PANEL] = a[i * m + j];
}

/* The GR_PANEL lanes of panel_add */
#define GR_LANES(F) F(0) F(1) F(2) F(3) F(4) F(5) F(6) F(7) F(8) F(9) F(10) F(11) F(12) F(13) F(14) F(15) \
    F(16) F(17) F(18) F(19) F(20) F(21) F(22) F(23) F(24) F(25) F(26) F(27) F(28) F(29) F(30) F(31)
#define GR_LOAD(l) double s##l = s[l];
#define GR_MUL_ADD(l) s##l += pj[l] * xj;
#define GR_STORE(l) s[l] = s##l;

/* GR_PANEL independent sums (the vector lanes), each over the columns nz[k] in ascending order. */
static GR_INLINE void panel_add(size_t n, const size_t *nz, const double *p, const double *x, double *s)
{
    size_t k;
    GR_LANES(GR_LOAD)
    for (k = 0; k < n; k++) {
        const double xj = x[nz[k]], *pj = p + nz[k] * GR_PANEL;
        GR_LANES(GR_MUL_ADD)
    }
    GR_LANES(GR_STORE)
}

static void panel_add_baseline(size_t n, const size_t *nz, const double *p, const double *x, double *s)
{
    panel_add(n, nz, p, x, s);
}

#if GR_X86_AVX2
/* The same loop compiled for AVX2 (four lanes a vector; AVX2 has no fused multiply-add, that is FMA). */
__attribute__((target("avx2"))) static void panel_add_avx2(size_t n, const size_t *nz, const double *p,
                                                           const double *x, double *s)
{
    panel_add(n, nz, p, x, s);
}

/* The processor has AVX2 and the operating system saves the AVX registers (CPUID, XGETBV). */
static int have_avx2(void)
{
    unsigned a, b, c, d, xcr0_lo, xcr0_hi;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & bit_OSXSAVE) || !(c & bit_AVX))
        return 0;
    __asm__ __volatile__("xgetbv" : "=a"(xcr0_lo), "=d"(xcr0_hi) : "c"(0));
    (void)xcr0_hi;
    return (xcr0_lo & 6u) == 6u && __get_cpuid_count(7, 0, &a, &b, &c, &d) && (b & bit_AVX2);
}

GrPanelAdd *gr_panel_kernel(void) { return have_avx2() ? panel_add_avx2 : panel_add_baseline; }
#else
GrPanelAdd *gr_panel_kernel(void) { return panel_add_baseline; }
#endif

size_t gr_nonzero(size_t m, const double *x, size_t *nz)
{
    size_t j, n = 0;
    for (j = 0; j < m; j++) {            /* branch free: nz[n] is overwritten until x[j] != 0 */
        nz[n] = j;
        n += x[j] != 0.0;
    }
    return n;
}

void gr_band_add(size_t k, const double *b, const double *x, double *s)
{
    size_t e, l;
    for (e = 0; e < 2 * k - 1; e++, b += GR_PANEL) {
        const double *xe = x + e - (k - 1);
        for (l = 0; l < GR_PANEL; l++)
            s[l] += b[l] * xe[l];
    }
}

void gr_panel_matvec(GrPanelAdd *add, size_t n, size_t m, const double *p, const double *x, const size_t *nz,
                     size_t n_nz, double *y)
{
    size_t i;
    for (i = 0; i < n; i += GR_PANEL, p += GR_PANEL * m) {
        double s[GR_PANEL] = {0.0};
        add(n_nz, nz, p, x, s);
        memcpy(y + i, s, (n - i < GR_PANEL ? n - i : GR_PANEL) * sizeof *s);
    }
}

int gr_all_finite(size_t n, const double *x)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

/* y += c x (n entries) */
static void axpy(size_t n, double c, const double *x, double *y)
{
    size_t i;
    for (i = 0; i < n; i++)
        y[i] += c * x[i];
}

/* y = c1 x1 + c2 x2 + c3 x3 (n entries) */
static void combine(size_t n, double c1, const double *x1, double c2, const double *x2, double c3, const double *x3,
                    double *y)
{
    size_t i;
    for (i = 0; i < n; i++)
        y[i] = c1 * x1[i] + c2 * x2[i] + c3 * x3[i];
}

/* Gaussian elimination with partial pivoting of the first `rows` rows of p (row stride n; the pivot
 * columns are 0..rows-1, rows >= `rows` are zero there), applied to q (rows x n) alike. 0 if singular. */
static int eliminate(size_t rows, size_t n, double *p, double *q)
{
    size_t i, j, c;
    for (c = 0; c < rows; c++) {
        size_t piv = c;
        for (i = c + 1; i < rows; i++)
            if (fabs(p[i * n + c]) > fabs(p[piv * n + c]))
                piv = i;
        if (p[piv * n + c] == 0.0)
            return 0;
        if (piv != c)
            for (j = 0; j < n; j++) {
                double t = p[c * n + j];
                p[c * n + j] = p[piv * n + j];
                p[piv * n + j] = t;
                t = q[c * n + j];
                q[c * n + j] = q[piv * n + j];
                q[piv * n + j] = t;
            }
        for (i = c + 1; i < rows; i++) {
            const double f = p[i * n + c] / p[c * n + c];
            if (f == 0.0)
                continue;
            for (j = c + 1; j < n; j++)
                p[i * n + j] -= f * p[c * n + j];
            for (j = 0; j < n; j++)
                q[i * n + j] -= f * q[c * n + j];
        }
    }
    return 1;
}

int gr_lu_solve(size_t n, double *p, double *q)
{
    size_t i, j, k;
    if (!eliminate(n, n, p, q))
        return 0;
    for (i = n; i-- > 0;) {
        for (k = i + 1; k < n; k++) {
            const double f = p[i * n + k];
            for (j = 0; j < n; j++)
                q[i * n + j] -= f * q[k * n + j];
        }
        for (j = 0; j < n; j++)
            q[i * n + j] /= p[i * n + i];
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* The Van Loan form (gustrom_linalg.h): x holds rows 0..k-1 (n = 3k columns), x[k n ..] alpha, beta, gamma.  */
/* Each routine below forms every entry by the same operations in the same order as the dense routine   */
/* on the full n x n matrix (gr_lu_solve, a row-by-row product); it only leaves out the terms with a    */
/* factor from the blocks that are zero in this form, which add exact zeros.                           */
/* ------------------------------------------------------------------------------------------ */
#define VL_ALPHA(k, x) ((x)[3 * (k) * (k)])
#define VL_BETA(k, x) ((x)[3 * (k) * (k) + 1])
#define VL_GAMMA(k, x) ((x)[3 * (k) * (k) + 2])

size_t gr_van_loan_size(size_t k) { return 3 * k * k + 3; }

/* the 1-norm (largest column sum, rows in order; a NaN wins) */
static double van_loan_norm1(size_t k, const double *x)
{
    const size_t n = 3 * k;
    double norm = 0.0;
    size_t i, j;
    for (j = 0; j < n; j++) {
        double col = 0.0;
        for (i = 0; i < k; i++)
            col += fabs(x[i * n + j]);
        if (j >= k)
            col += fabs(j < 2 * k ? VL_ALPHA(k, x) : VL_BETA(k, x));   /* row j - k (block 2) */
        if (j >= 2 * k)
            col += fabs(VL_GAMMA(k, x));                               /* row j (block 3) */
        if (!(col <= norm))
            norm = col;
    }
    return norm;
}

/* c = a b: first rows sum over l < k, then the terms of b's rows k + t (alpha, beta) and 2k + t (gamma) */
static void van_loan_product(size_t k, const double *a, const double *b, double *c)
{
    const size_t n = 3 * k;
    size_t i, j, l, t;
    memset(c, 0, k * n * sizeof *c);
    for (i = 0; i < k; i++) {
        const double *ai = a + i * n;
        double *ci = c + i * n;
        for (l = 0; l < k; l++) {
            const double ail = ai[l];
            const double *bl = b + l * n;
            for (j = 0; j < n; j++)
                ci[j] += ail * bl[j];
        }
        for (t = 0; t < k; t++) {
            ci[k + t] += ai[k + t] * VL_ALPHA(k, b);
            ci[2 * k + t] += ai[k + t] * VL_BETA(k, b);
            ci[2 * k + t] += ai[2 * k + t] * VL_GAMMA(k, b);
        }
    }
    VL_ALPHA(k, c) = 0.0 + VL_ALPHA(k, a) * VL_ALPHA(k, b);
    VL_BETA(k, c) = 0.0 + VL_ALPHA(k, a) * VL_BETA(k, b) + VL_BETA(k, a) * VL_GAMMA(k, b);
    VL_GAMMA(k, c) = 0.0 + VL_GAMMA(k, a) * VL_GAMMA(k, b);
}

/* y += d I */
static void van_loan_add_identity(size_t k, double d, double *y)
{
    size_t i;
    for (i = 0; i < k; i++)
        y[i * 3 * k + i] += d;
    VL_ALPHA(k, y) += d;
    VL_GAMMA(k, y) += d;
}

/* Forward elimination of gr_lu_solve: the pivot columns of block 1 find their pivots and eliminate in
 * rows 0..k-1 (rows k.. are zero there); those of blocks 2, 3 have alpha, gamma as pivots with zeros
 * below. 0 if p is singular. */
static int van_loan_eliminate(size_t k, double *p, double *q)
{
    if (!eliminate(k, 3 * k, p, q))
        return 0;
    return VL_ALPHA(k, p) != 0.0 && VL_GAMMA(k, p) != 0.0;
}

/* Back substitution of gr_lu_solve, rows n-1 .. 0: block 3, block 2, then block 1 (its row i takes
 * the solved rows i+1..k-1, then per t the rows k + t and 2k + t with their one or two entries). */
static void van_loan_back_substitute(size_t k, const double *p, double *q)
{
    const size_t n = 3 * k;
    size_t i, j, l, t;
    VL_GAMMA(k, q) /= VL_GAMMA(k, p);
    VL_BETA(k, q) -= VL_BETA(k, p) * VL_GAMMA(k, q);
    VL_ALPHA(k, q) /= VL_ALPHA(k, p);
    VL_BETA(k, q) /= VL_ALPHA(k, p);
    for (i = k; i-- > 0;) {
        double *qi = q + i * n;
        const double *pi = p + i * n;
        for (l = i + 1; l < k; l++) {
            const double f = pi[l];
            const double *ql = q + l * n;
            for (j = 0; j < n; j++)
                qi[j] -= f * ql[j];
        }
        for (t = 0; t < k; t++) {
            qi[k + t] -= pi[k + t] * VL_ALPHA(k, q);
            qi[2 * k + t] -= pi[k + t] * VL_BETA(k, q);
            qi[2 * k + t] -= pi[2 * k + t] * VL_GAMMA(k, q);
        }
        for (j = 0; j < n; j++)
            qi[j] /= pi[i];
    }
}

GrExpmResult gr_expm_van_loan(size_t k, const double *m, double *e)
{
    const double *b = PADE13;
    const size_t nn = gr_van_loan_size(k);
    double norm = van_loan_norm1(k, m), x, scale = 1.0;
    double *w, *a, *a2, *a4, *a6, *t, *u, *v;
    size_t i;
    unsigned s = 0, q;
    GrExpmResult result = GR_EXPM_OK;

    if (!isfinite(norm))
        return GR_EXPM_NOT_FINITE;
    for (x = norm / THETA13; x > 1.0; x *= 0.5) {   /* s = ceil(log2(norm / theta13)) */
        s++;
        scale *= 0.5;
    }
    w = (double *)calloc(7 * nn, sizeof *w);
    if (w == NULL)
        return GR_EXPM_NO_MEMORY;
    a = w; a2 = a + nn; a4 = a2 + nn; a6 = a4 + nn; t = a6 + nn; u = t + nn; v = u + nn;
    for (i = 0; i < nn; i++)
        a[i] = m[i] * scale;
    van_loan_product(k, a, a, a2);
    van_loan_product(k, a2, a2, a4);
    van_loan_product(k, a4, a2, a6);
    combine(nn, b[13], a6, b[11], a4, b[9], a2, t);
    van_loan_product(k, a6, t, v);
    axpy(nn, b[7], a6, v);
    axpy(nn, b[5], a4, v);
    axpy(nn, b[3], a2, v);
    van_loan_add_identity(k, b[1], v);
    van_loan_product(k, a, v, u);                      /* U */
    combine(nn, b[12], a6, b[10], a4, b[8], a2, t);
    van_loan_product(k, a6, t, v);
    axpy(nn, b[6], a6, v);
    axpy(nn, b[4], a4, v);
    axpy(nn, b[2], a2, v);
    van_loan_add_identity(k, b[0], v);                 /* V */
    for (i = 0; i < nn; i++) {
        t[i] = v[i] - u[i];
        v[i] = v[i] + u[i];
    }
    if (!van_loan_eliminate(k, t, v)) {
        result = GR_EXPM_SINGULAR;
    } else {
        van_loan_back_substitute(k, t, v);
        for (q = 0; q < s; q++) {                      /* r13(A)^(2^s) */
            van_loan_product(k, v, v, u);
            memcpy(v, u, nn * sizeof *v);
        }
        memcpy(e, v, nn * sizeof *e);
        if (!gr_all_finite(nn, e))
            result = GR_EXPM_NOT_FINITE;
    }
    free(w);
    return result;
}
