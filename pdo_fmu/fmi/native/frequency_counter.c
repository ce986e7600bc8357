/*
 * FrequencyCounter: the read-out of the PDO bitstream's frequency, model code only (the FMI
 * glue is native_glue.c under fmi2_glue.c or fmi3_glue.c, the contract model.h; value
 * references and STEP_TOLERANCE come from the generated config.h).
 *
 * At sampling instant n (every Ts, counted from the step sizes with relative tolerance
 * STEP_TOLERANCE, as the controller counts them) the input bit is taken as sgn(b), sgn(0) =
 * +1; gate g holds the bits of instants gN ... gN+N-1 (N = gate). When the step that takes
 * a gate's last bit begins, the gate's estimate replaces the outputs: f_osc in cycles per
 * sample, frequency = f_osc/Ts, valid, gates. The estimators mirror pdo_fmu.core.counter
 * (and pdo_fmu.core.readout) operation for operation: sign-change counting is
 * changes/(2 pairs) of exact integers, one correctly rounded division, the same bits as
 * the Python core. docs/design.md §3 (communication steps Ts/k), docs/fmus.md.
 */
#include "pdo_math.h" /* math.h, and no fused multiply-add in this file */
#include <limits.h>
#include <stdio.h>

#include "model.h"

struct ModelData {
    double Ts;
    long gate;
    int estimator;
    int b;            /* input */
    double n;         /* sampling instants passed (an integer <= 2**53) */
    double phase;     /* time since the last sampling instant */
    int prev;         /* the last bit taken (0: none yet) */
    double changes;   /* sign changes in the current gate (an integer) */
    double pairs;     /* pairs of bits in the current gate (an integer) */
    double f_osc;     /* the last complete gate's estimate (0 while not valid) */
    int valid;
    double gates;     /* complete gates (an integer) */
};

const size_t MODEL_DATA_SIZE = sizeof(ModelData);

void model_build(ModelData *m, const double *par) {
    m->Ts = par[P_TS];
    m->gate = (long)par[P_GATE];
    m->estimator = (int)par[P_ESTIMATOR];
    m->n = 0.0; m->phase = 0.0; m->prev = 0;
    m->changes = 0.0; m->pairs = 0.0;
    m->f_osc = 0.0; m->valid = 0; m->gates = 0.0;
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
    else if (vr == VR_GATES) *v = m->gates >= INT_MAX ? INT_MAX : (int)m->gates;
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

/* the bit of instant n into the gate; at the gate's last bit, its estimate */
static void take(ModelData *m) {
    int bit = m->b >= 0 ? 1 : -1;
    if (m->prev != 0) {
        m->pairs += 1.0;
        if (bit != m->prev) m->changes += 1.0;
    }
    m->prev = bit;
    if (fmod(m->n + 1.0, (double)m->gate) == 0.0) {
        m->valid = m->pairs > 0.0;
        m->f_osc = m->valid ? m->changes / (2.0 * m->pairs) : 0.0;
        m->gates += 1.0;
        m->changes = 0.0; m->pairs = 0.0;
    }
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

/* f_osc is in [0, 1/2] and Ts >= its lower limit: the outputs are finite */
int model_check(const ModelData *m, char *why, size_t n) {
    (void)m; (void)why; (void)n;
    return 0;
}

/* the state: b, n, phase, prev, f_osc, valid, gates, changes, pairs */
const unsigned MODEL_N_VALUES = 9;

void model_save(const ModelData *m, double *v) {
    v[0] = m->b; v[1] = m->n; v[2] = m->phase; v[3] = m->prev; v[4] = m->f_osc;
    v[5] = m->valid; v[6] = m->gates; v[7] = m->changes; v[8] = m->pairs;
}

static int whole(double v, double lo, double hi) {
    return isfinite(v) && v == floor(v) && v >= lo && v <= hi;
}

int model_load(ModelData *m, const double *v, char *why, size_t n) {
    static const char *const names[] = {"b", "n", "phase", "prev", "f_osc", "valid", "gates",
                                        "changes", "pairs"};
    double gate = (double)m->gate;
    int bad = -1;
    if (!whole(v[0], -1, 1)) bad = 0;
    else if (!whole(v[1], 0, 9007199254740992.0)) bad = 1;
    else if (!(v[2] >= 0.0 && v[2] < m->Ts)) bad = 2;
    else if (!whole(v[3], -1, 1)) bad = 3;
    else if (!(v[4] >= 0.0 && v[4] <= 1.0)) bad = 4;
    else if (!whole(v[5], 0, 1)) bad = 5;
    else if (!whole(v[6], 0, floor(v[1] / gate) + 1.0)) bad = 6;
    else if (!whole(v[8], 0, gate)) bad = 8;
    else if (!whole(v[7], 0, v[8])) bad = 7;
    if (bad >= 0) {
        snprintf(why, n, "counter state %s = %s is invalid: allowed a value a FrequencyCounter "
                 "with gate = %ld and Ts = %s can reach", names[bad], PDO_REPR(v[bad]), m->gate,
                 PDO_REPR(m->Ts));
        return 1;
    }
    m->b = (int)v[0]; m->n = v[1]; m->phase = v[2]; m->prev = (int)v[3]; m->f_osc = v[4];
    m->valid = (int)v[5]; m->gates = v[6]; m->changes = v[7]; m->pairs = v[8];
    return 0;
}
