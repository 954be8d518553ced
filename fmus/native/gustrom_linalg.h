/* Dense linear algebra of the native cores: row-major double matrices. */
#ifndef GUSTROM_LINALG_H
#define GUSTROM_LINALG_H

#include <stddef.h>

#include "gustrom_block.h"

/* Rows per panel of the panel layout (gustrom_linalg.c): row i, column j of an n x m matrix is
 * p[(i / GR_PANEL) * GR_PANEL * m + j * GR_PANEL + i % GR_PANEL]. */
#define GR_PANEL 32

/* n rounded up to whole panels */
GR_INTERNAL size_t gr_panel_rows(size_t n);

/* Columns col .. col + m - 1 of the panels p (width columns, zero-initialised) from the row-major n x m a. */
GR_INTERNAL void gr_pack_panels(size_t n, size_t m, const double *a, size_t width, size_t col, double *p);

/* s (GR_PANEL) += the columns j = nz[0], ..., nz[n - 1] (ascending) of the panel p times x[j] */
typedef void GrPanelAdd(size_t n, const size_t *nz, const double *p, const double *x, double *s);

/* The GrPanelAdd for this processor (gustrom_linalg.c); all give the same results. */
GR_INTERNAL GrPanelAdd *gr_panel_kernel(void);

/* s (GR_PANEL) += the band of k x k blocks b (2 k - 1 diagonals of GR_PANEL rows) times x: s[l] +=
 * b[e GR_PANEL + l] x[l + e - (k - 1)] for e = 0 .. 2 k - 2 in order (x readable from x - (k - 1)) */
GR_INTERNAL void gr_band_add(size_t k, const double *b, const double *x, double *s);

/* The positions of the entries of x (m) that are not exactly zero, ascending, into nz; their number. */
GR_INTERNAL size_t gr_nonzero(size_t m, const double *x, size_t *nz);

/* y (n) = a x for the n x m matrix a in panels p, with nz, n_nz = gr_nonzero(m, x): the columns of the zero
 * entries of x are skipped (exact: they add zeros, so y differs at most in the sign of a zero) */
GR_INTERNAL void gr_panel_matvec(GrPanelAdd *add, size_t n, size_t m, const double *p, const double *x,
                                 const size_t *nz, size_t n_nz, double *y);

/* Solve p x = q for x (n x n right-hand sides) by LU with partial pivoting, overwriting p with its
 * factors and q with x; 0 if p is singular. */
GR_INTERNAL int gr_lu_solve(size_t n, double *p, double *q);

/* 1 if all n entries are finite */
GR_INTERNAL int gr_all_finite(size_t n, const double *x);

typedef enum { GR_EXPM_OK, GR_EXPM_NOT_FINITE, GR_EXPM_SINGULAR, GR_EXPM_NO_MEMORY } GrExpmResult;

/* The Van Loan form of an n x n matrix, n = 3k: [[X1, X2, X3], [0, alpha I, beta I], [0, 0, gamma I]] with
 * k x k blocks, stored as its first k rows (k x n, row-major) followed by alpha, beta, gamma:
 * gr_van_loan_size(k) doubles. Products, sums and inverses keep the form. */
GR_INTERNAL size_t gr_van_loan_size(size_t k);

/* e = exp(m) for m, e in the Van Loan form of size k (Higham 2005: scaling and squaring, [13/13] Pade),
 * entry by entry the operations of that algorithm on the full n x n matrix less the terms with a factor
 * from a zero block. */
GR_INTERNAL GrExpmResult gr_expm_van_loan(size_t k, const double *m, double *e);

#endif
