/*
 * pdo-fmu native runtime: the generic FMI 2.0 co-simulation glue (no model
 * code; the model contract is model.h, the model's constants, value
 * references and descriptors are in its generated config.h).
 *
 * The model-independent part -- the instance core, the FMI 2.0 state machine
 * (every function a MASK_fmi2XXX of the states the standard allows it in, as in
 * the Modelica Association's Reference FMUs; a call in another state is refused
 * with fmi2Error and a log line naming the function and the state), logging,
 * the fmi2Instantiate checks, the resource URI, the status queries and the
 * FMU-state handle list -- is the shared runtime fmi2_runtime.h/.c, which the
 * pythonfmu FMUs' glue (fmi2_python.c) uses as well. Any fmi2Error
 * moves the instance to Error (FMI 2.0 §4.2.4: then only the getters,
 * fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance); the first error's text is
 * kept for later refusals. A refused step (bad h, or one the model refuses)
 * returns fmi2Discard and moves to StepFailed. docs/design.md §2 (interface
 * and error policy), §3 (calling sequence).
 *
 * The glue owns the parameters: their values (par[], the order of
 * PARAMETERS), the checks at fmi2ExitInitializationMode against the limits
 * of pdo_fmu.core.limits (the same messages as the Python core), and the
 * refusal of a fixed parameter after initialisation and of a set with the
 * wrong type. FMU states are bytes of values only (a header {magic, format
 * version, size, checksum, GUID hash, model name, counts}, then the lifecycle
 * state, time, step count, parameters and the model's values as doubles): no
 * pointers, no names, no message text. Every field is checked when a state is
 * used (fmi2SetFMUstate, fmi2DeSerializeFMUstate), the parameters against the
 * limits, the model's values by the model, and the model is rebuilt from the
 * parameters: a refused state changes nothing. The handles an instance gave out
 * are kept in its list: a handle passed back is recognised (and reused by
 * fmi2GetFMUstate) without reading through it, and freed with the instance.
 *
 * Numbers: inputs are finite (and within their bound in config.h, e.g. the
 * impulse |J| <= IMPULSE_MAX), a step is 0 < h <= STEP_MAX, and a step whose
 * result would not be finite is refused by the model (fmi2Discard, the state
 * unchanged): finite inputs give finite outputs or a refusal.
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_runtime.h"
#include "model.h"

/* the states an FMU state may carry (what fmi2SetFMUstate restores) */
#define SNAPSHOT_STATES (Instantiated | InitializationMode | StepComplete | StepFailed \
                         | StepCanceled | Terminated | Error)

/* ------------------------------------------------------ the instance */
typedef struct {
    int built;                   /* the model is built from par[] (after fmi2ExitInitializationMode) */
    double steps;                /* successful doSteps since the start (an integer) */
    double par[N_PARAMETERS];    /* parameter values, PARAMETERS order */
} Core;

/* a decoded FMU state: the lifecycle state and time of the runtime, and the Core */
typedef struct {
    int state;
    double time;
    Core core;
} Decoded;

/* An FMU state (fmi2GetFMUstate, fmi2DeSerializeFMUstate) is an RtBox of the runtime holding
 * its serialised bytes (STATE_BYTES), in the list of the instance that made it, so that a
 * handle is recognised without reading through it. */
typedef struct {
    RtInstance rt;               /* name, resources, logging, state, time, failure, handles */
    Core core;
    ModelData *model, *scratch;  /* the model's data, and room to check a state before it is used */
} Instance;
/* the shared entry points of fmi2_runtime.c read an Instance as its RtInstance */
typedef char rt_comes_first[offsetof(Instance, rt) == 0 ? 1 : -1];

#define fail(c, ...) rt_fail(&(c)->rt, __VA_ARGS__)
#define logmsg(c, ...) rt_log(&(c)->rt, __VA_ARGS__)
#define CHECK(comp, function) RT_CHECK(Instance, comp, function)
#define NOT_NULL(p, function, what) RT_NOT_NULL(p, function, what)
#define NUM(v) PDO_REPR(v)

#define MODEL(c) ((c)->model)

/* The serialised FMU state (docs/design.md §2): a header, then only values, as doubles
 * (native byte order): lifecycle state, built, time, steps, par[N_PARAMETERS], then the
 * model's MODEL_N_VALUES values (model_save). No pointers, no names, no message text. */
#define STATE_MAGIC 0x534f4450u /* "PDOS" */
#define STATE_FORMAT 2u
#define CORE_VALUES (4 + N_PARAMETERS)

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
static void range_text(char *buf, size_t n, const ParameterDesc *p) {
    char lo[40] = "", hi[40] = "";
    if (p->has_lo) snprintf(lo, sizeof lo, "%g %s ", p->lo, p->lo_open ? "<" : "<=");
    if (p->has_hi) snprintf(hi, sizeof hi, " %s %g", p->hi_open ? "<" : "<=", p->hi);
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

/* start values, a model built from them, the inputs at their starts */
static void defaults(Instance *c) {
    memset(&c->core, 0, sizeof c->core);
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

static const VariableDesc *variable(fmi2ValueReference vr) {
    return vr < N_VARIABLES ? &VARIABLES[vr] : NULL;
}

static int initialised(const Instance *c) {
    return !(c->rt.state & (Instantiated | InitializationMode));
}

/* ------------------------------------------------------ FMI 2.0 API */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static void free_instance(Instance *c) {
    rt_release(&c->rt); /* the boxes hold only bytes */
    free(c->model); free(c->scratch);
    free(c);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)visible;
    RtInstance rt;
    if (rt_instantiate(&rt, name, type, guid, MODEL_GUID, res, 0, cb, logging) != 0) return NULL;
    Instance *c = calloc(1, sizeof *c);
    if (c) {
        c->rt = rt;
        c->model = calloc(1, MODEL_DATA_SIZE);
        c->scratch = calloc(1, MODEL_DATA_SIZE);
    }
    if (!c || !c->model || !c->scratch) {
        if (c) free_instance(c); else rt_release(&rt);
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return NULL;
    }
    defaults(c);
    if (rt_register(c) != 0) { /* every later call checks the registry (rt_live) */
        free_instance(c);
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return NULL;
    }
    return c;
}

/* a second fmi2FreeInstance, or any call after it, is refused by the registry (rt_live) */
void fmi2FreeInstance(fmi2Component comp) { RT_FREE_INSTANCE(Instance, comp, free_instance); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    CHECK(comp, fmi2SetupExperiment);
    if (!isfinite(start))
        return fail(c, "fmi2SetupExperiment: startTime = %s is invalid: allowed a finite real number",
                    NUM(start));
    c->rt.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2EnterInitializationMode);
    c->rt.state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2ExitInitializationMode);
    char why[256];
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
    c->rt.state = StepComplete;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    CHECK(comp, fmi2Terminate);
    c->rt.state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    CHECK(comp, fmi2Reset);
    defaults(c);
    return fmi2OK;
}

/* --------------------------------------------------- get and set */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CHECK(comp, fmi2GetReal);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetReal", "vr[]");
    NOT_NULL(v, "fmi2GetReal", "value[]");
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        int ok = var && var->type == TYPE_REAL;
        if (ok && var->parameter >= 0) v[k] = c->core.par[var->parameter];
        else if (ok) ok = model_get_real(MODEL(c), vr[k], &v[k]) == 0;
        if (!ok)
            return fail(c, "value reference %u is invalid for fmi2GetReal: allowed a Real variable",
                        vr[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    CHECK(comp, fmi2GetInteger);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetInteger", "vr[]");
    NOT_NULL(v, "fmi2GetInteger", "value[]");
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        int ok = var && var->type == TYPE_INTEGER;
        if (ok && var->parameter >= 0) v[k] = (fmi2Integer)c->core.par[var->parameter];
        else if (ok) ok = model_get_integer(MODEL(c), vr[k], &v[k]) == 0;
        if (!ok)
            return fail(c, "value reference %u is invalid for fmi2GetInteger: allowed an Integer "
                        "variable", vr[k]);
    }
    return fmi2OK;
}

static int settable(const VariableDesc *var) {
    return var && (var->causality == CAUSALITY_PARAMETER || var->causality == CAUSALITY_INPUT);
}

/* where a set happens, for messages: "t = 0.5, after step 3" */
#define WHEN_TEXT(c) when_text((char[96]){0}, 96, (c))
static const char *when_text(char *buf, size_t n, const Instance *c) {
    snprintf(buf, n, "t = %s, after step %.0f", NUM(c->rt.time), c->core.steps);
    return buf;
}

/* Every value is checked before any is used: a refused set changes nothing. */
fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    CHECK(comp, fmi2SetReal);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2SetReal", "vr[]");
    NOT_NULL(v, "fmi2SetReal", "value[]");
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        if (settable(var) && var->type == TYPE_INTEGER)
            return fail(c, "%s = %s set with fmi2SetReal is refused: %s (value reference %u) is of "
                        "type Integer, allowed only with fmi2SetInteger", var->name, NUM(v[k]),
                        var->name, vr[k]);
        if (!settable(var))
            return fail(c, "value reference %u (value %s) cannot be set with fmi2SetReal: allowed "
                        "a Real parameter or input", vr[k], NUM(v[k]));
        if (var->causality == CAUSALITY_INPUT) {
            if (!isfinite(v[k]))
                return fail(c, "%s = %s is invalid: allowed a finite real number", var->name,
                            NUM(v[k]));
            if (var->bound > 0.0 && fabs(v[k]) > var->bound)
                return fail(c, "%s = %s is invalid: allowed %g <= %s <= %g (a finite real "
                            "number; set at %s)", var->name, NUM(v[k]), -var->bound, var->name,
                            var->bound, WHEN_TEXT(c));
            continue;
        }
        if (initialised(c))
            return fail(c, "%s = %s is refused: %s is a fixed parameter, allowed to change only "
                        "before initialisation (it stays %s)", var->name, NUM(v[k]), var->name,
                        NUM(c->core.par[var->parameter]));
    }
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        if (var->causality == CAUSALITY_INPUT) model_set_real(MODEL(c), vr[k], v[k]);
        else c->core.par[var->parameter] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    CHECK(comp, fmi2SetInteger);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2SetInteger", "vr[]");
    NOT_NULL(v, "fmi2SetInteger", "value[]");
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        if (settable(var) && var->type == TYPE_REAL)
            return fail(c, "%s = %d set with fmi2SetInteger is refused: %s (value reference %u) is "
                        "of type Real, allowed only with fmi2SetReal", var->name, v[k], var->name,
                        vr[k]);
        if (!settable(var))
            return fail(c, "value reference %u (value %d) cannot be set with fmi2SetInteger: "
                        "allowed an Integer parameter", vr[k], v[k]);
        if (var->causality != CAUSALITY_INPUT && initialised(c))
            return fail(c, "%s = %d is refused: %s is a fixed parameter, allowed to change only "
                        "before initialisation (it stays %d)", var->name, v[k], var->name,
                        (int)c->core.par[var->parameter]);
    }
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = variable(vr[k]);
        if (var->causality == CAUSALITY_INPUT) model_set_integer(MODEL(c), vr[k], v[k]);
        else c->core.par[var->parameter] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v;
    CHECK(comp, fmi2GetBoolean);
    return n ? fail(c, "fmi2GetBoolean is invalid: allowed none (this FMU has no Boolean variables)") : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v;
    CHECK(comp, fmi2SetBoolean);
    return n ? fail(c, "fmi2SetBoolean is invalid: allowed none (this FMU has no Boolean variables)") : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v;
    CHECK(comp, fmi2GetString);
    return n ? fail(c, "fmi2GetString is invalid: allowed none (this FMU has no String variables)") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v;
    CHECK(comp, fmi2SetString);
    return n ? fail(c, "fmi2SetString is invalid: allowed none (this FMU has no String variables)") : fmi2OK;
}

/* ------------------------------------------------------------ step */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    (void)t; (void)noPrior;
    CHECK(comp, fmi2DoStep);
    char why[512];
    /* h <= STEP_MAX keeps every derived quantity finite (config.h, pdo_fmu.fmi.native_build) */
    if (!(h > 0.0 && h <= STEP_MAX && isfinite(c->rt.time + h))) {
        logmsg(c, fmi2Discard, "communication step size h = %s is invalid: allowed 0 < h <= %g "
               "(a finite real number; step %.0f from t = %s refused, the state is unchanged)",
               NUM(h), STEP_MAX, c->core.steps + 1, NUM(c->rt.time));
        c->rt.state = StepFailed;
        return fmi2Discard;
    }
    if (model_do_step(MODEL(c), h, why, sizeof why) != 0) {
        logmsg(c, fmi2Discard, "fmi2DoStep refused step %.0f from t = %s (the state is "
               "unchanged): %s", c->core.steps + 1, NUM(c->rt.time), why);
        c->rt.state = StepFailed;
        return fmi2Discard;
    }
    c->rt.time += h;
    c->core.steps += 1.0;
    return fmi2OK;
}

/* ------------------------------------------------- not provided */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    CHECK(comp, fmi2SetRealInputDerivatives);
    return fail(c, "fmi2SetRealInputDerivatives is invalid: allowed never (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    CHECK(comp, fmi2GetRealOutputDerivatives);
    return fail(c, "fmi2GetRealOutputDerivatives is invalid: allowed never (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    CHECK(comp, fmi2GetDirectionalDerivative);
    return fail(c, "fmi2GetDirectionalDerivative is invalid: allowed never (providesDirectionalDerivative = false)");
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
    int state = integral(v[0], 1, Fatal) ? (int)v[0] : 0;
    if (!(state & SNAPSHOT_STATES) || (state & (state - 1))) {
        snprintf(buf, n, "lifecycle state %s is invalid: allowed one of the states an FMU state "
                 "records", NUM(v[0]));
        return 1;
    }
    int built = v[1] == 1.0 ? 1 : v[1] == 0.0 ? 0 : -1;
    int before = state & (Instantiated | InitializationMode), after = !before && state != Error;
    if (built < 0 || (before && built) || (after && !built)) {
        snprintf(buf, n, "built = %s is invalid in state %s: allowed %s", NUM(v[1]),
                 rt_state_name(state), before ? "0" : after ? "1" : "0 or 1");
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
         * fmi2ExitInitializationMode); a built model only from allowed values */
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

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2GetFMUstate);
    NOT_NULL(state, "fmi2GetFMUstate", "FMUstate");
    RtBox *s = NULL;
    if (*state && !(s = rt_box_find(&c->rt, *state))) /* a state of ours is overwritten (FMI 2.0 §2.1.8) */
        return fail(c, "fmi2GetFMUstate: *FMUstate = %p " RT_NOT_OURS " (or NULL)", *state);
    if (!s && !(s = new_box(c))) return fail(c, "fmi2GetFMUstate: out of memory");
    snapshot(c, s->bytes);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    CHECK(comp, fmi2SetFMUstate);
    if (!state)
        return fail(c, "fmi2SetFMUstate is invalid with a null state: allowed a state from fmi2GetFMUstate");
    RtBox *s = rt_box_find(&c->rt, state);
    if (!s) return fail(c, "fmi2SetFMUstate: FMUstate = %p " RT_NOT_OURS, state);
    char why[512];
    Decoded d;
    if (decode_state(c, s->bytes, STATE_BYTES, &d, why, sizeof why))
        return fail(c, "fmi2SetFMUstate: the state is refused (the instance is unchanged): %s", why);
    ModelData *m = c->scratch; /* checked: now taken over whole */
    c->scratch = c->model;
    c->model = m;
    c->core = d.core;
    c->rt.state = d.state;
    c->rt.time = d.time;
    c->rt.failure[0] = 0;
    if (d.state == Error)
        snprintf(c->rt.failure, sizeof c->rt.failure, "(restored from an FMU state taken in state Error)");
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2FreeFMUstate);
    if (!state || !*state) return fmi2OK;
    RtBox *s = rt_box_find(&c->rt, *state);
    if (!s) return fail(c, "fmi2FreeFMUstate: *FMUstate = %p " RT_NOT_OURS " (nothing is freed)", *state);
    rt_box_drop(&c->rt, s);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    CHECK(comp, fmi2SerializedFMUstateSize);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    if (state && !rt_box_find(&c->rt, state))
        return fail(c, "fmi2SerializedFMUstateSize: FMUstate = %p " RT_NOT_OURS, state);
    *size = STATE_BYTES;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(comp, fmi2SerializeFMUstate);
    NOT_NULL(state, "fmi2SerializeFMUstate", "FMUstate");
    NOT_NULL(bytes, "fmi2SerializeFMUstate", "serializedState[]");
    RtBox *s = rt_box_find(&c->rt, state);
    if (!s) return fail(c, "fmi2SerializeFMUstate: FMUstate = %p " RT_NOT_OURS, state);
    if (size < STATE_BYTES)
        return fail(c, "fmi2SerializeFMUstate size = %zu is invalid: allowed %zu", size,
                    (size_t)STATE_BYTES);
    memcpy(bytes, s->bytes, STATE_BYTES);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    CHECK(comp, fmi2DeSerializeFMUstate);
    NOT_NULL(bytes, "fmi2DeSerializeFMUstate", "serializedState[]");
    NOT_NULL(state, "fmi2DeSerializeFMUstate", "FMUstate");
    char why[512];
    Decoded d;
    RtBox *reuse = *state ? rt_box_find(&c->rt, *state) : NULL;
    /* checked in an aligned copy of our own (the importer's bytes may be unaligned) */
    RtBox *s = new_box(c);
    if (!s) return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s->bytes, bytes, size < STATE_BYTES ? size : STATE_BYTES);
    if (decode_state(c, s->bytes, size, &d, why, sizeof why)) {
        rt_box_drop(&c->rt, s);
        return fail(c, "fmi2DeSerializeFMUstate: the bytes are refused: %s", why);
    }
    if (reuse) { /* a state of ours passed in: overwritten, no new allocation kept */
        memcpy(reuse->bytes, s->bytes, STATE_BYTES);
        rt_box_drop(&c->rt, s);
        s = reuse;
    }
    *state = s;
    return fmi2OK;
}
