/*
 * PulseController: the PDO's 1-bit quantiser and delay line, model code only
 * (the FMI glue is native_glue.c under fmi2_glue.c or fmi3_glue.c, the contract model.h; value references,
 * MAX_DELAY and STEP_TOLERANCE come from the generated config.h).
 *
 * At sampling instant n (every Ts, counted from the step sizes with relative
 * tolerance STEP_TOLERANCE) the bit b_n = sgn(y - y0) (y0 the comparator offset
 * `offset`, docs/model.md §10.3; y0 = 0 compares y itself, no subtraction) is sampled into a ring of
 * L+1 bits and the impulse output is J_n = -sigma F0 b_(n-L-1) (eq. (8);
 * J_0 = 0, bits before the start = b_pre), 0 between instants; the bit output
 * b = sgn(y - y0) answers the current input at once (direct feedthrough).
 * docs/design.md §1 (sgn(0) = +1) and §3 (communication steps Ts/k).
 * Noise (docs/model.md §11.3-§11.4): at instant n the comparator sees y + e_n,
 * e_n = comparator_noise * N(n) of stream 1, and the pulse is J_n (1 + pulse_noise * N(n))
 * of stream 2, the map's draws under `seed` (noise.h, the counter n of the state); between
 * instants the bit output uses e_n of the last instant.
 */
#include "pdo_math.h" /* math.h, and no fused multiply-add in this file */
#include <stdio.h>

#include "model.h"
#include "noise.h"
#include "quantise.h"

struct ModelData {
    double Ts, F0, offset;
    double comparator_noise, pulse_noise;
    uint64_t key_comparator, key_pulse; /* stream keys under the seed (noise.h) */
    int L, sigma;
    double y;                   /* input */
    int delay[MAX_DELAY + 1];   /* ring of L+1 bits: oldest at head */
    int head;
    long n;                     /* sampling instants passed */
    double phase;               /* time since the last sampling instant (plain builds) */
#if CLOCKED
    double j;                   /* J_n of the last tick of `sample` (0 before the first) */
    int bit;                    /* b_n of the last tick (+1 before the first: sgn(0)) */
#endif
};

const size_t MODEL_DATA_SIZE = sizeof(ModelData);

void model_build(ModelData *m, const double *par) {
    m->Ts = par[P_TS];
    m->F0 = par[P_F0];
    m->offset = par[P_OFFSET];
    m->L = (int)par[P_L];
    m->sigma = (int)par[P_SIGMA];
    m->comparator_noise = par[P_COMPARATOR_NOISE];
    m->pulse_noise = par[P_PULSE_NOISE];
    m->key_comparator = pdo_noise_key((uint64_t)par[P_SEED], PDO_NOISE_STREAM_COMPARATOR);
    m->key_pulse = pdo_noise_key((uint64_t)par[P_SEED], PDO_NOISE_STREAM_PULSE);
    int b_pre = (int)par[P_B_PRE];
    for (int k = 0; k <= m->L && k <= MAX_DELAY; k++) m->delay[k] = b_pre;
    m->head = 0; m->n = 0; m->phase = 0.0;
#if CLOCKED
    m->j = 0.0;
    m->bit = 1;
#endif
}

/* the normal of counter n of a stream of one normal per sample: z1 of pair n/2 for even n,
 * z2 for odd n (pdo_fmu.core.noise.single_normals) */
static double normal_at(uint64_t key, long n) {
    double z1, z2;
    pdo_noise_pair(key, (uint64_t)n >> 1, &z1, &z2);
    return (n & 1) ? z2 : z1;
}

/* J_n = -sigma F0 b_(n-L-1) at sampling instant n >= 1 (the oldest bit of the ring); with
 * pulse noise the map's amplitude b (1 + pulse_noise g_n) first */
static double pulse(const ModelData *m) {
    if (m->n == 0) return 0.0;
    if (m->pulse_noise > 0.0) {
        double a = m->delay[m->head] * (1.0 + m->pulse_noise * normal_at(m->key_pulse, m->n));
        return -m->sigma * m->F0 * a;
    }
    return -m->sigma * m->F0 * m->delay[m->head];
}

/* plain builds: the impulse at a sampling instant, 0 between them; clocked builds: the
 * clocked output of the last tick */
static double impulse_now(const ModelData *m) {
#if CLOCKED
    return m->j;
#else
    return m->phase != 0.0 ? 0.0 : pulse(m);
#endif
}

/* sgn(y - y0) of the current input (y0 = 0: sgn(y), no subtraction) */
static int bit_of(const ModelData *m) {
    double y = m->y;
    if (m->comparator_noise > 0.0) y = y + m->comparator_noise * normal_at(m->key_comparator, m->n);
    return m->offset == 0.0 ? quantise(y) : quantise(y - m->offset);
}

/* sample b_n = sgn(y - y0) into the ring, dropping b_(n-L-1) */
static void sample(ModelData *m) {
    m->delay[m->head] = bit_of(m);
    m->head = (m->head + 1) % (m->L + 1);
}

int model_get_real(const ModelData *m, unsigned vr, double *v) {
    if (vr == VR_Y) *v = m->y;
    else if (vr == VR_IMPULSE) *v = impulse_now(m);
    else return -1;
    return 0;
}

int model_get_integer(const ModelData *m, unsigned vr, int *v) {
    if (vr != VR_B) return -1;
#if CLOCKED
    *v = m->bit; /* clocked by `sample`: the bit of the last tick */
#else
    *v = bit_of(m); /* direct feedthrough */
#endif
    return 0;
}

int model_set_real(ModelData *m, unsigned vr, double v) {
    if (vr != VR_Y) return -1;
    m->y = v;
    return 0;
}

int model_set_integer(ModelData *m, unsigned vr, int v) {
    (void)m; (void)vr; (void)v;
    return -1;
}

#if CLOCKED
/* Clocked builds: the sampling instants are the ticks of `sample` (model_tick); a step only
 * lets time pass. */
int model_do_step(ModelData *m, double h, char *why, size_t n) {
    (void)m; (void)h; (void)why; (void)n;
    return 0;
}

/* tick n of `sample`: J_n from the ring, then b_n = sgn(y - y0) sampled into it */
int model_tick(ModelData *m, char *why, size_t n) {
    (void)why; (void)n;
    m->j = pulse(m);
    m->bit = bit_of(m);
    sample(m);
    m->n += 1;
    return 0;
}

/* the interval of the fixed periodic clock `sample`: Ts */
double model_clock_interval(const ModelData *m) { return m->Ts; }
#else
int model_do_step(ModelData *m, double h, char *why, size_t n) {
    if (m->phase + h > m->Ts * (1.0 + STEP_TOLERANCE)) {
        snprintf(why, n, "step size h = %s from t = %s after sampling instant %ld jumps across "
                 "the next sampling instant: allowed h <= %s (communication steps Ts/k, Ts = %s: "
                 "h = %s, %s, %s, ...)", PDO_REPR(h), PDO_REPR(m->phase), m->n,
                 PDO_REPR(m->Ts - m->phase), PDO_REPR(m->Ts), PDO_REPR(m->Ts),
                 PDO_REPR(m->Ts / 2), PDO_REPR(m->Ts / 3));
        return 1;
    }
    if (m->phase == 0.0) sample(m);
    double phase = m->phase + h;
    if (fabs(phase - m->Ts) <= STEP_TOLERANCE * m->Ts) { m->n += 1; m->phase = 0.0; }
    else m->phase = phase;
    return 0;
}
#endif

/* the outputs are a bit and +-sigma F0 (F0 <= F0_MAX), times a finite factor with pulse
 * noise: always finite. With noise, the generator's self-test (noise.h) must pass: a build
 * that contracts into fused multiply-adds would draw other numbers than the map. */
int model_check(const ModelData *m, char *why, size_t n) {
    if ((m->comparator_noise > 0.0 || m->pulse_noise > 0.0) && pdo_noise_self_test() != 0) {
        snprintf(why, n, "the noise generator of this binary does not reproduce "
                 "pdo_fmu/core/noise.py (pdo_noise_self_test = %d): allowed only binaries "
                 "compiled without fused multiply-add (-ffp-contract=off) and with SSE2 or a "
                 "64-bit target", pdo_noise_self_test());
        return 1;
    }
    return 0;
}

/* the state: y, head, n, phase, then the ring delay[0 .. MAX_DELAY] (0 beyond L); clocked
 * builds: then J and b of the last tick */
const unsigned MODEL_N_VALUES = 4 + MAX_DELAY + 1 + 2 * CLOCKED;

void model_save(const ModelData *m, double *v) {
    v[0] = m->y;
    v[1] = m->head;
    v[2] = (double)m->n;
    v[3] = m->phase;
    for (int k = 0; k <= MAX_DELAY; k++) v[4 + k] = k <= m->L ? m->delay[k] : 0.0;
#if CLOCKED
    v[5 + MAX_DELAY] = m->j;
    v[6 + MAX_DELAY] = m->bit;
#endif
}

static int whole(double v, double lo, double hi) {
    return isfinite(v) && v == floor(v) && v >= lo && v <= hi;
}

int model_load(ModelData *m, const double *v, char *why, size_t n) {
    if (!isfinite(v[0])) {
        snprintf(why, n, "y = %s is invalid: allowed a finite real number", PDO_REPR(v[0]));
        return 1;
    }
    if (!whole(v[1], 0, m->L)) {
        snprintf(why, n, "delay-line head = %s is invalid: allowed an integer 0 <= head <= L = %d",
                 PDO_REPR(v[1]), m->L);
        return 1;
    }
    if (!whole(v[2], 0, 9007199254740992.0)) {
        snprintf(why, n, "sampling instant n = %s is invalid: allowed an integer 0 <= n <= 2**53",
                 PDO_REPR(v[2]));
        return 1;
    }
    if (!(v[3] >= 0.0 && v[3] <= m->Ts * (1.0 + STEP_TOLERANCE))) {
        snprintf(why, n, "phase = %s is invalid: allowed 0 <= phase <= Ts = %s (finite)",
                 PDO_REPR(v[3]), PDO_REPR(m->Ts));
        return 1;
    }
    for (int k = 0; k <= MAX_DELAY; k++) {
        double b = v[4 + k];
        int ok = k <= m->L ? (b == -1.0 || b == 0.0 || b == 1.0) : b == 0.0;
        if (!ok) {
            snprintf(why, n, "delay-line bit %d = %s is invalid: allowed %s", k, PDO_REPR(b),
                     k <= m->L ? "-1, 0 or +1" : "0 (beyond the L + 1 bits in use)");
            return 1;
        }
    }
#if CLOCKED
    double j = v[5 + MAX_DELAY], bit = v[6 + MAX_DELAY];
    if (m->pulse_noise > 0.0 ? !isfinite(j) : !(j == 0.0 || fabs(j) == m->F0)) {
        snprintf(why, n, "impulse of the last tick = %s is invalid: allowed %s", PDO_REPR(j),
                 m->pulse_noise > 0.0 ? "a finite real number (pulse noise)" : "0 or +-F0");
        return 1;
    }
    if (!(bit == -1.0 || bit == 1.0)) {
        snprintf(why, n, "bit of the last tick = %s is invalid: allowed -1 or +1", PDO_REPR(bit));
        return 1;
    }
    m->j = j;
    m->bit = (int)bit;
#endif
    m->y = v[0];
    m->head = (int)v[1];
    m->n = (long)v[2];
    m->phase = v[3];
    for (int k = 0; k <= m->L && k <= MAX_DELAY; k++) m->delay[k] = (int)v[4 + k];
    return 0;
}
