/*
 * pdo-fmu native runtime: the glue of a native model common to FMI 2.0 and 3.0
 * (native_glue.h): parameters, inputs, steps, FMU states. docs/design.md §2, §3.
 */
#include "pdo_math.h" /* math.h, and no fused multiply-add in this file */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "native_glue.h"

#ifndef CLOCKED
#define CLOCKED 0
#endif

/* the lifecycle states an FMU state may carry: NG_SNAPSHOT_STATES (native_glue.h) */
#define SNAPSHOT_STATES NG_SNAPSHOT_STATES

/* a decoded FMU state: the lifecycle state and time of the runtime, and the Core */
typedef struct {
    int state;
    double time;
    Core core;
} Decoded;

#define fail(c, ...) rt_fail(&(c)->rt, __VA_ARGS__)
#define logmsg(c, ...) rt_log(&(c)->rt, __VA_ARGS__)
#define MODEL(c) ((c)->model)

/* The serialised FMU state (docs/design.md §2): a header, then only values, as doubles
 * (native byte order): lifecycle state, built, time, steps, par[N_PARAMETERS], the clock
 * (FMI 3.0 only), then the model's MODEL_N_VALUES values (model_save). No pointers, no
 * names, no message text. */
#define STATE_MAGIC 0x534f4450u /* "PDOS" */
#define STATE_FORMAT 2u
#define CORE_VALUES (4 + N_PARAMETERS + (FMI_MAJOR == 3))

typedef struct {
    unsigned magic, format;
    unsigned long long size;      /* bytes of the whole state, this header included */
    unsigned long long checksum;  /* FNV-1a (64 bit) of the bytes after the header */
    unsigned long long guid_hash; /* FNV-1a (64 bit) of MODEL_GUID */
    char model[16];               /* MODEL_NAME, NUL-padded */
    unsigned n_par, n_values;     /* N_PARAMETERS, MODEL_N_VALUES */
} StateHeader;

#define STATE_BYTES (sizeof(StateHeader) + sizeof(double) * (CORE_VALUES + MODEL_N_VALUES))

/* ----------------------------------------------------- parameters */
/* a bound as pdo_fmu.core.validation.range_text writes it: %g, integers from 2^31 - 1 up
 * exactly (the noise seed's bound) */
static void bound_text(char *buf, size_t n, const ParameterDesc *p, double v) {
    if (p->type == TYPE_INTEGER && fabs(v) >= 2147483647.0) snprintf(buf, n, "%.0f", v);
    else snprintf(buf, n, "%g", v);
}

static void range_text(char *buf, size_t n, const ParameterDesc *p) {
    char lo[40] = "", hi[40] = "", num[32];
    if (p->has_lo) {
        bound_text(num, sizeof num, p, p->lo);
        snprintf(lo, sizeof lo, "%s %s ", num, p->lo_open ? "<" : "<=");
    }
    if (p->has_hi) {
        bound_text(num, sizeof num, p, p->hi);
        snprintf(hi, sizeof hi, " %s %s", p->hi_open ? "<" : "<=", num);
    }
    snprintf(buf, n, "%s%s%s", lo, p->name, hi);
}

/* the check of pdo_fmu.core.limits.Limit.check, with its message (NULL if the value is allowed) */
static const char *parameter_problem(const ParameterDesc *p, double v, char *buf, size_t n) {
    char allowed_text[160];
    if (p->n_choices > 0) {
        int ok = 0;
        size_t used = 0;
        used += snprintf(allowed_text, sizeof allowed_text, "one of ");
        for (int k = 0; k < p->n_choices; k++) {
            if (v == p->choices[k]) ok = 1;
            if (p->choices[k]) used += snprintf(allowed_text + used, sizeof allowed_text - used,
                                                "%s%+d", k ? ", " : "", p->choices[k]);
            else used += snprintf(allowed_text + used, sizeof allowed_text - used, "%s0",
                                  k ? ", " : "");
        }
        if (ok) return NULL;
        snprintf(buf, n, "%s = %d is invalid: allowed %s (an integer)", p->name, (int)v,
                 allowed_text);
        return buf;
    }
    range_text(allowed_text, sizeof allowed_text, p);
    int bad = p->type == TYPE_REAL && !isfinite(v);
    if (p->has_lo && (v < p->lo || (p->lo_open && v == p->lo))) bad = 1;
    if (p->has_hi && (v > p->hi || (p->hi_open && v == p->hi))) bad = 1;
    if (!bad) return NULL;
    if (p->type == TYPE_INTEGER)
        snprintf(buf, n, "%s = %d is invalid: allowed %s (an integer)", p->name, (int)v,
                 allowed_text);
    else
        snprintf(buf, n, "%s = %s is invalid: allowed %s (a finite real number)", p->name,
                 NUM(v), allowed_text);
    return buf;
}

/* ----------------------------------------------------- the instance */
void ng_defaults(Instance *c) {
    memset(&c->core, 0, sizeof c->core);
    c->evaluated = 0;
    c->stale = 0;
    c->rt.failure[0] = 0;
    c->rt.time = 0.0;
    memset(MODEL(c), 0, MODEL_DATA_SIZE);
    c->rt.state = Instantiated;
    for (int k = 0; k < N_PARAMETERS; k++) c->core.par[k] = PARAMETERS[k].start;
    model_build(MODEL(c), c->core.par);
    for (unsigned vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].causality == CAUSALITY_INPUT) {
            if (VARIABLES[vr].type == TYPE_REAL) model_set_real(MODEL(c), vr, VARIABLES[vr].start);
            else model_set_integer(MODEL(c), vr, (int)VARIABLES[vr].start);
        }
}

void ng_free(Instance *c) {
    rt_release(&c->rt); /* the boxes hold only bytes */
    free(c->model); free(c->scratch); free(c->ticked);
    free(c);
}

Instance *ng_new(const RtInstance *rt) {
    Instance *c = calloc(1, sizeof *c);
    if (c) {
        c->rt = *rt;
        c->model = calloc(1, MODEL_DATA_SIZE);
        c->scratch = calloc(1, MODEL_DATA_SIZE);
        c->ticked = calloc(1, MODEL_DATA_SIZE);
    }
    if (!c || !c->model || !c->scratch || !c->ticked) {
        if (c) ng_free(c); else { RtInstance copy = *rt; rt_release(&copy); }
        return NULL;
    }
    ng_defaults(c);
    if (rt_register(c) != 0) { /* every later call checks the registry (rt_live) */
        ng_free(c);
        return NULL;
    }
    return c;
}

int ng_initialised(const Instance *c) {
    return !(c->rt.state & (Instantiated | InitializationMode | ConfigurationMode));
}

int ng_exit_initialization(Instance *c, const char *function) {
    char why[256];
    (void)function;
    for (int k = 0; k < N_PARAMETERS; k++)
        if (parameter_problem(&PARAMETERS[k], c->core.par[k], why, sizeof why))
            return fail(c, "initialisation refused: %s", why);
    /* built aside (with the inputs as set) and checked: a refusal changes nothing */
    memcpy(c->scratch, MODEL(c), MODEL_DATA_SIZE);
    model_build(c->scratch, c->core.par);
    if (model_check(c->scratch, why, sizeof why)) return fail(c, "initialisation refused: %s", why);
    ModelData *built = c->scratch;
    c->scratch = c->model;
    c->model = built;
    c->core.built = 1;
    c->stale = 0;
    c->rt.state = StepComplete;
    return RT_OK;
}

int ng_follow_parameters(Instance *c, const char *function) {
    if (!c->stale) return RT_OK;
    char why[256];
    for (int k = 0; k < N_PARAMETERS; k++)
        if (parameter_problem(&PARAMETERS[k], c->core.par[k], why, sizeof why))
            return fail(c, "%s is refused: the values read before initialisation follow the "
                        "parameters set, and %s", function, why);
    /* built aside (with the inputs as set) and checked, as at the end of initialisation */
    memcpy(c->scratch, MODEL(c), MODEL_DATA_SIZE);
    model_build(c->scratch, c->core.par);
    if (model_check(c->scratch, why, sizeof why))
        return fail(c, "%s is refused: the values read before initialisation follow the "
                    "parameters set, and %s", function, why);
    ModelData *built = c->scratch;
    c->scratch = c->model;
    c->model = built;
    c->stale = 0;
    c->evaluated = 0;
    return RT_OK;
}

/* ----------------------------------------------------- get and set */
const VariableDesc *ng_variable(unsigned vr) {
    return vr < N_VARIABLES ? &VARIABLES[vr] : NULL;
}

int ng_read_real(const Instance *c, const ModelData *m, unsigned vr, double *v) {
    const VariableDesc *var = ng_variable(vr);
    if (!var || var->type != TYPE_REAL) return -1;
    if (var->parameter >= 0) { *v = c->core.par[var->parameter]; return 0; }
    return model_get_real(m, vr, v);
}

int ng_read_integer(const Instance *c, const ModelData *m, unsigned vr, int *v) {
    const VariableDesc *var = ng_variable(vr);
    if (!var || var->type != TYPE_INTEGER) return -1;
    if (var->parameter >= 0) { *v = (int)c->core.par[var->parameter]; return 0; }
    return model_get_integer(m, vr, v);
}

/* where a set happens, for messages: "t = 0.5, after step 3" */
#define WHEN_TEXT(c) when_text((char[96]){0}, 96, (c))
static const char *when_text(char *buf, size_t n, const Instance *c) {
    snprintf(buf, n, "t = %s, after step %.0f", NUM(c->rt.time), c->core.steps);
    return buf;
}

int ng_check_real(const Instance *c, const VariableDesc *var, double v, char *why, size_t n) {
    if (var->causality == CAUSALITY_INPUT) {
        if (!isfinite(v))
            snprintf(why, n, "%s = %s is invalid: allowed a finite real number", var->name, NUM(v));
        else if (var->bound > 0.0 && fabs(v) > var->bound)
            snprintf(why, n, "%s = %s is invalid: allowed %g <= %s <= %g (a finite real number; "
                     "set at %s)", var->name, NUM(v), -var->bound, var->name, var->bound,
                     WHEN_TEXT(c));
        else return 0;
        return 1;
    }
    if (!ng_initialised(c)) return 0;
    snprintf(why, n, "%s = %s is refused: %s is a fixed parameter, allowed to change only "
             "before initialisation (it stays %s)", var->name, NUM(v), var->name,
             NUM(c->core.par[var->parameter]));
    return 1;
}

int ng_check_integer(const Instance *c, const VariableDesc *var, int v, char *why, size_t n) {
    if (var->causality == CAUSALITY_INPUT) {
        if (!(var->bound > 0.0) || fabs((double)v) <= var->bound) return 0;
        snprintf(why, n, "%s = %d is invalid: allowed %g <= %s <= %g (an integer; set at %s)",
                 var->name, v, -var->bound, var->name, var->bound, WHEN_TEXT(c));
        return 1;
    }
    if (!ng_initialised(c)) return 0;
    snprintf(why, n, "%s = %d is refused: %s is a fixed parameter, allowed to change only "
             "before initialisation (it stays %d)", var->name, v, var->name,
             (int)c->core.par[var->parameter]);
    return 1;
}

/* a parameter set (before initialisation, ng_check_*): the model follows at the next read */
void ng_write_real(Instance *c, unsigned vr, double v) {
    const VariableDesc *var = ng_variable(vr);
    if (var->causality == CAUSALITY_INPUT) model_set_real(MODEL(c), vr, v);
    else {
        c->core.par[var->parameter] = v;
        c->stale = 1;
    }
}

void ng_write_integer(Instance *c, unsigned vr, int v) {
    const VariableDesc *var = ng_variable(vr);
    if (var->causality == CAUSALITY_INPUT) model_set_integer(MODEL(c), vr, v);
    else {
        c->core.par[var->parameter] = v;
        c->stale = 1;
    }
}

/* ------------------------------------------------------------ step */
int ng_do_step(Instance *c, const char *function, double h) {
    char why[512];
    /* h <= STEP_MAX keeps every derived quantity finite (config.h, pdo_fmu.fmi.build_native) */
    if (!(h > 0.0 && h <= STEP_MAX && isfinite(c->rt.time + h))) {
        logmsg(c, RT_DISCARD, "communication step size h = %s is invalid: allowed 0 < h <= %g "
               "(a finite real number; step %.0f from t = %s refused, the state is unchanged)",
               NUM(h), STEP_MAX, c->core.steps + 1, NUM(c->rt.time));
        c->rt.state = StepFailed;
        return RT_DISCARD;
    }
    if (model_do_step(MODEL(c), h, why, sizeof why) != 0) {
        logmsg(c, RT_DISCARD, "%s refused step %.0f from t = %s (the state is unchanged): %s",
               function, c->core.steps + 1, NUM(c->rt.time), why);
        c->rt.state = StepFailed;
        return RT_DISCARD;
    }
    c->rt.time += h;
    c->core.steps += 1.0;
    return RT_OK;
}

/* ------------------------------------------------------ FMU states */
static unsigned long long fnv1a(const unsigned char *p, size_t n) {
    unsigned long long h = 14695981039346656037ull; /* FNV-1a, 64 bit */
    for (size_t k = 0; k < n; k++) h = (h ^ p[k]) * 1099511628211ull;
    return h;
}

static StateHeader this_header(void) {
    StateHeader h;
    memset(&h, 0, sizeof h);
    h.magic = STATE_MAGIC;
    h.format = STATE_FORMAT;
    h.size = STATE_BYTES;
    h.guid_hash = fnv1a((const unsigned char *)MODEL_GUID, strlen(MODEL_GUID));
    size_t len = strlen(MODEL_NAME);
    memcpy(h.model, MODEL_NAME, len < sizeof h.model ? len : sizeof h.model - 1);
    h.n_par = N_PARAMETERS;
    h.n_values = MODEL_N_VALUES;
    return h;
}

/* the instance's state into bytes (STATE_BYTES, 8-byte aligned: a RtBox) */
static void snapshot(const Instance *c, unsigned char *bytes) {
    StateHeader h = this_header();
    double *v = (double *)(void *)(bytes + sizeof h);
    memset(v, 0, sizeof(double) * (CORE_VALUES + MODEL_N_VALUES));
    v[0] = c->rt.state;
    v[1] = c->core.built;
    v[2] = c->rt.time;
    v[3] = c->core.steps;
    for (int k = 0; k < N_PARAMETERS; k++) v[4 + k] = c->core.par[k];
#if FMI_MAJOR == 3
    v[4 + N_PARAMETERS] = c->core.clock;
#endif
    model_save(MODEL(c), v + CORE_VALUES);
    h.checksum = fnv1a(bytes + sizeof h, STATE_BYTES - sizeof h);
    memcpy(bytes, &h, sizeof h);
}

static int integral(double v, double lo, double hi) {
    return isfinite(v) && v == floor(v) && v >= lo && v <= hi;
}

/* Check the bytes of a state completely -- the header, the checksum, then every value (the
 * lifecycle state, time, step count, the parameters against pdo_fmu.core.limits, the model's
 * values with model_load) -- and decode them into *d and c->scratch. `bytes` are 8-byte
 * aligned (a RtBox). Returns 0, or 1 with why in buf; the instance itself is not touched. */
static int decode_state(Instance *c, const unsigned char *bytes, size_t size, Decoded *d,
                        char *buf, size_t n) {
    StateHeader want = this_header(), h;
    if (size < sizeof h) {
        snprintf(buf, n, "size = %zu is invalid: allowed %zu (the bytes are shorter than a state "
                 "header)", size, (size_t)STATE_BYTES);
        return 1;
    }
    memcpy(&h, bytes, sizeof h);
    char model[sizeof h.model + 1];
    memcpy(model, h.model, sizeof h.model);
    model[sizeof h.model] = 0;
    for (char *q = model; *q; q++)
        if ((unsigned char)*q < 0x20 || (unsigned char)*q > 0x7e) *q = '?';
    unsigned long long sum = size == STATE_BYTES ? fnv1a(bytes + sizeof h, size - sizeof h) : 0;
    if (h.magic != STATE_MAGIC)
        snprintf(buf, n, "not an FMU state of pdo-fmu (magic 0x%08x): allowed a state of %s "
                 "(magic 0x%08x)", h.magic, MODEL_NAME, STATE_MAGIC);
    else if (h.format != STATE_FORMAT)
        snprintf(buf, n, "state format %u is invalid: allowed %u", h.format, STATE_FORMAT);
    else if (h.guid_hash != want.guid_hash || memcmp(h.model, want.model, sizeof h.model) != 0)
        snprintf(buf, n, "a state of another FMU (model %s, guid hash 0x%016llx): allowed a state "
                 "of %s (guid %s, hash 0x%016llx)", model, h.guid_hash, MODEL_NAME, MODEL_GUID,
                 want.guid_hash);
    else if (h.size != STATE_BYTES || h.n_par != want.n_par || h.n_values != want.n_values)
        snprintf(buf, n, "state size %llu (%u parameters, %u values) in the header is invalid: "
                 "allowed %zu (%u, %u)", h.size, h.n_par, h.n_values, (size_t)STATE_BYTES,
                 want.n_par, want.n_values);
    else if (size != STATE_BYTES)
        snprintf(buf, n, "size = %zu is invalid: allowed %zu (the size in its header; the bytes "
                 "are truncated or padded)", size, (size_t)STATE_BYTES);
    else if (sum != h.checksum)
        snprintf(buf, n, "checksum 0x%016llx of the bytes is invalid: allowed 0x%016llx from the "
                 "header (the state is corrupted)", sum, h.checksum);
    else goto values;
    return 1;
values:;
    const double *v = (const double *)(const void *)(bytes + sizeof h);
    char why[256];
    Core *core = &d->core;
    memset(d, 0, sizeof *d);
    /* one bit of SNAPSHOT_STATES: a state of this FMI version that GetFMUState is allowed in
     * (up to EventMode, the highest bit of any version's SNAPSHOT_STATES) */
    int state = integral(v[0], 1, EventMode) ? (int)v[0] : 0;
    if (!(state & SNAPSHOT_STATES) || (state & (state - 1))) {
        char names[200] = "";
        for (int k = 0; k < RT_N_STATES; k++)
            if (SNAPSHOT_STATES & (1 << k)) {
                size_t used = strlen(names);
                snprintf(names + used, sizeof names - used, "%s%s (%d)", used ? ", " : "",
                         rt_state_name(&c->rt, 1 << k), 1 << k);
            }
        snprintf(buf, n, "lifecycle state %s is invalid: allowed one of the FMI %d.0 states an "
                 "FMU state records: %s", NUM(v[0]), FMI_MAJOR, names);
        return 1;
    }
    int built = v[1] == 1.0 ? 1 : v[1] == 0.0 ? 0 : -1;
    int before = state & (Instantiated | InitializationMode), after = !before && state != Error;
    if (built < 0 || (before && built) || (after && !built)) {
        snprintf(buf, n, "built = %s is invalid in state %s: allowed %s", NUM(v[1]),
                 rt_state_name(&c->rt, state), before ? "0" : after ? "1" : "0 or 1");
        return 1;
    }
    if (!isfinite(v[2])) {
        snprintf(buf, n, "time = %s is invalid: allowed a finite real number", NUM(v[2]));
        return 1;
    }
    if (!integral(v[3], 0, 9007199254740992.0)) {
        snprintf(buf, n, "step count = %s is invalid: allowed an integer 0 <= steps <= 2**53",
                 NUM(v[3]));
        return 1;
    }
    d->state = state;
    core->built = built;
    d->time = v[2];
    core->steps = v[3];
    for (int k = 0; k < N_PARAMETERS; k++) {
        const ParameterDesc *p = &PARAMETERS[k];
        double x = v[4 + k];
        /* before initialisation any value the setters take (the limits come at
         * the end of initialisation); a built model only from allowed values */
        int ok = p->type == TYPE_REAL ? isfinite(x) : integral(x, -2147483648.0, 2147483647.0);
        if (!ok) {
            snprintf(buf, n, "parameter %s = %s is invalid: allowed a finite %s", p->name, NUM(x),
                     p->type == TYPE_REAL ? "real number" : "integer");
            return 1;
        }
        if (built && parameter_problem(p, x, why, sizeof why)) {
            snprintf(buf, n, "parameter %s", why);
            return 1;
        }
        core->par[k] = x;
    }
#if FMI_MAJOR == 3
    double clock = v[4 + N_PARAMETERS];
    if (!(clock == 0.0 || (clock == 1.0 && state == EventMode))) {
        snprintf(buf, n, "clock = %s is invalid in state %s: allowed 0%s", NUM(clock),
                 rt_state_name(&c->rt, state), state == EventMode ? " or 1" : "");
        return 1;
    }
    core->clock = (int)clock;
#endif
    double start[N_PARAMETERS];
    for (int k = 0; k < N_PARAMETERS; k++) start[k] = PARAMETERS[k].start;
    memset(c->scratch, 0, MODEL_DATA_SIZE);
    model_build(c->scratch, built ? core->par : start);
    if (model_load(c->scratch, v + CORE_VALUES, why, sizeof why) || model_check(c->scratch, why, sizeof why)) {
        snprintf(buf, n, "%s", why);
        return 1;
    }
    return 0;
}


static RtBox *new_box(Instance *c) { return rt_box_new(&c->rt, STATE_BYTES); }

int ng_get_state(Instance *c, const char *fn, void **state) {
    RT_NOT_NULL(state, fn, c->rt.api->state_arg);
    RtBox *s = NULL;
    if (*state && !(s = rt_box_find(&c->rt, *state))) /* a state of ours is overwritten */
        return fail(c, "%s: *%s = %p %s (or NULL)", fn, c->rt.api->state_arg, *state,
                    c->rt.api->not_ours);
    if (!s && !(s = new_box(c))) return fail(c, "%s: out of memory", fn);
    snapshot(c, s->bytes);
    *state = s;
    return RT_OK;
}

int ng_set_state(Instance *c, const char *fn, void *state) {
    if (!state) return fail(c, "%s is invalid with a null state: allowed a state from %s", fn,
                            c->rt.api->get_state);
    RtBox *s = rt_box_find(&c->rt, state);
    if (!s) return fail(c, "%s: %s = %p %s", fn, c->rt.api->state_arg, state, c->rt.api->not_ours);
    char why[512];
    Decoded d;
    if (decode_state(c, s->bytes, STATE_BYTES, &d, why, sizeof why))
        return fail(c, "%s: the state is refused (the instance is unchanged): %s", fn, why);
    ModelData *m = c->scratch; /* checked: now taken over whole */
    c->scratch = c->model;
    c->model = m;
    c->core = d.core;
    c->evaluated = 0; /* a tick of the restored inputs is evaluated again when needed */
    /* before initialisation the model was checked as built from the start values: the
     * values read follow the restored parameters (ng_follow_parameters) */
    c->stale = !d.core.built;
    c->rt.state = d.state;
    c->rt.time = d.time;
    c->rt.failure[0] = 0;
    if (d.state == Error)
        snprintf(c->rt.failure, sizeof c->rt.failure, "(restored from an FMU state taken in state Error)");
    return RT_OK;
}

int ng_free_state(Instance *c, const char *fn, void **state) {
    if (!state || !*state) return RT_OK;
    RtBox *s = rt_box_find(&c->rt, *state);
    if (!s) return fail(c, "%s: *%s = %p %s (nothing is freed)", fn, c->rt.api->state_arg, *state,
                        c->rt.api->not_ours);
    rt_box_drop(&c->rt, s);
    *state = NULL;
    return RT_OK;
}

int ng_state_size(Instance *c, const char *fn, void *state, size_t *size) {
    RT_NOT_NULL(size, fn, "size");
    if (state && !rt_box_find(&c->rt, state))
        return fail(c, "%s: %s = %p %s", fn, c->rt.api->state_arg, state, c->rt.api->not_ours);
    *size = STATE_BYTES;
    return RT_OK;
}

int ng_serialize(Instance *c, const char *fn, void *state, unsigned char *bytes, size_t size) {
    RT_NOT_NULL(state, fn, c->rt.api->state_arg);
    RT_NOT_NULL(bytes, fn, "serializedState[]");
    RtBox *s = rt_box_find(&c->rt, state);
    if (!s) return fail(c, "%s: %s = %p %s", fn, c->rt.api->state_arg, state, c->rt.api->not_ours);
    if (size < STATE_BYTES)
        return fail(c, "%s size = %zu is invalid: allowed %zu", fn, size, (size_t)STATE_BYTES);
    memcpy(bytes, s->bytes, STATE_BYTES);
    return RT_OK;
}

int ng_deserialize(Instance *c, const char *fn, const unsigned char *bytes, size_t size,
                   void **state) {
    RT_NOT_NULL(bytes, fn, "serializedState[]");
    RT_NOT_NULL(state, fn, c->rt.api->state_arg);
    char why[512];
    Decoded d;
    RtBox *reuse = *state ? rt_box_find(&c->rt, *state) : NULL;
    /* checked in an aligned copy of our own (the importer's bytes may be unaligned) */
    RtBox *s = new_box(c);
    if (!s) return fail(c, "%s: out of memory", fn);
    memcpy(s->bytes, bytes, size < STATE_BYTES ? size : STATE_BYTES);
    if (decode_state(c, s->bytes, size, &d, why, sizeof why)) {
        rt_box_drop(&c->rt, s);
        return fail(c, "%s: the bytes are refused: %s", fn, why);
    }
    if (reuse) { /* a state of ours passed in: overwritten, no new allocation kept */
        memcpy(reuse->bytes, s->bytes, STATE_BYTES);
        rt_box_drop(&c->rt, s);
        s = reuse;
    }
    *state = s;
    return RT_OK;
}
