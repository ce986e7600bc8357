/*
 * pdo-fmu native runtime: the generic FMI 2.0 co-simulation glue (no model
 * code; the model contract is model.h, the model's constants, value
 * references and descriptors are in its generated config.h).
 *
 * In the manner of the Modelica Association's Reference FMUs: every instance
 * has a `state` field, every function a MASK_fmi2XXX of the states the
 * FMI 2.0 standard allows it in, and a call in another state is refused with
 * fmi2Error and a log line naming the function and the state. Any fmi2Error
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
 * wrong type. FMU states are one block {header, core, model data}; the
 * serialised bytes are that block, the header {magic, format version, size,
 * checksum, GUID} checked before anything else is read.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

/* ------------------------------------------------------------ states */
enum {
    StartAndEnd = 1 << 0,
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete = 1 << 3,
    StepInProgress = 1 << 4,
    StepFailed = 1 << 5,
    StepCanceled = 1 << 6,
    Terminated = 1 << 7,
    Error = 1 << 8,
    Fatal = 1 << 9
};

static const char *const STATE_NAMES[] = {
    "StartAndEnd", "Instantiated", "InitializationMode", "StepComplete", "StepInProgress",
    "StepFailed", "StepCanceled", "Terminated", "Error", "Fatal"};
#define N_STATES 10

/* the FMI 2.0 co-simulation state masks (as in the Reference FMUs' fmi2Functions.c) */
#define MASK_fmi2SetDebugLogging (Instantiated | InitializationMode | StepComplete | StepInProgress \
                                  | StepFailed | StepCanceled | Terminated | Error)
#define MASK_fmi2FreeInstance    (Instantiated | InitializationMode | StepComplete | StepFailed \
                                  | StepCanceled | Terminated | Error)
#define MASK_fmi2SetupExperiment Instantiated
#define MASK_fmi2EnterInitializationMode Instantiated
#define MASK_fmi2ExitInitializationMode InitializationMode
#define MASK_fmi2Terminate       (StepComplete | StepFailed)
#define MASK_fmi2Reset           MASK_fmi2FreeInstance
#define MASK_fmi2GetReal         (InitializationMode | StepComplete | StepFailed | StepCanceled \
                                  | Terminated | Error)
#define MASK_fmi2GetInteger      MASK_fmi2GetReal
#define MASK_fmi2GetBoolean      MASK_fmi2GetReal
#define MASK_fmi2GetString       MASK_fmi2GetReal
#define MASK_fmi2SetReal         (Instantiated | InitializationMode | StepComplete)
#define MASK_fmi2SetInteger      (Instantiated | InitializationMode | StepComplete)
#define MASK_fmi2SetBoolean      MASK_fmi2SetInteger
#define MASK_fmi2SetString       MASK_fmi2SetInteger
#define MASK_fmi2GetFMUstate     MASK_fmi2FreeInstance
#define MASK_fmi2SetFMUstate     MASK_fmi2FreeInstance
#define MASK_fmi2FreeFMUstate    MASK_fmi2FreeInstance
#define MASK_fmi2SerializedFMUstateSize MASK_fmi2FreeInstance
#define MASK_fmi2SerializeFMUstate MASK_fmi2FreeInstance
#define MASK_fmi2DeSerializeFMUstate MASK_fmi2FreeInstance
#define MASK_fmi2GetDirectionalDerivative MASK_fmi2GetReal
#define MASK_fmi2SetRealInputDerivatives (Instantiated | InitializationMode | StepComplete)
#define MASK_fmi2GetRealOutputDerivatives (StepComplete | StepFailed | StepCanceled | Terminated \
                                           | Error)
#define MASK_fmi2DoStep          StepComplete
#define MASK_fmi2CancelStep      StepInProgress
#define MASK_fmi2GetStatus       (StepComplete | StepInProgress | StepFailed | Terminated)
#define MASK_fmi2GetRealStatus   MASK_fmi2GetStatus
#define MASK_fmi2GetIntegerStatus MASK_fmi2GetStatus
#define MASK_fmi2GetBooleanStatus MASK_fmi2GetStatus
#define MASK_fmi2GetStringStatus MASK_fmi2GetStatus

/* the states an FMU state may carry (what fmi2SetFMUstate restores) */
#define SNAPSHOT_STATES (Instantiated | InitializationMode | StepComplete | StepFailed \
                         | StepCanceled | Terminated | Error)

/* ------------------------------------------------------ the instance */
#define STATE_MAGIC 0x534f4450u /* "PDOS" */
#define STATE_FORMAT 1u
#define GUID_BYTES 40

typedef struct {
    unsigned magic, format;
    unsigned long long size;     /* bytes of the whole state, this header included */
    unsigned long long checksum; /* FNV-1a (64 bit) of the bytes after the header */
    char guid[GUID_BYTES];       /* MODEL_GUID, NUL-padded */
} StateHeader;

typedef struct {
    int state;                   /* one of the states above */
    double time;                 /* start time + the sizes of the successful steps */
    char failure[512];           /* the first error's message ("" if none) */
    double par[N_PARAMETERS];    /* parameter values, PARAMETERS order */
} Core;

/* an FMU state, and the live data of an instance: a Block then the model's data */
typedef struct {
    StateHeader h;
    Core core;
} Block;

#define BLOCK_SIZE (sizeof(Block) + MODEL_DATA_SIZE)

typedef struct {
    fmi2CallbackFunctions cb;
    char name[256];
    int logging;
    Block *b;
} Instance;

#define MODEL(c) ((ModelData *)((unsigned char *)(c)->b + sizeof(Block)))

/* -------------------------------------------- numbers as Python repr */
/* The shortest text that reads back as v, in Python's repr style (0.0, -0.1, 1000000.0,
 * 1e-05, nan, inf), so that messages read the same as the pythonfmu build's. */
const char *pdo_repr(char *buf, size_t n, double v) {
    if (isnan(v)) return "nan";
    if (isinf(v)) return v > 0 ? "inf" : "-inf";
    int p;
    for (p = 1; p < 17; p++) {
        snprintf(buf, n, "%.*g", p, v);
        if (strtod(buf, NULL) == v) break;
    }
    snprintf(buf, n, "%.*g", p, v);
    int e = v == 0.0 ? 0 : (int)floor(log10(fabs(v)));
    if (e >= -4 && e < 16) {
        int dec = p - 1 - e;
        snprintf(buf, n, "%.*f", dec < 1 ? 1 : dec, v);
    }
    return buf;
}
#define NUM(v) PDO_REPR(v)

/* ------------------------------------------------------------ logging */
static const char *category(fmi2Status s) {
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* messages of status fmi2Discard and above always reach the importer, others when logging is on */
static void vlog(Instance *c, fmi2Status status, const char *fmt, va_list ap) {
    char buf[1024];
    vsnprintf(buf, sizeof buf, fmt, ap);
    if (c->cb.logger && (c->logging || status >= fmi2Discard))
        c->cb.logger(c->cb.componentEnvironment, c->name, status, category(status), "%s", buf);
}

static void logmsg(Instance *c, fmi2Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, fmt, ap);
    va_end(ap);
}

/* log an error, move to Error (keeping the first error's text) and answer fmi2Error */
static fmi2Status fail(Instance *c, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    logmsg(c, fmi2Error, "%s", buf);
    if (!c->b->core.failure[0]) snprintf(c->b->core.failure, sizeof c->b->core.failure, "%s", buf);
    c->b->core.state = Error;
    return fmi2Error;
}

static const char *state_name(int state) {
    for (int k = 0; k < N_STATES; k++)
        if (state == 1 << k) return STATE_NAMES[k];
    return "unknown";
}

static void mask_names(int mask, char *buf, size_t n) {
    buf[0] = 0;
    for (int k = 0; k < N_STATES; k++)
        if (mask & (1 << k)) {
            size_t used = strlen(buf);
            snprintf(buf + used, n - used, "%s%s", used ? ", " : "", STATE_NAMES[k]);
        }
}

/* is `function` allowed in the instance's state? If not: fmi2Error, a log line, state Error */
static int allowed(Instance *c, const char *function, int mask) {
    int state = c->b->core.state;
    if (state & mask) return 1;
    char states[256], hint[600] = "";
    mask_names(mask, states, sizeof states);
    if (state == Error && c->b->core.failure[0])
        snprintf(hint, sizeof hint, " (after an earlier error: %s)", c->b->core.failure);
    else if (mask == StepComplete && (state & (Instantiated | InitializationMode)))
        snprintf(hint, sizeof hint, " (doStep refused: the instance is not initialised; call "
                 "fmi2EnterInitializationMode and fmi2ExitInitializationMode first)");
    else if (state == Terminated)
        snprintf(hint, sizeof hint, " (the instance is terminated: allowed only fmi2Reset, the "
                 "getters and fmi2FreeInstance)");
    else if (state == StepFailed)
        snprintf(hint, sizeof hint, " (after a discarded step: allowed fmi2SetFMUstate, "
                 "fmi2Terminate or fmi2Reset)");
    fail(c, "%s is not allowed in state %s: allowed in %s%s", function, state_name(state), states,
         hint);
    return 0;
}

#define CHECK(comp, function) \
    Instance *c = (Instance *)(comp); \
    if (!c) return fmi2Error; \
    if (!allowed(c, #function, MASK_##function)) return fmi2Error

#define NOT_NULL(p, function, what) \
    if (!(p)) return fail(c, "%s: %s = NULL is invalid: allowed a valid pointer", function, what)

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
    memset(&c->b->core, 0, sizeof c->b->core);
    memset(MODEL(c), 0, MODEL_DATA_SIZE);
    c->b->core.state = Instantiated;
    for (int k = 0; k < N_PARAMETERS; k++) c->b->core.par[k] = PARAMETERS[k].start;
    model_build(MODEL(c), c->b->core.par);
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
    return !(c->b->core.state & (Instantiated | InitializationMode));
}

/* ------------------------------------------------------ FMI 2.0 API */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)res; (void)visible;
    if (!cb || !cb->logger) return NULL; /* no way to say why */
    const char *shown = name ? name : "";
    if (!name || !guid || type != fmi2CoSimulation || strcmp(guid, MODEL_GUID) != 0) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: instance name %s, guid %s or type %d is invalid: "
                   "allowed a name, %s, fmi2CoSimulation (%d)", name ? name : "NULL",
                   guid ? guid : "NULL", (int)type, MODEL_GUID, (int)fmi2CoSimulation);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    Block *b = calloc(1, BLOCK_SIZE);
    if (!c || !b) {
        free(c); free(b);
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return NULL;
    }
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name);
    c->logging = logging;
    c->b = b;
    b->h.magic = STATE_MAGIC;
    b->h.format = STATE_FORMAT;
    b->h.size = BLOCK_SIZE;
    snprintf(b->h.guid, sizeof b->h.guid, "%s", MODEL_GUID);
    defaults(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = comp;
    if (!c) return;
    if (!allowed(c, "fmi2FreeInstance", MASK_fmi2FreeInstance)) return;
    free(c->b);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    CHECK(comp, fmi2SetDebugLogging);
    if (n > 0) NOT_NULL(cats, "fmi2SetDebugLogging", "categories[]");
    c->logging = on; /* every category: the messages are few */
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    CHECK(comp, fmi2SetupExperiment);
    if (!isfinite(start))
        return fail(c, "fmi2SetupExperiment: startTime = %s is invalid: allowed a finite real number",
                    NUM(start));
    c->b->core.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2EnterInitializationMode);
    c->b->core.state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2ExitInitializationMode);
    char why[256];
    for (int k = 0; k < N_PARAMETERS; k++)
        if (parameter_problem(&PARAMETERS[k], c->b->core.par[k], why, sizeof why))
            return fail(c, "initialisation refused: %s", why);
    model_build(MODEL(c), c->b->core.par);
    c->b->core.state = StepComplete;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    CHECK(comp, fmi2Terminate);
    c->b->core.state = Terminated;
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
        if (ok && var->parameter >= 0) v[k] = c->b->core.par[var->parameter];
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
        if (ok && var->parameter >= 0) v[k] = (fmi2Integer)c->b->core.par[var->parameter];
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
            model_set_real(MODEL(c), vr[k], v[k]);
            continue;
        }
        double *p = &c->b->core.par[var->parameter];
        if (initialised(c))
            return fail(c, "%s = %s is refused: %s is a fixed parameter, allowed to change only "
                        "before initialisation (it stays %s)", var->name, NUM(v[k]), var->name,
                        NUM(*p));
        *p = v[k];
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
        if (var->causality == CAUSALITY_INPUT) {
            model_set_integer(MODEL(c), vr[k], v[k]);
            continue;
        }
        double *p = &c->b->core.par[var->parameter];
        if (initialised(c))
            return fail(c, "%s = %d is refused: %s is a fixed parameter, allowed to change only "
                        "before initialisation (it stays %d)", var->name, v[k], var->name, (int)*p);
        *p = v[k];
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
    if (!(isfinite(h) && h > 0.0)) {
        logmsg(c, fmi2Discard, "communication step size h = %s is invalid: allowed 0 < h (finite)",
               NUM(h));
        c->b->core.state = StepFailed;
        return fmi2Discard;
    }
    if (model_do_step(MODEL(c), h, why, sizeof why) != 0) {
        logmsg(c, fmi2Discard, "%s", why);
        c->b->core.state = StepFailed;
        return fmi2Discard;
    }
    c->b->core.time += h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    CHECK(comp, fmi2CancelStep); /* never StepInProgress: doStep is synchronous */
    return fmi2OK;
}

/* ---------------------------------------------------- status queries */
static const char *kind_name(fmi2StatusKind s) {
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "an unknown kind";
    }
}

/* a status kind FMI 2.0 does not define for this query: fmi2Discard, the instance stays usable */
static fmi2Status undefined_kind(Instance *c, const char *function, fmi2StatusKind s, const char *allowed_kinds) {
    logmsg(c, fmi2Discard, "%s(%s (%d)) is not defined: allowed %s", function, kind_name(s), (int)s,
           allowed_kinds);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *v) {
    CHECK(comp, fmi2GetStatus);
    NOT_NULL(v, "fmi2GetStatus", "value");
    if (s != fmi2DoStepStatus) return undefined_kind(c, "fmi2GetStatus", s, "fmi2DoStepStatus");
    *v = fmi2OK; /* doStep is synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *v) {
    CHECK(comp, fmi2GetRealStatus);
    NOT_NULL(v, "fmi2GetRealStatus", "value");
    if (s != fmi2LastSuccessfulTime)
        return undefined_kind(c, "fmi2GetRealStatus", s, "fmi2LastSuccessfulTime");
    *v = c->b->core.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *v) {
    CHECK(comp, fmi2GetIntegerStatus);
    NOT_NULL(v, "fmi2GetIntegerStatus", "value");
    return undefined_kind(c, "fmi2GetIntegerStatus", s, "none");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *v) {
    CHECK(comp, fmi2GetBooleanStatus);
    NOT_NULL(v, "fmi2GetBooleanStatus", "value");
    if (s != fmi2Terminated) return undefined_kind(c, "fmi2GetBooleanStatus", s, "fmi2Terminated");
    *v = fmi2False; /* the slave never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *v) {
    CHECK(comp, fmi2GetStringStatus);
    NOT_NULL(v, "fmi2GetStringStatus", "value");
    return undefined_kind(c, "fmi2GetStringStatus", s, "none (doStep is never pending)");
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
static unsigned long long checksum(const unsigned char *p, size_t n) {
    unsigned long long h = 14695981039346656037ull; /* FNV-1a, 64 bit */
    for (size_t k = 0; k < n; k++) h = (h ^ p[k]) * 1099511628211ull;
    return h;
}

/* why a header is not one of this FMU's states (NULL if it is) */
static const char *header_problem(const StateHeader *h, char *buf, size_t n) {
    char guid[GUID_BYTES + 1];
    memcpy(guid, h->guid, GUID_BYTES);
    guid[GUID_BYTES] = 0;
    if (h->magic != STATE_MAGIC)
        snprintf(buf, n, "not an FMU state of pdo-fmu (magic 0x%08x): allowed a state of %s "
                 "(magic 0x%08x)", h->magic, MODEL_NAME, STATE_MAGIC);
    else if (h->format != STATE_FORMAT)
        snprintf(buf, n, "state format %u is invalid: allowed %u", h->format, STATE_FORMAT);
    else if (strcmp(guid, MODEL_GUID) != 0)
        snprintf(buf, n, "a state of another FMU (guid %s): allowed a state of %s (guid %s)", guid,
                 MODEL_NAME, MODEL_GUID);
    else if (h->size != BLOCK_SIZE)
        snprintf(buf, n, "state size %llu in the header is invalid: allowed %zu", h->size,
                 (size_t)BLOCK_SIZE);
    else return NULL;
    return buf;
}

static int snapshot_state_ok(int state) {
    return (state & SNAPSHOT_STATES) && !(state & (state - 1));
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2GetFMUstate);
    NOT_NULL(state, "fmi2GetFMUstate", "FMUstate");
    char why[256];
    Block *s = *state;  /* a state of ours is overwritten (FMI 2.0 §2.1.8) */
    if (s && header_problem(&s->h, why, sizeof why))
        return fail(c, "fmi2GetFMUstate: *FMUstate is %s", why);
    if (!s) s = malloc(BLOCK_SIZE);
    if (!s) return fail(c, "fmi2GetFMUstate: out of memory");
    memcpy(s, c->b, BLOCK_SIZE);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    CHECK(comp, fmi2SetFMUstate);
    if (!state)
        return fail(c, "fmi2SetFMUstate is invalid with a null state: allowed a state from fmi2GetFMUstate");
    char why[256];
    const Block *s = state;
    if (header_problem(&s->h, why, sizeof why)) return fail(c, "fmi2SetFMUstate: the state is %s", why);
    memcpy(c->b, s, BLOCK_SIZE); /* with its lifecycle state, time and parameters */
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2FreeFMUstate);
    if (state) { free(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)state;
    CHECK(comp, fmi2SerializedFMUstateSize);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    *size = BLOCK_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(comp, fmi2SerializeFMUstate);
    NOT_NULL(state, "fmi2SerializeFMUstate", "FMUstate");
    NOT_NULL(bytes, "fmi2SerializeFMUstate", "serializedState[]");
    char why[256];
    if (header_problem(&((const Block *)state)->h, why, sizeof why))
        return fail(c, "fmi2SerializeFMUstate: the state is %s", why);
    if (size < BLOCK_SIZE)
        return fail(c, "fmi2SerializeFMUstate size = %zu is invalid: allowed %zu", size,
                    (size_t)BLOCK_SIZE);
    memcpy(bytes, state, BLOCK_SIZE);
    StateHeader h;
    memcpy(&h, bytes, sizeof h);
    h.checksum = checksum((const unsigned char *)bytes + sizeof h, BLOCK_SIZE - sizeof h);
    memcpy(bytes, &h, sizeof h);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    CHECK(comp, fmi2DeSerializeFMUstate);
    NOT_NULL(bytes, "fmi2DeSerializeFMUstate", "serializedState[]");
    NOT_NULL(state, "fmi2DeSerializeFMUstate", "FMUstate");
    char why[256];
    StateHeader h;
    if (size < sizeof h)
        return fail(c, "fmi2DeSerializeFMUstate size = %zu is invalid: allowed %zu (the bytes are "
                    "shorter than a state header)", size, (size_t)BLOCK_SIZE);
    memcpy(&h, bytes, sizeof h);
    if (header_problem(&h, why, sizeof why)) return fail(c, "fmi2DeSerializeFMUstate: the bytes are %s", why);
    if (size != BLOCK_SIZE)
        return fail(c, "fmi2DeSerializeFMUstate size = %zu is invalid: allowed %zu (the size in its "
                    "header; the bytes are truncated or padded)", size, (size_t)BLOCK_SIZE);
    unsigned long long sum = checksum((const unsigned char *)bytes + sizeof h, BLOCK_SIZE - sizeof h);
    if (sum != h.checksum)
        return fail(c, "fmi2DeSerializeFMUstate: checksum 0x%016llx of the bytes is invalid: allowed "
                    "0x%016llx from the header (the state is corrupted)", sum, h.checksum);
    Core core;
    memcpy(&core, (const unsigned char *)bytes + offsetof(Block, core), sizeof core);
    if (!snapshot_state_ok(core.state))
        return fail(c, "fmi2DeSerializeFMUstate: lifecycle state %d is invalid: allowed one of the "
                    "states an FMU state records", core.state);
    if (core.failure[sizeof core.failure - 1] != 0)
        return fail(c, "fmi2DeSerializeFMUstate: the recorded error text is not terminated");
    Block *s = malloc(BLOCK_SIZE); /* always a new state (*FMUstate is output only) */
    if (!s) return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s, bytes, BLOCK_SIZE);
    *state = s;
    return fmi2OK;
}
