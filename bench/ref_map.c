/* The machine's reference for the map benchmarks (bench/map_bench.py): a plain scalar C loop
 * of the PDO map, eq. (13), z_i <- alpha_i e^{2 pi i f_i} z_i + i zeta_i b_{n-1-L},
 * b_n = sgn(sum_i psi_i(xi_s) x_i) - one run after the other, the modes innermost, the
 * extremes of x over the final window kept, as a C programmer would write it. Compiled by
 * map_bench.py in the same run with `cc -O2 -fno-tree-vectorize -ffp-contract=off` (scalar).
 *
 *   ref_map CONSTANTS.bin M B N L WINDOW REPEAT
 *
 * CONSTANTS.bin: float64, mode-major (M, B) like pdo_map._stack: rot re, rot im, zeta, psi_s,
 * z0 re, z0 im, then b_pre (B). Prints one JSON line: the best of REPEAT timings and a
 * checksum of the final states (so that nothing is optimised away).
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define MMAX 64
#define LMAX 64

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc != 8) {
        fprintf(stderr, "usage: ref_map CONSTANTS.bin M B N L WINDOW REPEAT\n");
        return 2;
    }
    const long M = atol(argv[2]), B = atol(argv[3]), N = atol(argv[4]), L = atol(argv[5]);
    const long win = atol(argv[6]), repeat = atol(argv[7]);
    if (M < 1 || M > MMAX || B < 1 || N < 0 || L < 0 || L + 1 > LMAX || win < 1 || repeat < 1) {
        fprintf(stderr, "ref_map: M = %ld (1 ... %d), B = %ld (>= 1), N = %ld (>= 0), "
                "L = %ld (0 ... %d), WINDOW = %ld (>= 1), REPEAT = %ld (>= 1)\n",
                M, MMAX, B, N, L, LMAX - 1, win, repeat);
        return 2;
    }
    const long mb = M * B;
    double *c = malloc(sizeof(double) * (size_t)(6 * mb + B));
    FILE *f = fopen(argv[1], "rb");
    if (c == NULL || f == NULL || fread(c, sizeof(double), (size_t)(6 * mb + B), f)
                                      != (size_t)(6 * mb + B)) {
        fprintf(stderr, "ref_map: cannot read %ld doubles from %s\n", 6 * mb + B, argv[1]);
        return 2;
    }
    fclose(f);
    const double *rr = c, *ri = c + mb, *ze = c + 2 * mb, *ps = c + 3 * mb;
    const double *z0r = c + 4 * mb, *z0i = c + 5 * mb, *bpre = c + 6 * mb;
    double best = 1e300, checksum = 0.0;
    for (long rep = 0; rep < repeat; rep++) {
        checksum = 0.0;
        const double t0 = now();
        for (long b = 0; b < B; b++) {
            double zr[MMAX], zi[MMAX], xmax[MMAX], xmin[MMAX], ring[LMAX];
            for (long i = 0; i < M; i++) {
                zr[i] = z0r[i * B + b];
                zi[i] = z0i[i * B + b];
                xmax[i] = -1e300;
                xmin[i] = 1e300;
            }
            for (long k = 0; k <= L; k++) ring[k] = bpre[b];
            double y = 0.0;
            for (long i = 0; i < M; i++) y += ps[i * B + b] * zr[i];
            ring[0] = y >= 0.0 ? 1.0 : -1.0;
            long s = 0;
            for (long n = 1; n <= N; n++) {
                s = (s == L) ? 0 : s + 1; /* n mod (L+1) */
                const double bit = ring[s];
                y = 0.0;
                for (long i = 0; i < M; i++) {
                    const double ar = zr[i], ai = zi[i], cr = rr[i * B + b], ci = ri[i * B + b];
                    zr[i] = ar * cr - ai * ci;
                    zi[i] = ar * ci + ai * cr + ze[i * B + b] * bit;
                    y += ps[i * B + b] * zr[i];
                }
                ring[s] = y >= 0.0 ? 1.0 : -1.0;
                if (n > N - win)
                    for (long i = 0; i < M; i++) {
                        xmax[i] = zr[i] > xmax[i] ? zr[i] : xmax[i];
                        xmin[i] = zr[i] < xmin[i] ? zr[i] : xmin[i];
                    }
            }
            for (long i = 0; i < M; i++) checksum += zr[i] + zi[i] + xmax[i] - xmin[i];
        }
        const double dt = now() - t0;
        if (dt < best) best = dt;
    }
    printf("{\"seconds\": %.9g, \"mode_steps_per_s\": %.6g, \"steps_per_s\": %.6g, "
           "\"checksum\": %.17g}\n", best, (double)M * (double)B * (double)N / best,
           (double)B * (double)N / best, checksum);
    free(c);
    return 0;
}
