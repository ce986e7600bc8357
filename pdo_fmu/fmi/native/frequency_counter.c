/*
 * FrequencyCounter: the read-out of the PDO bitstream's frequency, model code only (the FMI
 * glue is native_glue.c under fmi2_glue.c or fmi3_glue.c, the contract model.h; value
 * references, STEP_TOLERANCE, GATE_MAX and the estimators' constants come from the
 * generated config.h).
 *
 * At sampling instant n (every Ts, counted from the step sizes with relative tolerance
 * STEP_TOLERANCE, as the controller counts them) the input bit is taken as sgn(b), sgn(0) =
 * +1, into the gate's bits; gate g holds the bits of instants gN ... gN+N-1 (N = gate).
 * When the step that takes a gate's last bit begins, the gate's estimate replaces the
 * outputs (f_osc, frequency = f_osc/Ts, valid, gates).
 *
 * The estimators mirror pdo_fmu.core.readout operation for operation (count_gate,
 * count_frequency, demod_gate with gate_phasor, split_frequency, sincos_turns, phase_turns,
 * wrap_turns): the same IEEE-754 +, -, *, /, sqrt and floor in the same order, sums in
 * sample order, the polynomial coefficients from config.h (written from readout's own
 * literals with float.hex), no fused multiply-add (-ffp-contract=off) -- so the FMU gives
 * the bits of the Python core (tests/fmi/test_counter.py). docs/design.md §3, docs/fmus.md.
 */
#include "pdo_math.h" /* math.h, and no fused multiply-add in this file */
#include <stdio.h>

#include "model.h"

struct ModelData {
    double Ts;
    long gate;
    int estimator;
    int b;                  /* input */
    double n;               /* sampling instants passed (an integer <= 2**53) */
    double phase;           /* time since the last sampling instant */
    int last_bit;           /* counting: the previous gate's last bit (0: none) */
    double f_ref, dphase;   /* demodulating: readout.DemodState (f_ref, phase, gates) */
    double dgates;
    double f_osc;           /* the last complete gate's estimate (0 before the first) */
    int valid;
    double gates;           /* complete gates (an integer, saturating at GATES_MAX) */
    signed char bits[GATE_MAX]; /* the current gate's bits so far */
};

#define GATES_MAX 2147483647.0

const size_t MODEL_DATA_SIZE = sizeof(ModelData);

void model_build(ModelData *m, const double *par) {
    m->Ts = par[P_TS];
    m->gate = (long)par[P_GATE];
    m->estimator = (int)par[P_ESTIMATOR];
    m->n = 0.0; m->phase = 0.0; m->last_bit = 0;
    m->f_ref = 0.0; m->dphase = 0.0; m->dgates = 0.0;
    m->f_osc = 0.0; m->valid = 0; m->gates = 0.0;
    for (long k = 0; k < m->gate && k < GATE_MAX; k++) m->bits[k] = 0; /* beyond: never read */
}

int model_get_real(const ModelData *m, unsigned vr, double *v) {
    if (vr == VR_F_OSC) *v = m->f_osc;
    else if (vr == VR_FREQUENCY) *v = m->f_osc / m->Ts;
    else return -1;
    return 0;
}

int model_get_integer(const ModelData *m, unsigned vr, int *v) {
    if (vr == VR_B) *v = m->b;
    else if (vr == VR_VALID) *v = m->valid;
    else if (vr == VR_GATES) *v = (int)m->gates;
    else return -1;
    return 0;
}

int model_set_real(ModelData *m, unsigned vr, double v) {
    (void)m; (void)vr; (void)v;
    return -1;
}

int model_set_integer(ModelData *m, unsigned vr, int v) {
    if (vr != VR_B) return -1;
    m->b = v; /* |b| <= 1: checked by the glue (the input's bound) */
    return 0;
}

/* ---------------------------------------------- pdo_fmu.core.readout, mirrored */
static double horner(const double *c, int n, double w2) {
    double p = c[n - 1];
    for (int k = n - 2; k >= 0; k--) p = p * w2 + c[k];
    return p;
}

/* readout.sincos_turns: cos(2 pi t), sin(2 pi t) for t >= 0 */
static void sincos_turns(double t, double *cs, double *sn) {
    double r = t - floor(t);
    double q = floor(4.0 * r);
    double w = r - 0.25 * q;
    int swap = w > 0.125;
    if (swap) w = 0.25 - w;
    double w2 = w * w;
    double s = w * horner(READOUT_SIN, READOUT_N_SIN, w2);
    double c = horner(READOUT_COS, READOUT_N_COS, w2);
    if (swap) { double tmp = c; c = s; s = tmp; }
    if (q == 0.0) { *cs = c; *sn = s; }
    else if (q == 1.0) { *cs = -s; *sn = c; }
    else if (q == 2.0) { *cs = -c; *sn = -s; }
    else { *cs = s; *sn = -c; }
}

/* readout.phase_turns: atan2(y, x)/(2 pi) in turns, 0 for x = y = 0 */
static double phase_turns(double y, double x) {
    double ax = fabs(x), ay = fabs(y);
    if (ax == 0.0 && ay == 0.0) return 0.0;
    int swap = ay > ax;
    double z = swap ? ax / ay : ay / ax;
    for (int k = 0; k < 2; k++) z = z / (1.0 + sqrt(1.0 + z * z));
    double a = z * horner(READOUT_ATAN, READOUT_N_ATAN, z * z) * READOUT_TWO_OVER_PI;
    if (swap) a = 0.25 - a;
    if (x < 0.0) a = 0.5 - a;
    return y < 0.0 ? -a : a;
}

static double wrap_turns(double t) { return t - floor(t + 0.5); }

/* readout.count_gate (changes, pairs; last_bit 0: the first gate) */
static void count_gate(const signed char *b, long n, int last_bit, double *changes,
                       double *pairs) {
    double c = 0.0;
    for (long j = 1; j < n; j++) if (b[j] != b[j - 1]) c += 1.0;
    double p = (double)(n - 1);
    if (last_bit != 0) { if (b[0] != last_bit) c += 1.0; p += 1.0; }
    *changes = c; *pairs = p;
}

static double count_frequency(double changes, double pairs) { return changes / (2.0 * pairs); }

/* the sequential sum of np.cumsum(terms)[-1] (from the first term, not 0 + it) */
#define CUMSUM(acc, j0, j, term) ((acc) = (j) == (j0) ? (term) : (acc) + (term))

/* readout.gate_phasor: sum_j b_j e^{-2 pi i f_ref j}, j = 0 ... n-1, in sample order */
static void gate_phasor(const signed char *b, long n, double f_ref, double *re, double *im) {
    double r = 0.0, i = 0.0;
    for (long j = 0; j < n; j++) {
        double c, s, bj = (double)b[j];
        sincos_turns(f_ref * (double)j, &c, &s);
        CUMSUM(r, 0, j, bj * c);
        CUMSUM(i, 0, j, -(bj * s));
    }
    *re = r; *im = i;
}

/* readout.split_frequency: f_ref + the phase advance between the gate's two halves / h */
static double split_frequency(const signed char *b, long n, double f_ref) {
    long h = n / 2;
    double r1 = 0.0, i1 = 0.0, r2 = 0.0, i2 = 0.0;
    for (long j = 0; j < 2 * h; j++) {
        double c, s, bj = (double)b[j];
        sincos_turns(f_ref * (double)j, &c, &s);
        double re = bj * c, im = -(bj * s);
        if (j < h) { CUMSUM(r1, 0, j, re); CUMSUM(i1, 0, j, im); }
        else { CUMSUM(r2, h, j, re); CUMSUM(i2, h, j, im); }
    }
    return f_ref + phase_turns(i2 * r1 - r2 * i1, r2 * r1 + i2 * i1) / (double)h;
}

/* readout.demod_gate: the gate's estimate and validity; the state (f_ref, dphase, dgates).
   No sign change (constant bits) is invalid in either state, before the phasor: their
   phasor is not 0 unless f_ref*n is an integer */
static void demod_gate(ModelData *m, double *f, int *valid) {
    const signed char *b = m->bits;
    long n = m->gate;
    double re, im, changes, pairs;
    count_gate(b, n, 0, &changes, &pairs);
    if (changes == 0.0) {
        *f = 0.0; *valid = 0;
        m->f_ref = 0.0; m->dphase = 0.0; m->dgates = 0.0;
        return;
    }
    if (m->dgates == 0.0) {
        m->f_ref = 0.0; m->dphase = 0.0;
        double f_ref = split_frequency(b, n, count_frequency(changes, pairs));
        gate_phasor(b, n, f_ref, &re, &im);
        if (re == 0.0 && im == 0.0) { *f = 0.0; *valid = 0; return; }
        *f = f_ref; *valid = 1;
        m->f_ref = f_ref; m->dphase = phase_turns(im, re); m->dgates = 1.0;
        return;
    }
    gate_phasor(b, n, m->f_ref, &re, &im);
    if (re == 0.0 && im == 0.0) {
        *f = m->f_ref; *valid = 0;
        m->f_ref = 0.0; m->dphase = 0.0; m->dgates = 0.0;
        return;
    }
    double phase = phase_turns(im, re);
    double offset = wrap_turns(phase - m->dphase - m->f_ref * (double)n) / (double)n;
    *f = m->f_ref + offset;
    if (fabs(offset) * (double)n > READOUT_MARGIN) {
        *valid = 0;
        m->f_ref = 0.0; m->dphase = 0.0; m->dgates = 0.0;
        return;
    }
    *valid = 1;
    m->dphase = phase; m->dgates += 1.0;
}

/* ---------------------------------------------------------------- the model */
/* the bit of instant n into the gate; at the gate's last bit, its estimate */
static void take(ModelData *m) {
    long k = (long)((long long)m->n % m->gate);
    m->bits[k] = m->b >= 0 ? 1 : -1;
    if (k + 1 < m->gate) return;
    double f;
    int valid;
    if (m->estimator == 0) {
        double changes, pairs;
        count_gate(m->bits, m->gate, m->last_bit, &changes, &pairs);
        m->last_bit = m->bits[m->gate - 1];
        f = count_frequency(changes, pairs);
        valid = 1;
    } else {
        demod_gate(m, &f, &valid);
    }
    m->f_osc = f; m->valid = valid;
    if (m->gates < GATES_MAX) m->gates += 1.0;
}

int model_do_step(ModelData *m, double h, char *why, size_t n) {
    if (m->phase + h > m->Ts * (1.0 + STEP_TOLERANCE)) {
        snprintf(why, n, "step size h = %s from t = %s after sampling instant %.0f jumps across "
                 "the next sampling instant: allowed h <= %s (communication steps Ts/k, Ts = %s)",
                 PDO_REPR(h), PDO_REPR(m->phase), m->n, PDO_REPR(m->Ts - m->phase),
                 PDO_REPR(m->Ts));
        return 1;
    }
    if (m->phase == 0.0) take(m);
    double phase = m->phase + h;
    if (fabs(phase - m->Ts) <= STEP_TOLERANCE * m->Ts) { m->n += 1.0; m->phase = 0.0; }
    else m->phase = phase;
    return 0;
}

/* f_osc is within [-1, 1] and Ts >= its lower limit: the outputs are finite */
int model_check(const ModelData *m, char *why, size_t n) {
    (void)m; (void)why; (void)n;
    return 0;
}

/* the state: b, n, phase, last_bit, f_ref, dphase, dgates, f_osc, valid, gates, then the
 * gate's bits so far packed 32 to a value (bit j of word w: bits[32w + j] == +1) */
#define N_SCALARS 10
#define N_WORDS ((GATE_MAX + 31) / 32)
const unsigned MODEL_N_VALUES = N_SCALARS + N_WORDS;

void model_save(const ModelData *m, double *v) {
    v[0] = m->b; v[1] = m->n; v[2] = m->phase; v[3] = m->last_bit; v[4] = m->f_ref;
    v[5] = m->dphase; v[6] = m->dgates; v[7] = m->f_osc; v[8] = m->valid; v[9] = m->gates;
    long k = (long)((long long)m->n % m->gate);
    for (long w = 0; w < N_WORDS; w++) {
        unsigned long word = 0;
        for (long j = 0; j < 32 && 32 * w + j < k; j++)
            if (m->bits[32 * w + j] > 0) word |= 1ul << j;
        v[N_SCALARS + w] = (double)word;
    }
}

static int whole(double v, double lo, double hi) {
    return isfinite(v) && v == floor(v) && v >= lo && v <= hi;
}

int model_load(ModelData *m, const double *v, char *why, size_t n) {
    static const char *const names[] = {"b", "n", "phase", "last_bit", "demod f_ref",
                                        "demod phase", "demod gates", "f_osc", "valid",
                                        "gates"};
    double gate = (double)m->gate;
    int bad = -1;
    if (!whole(v[0], -1, 1)) bad = 0;
    else if (!whole(v[1], 0, 9007199254740992.0)) bad = 1;
    else if (!(v[2] >= 0.0 && v[2] < m->Ts)) bad = 2;
    else if (!whole(v[3], -1, 1)) bad = 3;
    else if (!(v[4] >= -1.0 && v[4] <= 1.0)) bad = 4;
    else if (!(v[5] >= -0.5 && v[5] <= 0.5)) bad = 5;
    else if (!whole(v[6], 0, floor(v[1] / gate))) bad = 6;
    else if (!(v[7] >= -1.0 && v[7] <= 1.0)) bad = 7;
    else if (!whole(v[8], 0, 1)) bad = 8;
    else if (!whole(v[9], 0, floor(v[1] / gate) < GATES_MAX ? floor(v[1] / gate) : GATES_MAX))
        bad = 9;
    if (bad >= 0) {
        snprintf(why, n, "counter state %s = %s is invalid: allowed a value a FrequencyCounter "
                 "with gate = %ld and Ts = %s can reach", names[bad], PDO_REPR(v[bad]), m->gate,
                 PDO_REPR(m->Ts));
        return 1;
    }
    long k = (long)((long long)v[1] % m->gate);
    for (long w = 0; w < N_WORDS; w++) {
        double word = v[N_SCALARS + w];
        long used = k - 32 * w < 0 ? 0 : (k - 32 * w > 32 ? 32 : k - 32 * w);
        if (!whole(word, 0, (double)((1ull << used) - 1ull))) {
            snprintf(why, n, "counter state bits word %ld = %s is invalid: allowed an integer "
                     "0 <= word < 2**%ld (the %ld bits of the gate so far)", w, PDO_REPR(word),
                     used, k);
            return 1;
        }
    }
    m->b = (int)v[0]; m->n = v[1]; m->phase = v[2]; m->last_bit = (int)v[3];
    m->f_ref = v[4]; m->dphase = v[5]; m->dgates = v[6]; m->f_osc = v[7];
    m->valid = (int)v[8]; m->gates = v[9];
    for (long j = 0; j < m->gate && j < GATE_MAX; j++) {
        unsigned long word = (unsigned long)v[N_SCALARS + j / 32];
        m->bits[j] = j < k ? ((word >> (j % 32)) & 1ul ? 1 : -1) : 0;
    }
    return 0;
}
