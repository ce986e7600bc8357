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
 *
 * Noise (docs/model.md §11; flags THERMAL, COMPARATOR, PULSE): a separate instantiation
 * of the same block loop (run_block with NOISY = 1; with NOISY = 0 it is the loop above,
 * unchanged). The draws come from pdo_fmu/core/noise.h, the C twin of
 * pdo_fmu/core/noise.py (counter-based: sample n's draws depend on the seed's stream keys
 * and n only), computed ahead for a chunk of steps in loops that vectorise (over the runs,
 * or over the steps for one run), then consumed as numpy's noise loop does:
 * thermal (dx, dv) after the free motion and the finite pulse's rest, the pulse amplitude
 * b*(1 + sd*g), the comparator's e added to the sum before the offset is subtracted.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../core/noise.h"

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
#define FLAG_THERMAL 32    /* thermal force noise: th_keys, th_fac */
#define FLAG_COMPARATOR 64 /* comparator noise: cmp_keys, cmp_sd */
#define FLAG_PULSE 128     /* pulse amplitude noise: pul_keys, pul_sd */
#define FLAG_NOISE (FLAG_THERMAL | FLAG_COMPARATOR | FLAG_PULSE)
#define FLAG_ALL 255
/* steps x runs of draws computed ahead per chunk (a chunk: NOISE_SPAN / W steps) */
#define NOISE_SPAN 256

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
    /* noise (docs/model.md §11), read only with the flags THERMAL / COMPARATOR / PULSE */
    const uint64_t *th_keys; /* (M, B): the stream key of mode i's thermal force */
    const double *th_fac;    /* (3, M, B): m11, m21, m22 of the increment over Ts */
    const uint64_t *cmp_keys, *pul_keys; /* (B,) */
    const double *cmp_sd, *pul_sd;       /* (B,) */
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

/* The normal pairs of counters n0 ... n0+S-1 of the W stream keys, z1/z2[s*W + w]
 * (pdo_noise_pair's values, bit for bit): try 0 of every lane in a loop that vectorises,
 * the lanes it rejects (21 %) listed and tried again in vectorised rounds over the list
 * (try t = 1, 2, ... until none is left), then the radius of every lane. */
typedef struct {
    uint64_t *x, *list; /* (S*W): word 0 of each lane, the lanes still rejected */
    double *tu, *tv, *ts; /* (S*W): the retried tries of the listed lanes */
} Retry;

PDO_INLINE void fill_pairs(const uint64_t *restrict key, uint64_t n0, const int S, const int W,
                           double *restrict z1, double *restrict z2, double *restrict ss,
                           const Retry *rt)
{
    uint64_t *restrict xs = rt->x, *restrict list = rt->list;
    double *restrict tu = rt->tu, *restrict tv = rt->tv, *restrict ts = rt->ts;
    for (int k = 0; k < S; k++)
        for (int w = 0; w < W; w++) {
            const uint64_t x = pdo_noise_counter(key[w], n0 + (uint64_t)k);
            double u, v, s;
            pdo_noise_try(x, 0, &u, &v, &s);
            xs[k * W + w] = x;
            z1[k * W + w] = u;
            z2[k * W + w] = v;
            ss[k * W + w] = s;
        }
    uint64_t cnt = 0;
    for (int q = 0; q < S * W; q++) { /* branch-free compaction */
        list[cnt] = (uint64_t)q;
        cnt += (uint64_t)!pdo_noise_accept(ss[q]);
    }
    for (uint64_t t = 1; cnt > 0; t++) {
        for (uint64_t j = 0; j < cnt; j++) pdo_noise_try(xs[list[j]], t, &tu[j], &tv[j], &ts[j]);
        uint64_t left = 0;
        for (uint64_t j = 0; j < cnt; j++) {
            const uint64_t q = list[j];
            z1[q] = tu[j];
            z2[q] = tv[j];
            ss[q] = ts[j];
            list[left] = q;
            left += (uint64_t)!pdo_noise_accept(ts[j]);
        }
        cnt = left;
    }
    for (int q = 0; q < S * W; q++) {
        const double r = pdo_noise_radius(ss[q]);
        z1[q] = z1[q] * r;
        z2[q] = z2[q] * r;
    }
}

/* The noise of one block of W runs: the constants, then the draws of one chunk of S steps.
 * The comparator and pulse streams use one normal per sample: sample n takes z1 (n even)
 * or z2 (n odd) of pair n/2 (pdo_fmu/core/noise.py, single_normals). */
typedef struct {
    uint64_t *thk, *ck, *pk; /* (M, W), (W,), (W,) keys */
    double *m11, *m21, *m22; /* (M, W) */
    double *csd, *psd;       /* (W,) */
    double *dx, *dv;         /* (M, S, W): the thermal increments of the chunk */
    double *e, *g;           /* (S, W): comparator noise, pulse amplitude factor 1 + sd*g */
    double *z1, *z2;         /* (S/2 + 1, W) scratch: the pairs of a single-normal stream */
    double *ss;              /* (S, W) scratch: the accepted s of each lane */
    double *amp;             /* (W,): the kick's amplitude b*(1 + sd*g) with pulse noise */
    Retry rt;
} Noise;

static size_t noise_work_doubles(Py_ssize_t M, Py_ssize_t W)
{
    const Py_ssize_t S = NOISE_SPAN / W;
    return (size_t)((M + 2) * W + 3 * M * W + 2 * W + 2 * M * S * W + 2 * S * W + W +
                    2 * (S / 2 + 1) * W + 6 * S * W);
}

static void noise_layout(Noise *nz, double *buf, Py_ssize_t M, Py_ssize_t W)
{
    const Py_ssize_t S = NOISE_SPAN / W, H = (S / 2 + 1) * W;
    nz->thk = (uint64_t *)buf; /* uint64 and double have the same size (noise.h's memcpy) */
    nz->ck = nz->thk + M * W;
    nz->pk = nz->ck + W;
    nz->m11 = buf + (M + 2) * W;
    nz->m21 = nz->m11 + M * W;
    nz->m22 = nz->m21 + M * W;
    nz->csd = nz->m22 + M * W;
    nz->psd = nz->csd + W;
    nz->dx = nz->psd + W;
    nz->dv = nz->dx + M * S * W;
    nz->e = nz->dv + M * S * W;
    nz->g = nz->e + S * W;
    nz->amp = nz->g + S * W;
    nz->z1 = nz->amp + W;
    nz->z2 = nz->z1 + H;
    nz->ss = nz->z2 + H;
    nz->rt.tu = nz->ss + S * W;
    nz->rt.tv = nz->rt.tu + S * W;
    nz->rt.ts = nz->rt.tv + S * W;
    nz->rt.x = (uint64_t *)(nz->rt.ts + S * W);
    nz->rt.list = nz->rt.x + S * W;
}

/* the single normals of samples n0 ... n0+S-1 (pairs n0/2 ... (n0+S-1)/2) times sd[w], plus
 * one with PLUS_ONE (pulse: the amplitude factor 1 + sd*g; comparator: sd*e) */
PDO_INLINE void fill_single(const Noise *nz, const uint64_t *restrict key,
                            const double *restrict sd, const int PLUS_ONE, uint64_t n0,
                            const int S, const int W, double *restrict out)
{
    const uint64_t p0 = n0 >> 1;
    const int odd = (int)(n0 & 1);
    /* S is even, so S/2 + odd pairs cover the S samples */
    fill_pairs(key, p0, S / 2 + odd, W, nz->z1, nz->z2, nz->ss, &nz->rt);
    for (int k = 0; k < S; k++) {
        const int j = (k + odd) >> 1;
        const double *restrict z = ((k + odd) & 1) ? nz->z2 + j * W : nz->z1 + j * W;
        for (int w = 0; w < W; w++)
            out[k * W + w] = PLUS_ONE ? 1.0 + sd[w] * z[w] : sd[w] * z[w];
    }
}

/* the draws of steps n0 ... n0+S-1, as numpy's noise loop computes them:
 * dx = m11*n1, dv = m21*n1 + m22*n2, e = sd*normal, g = 1 + sd*normal */
PDO_INLINE void noise_chunk(const Noise *nz, Py_ssize_t M, uint64_t n0, const int S, const int W,
                            int flags)
{
    if (flags & FLAG_THERMAL) {
        for (Py_ssize_t i = 0; i < M; i++) {
            double *restrict dx = nz->dx + i * S * W, *restrict dv = nz->dv + i * S * W;
            const double *restrict m11 = nz->m11 + i * W, *restrict m21 = nz->m21 + i * W,
                                   *restrict m22 = nz->m22 + i * W;
            fill_pairs(nz->thk + i * W, n0, S, W, dx, dv, nz->ss, &nz->rt);
            for (int k = 0; k < S; k++)
                for (int w = 0; w < W; w++) {
                    const double n1 = dx[k * W + w], n2 = dv[k * W + w];
                    dx[k * W + w] = m11[w] * n1;
                    dv[k * W + w] = m21[w] * n1 + m22[w] * n2;
                }
        }
    }
    if (flags & FLAG_COMPARATOR) fill_single(nz, nz->ck, nz->csd, 0, n0, S, W, nz->e);
    if (flags & FLAG_PULSE) fill_single(nz, nz->pk, nz->psd, 1, n0, S, W, nz->g);
}

/* MODE_STEP with noise: the thermal increment after the free motion (and the finite
 * pulse's rest), the kick of amplitude amp[w] (the bit times 1 + sd*g with pulse noise).
 * A function with restrict parameters, not a macro on local pointers: GCC keeps the
 * parameters' restrict through inlining, so the loop vectorises without the run-time alias
 * checks it would otherwise need (more than its limit of 10, the loop then stays scalar). */
PDO_INLINE void mode_step_noise(const int W, const int fused, const int CORR, const int TH,
                                double *restrict a, double *restrict b,
                                const double *restrict c, const double *restrict d,
                                const double *restrict e, const double *restrict p,
                                const double *restrict q, const double *restrict prev,
                                const double *restrict dx, const double *restrict dv,
                                const double *restrict amp)
{
#define MODE_STEP_NOISE(MUL) do { \
    for (int w = 0; w < W; w++) { \
        double re, im; \
        MUL(a[w], b[w], c[w], d[w], re, im); \
        if (CORR) { \
            double tr, ti; \
            MUL(p[w], q[w], prev[w], 0.0, tr, ti); \
            re = re + tr; \
            im = im + ti; \
        } \
        if (TH) { \
            re = re + dx[w]; \
            im = im + dv[w]; \
        } \
        a[w] = re; \
        b[w] = im + e[w] * amp[w]; \
    } } while (0)
    if (fused)
        MODE_STEP_NOISE(FMA_MUL);
    else
        MODE_STEP_NOISE(PLAIN_MUL);
#undef MODE_STEP_NOISE
}

/* One block of W runs (columns b0 ... b0+nb-1, nb <= W; the rest padding),
 * steps n_lo ... n_hi-1. W is a compile-time constant in every caller. */
PDO_INLINE void run_block(const Map *m, Py_ssize_t b0, Py_ssize_t nb, const int W,
                          double *restrict work, const int NOISY, double *restrict nwork)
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
    /* noise: the block's keys and constants (padding lanes: key 0, factors 0) */
    const int S = NOISY ? NOISE_SPAN / W : 0;
    const int has_th = NOISY && (m->flags & FLAG_THERMAL),
              has_cmp = NOISY && (m->flags & FLAG_COMPARATOR),
              has_pul = NOISY && (m->flags & FLAG_PULSE);
    Noise nz;
    if (NOISY) {
        noise_layout(&nz, nwork, M, W);
        memset(nwork, 0, sizeof(double) * noise_work_doubles(M, W));
        for (Py_ssize_t i = 0; i < M; i++)
            for (Py_ssize_t w = 0; w < nb; w++) {
                const Py_ssize_t k = i * B + b0 + w;
                if (has_th) {
                    nz.thk[i * W + w] = m->th_keys[k];
                    nz.m11[i * W + w] = m->th_fac[k];
                    nz.m21[i * W + w] = m->th_fac[M * B + k];
                    nz.m22[i * W + w] = m->th_fac[2 * M * B + k];
                }
            }
        for (Py_ssize_t w = 0; w < nb; w++) {
            if (has_cmp) {
                nz.ck[w] = m->cmp_keys[b0 + w];
                nz.csd[w] = m->cmp_sd[b0 + w];
            }
            if (has_pul) {
                nz.pk[w] = m->pul_keys[b0 + w];
                nz.psd[w] = m->pul_sd[b0 + w];
            }
        }
    }

    const Py_ssize_t first = m->rec_from < m->win_from
        ? (m->rec_from < m->bits_from ? m->rec_from : m->bits_from)
        : (m->win_from < m->bits_from ? m->win_from : m->bits_from);
    Py_ssize_t s = m->n_lo % L1;
    int kc = S; /* the step's index in the noise chunk (NOISY) */
    for (Py_ssize_t n = m->n_lo; n < m->n_hi; n++, s = (s + 1 == L1 ? 0 : s + 1)) {
        double *restrict slot = ring + s * W; /* b_{(n-1)-L}: drives the pulse at tau_n */
        const double *restrict amp = slot;  /* the kick's amplitude (NOISY) */
        if (NOISY) {
            if (kc == S) {
                noise_chunk(&nz, M, (uint64_t)n, S, W, m->flags);
                kc = 0;
            }
            if (has_pul && n) {
                for (int w = 0; w < W; w++) nz.amp[w] = slot[w] * nz.g[kc * W + w];
                amp = nz.amp;
            }
        }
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
            if (NOISY) {
                const double *restrict dx = nz.dx + (i * S + kc) * W,
                                       *restrict dv = nz.dv + (i * S + kc) * W;
                if (!n) {
                    /* tau_0: no step, the first bit only */
                } else if (has_corr && has_th) {
                    mode_step_noise(W, fused, 1, 1, a, b, c, d, e, p, q, prev, dx, dv, amp);
                } else if (has_corr) {
                    mode_step_noise(W, fused, 1, 0, a, b, c, d, e, p, q, prev, dx, dv, amp);
                } else if (has_th) {
                    mode_step_noise(W, fused, 0, 1, a, b, c, d, e, p, q, prev, dx, dv, amp);
                } else {
                    mode_step_noise(W, fused, 0, 0, a, b, c, d, e, p, q, prev, dx, dv, amp);
                }
            } else if (!n) {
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
            for (int w = 0; w < W; w++) prev[w] = amp[w];
        if (pairwise) y[0] = 0.0 + pairwise_sum(t, M);
        if (has_cmp)
            for (int w = 0; w < W; w++) y[w] = y[w] + nz.e[kc * W + w];
        if (NOISY) kc++;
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
        run_block(m, b0, nb, BLOCK_WIDE, work, 0, NULL);
    }
}

PDO_CLONES static void run_narrow(const Map *m, double *work)
{
    for (Py_ssize_t b0 = 0; b0 < m->B; b0 += 4) {
        const Py_ssize_t nb = m->B - b0 < 4 ? m->B - b0 : 4;
        run_block(m, b0, nb, 4, work, 0, NULL);
    }
}

PDO_CLONES static void run_single(const Map *m, double *work)
{
    run_block(m, 0, 1, 1, work, 0, NULL);
}

/* the same with noise (docs/model.md §11) */
PDO_CLONES static void run_wide_noise(const Map *m, double *work, double *nwork)
{
    for (Py_ssize_t b0 = 0; b0 < m->B; b0 += BLOCK_WIDE) {
        const Py_ssize_t nb = m->B - b0 < BLOCK_WIDE ? m->B - b0 : BLOCK_WIDE;
        run_block(m, b0, nb, BLOCK_WIDE, work, 1, nwork);
    }
}

PDO_CLONES static void run_narrow_noise(const Map *m, double *work, double *nwork)
{
    for (Py_ssize_t b0 = 0; b0 < m->B; b0 += 4) {
        const Py_ssize_t nb = m->B - b0 < 4 ? m->B - b0 : 4;
        run_block(m, b0, nb, 4, work, 1, nwork);
    }
}

PDO_CLONES static void run_single_noise(const Map *m, double *work, double *nwork)
{
    run_block(m, 0, 1, 1, work, 1, nwork);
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
"    n_modes, n_batch, lag, n_lo, n_hi, n_steps, record_from, window_start, bits_from, flags,\n"
"    noise=None)\n"
"--\n\n"
"Steps n_lo ... n_hi-1 of the PDO map, eq. (13), in place (docs/design.md §1).\n\n"
"Every array is a C-contiguous numpy array as pdo_map._run_compiled allocates it\n"
"(mode-major (M, B), complex128 interleaved); corr / offset are read only when\n"
"flags has 2 / 4; flags & 1 selects numpy's fused complex multiply (& 16: the\n"
"same for M = B = 1); flags & 8\n"
"records z_rec as (2, n_rec, M, B) doubles (x, then v). noise: with flags 32 / 64 / 128\n"
"(thermal / comparator / pulse noise, docs/model.md §11) the tuple (th_keys (M, B) uint64,\n"
"th_fac (3, M, B), cmp_keys (B,) uint64, cmp_sd (B,), pul_keys (B,) uint64, pul_sd (B,)),\n"
"the entries of absent sources any object. The GIL is released while it runs.");

static PyObject *kernel_run(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *o[18], *noise = Py_None;
    Py_ssize_t M, B, L, n_lo, n_hi, n_steps, rec_from, win_from, bits_from;
    int flags;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOOnnnnnnnnni|O", &o[0], &o[1], &o[2], &o[3], &o[4],
                          &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &M, &B, &L,
                          &n_lo, &n_hi, &n_steps, &rec_from, &win_from, &bits_from, &flags,
                          &noise))
        return NULL;
    if (M < 1 || B < 1 || L < 0 || n_steps < 0 || n_lo < 0 || n_lo > n_hi ||
        n_hi > n_steps + 1 || rec_from < 0 || rec_from > n_steps + 1 || win_from < 0 ||
        bits_from < 0 || bits_from > n_steps + 1 || flags < 0 || flags > FLAG_ALL) {
        PyErr_Format(PyExc_ValueError,
                     "invalid sizes: n_modes = %zd (>= 1), n_batch = %zd (>= 1), lag = %zd "
                     "(>= 0), steps %zd ... %zd of n_steps = %zd (0 <= n_lo <= n_hi <= "
                     "n_steps + 1), record_from = %zd, window_start = %zd, bits_from = %zd "
                     "(0 ... n_steps + 1), flags = %d (0 ... 255)",
                     M, B, L, n_lo, n_hi, n_steps, rec_from, win_from, bits_from, flags);
        return NULL;
    }
    const Py_ssize_t mb = M * B, d = (Py_ssize_t)sizeof(double);
    const int th = flags & FLAG_THERMAL, cmp = flags & FLAG_COMPARATOR, pul = flags & FLAG_PULSE;
    if (flags & FLAG_NOISE) {
        if (!PyTuple_Check(noise) || PyTuple_GET_SIZE(noise) != 6) {
            PyErr_SetString(PyExc_ValueError, "noise must be a tuple of 6 arrays with flags "
                            "32 / 64 / 128 (thermal / comparator / pulse noise)");
            return NULL;
        }
        for (int k = 0; k < 6; k++) o[12 + k] = PyTuple_GET_ITEM(noise, k);
    } else {
        for (int k = 0; k < 6; k++) o[12 + k] = Py_None;
    }
    const Py_ssize_t need[18] = {
        2 * d * mb, d * mb, d * mb, (flags & FLAG_CORR) ? 2 * d * mb : -1,
        (flags & FLAG_OFFSET) ? d * B : -1, 2 * d * mb, d * (L + 1) * B, d * B, d * mb, d * mb,
        2 * d * mb * (n_steps + 1 - rec_from), B * (n_steps + 1 - bits_from),
        th ? 8 * mb : -1, th ? 3 * d * mb : -1, cmp ? 8 * B : -1, cmp ? d * B : -1,
        pul ? 8 * B : -1, pul ? d * B : -1};
    static const char *names[18] = {"rot", "zeta", "psi_s", "corr", "offset", "z", "ring",
                                    "prev", "x_max", "x_min", "z_rec", "bits", "th_keys",
                                    "th_fac", "cmp_keys", "cmp_sd", "pul_keys", "pul_sd"};
    Py_buffer v[18];
    int got = 0;
    for (; got < 18; got++) {
        if (need[got] < 0) { /* not used: any object */
            v[got].buf = NULL;
            v[got].obj = NULL;
            continue;
        }
        if (take(o[got], &v[got], got >= 5 && got < 12, need[got], names[got]) < 0) break;
    }
    PyObject *result = NULL;
    if (got == 18) {
        Map m = {M, B, L, v[0].buf, v[1].buf, v[2].buf, v[3].buf, v[4].buf, v[5].buf,
                 v[6].buf, v[7].buf, v[8].buf, v[9].buf, v[10].buf, v[11].buf,
                 n_lo, n_hi, rec_from, win_from, bits_from, n_steps + 1 - rec_from, flags,
                 v[12].buf, v[13].buf, v[14].buf, v[16].buf, v[15].buf, v[17].buf};
        const Py_ssize_t W = B == 1 ? 1 : (B < 2 * BLOCK_WIDE ? 4 : BLOCK_WIDE);
        double *work = malloc(sizeof(double) * (size_t)((10 * M + L + 4) * W + M));
        double *nwork = (flags & FLAG_NOISE) ? malloc(sizeof(double) * noise_work_doubles(M, W))
                                             : NULL;
        if (work == NULL || ((flags & FLAG_NOISE) && nwork == NULL)) {
            PyErr_NoMemory();
        } else if (flags & FLAG_NOISE) {
            Py_BEGIN_ALLOW_THREADS
            if (W == 1) run_single_noise(&m, work, nwork);
            else if (W == 4) run_narrow_noise(&m, work, nwork);
            else run_wide_noise(&m, work, nwork);
            Py_END_ALLOW_THREADS
            result = Py_NewRef(Py_None);
        } else {
            Py_BEGIN_ALLOW_THREADS
            if (W == 1) run_single(&m, work);
            else if (W == 4) run_narrow(&m, work);
            else run_wide(&m, work);
            Py_END_ALLOW_THREADS
            result = Py_NewRef(Py_None);
        }
        free(work);
        free(nwork);
    }
    for (int k = 0; k < got; k++)
        if (v[k].obj != NULL) PyBuffer_Release(&v[k]);
    return result;
}

PyDoc_STRVAR(pairs_doc,
"noise_pairs(keys, counters, out)\n--\n\n"
"The normal pairs of pdo_fmu/core/noise.h (pdo_noise_pair) of every stream key (K,) uint64\n"
"at every counter (N,) uint64, into out (2, K, N) float64 (docs/model.md §11.1).");

static PyObject *kernel_noise_pairs(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *ko, *co, *oo;
    if (!PyArg_ParseTuple(args, "OOO", &ko, &co, &oo)) return NULL;
    Py_buffer kb, cb, ob;
    if (PyObject_GetBuffer(ko, &kb, PyBUF_SIMPLE) < 0) return NULL;
    if (PyObject_GetBuffer(co, &cb, PyBUF_SIMPLE) < 0) {
        PyBuffer_Release(&kb);
        return NULL;
    }
    const Py_ssize_t K = kb.len / 8, N = cb.len / 8;
    if (take(oo, &ob, 1, 2 * 8 * K * N, "out") < 0) {
        PyBuffer_Release(&kb);
        PyBuffer_Release(&cb);
        return NULL;
    }
    const uint64_t *keys = kb.buf, *counters = cb.buf;
    double *out = ob.buf;
    for (Py_ssize_t k = 0; k < K; k++)
        for (Py_ssize_t n = 0; n < N; n++)
            pdo_noise_pair(keys[k], counters[n], &out[k * N + n], &out[(K + k) * N + n]);
    PyBuffer_Release(&kb);
    PyBuffer_Release(&cb);
    PyBuffer_Release(&ob);
    return Py_NewRef(Py_None);
}

static PyObject *kernel_noise_self_test(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    return PyLong_FromLong(pdo_noise_self_test());
}

static PyMethodDef methods[] = {
    {"run", kernel_run, METH_VARARGS, run_doc},
    {"noise_pairs", kernel_noise_pairs, METH_VARARGS, pairs_doc},
    {"noise_self_test", kernel_noise_self_test, METH_NOARGS,
     "0 if pdo_noise_self_test() of pdo_fmu/core/noise.h passes (known draws reproduced)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "Compiled kernel of the PDO map, eq. (13): bit-identical to the numpy loop of "
    "pdo_fmu.physics.pdo_map (used through it; see pdo_map.KERNEL).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&module); }
