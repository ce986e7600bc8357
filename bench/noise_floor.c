/* What a Gaussian pair costs at least on this machine (bench/map_bench.py, make bench):
 * per lane, in loops the compiler vectorises like the map's kernel (-O3, this CPU's vector
 * unit, no contraction), the operations of pdo_fmu/core/noise.h one by one:
 *   words     the two 64-bit words of a pair (SplitMix64 mixes) made uniforms
 *   div_sqrt  one division and one square root (polar's r = sqrt(-2 ln s / s) has two
 *             divisions, Box-Muller's sqrt(-2 ln u) one of each counting the ln's)
 *   log       pdo_noise_log (the arithmetic-only ln)
 *   pair      pdo_noise_pair's work without the retries: try 0 and the radius
 *   table     a ziggurat's fast path for one normal: a word, a table lookup by its low
 *             bits, a multiply and the acceptance compare (the lookups are gathers)
 * Prints one JSON object: ns per lane of each (the best of 30 repeats, thread CPU time).
 * Measured, never asserted. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "../pdo_fmu/core/noise.h"

#define N 4096
#define REPS 100

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double X[129], R[128];

__attribute__((noinline)) static void words(uint64_t key, uint64_t n0, double *restrict u,
                                            double *restrict v)
{
    for (int q = 0; q < N; q++) {
        const uint64_t x = pdo_noise_counter(key, n0 + (uint64_t)q);
        u[q] = pdo_noise_uniform(x);
        v[q] = pdo_noise_uniform(pdo_noise_word(x, 1));
    }
}

__attribute__((noinline)) static void div_sqrt(double *restrict z, const double *restrict s)
{
    for (int q = 0; q < N; q++) z[q] = sqrt((z[q] + 2.0) / (s[q] + 3.0));
}

__attribute__((noinline)) static void logs(double *restrict z, const double *restrict s)
{
    for (int q = 0; q < N; q++) z[q] = pdo_noise_log(s[q] + 2.0);
}

__attribute__((noinline)) static void pairs(uint64_t key, uint64_t n0, double *restrict z1,
                                            double *restrict z2, double *restrict ss)
{
    for (int q = 0; q < N; q++) {
        double u, v, s;
        pdo_noise_try(pdo_noise_counter(key, n0 + (uint64_t)q), 0, &u, &v, &s);
        z1[q] = u;
        z2[q] = v;
        ss[q] = s;
    }
    for (int q = 0; q < N; q++) {
        const double r = pdo_noise_radius(ss[q] * 0.5 + 0.25); /* in (0, 1): no NaN */
        z1[q] = z1[q] * r;
        z2[q] = z2[q] * r;
    }
}

__attribute__((noinline)) static void table(uint64_t key, uint64_t n0, double *restrict z,
                                            unsigned char *restrict ok)
{
    for (int q = 0; q < N; q++) {
        const uint64_t x = pdo_noise_counter(key, n0 + (uint64_t)q);
        const int i = (int)(x & 127);
        const double u = pdo_noise_uniform(x);
        z[q] = u * X[i];
        ok[q] = (unsigned char)(u * u < R[i]);
    }
}

int main(void)
{
    static double a[N], b[N], c[N];
    static unsigned char ok[N];
    for (int i = 0; i < 129; i++) X[i] = 3.7 * (1.0 - i / 129.0) + 0.2;
    for (int i = 0; i < 128; i++) R[i] = 0.98;
    for (int q = 0; q < N; q++) c[q] = 0.5 + 0.25 * sin((double)q);
    double best[5] = {1e9, 1e9, 1e9, 1e9, 1e9};
    for (int rep = 0; rep < 30; rep++) {
        double t0 = cpu_now();
        for (int k = 0; k < REPS; k++) words(12345, (uint64_t)k * N, a, b);
        double t1 = cpu_now();
        best[0] = fmin(best[0], t1 - t0);
        for (int k = 0; k < REPS; k++) div_sqrt(a, c);
        t0 = cpu_now();
        best[1] = fmin(best[1], t0 - t1);
        for (int k = 0; k < REPS; k++) logs(a, c);
        t1 = cpu_now();
        best[2] = fmin(best[2], t1 - t0);
        for (int k = 0; k < REPS; k++) pairs(12345, (uint64_t)k * N, a, b, c);
        t0 = cpu_now();
        best[3] = fmin(best[3], t0 - t1);
        for (int k = 0; k < REPS; k++) table(12345, (uint64_t)k * N, a, ok);
        t1 = cpu_now();
        best[4] = fmin(best[4], t1 - t0);
        for (int q = 0; q < N; q++) c[q] = 0.5 + 0.25 * sin((double)q); /* pairs() wrote it */
    }
    const double ns = 1e9 / ((double)REPS * N);
    printf("{\"words_ns\": %.4f, \"div_sqrt_ns\": %.4f, \"log_ns\": %.4f, \"pair_ns\": %.4f, "
           "\"table_ns\": %.4f, \"checksum\": %.17g}\n",
           best[0] * ns, best[1] * ns, best[2] * ns, best[3] * ns, best[4] * ns,
           a[7] + b[3] + ok[5]);
    return 0;
}
