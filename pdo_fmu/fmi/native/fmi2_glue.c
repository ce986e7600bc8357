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
typedef struct {
    int state;                   /* one of the states above */
    int built;                   /* the model is built from par[] (after fmi2ExitInitializationMode) */
    double time;                 /* start time + the sizes of the successful steps */
    double steps;                /* successful doSteps since the start (an integer) */
    double par[N_PARAMETERS];    /* parameter values, PARAMETERS order */
} Core;

/* An FMU state (fmi2GetFMUstate, fmi2DeSerializeFMUstate): its serialised bytes, in a list
 * of the instance that made it, so that a handle is recognised without reading through it. */
typedef struct StateBox {
    struct StateBox *next;
    unsigned char bytes[];       /* STATE_BYTES: the serialised state */
} StateBox;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;                  /* the instance name (a copy) */
    char *resources;             /* the decoded path of fmi2ResourceLocation, NULL if none */
    int logging;
    Core core;
    char failure[512];           /* the first error's message ("" if none); never serialised */
    ModelData *model, *scratch;  /* the model's data, and room to check a state before it is used */
    StateBox *states;            /* the FMU states of this instance (freed with it) */
} Instance;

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
    char sci[40]; /* the decimal exponent as printed (log10 can round across a power of 10) */
    snprintf(sci, sizeof sci, "%.*e", p - 1, v);
    int e = v == 0.0 ? 0 : atoi(strchr(sci, 'e') + 1);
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
    if (!c->failure[0]) snprintf(c->failure, sizeof c->failure, "%s", buf);
    c->core.state = Error;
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
    int state = c->core.state;
    if (state & mask) return 1;
    char states[256], hint[600] = "";
    mask_names(mask, states, sizeof states);
    if (state == Error && c->failure[0])
        snprintf(hint, sizeof hint, " (after an earlier error: %s)", c->failure);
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
    memset(&c->core, 0, sizeof c->core);
    c->failure[0] = 0;
    memset(MODEL(c), 0, MODEL_DATA_SIZE);
    c->core.state = Instantiated;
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
    return !(c->core.state & (Instantiated | InitializationMode));
}

/* ------------------------------------------------- resource location */
static int hex_digit(int ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* fmi2ResourceLocation as a local path (RFC 3986, RFC 8089): file:/p, file:///p and
 * file://localhost/p, percent-decoded (%C3%BC, %25, %23; bytes >= 0x80 and spaces are taken
 * as they are). NULL or "" is no location (*path = NULL: these FMUs need no resources).
 * Returns NULL, or why the URI is refused. */
static const char *decode_resource_uri(const char *uri, char **path, char *why, size_t n) {
    *path = NULL;
    if (!uri || !uri[0]) return NULL;
    if (strncmp(uri, "file:", 5) != 0 && strncmp(uri, "FILE:", 5) != 0) {
        snprintf(why, n, "the scheme is not file:");
        return why;
    }
    const char *p = uri + 5;
    if (p[0] == '/' && p[1] == '/') {       /* an authority: empty or localhost */
        const char *host = p + 2, *end = strchr(host, '/');
        size_t len = end ? (size_t)(end - host) : strlen(host);
        if (!end) { snprintf(why, n, "it has no path after the authority"); return why; }
        if (len != 0 && !(len == 9 && strncmp(host, "localhost", 9) == 0)) {
            snprintf(why, n, "the host %.*s is not local", (int)(len > 64 ? 64 : len), host);
            return why;
        }
        p = end;
    }
    if (p[0] != '/') { snprintf(why, n, "the path is not absolute"); return why; }
    char *out = malloc(strlen(p) + 1);
    if (!out) { snprintf(why, n, "out of memory"); return why; }
    size_t k = 0;
    for (const char *q = p; *q; q++) {
        unsigned char ch = (unsigned char)*q;
        if (ch == '%') {
            int hi = hex_digit((unsigned char)q[1]), lo = hi < 0 ? -1 : hex_digit((unsigned char)q[2]);
            if (hi < 0 || lo < 0) {
                snprintf(why, n, "'%%' at position %d is not followed by two hex digits",
                         (int)(q - uri));
                free(out);
                return why;
            }
            if (hi == 0 && lo == 0) { snprintf(why, n, "it encodes a NUL byte (%%00)"); free(out); return why; }
            out[k++] = (char)(hi * 16 + lo);
            q += 2;
        } else if (ch < 0x20 || ch == 0x7f) {
            snprintf(why, n, "it has a control character (0x%02x) at position %d", ch, (int)(q - uri));
            free(out);
            return why;
        } else if (ch == '?' || ch == '#') {
            snprintf(why, n, "it has a query or fragment ('%c' at position %d; in a path it is "
                     "written %s)", ch, (int)(q - uri), ch == '?' ? "%3F" : "%23");
            free(out);
            return why;
        } else out[k++] = (char)ch;
    }
    out[k] = 0;
    *path = out;
    return NULL;
}

/* ------------------------------------------------------ FMI 2.0 API */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static void free_instance(Instance *c) {
    for (StateBox *s = c->states, *next; s; s = next) { next = s->next; free(s); }
    free(c->name); free(c->resources); free(c->model); free(c->scratch);
    free(c);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)visible;
    if (!cb || !cb->logger) return NULL; /* no way to say why */
    const char *shown = name ? name : "";
    if (!name || !name[0]) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: instanceName = %s is invalid: allowed a non-empty "
                   "name", name ? "\"\"" : "NULL");
        return NULL;
    }
    if (!guid || type != fmi2CoSimulation || strcmp(guid, MODEL_GUID) != 0) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: instance name %s, guid %s or type %d is invalid: "
                   "allowed a name, %s, fmi2CoSimulation (%d)", name, guid ? guid : "NULL",
                   (int)type, MODEL_GUID, (int)fmi2CoSimulation);
        return NULL;
    }
    char why[256], *resources = NULL;
    if (decode_resource_uri(res, &resources, why, sizeof why)) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: fmi2ResourceLocation = %.600s is invalid (%s): "
                   "allowed NULL or a file: URI (file:/path, file:///path or "
                   "file://localhost/path, RFC 3986 percent-encoded)", res, why);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (c) {
        c->resources = resources;
        c->name = malloc(strlen(name) + 1);
        c->model = calloc(1, MODEL_DATA_SIZE);
        c->scratch = calloc(1, MODEL_DATA_SIZE);
    }
    if (!c || !c->name || !c->model || !c->scratch) {
        if (c) free_instance(c); else free(resources);
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(c->name, name);
    c->cb = *cb;
    c->logging = logging;
    defaults(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = comp;
    if (!c) return;
    if (!allowed(c, "fmi2FreeInstance", MASK_fmi2FreeInstance)) return;
    free_instance(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    CHECK(comp, fmi2SetDebugLogging);
    if (n > 0) NOT_NULL(cats, "fmi2SetDebugLogging", "categories[]");
    c->logging = on; /* every category: the messages are few */
    logmsg(c, fmi2OK, "fmi2SetDebugLogging: logging on for instance %s (resources at %s)",
           c->name, c->resources ? c->resources : "none: fmi2ResourceLocation was NULL or empty");
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    CHECK(comp, fmi2SetupExperiment);
    if (!isfinite(start))
        return fail(c, "fmi2SetupExperiment: startTime = %s is invalid: allowed a finite real number",
                    NUM(start));
    c->core.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2EnterInitializationMode);
    c->core.state = InitializationMode;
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
    c->core.state = StepComplete;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    CHECK(comp, fmi2Terminate);
    c->core.state = Terminated;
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
    snprintf(buf, n, "t = %s, after step %.0f", NUM(c->core.time), c->core.steps);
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
    if (!(h > 0.0 && h <= STEP_MAX && isfinite(c->core.time + h))) {
        logmsg(c, fmi2Discard, "communication step size h = %s is invalid: allowed 0 < h <= %g "
               "(a finite real number; step %.0f from t = %s refused, the state is unchanged)",
               NUM(h), STEP_MAX, c->core.steps + 1, NUM(c->core.time));
        c->core.state = StepFailed;
        return fmi2Discard;
    }
    if (model_do_step(MODEL(c), h, why, sizeof why) != 0) {
        logmsg(c, fmi2Discard, "fmi2DoStep refused step %.0f from t = %s (the state is "
               "unchanged): %s", c->core.steps + 1, NUM(c->core.time), why);
        c->core.state = StepFailed;
        return fmi2Discard;
    }
    c->core.time += h;
    c->core.steps += 1.0;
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
    *v = c->core.time;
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
    /* after a refused step (StepFailed) the slave cannot go on by itself: it asks the
     * master to end (fmpy's simulate_fmu then stops at fmi2LastSuccessfulTime) */
    *v = c->core.state & (StepFailed | Terminated) ? fmi2True : fmi2False;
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

/* the instance's state into bytes (STATE_BYTES, 8-byte aligned: a StateBox) */
static void snapshot(const Instance *c, unsigned char *bytes) {
    StateHeader h = this_header();
    double *v = (double *)(void *)(bytes + sizeof h);
    memset(v, 0, sizeof(double) * (CORE_VALUES + MODEL_N_VALUES));
    v[0] = c->core.state;
    v[1] = c->core.built;
    v[2] = c->core.time;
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
 * values with model_load) -- and decode them into *core and c->scratch. `bytes` are 8-byte
 * aligned (a StateBox). Returns 0, or 1 with why in buf; the instance itself is not touched. */
static int decode_state(Instance *c, const unsigned char *bytes, size_t size, Core *core,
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
    memset(core, 0, sizeof *core);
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
                 state_name(state), before ? "0" : after ? "1" : "0 or 1");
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
    core->state = state;
    core->built = built;
    core->time = v[2];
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

/* the state box of this instance at `state`, or NULL (found without reading through it) */
static StateBox *own_box(const Instance *c, const void *state) {
    for (StateBox *s = c->states; s; s = s->next)
        if ((const void *)s == state) return s;
    return NULL;
}

static StateBox *new_box(Instance *c) {
    StateBox *s = malloc(sizeof(StateBox) + STATE_BYTES);
    if (!s) return NULL;
    s->next = c->states;
    c->states = s;
    return s;
}

static void drop_box(Instance *c, StateBox *box) {
    for (StateBox **p = &c->states; *p; p = &(*p)->next)
        if (*p == box) { *p = box->next; free(box); return; }
}

#define NOT_OURS "is not an FMU state of this instance: allowed a state from its fmi2GetFMUstate " \
                 "or fmi2DeSerializeFMUstate, not yet freed"

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2GetFMUstate);
    NOT_NULL(state, "fmi2GetFMUstate", "FMUstate");
    StateBox *s = NULL;
    if (*state && !(s = own_box(c, *state))) /* a state of ours is overwritten (FMI 2.0 §2.1.8) */
        return fail(c, "fmi2GetFMUstate: *FMUstate = %p " NOT_OURS " (or NULL)", *state);
    if (!s && !(s = new_box(c))) return fail(c, "fmi2GetFMUstate: out of memory");
    snapshot(c, s->bytes);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    CHECK(comp, fmi2SetFMUstate);
    if (!state)
        return fail(c, "fmi2SetFMUstate is invalid with a null state: allowed a state from fmi2GetFMUstate");
    StateBox *s = own_box(c, state);
    if (!s) return fail(c, "fmi2SetFMUstate: FMUstate = %p " NOT_OURS, state);
    char why[512];
    Core core;
    if (decode_state(c, s->bytes, STATE_BYTES, &core, why, sizeof why))
        return fail(c, "fmi2SetFMUstate: the state is refused (the instance is unchanged): %s", why);
    ModelData *m = c->scratch; /* checked: now taken over whole */
    c->scratch = c->model;
    c->model = m;
    c->core = core;
    c->failure[0] = 0;
    if (core.state == Error)
        snprintf(c->failure, sizeof c->failure, "(restored from an FMU state taken in state Error)");
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2FreeFMUstate);
    if (!state || !*state) return fmi2OK;
    StateBox *s = own_box(c, *state);
    if (!s) return fail(c, "fmi2FreeFMUstate: *FMUstate = %p " NOT_OURS " (nothing is freed)", *state);
    drop_box(c, s);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    CHECK(comp, fmi2SerializedFMUstateSize);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    if (state && !own_box(c, state))
        return fail(c, "fmi2SerializedFMUstateSize: FMUstate = %p " NOT_OURS, state);
    *size = STATE_BYTES;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(comp, fmi2SerializeFMUstate);
    NOT_NULL(state, "fmi2SerializeFMUstate", "FMUstate");
    NOT_NULL(bytes, "fmi2SerializeFMUstate", "serializedState[]");
    StateBox *s = own_box(c, state);
    if (!s) return fail(c, "fmi2SerializeFMUstate: FMUstate = %p " NOT_OURS, state);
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
    Core core;
    StateBox *reuse = *state ? own_box(c, *state) : NULL;
    /* checked in an aligned copy of our own (the importer's bytes may be unaligned) */
    StateBox *s = new_box(c);
    if (!s) return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s->bytes, bytes, size < STATE_BYTES ? size : STATE_BYTES);
    if (decode_state(c, s->bytes, size, &core, why, sizeof why)) {
        drop_box(c, s);
        return fail(c, "fmi2DeSerializeFMUstate: the bytes are refused: %s", why);
    }
    if (reuse) { /* a state of ours passed in: overwritten, no new allocation kept */
        memcpy(reuse->bytes, s->bytes, STATE_BYTES);
        drop_box(c, s);
        s = reuse;
    }
    *state = s;
    return fmi2OK;
}
