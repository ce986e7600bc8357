/* Counter-based Gaussian noise of the PDO (docs/model.md §11.1): the C twin of
 * pdo_fmu/core/noise.py, bit for bit. Header only (static inline), C99, no libm but
 * sqrt: usable by the map's kernel (pdo_fmu/physics/_kernel.c) and by the native FMUs.
 *
 * The draw for counter n of a stream depends only on (seed, stream, n):
 *   mix(z)     SplitMix64's finaliser (Stafford's Mix13), a bijection of uint64
 *   key        mix(mix(seed + G) + stream*G), G = 0x9E3779B97F4A7C15
 *   x          mix(key + n*G)                      (word 0 of counter n)
 *   word j     x for j = 0, mix(x + j*G) for j >= 1
 *   uniform    the top 52 bits of a word as the fraction of a double in [2, 4), minus 3:
 *              [-1, 1) on the grid 2^-51, exact
 *   polar      try t: u = U(word 2t), v = U(word 2t+1), s = u*u + v*v, accepted iff
 *              0 < s < 1; r = sqrt((-2 ln s)/s); the pair (u*r, v*r)
 *   ln         pdo_noise_log: exponent and mantissa from the bits, an atanh series
 * Only wrapping uint64 arithmetic and IEEE-754 double +, -, *, / and sqrt are used, so
 * every conforming platform gives the same bits PROVIDED the compiler does not contract
 * a*b + c into a fused multiply-add: compile with -ffp-contract=off (GCC, Clang; MSVC
 * does not contract under its default /fp:precise) and with FLT_EVAL_METHOD 0 (SSE2 or
 * any 64-bit target, not the x87 unit). pdo_noise_self_test() checks a few known draws.
 */
#ifndef PDO_NOISE_H
#define PDO_NOISE_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD > 0
#error "pdo noise needs FLT_EVAL_METHOD == 0 (double arithmetic in double: SSE2, not x87)"
#endif
#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif

#define PDO_NOISE_GOLDEN UINT64_C(0x9E3779B97F4A7C15)
/* the streams (pdo_fmu/core/noise.py: STREAM_*) */
#define PDO_NOISE_STREAM_COMPARATOR 1
#define PDO_NOISE_STREAM_PULSE 2
#define PDO_NOISE_STREAM_THERMAL 256 /* + the mode, 1-based */

static inline uint64_t pdo_noise_mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* the key of a stream under a seed */
static inline uint64_t pdo_noise_key(uint64_t seed, uint64_t stream)
{
    return pdo_noise_mix(pdo_noise_mix(seed + PDO_NOISE_GOLDEN) + stream * PDO_NOISE_GOLDEN);
}

/* word 0 of counter n */
static inline uint64_t pdo_noise_counter(uint64_t key, uint64_t n)
{
    return pdo_noise_mix(key + n * PDO_NOISE_GOLDEN);
}

/* word j >= 1 of the counter whose word 0 is x */
static inline uint64_t pdo_noise_word(uint64_t x, uint64_t j)
{
    return pdo_noise_mix(x + j * PDO_NOISE_GOLDEN);
}

static inline double pdo_noise_uniform(uint64_t w)
{
    const uint64_t bits = (w >> 12) | UINT64_C(0x4000000000000000);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d - 3.0;
}

/* 0 < s < 1, as a bitwise and (no branch: loops over many draws stay branch-free) */
static inline int pdo_noise_accept(double s)
{
    return (s > 0.0) & (s < 1.0);
}

/* ln s for a positive normal double s (<= 2 ulp): s = 2^e m, m in (sqrt(1/2), sqrt(2)],
 * ln m = 2 atanh f, f = (m - 1)/(m + 1), 11 terms in w = f*f (Horner in this order),
 * ln s = e*LN2_HI + (e*LN2_LO + ln m); LN2_HI has 32 significant bits (e*LN2_HI exact). */
static inline double pdo_noise_log(double s)
{
    uint64_t bits;
    memcpy(&bits, &s, sizeof bits);
    /* m in [1, 2) and the biased exponent, then m above the double nearest sqrt(2) halved
     * and the exponent + 1 - in integer arithmetic on the bits (exact; positive doubles
     * order as their bits), which vectorises also without AVX-512's masks */
    uint64_t mbits = (bits & UINT64_C(0x000FFFFFFFFFFFFF)) | UINT64_C(0x3FF0000000000000);
    const uint64_t big = mbits > UINT64_C(0x3FF6A09E667F3BCD); /* 1.4142135623730951 */
    mbits -= big << 52;
    /* the exponent as a double, exactly: 2^52 + field, minus 2^52 (AVX2 has no 64-bit
     * integer-to-double conversion) */
    const uint64_t ebits = ((bits >> 52) + big) | UINT64_C(0x4330000000000000);
    double eb, m;
    memcpy(&eb, &ebits, sizeof eb);
    memcpy(&m, &mbits, sizeof m);
    const double e = (eb - 4503599627370496.0) - 1023.0;
    const double f = (m - 1.0) / (m + 1.0);
    const double w = f * f;
    double p = 0.08695652173913043; /* 2/23 */
    p = p * w + 0.09523809523809523; /* 2/21 ... 2/3: the doubles nearest 2/(2k+1) */
    p = p * w + 0.10526315789473684;
    p = p * w + 0.11764705882352941;
    p = p * w + 0.13333333333333333;
    p = p * w + 0.15384615384615385;
    p = p * w + 0.18181818181818182;
    p = p * w + 0.2222222222222222;
    p = p * w + 0.2857142857142857;
    p = p * w + 0.4;
    p = p * w + 0.6666666666666666;
    const double ln_m = f * 2.0 + f * (w * p);
    return e * 6.93147180369123816490e-01 + (e * 1.90821492927058770002e-10 + ln_m);
}

/* the radius factor of an accepted s */
static inline double pdo_noise_radius(double s)
{
    return sqrt((-2.0 * pdo_noise_log(s)) / s);
}

/* try t of the counter whose word 0 is x */
static inline void pdo_noise_try(uint64_t x, uint64_t t, double *u, double *v, double *s)
{
    *u = pdo_noise_uniform(t ? pdo_noise_word(x, 2 * t) : x);
    *v = pdo_noise_uniform(pdo_noise_word(x, 2 * t + 1));
    *s = *u * *u + *v * *v;
}

/* the pair of independent standard normals of counter n of the stream with this key */
static inline void pdo_noise_pair(uint64_t key, uint64_t n, double *z1, double *z2)
{
    const uint64_t x = pdo_noise_counter(key, n);
    double u, v, s;
    uint64_t t = 0;
    do {
        pdo_noise_try(x, t++, &u, &v, &s);
    } while (!pdo_noise_accept(s));
    const double r = pdo_noise_radius(s);
    *z1 = u * r;
    *z2 = v * r;
}

/* 0 if this build reproduces known draws of pdo_fmu/core/noise.py (seed 2026; stream 1 at
 * counters with rejected tries - 14: one, 22: two, 141: three - and a large one, stream 257 at
 * 0 ... 7; both normals, as bit patterns), else 1 + the index of the first differing value */
static inline int pdo_noise_self_test(void)
{
    static const uint64_t stream[16] = {1, 1, 1, 1, 1, 1, 1, 1, 257, 257, 257, 257, 257, 257,
                                        257, 257};
    static const uint64_t counter[16] = {0, 1, 2, 3, 14, 22, 141, UINT64_C(1099511627781),
                                         0, 1, 2, 3, 4, 5, 6, 7};
    static const uint64_t want[32] = {
        UINT64_C(0x3FFC5F3273981719), UINT64_C(0x4000EC617E237214), UINT64_C(0xBFF54681AD579B9F),
        UINT64_C(0xBFF9A8A0CA1DEE85), UINT64_C(0x3F94FD40D836ACFA), UINT64_C(0x3FC83E217FFD2E0E),
        UINT64_C(0x3FF0497ACD4CD6B2), UINT64_C(0xBFF5B3B228FB37D6), UINT64_C(0x3FE753126F3608AF),
        UINT64_C(0x3FD53472B8197C04), UINT64_C(0x3FDE49D541804D16), UINT64_C(0x40058B798E7670C2),
        UINT64_C(0xBFE35998A98C0F5F), UINT64_C(0x3FF91598D6D438C1), UINT64_C(0x3FEC06EAE8506F62),
        UINT64_C(0xBFC2D6F05D716BED), UINT64_C(0x3FEFFC320EC49951), UINT64_C(0xBFDBE84CD01713B6),
        UINT64_C(0x3FC95BB38B77968A), UINT64_C(0xBFDD35DA73C8D64A), UINT64_C(0x3FC4F6F0ECC15655),
        UINT64_C(0x3FD4FF1DE279179B), UINT64_C(0xBFC3D503A2F7E413), UINT64_C(0xBFEF11CB3F9A4E99),
        UINT64_C(0xBFDDCBBBFE35088A), UINT64_C(0xBFF2DF533DBCEEAB), UINT64_C(0xBFC4BF266650B65B),
        UINT64_C(0xBFF4D115ADD0BC6A), UINT64_C(0xBFF79CBD99C1077E), UINT64_C(0x3FD9670397A5E1B2),
        UINT64_C(0xBFE4AE34FAFB70AD), UINT64_C(0x3FC00D1B877C18AD),
    };
    for (int k = 0; k < 16; k++) {
        double z[2];
        pdo_noise_pair(pdo_noise_key(2026, stream[k]), counter[k], &z[0], &z[1]);
        for (int j = 0; j < 2; j++) {
            uint64_t b;
            memcpy(&b, &z[j], sizeof b);
            if (b != want[2 * k + j]) return 2 * k + j + 1;
        }
    }
    return 0;
}

#endif /* PDO_NOISE_H */
