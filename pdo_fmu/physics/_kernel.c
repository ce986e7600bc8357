/* The compiled kernel of the PDO map, eq. (13) (and its affine finite-pulse /
 * comparator-offset form, docs/model.md §10): the hot loop of
 * pdo_fmu.physics.pdo_map._run / _run_general, bit-identical to that numpy
 * reference (same operations in the same order, same rounding).
 *
 * Only the CPython C API and the buffer protocol are used (no numpy headers):
 * Python allocates every array with numpy and passes it here as a contiguous
 * buffer; the kernel reads the constants and updates the state in place.
 *
 * Layout (docs/design.md §1; as _stack builds it): mode-major (M, B) arrays,
 * B runs innermost; complex numbers interleaved (re, im). The runs are
 * processed in blocks of W columns copied into split (re / im) local arrays, so
 * the loops over the W runs of a block vectorise (SSE2 / AVX2 / AVX-512 clones
 * selected at run time, all giving the same bits: only IEEE-754 operations, no
 * reassociation, no contraction - the build passes -ffp-contract=off - and the
 * fused multiply-adds written out explicitly with fma()).
 *
 * Rounding of numpy's operations, replicated here:
 *  - complex multiply a*b: numpy's SIMD loop (x86-64-v3 and up) computes
 *    re = fma(ar, br, -(ai*bi)), im = fma(ar, bi, ai*br) (npyv_muladdsub);
 *    without FMA re = ar*br - ai*bi, im = ar*bi + ai*br - and so does numpy
 *    2.4 for an array of one element (M = B = 1: another loop). Python probes
 *    numpy once and passes the variants (flags FUSED, FUSED1): the probe runs
 *    this kernel against the numpy loop on small chaotic batches before use.
 *  - np.add.reduce over the modes with initial +0.0: for B > 1 the modes are
 *    added in order, y = ((0 + t0) + t1) + ...; for B = 1 the axis is
 *    contiguous and numpy uses its pairwise summation (different for M >= 8),
 *    replicated by pairwise_sum below.
 *  - np.maximum(x_max, x) / np.minimum(x_min, x) on x86: the second operand
 *    when they compare equal (maxsd / minsd semantics), the first if it is NaN.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif
#if defined(_MSC_VER) && !defined(__clang__)
#define restrict __restrict
#endif

#define FLAG_FUSED 1
#define FLAG_CORR 2
#define FLAG_OFFSET 4
#define FLAG_SPLIT 8 /* z_rec as (2, n_rec, M, B) doubles: the x, then the v of each state */
#define FLAG_FUSED1 16 /* FLAG_FUSED for M = B = 1 (numpy multiplies one element unfused) */

/* run-time selected variants (GCC >= 11 on x86-64 Linux: the x86-64-v* levels, ifunc);
 * elsewhere one portable build. All of them compute the same bits. */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11 && defined(__x86_64__) && \
    defined(__linux__) && !defined(PDO_NO_CLONES)
#define PDO_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define PDO_CLONES
#endif

#if defined(__GNUC__)
#define PDO_INLINE static inline __attribute__((always_inline))
#else
#define PDO_INLINE static inline
#endif

typedef struct {
    Py_ssize_t M, B, L;
    const double *rot;  /* (M, B) complex: alpha_i exp(2 pi i f_i) */
    const double *zeta; /* (M, B) */
    const double *psi;  /* (M, B): psi_i(xi_s) */
    const double *corr; /* (M, B) complex: P_delta - alpha R i zeta, or NULL */
    const double *y0;   /* (B,): comparator offset, or NULL */
    double *z;          /* (M, B) complex state, in / out */
    double *ring;       /* (L+1, B): ring[k mod (L+1)] = b_k */
    double *prev;       /* (B,): the bit of the pulse that started at tau_{n-1} */
    double *xmax, *xmin;/* (M, B) */
    double *zrec;       /* (n_rec, M, B) complex, or (2, n_rec, M, B) with FLAG_SPLIT */
    int8_t *bits;       /* (n_bits, B) */
    Py_ssize_t n_lo, n_hi, rec_from, win_from, bits_from, n_rec;
    int flags;
} Map;

/* numpy's DOUBLE_pairwise_sum (numpy/_core/src/umath/loops_utils.h.src) */
static double pairwise_sum(const double *a, Py_ssize_t n)
{
    if (n < 8) {
        double res = -0.0;
        for (Py_ssize_t i = 0; i < n; i++) res += a[i];
        return res;
    }
    else if (n <= 128) {
        double r[8], res;
        Py_ssize_t i;
        for (int j = 0; j < 8; j++) r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++) r[j] += a[i + j];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    else {
        Py_ssize_t n2 = n / 2;
        n2 -= n2 % 8;
        return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
    }
}

/* numpy's complex multiply x*y -> (re, im), in its two roundings */
#define FMA_MUL(xr, xi, yr, yi, re, im) do { re = fma(xr, yr, -((xi) * (yi))); \
    im = fma(xr, yi, (xi) * (yr)); } while (0)
#define PLAIN_MUL(xr, xi, yr, yi, re, im) do { re = (xr) * (yr) - (xi) * (yi); \
    im = (xr) * (yi) + (xi) * (yr); } while (0)
/* one mode, all W runs: z <- alpha R(2 pi f) z; [z <- z + corr * (prev + 0i)]; v <- v + zeta b */
#define MODE_STEP(MUL, CORR) do { \
    for (int w = 0; w < W; w++) { \
        double re, im; \
        MUL(a[w], b[w], c[w], d[w], re, im); \
        if (CORR) { \
            double tr, ti; \
            MUL(p[w], q[w], prev[w], 0.0, tr, ti); \
            re = re + tr; \
            im = im + ti; \
        } \
        a[w] = re; \
        b[w] = im + e[w] * slot[w]; \
    } } while (0)

/* One block of W runs (columns b0 ... b0+nb-1, nb <= W; the rest padding),
 * steps n_lo ... n_hi-1. W is a compile-time constant in every caller. */
PDO_INLINE void run_block(const Map *m, Py_ssize_t b0, Py_ssize_t nb, const int W,
                          double *restrict work)
{
    const Py_ssize_t M = m->M, B = m->B, L1 = m->L + 1;
    const int fused = (M * B == 1) ? (m->flags & FLAG_FUSED1) : (m->flags & FLAG_FUSED),
              has_corr = m->flags & FLAG_CORR,
              has_y0 = m->flags & FLAG_OFFSET;
    /* B = 1: numpy sums a contiguous axis pairwise; the same as in order for M < 8 */
    const int pairwise = (B == 1 && M >= 8), split = m->flags & FLAG_SPLIT;
    double *restrict zr = work, *restrict zi = zr + M * W;
    double *restrict rr = zi + M * W, *restrict ri = rr + M * W;
    double *restrict ze = ri + M * W, *restrict ps = ze + M * W;
    double *restrict cr = ps + M * W, *restrict ci = cr + M * W;
    double *restrict xmx = ci + M * W, *restrict xmn = xmx + M * W;
    double *restrict ring = xmn + M * W, *restrict prev = ring + L1 * W;
    double *restrict y0 = prev + W, *restrict y = y0 + W, *restrict t = y + W;
    /* t: M doubles (the products of one run, pairwise = 1) */

    memset(work, 0, sizeof(double) * (size_t)((10 * M + L1 + 3) * W + M));
    for (Py_ssize_t i = 0; i < M; i++) {
        for (Py_ssize_t w = 0; w < nb; w++) {
            const Py_ssize_t k = i * B + b0 + w;
            zr[i * W + w] = m->z[2 * k];
            zi[i * W + w] = m->z[2 * k + 1];
            rr[i * W + w] = m->rot[2 * k];
            ri[i * W + w] = m->rot[2 * k + 1];
            ze[i * W + w] = m->zeta[k];
            ps[i * W + w] = m->psi[k];
            if (has_corr) {
                cr[i * W + w] = m->corr[2 * k];
                ci[i * W + w] = m->corr[2 * k + 1];
            }
            xmx[i * W + w] = m->xmax[k];
            xmn[i * W + w] = m->xmin[k];
        }
    }
    for (Py_ssize_t s = 0; s < L1; s++)
        for (Py_ssize_t w = 0; w < nb; w++) ring[s * W + w] = m->ring[s * B + b0 + w];
    for (Py_ssize_t w = 0; w < nb; w++) {
        prev[w] = m->prev[b0 + w];
        if (has_y0) y0[w] = m->y0[b0 + w];
    }

    const Py_ssize_t first = m->rec_from < m->win_from
        ? (m->rec_from < m->bits_from ? m->rec_from : m->bits_from)
        : (m->win_from < m->bits_from ? m->win_from : m->bits_from);
    Py_ssize_t s = m->n_lo % L1;
    for (Py_ssize_t n = m->n_lo; n < m->n_hi; n++, s = (s + 1 == L1 ? 0 : s + 1)) {
        double *restrict slot = ring + s * W; /* b_{(n-1)-L}: drives the pulse at tau_n */
        /* The step n-1 -> n of every mode, then b_n = sgn(sum_i psi_i(xi_s) x_i - y0),
         * sgn(0) = +1, replacing b_{n-1-L}. One pass over the W runs per mode (each mode's
         * operations in numpy's order: free motion, the rest of the finite pulse, the kick,
         * then its term of the sum - the modes summed in order 0 ... M-1). */
        if (!pairwise)
            for (int w = 0; w < W; w++) y[w] = 0.0;
        for (Py_ssize_t i = 0; i < M; i++) {
            double *restrict a = zr + i * W, *restrict b = zi + i * W;
            const double *restrict c = rr + i * W, *restrict d = ri + i * W;
            const double *restrict e = ze + i * W, *restrict g = ps + i * W;
            const double *restrict p = cr + i * W, *restrict q = ci + i * W;
            if (!n) {
                /* tau_0: no step, the first bit only */
            } else if (fused && has_corr) {
                MODE_STEP(FMA_MUL, 1);
            } else if (fused) {
                MODE_STEP(FMA_MUL, 0);
            } else if (has_corr) {
                MODE_STEP(PLAIN_MUL, 1);
            } else {
                MODE_STEP(PLAIN_MUL, 0);
            }
            if (pairwise)
                t[i] = g[0] * a[0];
            else
                for (int w = 0; w < W; w++) y[w] = y[w] + g[w] * a[w];
        }
        if (n && has_corr)
            for (int w = 0; w < W; w++) prev[w] = slot[w];
        if (pairwise) y[0] = 0.0 + pairwise_sum(t, M);
        if (has_y0)
            for (int w = 0; w < W; w++) y[w] = y[w] - y0[w];
        for (int w = 0; w < W; w++) slot[w] = copysign(1.0, y[w]);
        if (n < first) continue;
        if (n >= m->win_from) {
            for (Py_ssize_t i = 0; i < M; i++) {
                double *restrict hi = xmx + i * W, *restrict lo = xmn + i * W;
                const double *restrict a = zr + i * W;
                for (int w = 0; w < W; w++) {
                    const double x = a[w];
                    hi[w] = (hi[w] > x || hi[w] != hi[w]) ? hi[w] : x;
                    lo[w] = (lo[w] < x || lo[w] != lo[w]) ? lo[w] : x;
                }
            }
        }
        if (n >= m->rec_from && split) {
            double *xo = m->zrec + (n - m->rec_from) * M * B + b0, *vo = xo + m->n_rec * M * B;
            for (Py_ssize_t i = 0; i < M; i++, xo += B, vo += B)
                for (Py_ssize_t w = 0; w < nb; w++) {
                    xo[w] = zr[i * W + w];
                    vo[w] = zi[i * W + w];
                }
        } else if (n >= m->rec_from) {
            double *out = m->zrec + 2 * ((n - m->rec_from) * M * B + b0);
            for (Py_ssize_t i = 0; i < M; i++, out += 2 * B)
                for (Py_ssize_t w = 0; w < nb; w++) {
                    out[2 * w] = zr[i * W + w];
                    out[2 * w + 1] = zi[i * W + w];
                }
        }
        if (n >= m->bits_from) {
            int8_t *out = m->bits + (n - m->bits_from) * B + b0;
            for (Py_ssize_t w = 0; w < nb; w++) out[w] = (int8_t)slot[w];
        }
    }

    for (Py_ssize_t i = 0; i < M; i++) {
        for (Py_ssize_t w = 0; w < nb; w++) {
            const Py_ssize_t k = i * B + b0 + w;
            m->z[2 * k] = zr[i * W + w];
            m->z[2 * k + 1] = zi[i * W + w];
            m->xmax[k] = xmx[i * W + w];
            m->xmin[k] = xmn[i * W + w];
        }
    }
    for (Py_ssize_t s = 0; s < L1; s++)
        for (Py_ssize_t w = 0; w < nb; w++) m->ring[s * B + b0 + w] = ring[s * W + w];
    for (Py_ssize_t w = 0; w < nb; w++) m->prev[b0 + w] = prev[w];
}

#ifndef BLOCK_WIDE
#define BLOCK_WIDE 64
#endif
/* BLOCK_WIDE runs per block of a batch: enough independent chains to hide latency */

PDO_CLONES static void run_wide(const Map *m, double *work)
{
    for (Py_ssize_t b0 = 0; b0 < m->B; b0 += BLOCK_WIDE) {
        const Py_ssize_t nb = m->B - b0 < BLOCK_WIDE ? m->B - b0 : BLOCK_WIDE;
        run_block(m, b0, nb, BLOCK_WIDE, work);
    }
}

PDO_CLONES static void run_narrow(const Map *m, double *work)
{
    for (Py_ssize_t b0 = 0; b0 < m->B; b0 += 4) {
        const Py_ssize_t nb = m->B - b0 < 4 ? m->B - b0 : 4;
        run_block(m, b0, nb, 4, work);
    }
}

PDO_CLONES static void run_single(const Map *m, double *work)
{
    run_block(m, 0, 1, 1, work);
}

static int take(PyObject *obj, Py_buffer *view, int writable, Py_ssize_t nbytes, const char *name)
{
    if (PyObject_GetBuffer(obj, view, writable ? PyBUF_WRITABLE : PyBUF_SIMPLE) < 0)
        return -1;
    if (view->len != nbytes) {
        PyErr_Format(PyExc_ValueError,
                     "%s has %zd bytes: allowed exactly %zd (a C-contiguous array of the "
                     "shape pdo_map._run_compiled allocates)", name, view->len, nbytes);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(run_doc,
"run(rot, zeta, psi_s, corr, offset, z, ring, prev, x_max, x_min, z_rec, bits,\n"
"    n_modes, n_batch, lag, n_lo, n_hi, n_steps, record_from, window_start, bits_from, flags)\n"
"--\n\n"
"Steps n_lo ... n_hi-1 of the PDO map, eq. (13), in place (docs/design.md §1).\n\n"
"Every array is a C-contiguous numpy array as pdo_map._run_compiled allocates it\n"
"(mode-major (M, B), complex128 interleaved); corr / offset are read only when\n"
"flags has 2 / 4; flags & 1 selects numpy's fused complex multiply (& 16: the\n"
"same for M = B = 1); flags & 8\n"
"records z_rec as (2, n_rec, M, B) doubles (x, then v). The GIL is\n"
"released while it runs.");

static PyObject *kernel_run(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *o[12];
    Py_ssize_t M, B, L, n_lo, n_hi, n_steps, rec_from, win_from, bits_from;
    int flags;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOOnnnnnnnnni", &o[0], &o[1], &o[2], &o[3], &o[4],
                          &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &M, &B, &L,
                          &n_lo, &n_hi, &n_steps, &rec_from, &win_from, &bits_from, &flags))
        return NULL;
    if (M < 1 || B < 1 || L < 0 || n_steps < 0 || n_lo < 0 || n_lo > n_hi ||
        n_hi > n_steps + 1 || rec_from < 0 || rec_from > n_steps + 1 || win_from < 0 ||
        bits_from < 0 || bits_from > n_steps + 1 || flags < 0 || flags > 31) {
        PyErr_Format(PyExc_ValueError,
                     "invalid sizes: n_modes = %zd (>= 1), n_batch = %zd (>= 1), lag = %zd "
                     "(>= 0), steps %zd ... %zd of n_steps = %zd (0 <= n_lo <= n_hi <= "
                     "n_steps + 1), record_from = %zd, window_start = %zd, bits_from = %zd "
                     "(0 ... n_steps + 1), flags = %d (0 ... 31)",
                     M, B, L, n_lo, n_hi, n_steps, rec_from, win_from, bits_from, flags);
        return NULL;
    }
    const Py_ssize_t mb = M * B, d = (Py_ssize_t)sizeof(double);
    const Py_ssize_t need[12] = {
        2 * d * mb, d * mb, d * mb, (flags & FLAG_CORR) ? 2 * d * mb : -1,
        (flags & FLAG_OFFSET) ? d * B : -1, 2 * d * mb, d * (L + 1) * B, d * B, d * mb, d * mb,
        2 * d * mb * (n_steps + 1 - rec_from), B * (n_steps + 1 - bits_from)};
    static const char *names[12] = {"rot", "zeta", "psi_s", "corr", "offset", "z", "ring",
                                    "prev", "x_max", "x_min", "z_rec", "bits"};
    Py_buffer v[12];
    int got = 0;
    for (; got < 12; got++) {
        if (need[got] < 0) { /* not used: any object */
            v[got].buf = NULL;
            v[got].obj = NULL;
            continue;
        }
        if (take(o[got], &v[got], got >= 5, need[got], names[got]) < 0) break;
    }
    PyObject *result = NULL;
    if (got == 12) {
        Map m = {M, B, L, v[0].buf, v[1].buf, v[2].buf, v[3].buf, v[4].buf, v[5].buf,
                 v[6].buf, v[7].buf, v[8].buf, v[9].buf, v[10].buf, v[11].buf,
                 n_lo, n_hi, rec_from, win_from, bits_from, n_steps + 1 - rec_from, flags};
        const Py_ssize_t W = B == 1 ? 1 : (B < 2 * BLOCK_WIDE ? 4 : BLOCK_WIDE);
        double *work = malloc(sizeof(double) * (size_t)((10 * M + L + 4) * W + M));
        if (work == NULL) {
            PyErr_NoMemory();
        } else {
            Py_BEGIN_ALLOW_THREADS
            if (W == 1) run_single(&m, work);
            else if (W == 4) run_narrow(&m, work);
            else run_wide(&m, work);
            Py_END_ALLOW_THREADS
            free(work);
            result = Py_NewRef(Py_None);
        }
    }
    for (int k = 0; k < got; k++)
        if (v[k].obj != NULL) PyBuffer_Release(&v[k]);
    return result;
}

static PyMethodDef methods[] = {
    {"run", kernel_run, METH_VARARGS, run_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "Compiled kernel of the PDO map, eq. (13): bit-identical to the numpy loop of "
    "pdo_fmu.physics.pdo_map (used through it; see pdo_map.KERNEL).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&module); }
