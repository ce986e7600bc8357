/*
 * pdo-fmu shared C runtime (fmi2_runtime.h): instance core, FMI 2.0 state machine, logging,
 * fmi2Instantiate checks, resource-URI decoding, status queries, FMU-state handles.
 * docs/design.md §2 (interface and error policy), §3 (calling sequence).
 */
#define _POSIX_C_SOURCE 200809L /* opendir */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <pthread.h>

#include "fmi2_runtime.h"

static const char *const STATE_NAMES[] = {
    "StartAndEnd", "Instantiated", "InitializationMode", "StepComplete", "StepInProgress",
    "StepFailed", "StepCanceled", "Terminated", "Error", "Fatal"};

/* -------------------------------------------- numbers as Python repr */
/* The shortest text that reads back as v, in Python's repr style (0.0, -0.1, 1000000.0,
 * 1e-05, nan, inf), so that messages read the same as the Python core's. */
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

void rt_log_text(RtInstance *rt, fmi2Status status, const char *cat, const char *text) {
    if (rt->cb.logger && (rt->logging || status >= fmi2Discard)) {
        rt->in_logger++; /* the logger may call back into this instance (not free it) */
        rt->cb.logger(rt->cb.componentEnvironment, rt->name ? rt->name : "", status,
                      cat ? cat : category(status), "%s", text);
        rt->in_logger--;
    }
}

/* ------------------------------------------------------ live instances */
/* Slots in chunks of LIVE_CHUNK, the first static, more appended when needed and never freed
 * (at most one chunk per LIVE_CHUNK instances alive at once), so a reader never meets freed
 * memory: rt_live reads the slots below the high-water mark with atomic loads and no lock (a
 * few ns per call; every fmi2* call asks). rt_register and rt_unregister change slots under
 * the mutex (pthread_mutex_lock/unlock: in libc at GLIBC_2.2.5), so of two concurrent
 * fmi2FreeInstance of one instance exactly one finds it. */
#define LIVE_CHUNK 64
typedef struct LiveChunk {
    const void *slot[LIVE_CHUNK];
    size_t used;                /* the high-water mark of slot[] (read atomically) */
    struct LiveChunk *next;     /* set once, atomically */
} LiveChunk;
static LiveChunk live_first;
static pthread_mutex_t live_lock = PTHREAD_MUTEX_INITIALIZER;

int rt_register(const void *comp) {
    int ok = -1;
    pthread_mutex_lock(&live_lock);
    for (LiveChunk *ch = &live_first; ch; ch = ch->next) {
        for (size_t k = 0; k < ch->used; k++) /* a hole left by rt_unregister */
            if (!ch->slot[k]) {
                __atomic_store_n(&ch->slot[k], comp, __ATOMIC_RELEASE);
                ok = 0;
                goto done;
            }
        if (ch->used < LIVE_CHUNK) {
            __atomic_store_n(&ch->slot[ch->used], comp, __ATOMIC_RELEASE);
            __atomic_store_n(&ch->used, ch->used + 1, __ATOMIC_RELEASE);
            ok = 0;
            goto done;
        }
        if (!ch->next) {
            LiveChunk *more = calloc(1, sizeof *more);
            if (!more) goto done; /* out of memory */
            __atomic_store_n(&ch->next, more, __ATOMIC_RELEASE);
        }
    }
done:
    pthread_mutex_unlock(&live_lock);
    return ok;
}

int rt_unregister(const void *comp) {
    int found = 0;
    if (!comp) return 0;
    pthread_mutex_lock(&live_lock);
    for (LiveChunk *ch = &live_first; ch && !found; ch = ch->next)
        for (size_t k = 0; k < ch->used; k++)
            if (ch->slot[k] == comp) {
                __atomic_store_n(&ch->slot[k], NULL, __ATOMIC_RELEASE);
                found = 1;
                break;
            }
    pthread_mutex_unlock(&live_lock);
    return found;
}

int rt_live(const void *comp) {
    if (!comp) return 0;
    for (LiveChunk *ch = &live_first; ch; ch = __atomic_load_n(&ch->next, __ATOMIC_ACQUIRE)) {
        size_t used = __atomic_load_n(&ch->used, __ATOMIC_ACQUIRE);
        for (size_t k = 0; k < used; k++)
            if (__atomic_load_n(&ch->slot[k], __ATOMIC_ACQUIRE) == comp) return 1;
    }
    return 0;
}

static void vlog(RtInstance *rt, fmi2Status status, const char *fmt, va_list ap) {
    char buf[1024];
    vsnprintf(buf, sizeof buf, fmt, ap);
    rt_log_text(rt, status, NULL, buf);
}

void rt_log(RtInstance *rt, fmi2Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(rt, status, fmt, ap);
    va_end(ap);
}

fmi2Status rt_fail(RtInstance *rt, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    rt_log_text(rt, fmi2Error, NULL, buf);
    if (!rt->failure[0]) { /* kept (truncated) for the refusals after it */
        size_t len = strlen(buf);
        if (len >= sizeof rt->failure) len = sizeof rt->failure - 1;
        memcpy(rt->failure, buf, len);
        rt->failure[len] = 0;
    }
    rt->state = Error;
    return fmi2Error;
}

/* ------------------------------------------------------ the state machine */
const char *rt_state_name(int state) {
    for (int k = 0; k < RT_N_STATES; k++)
        if (state == 1 << k) return STATE_NAMES[k];
    return "unknown";
}

static void mask_names(int mask, char *buf, size_t n) {
    buf[0] = 0;
    for (int k = 0; k < RT_N_STATES; k++)
        if (mask & (1 << k)) {
            size_t used = strlen(buf);
            snprintf(buf + used, n - used, "%s%s", used ? ", " : "", STATE_NAMES[k]);
        }
}

int rt_allowed(RtInstance *rt, const char *function, int mask) {
    int state = rt->state;
    if (state & mask) return 1;
    char states[256], hint[600] = "";
    mask_names(mask, states, sizeof states);
    if (state == Error && rt->failure[0])
        snprintf(hint, sizeof hint, " (after an earlier error: %s)", rt->failure);
    else if (mask == StepComplete && (state & (Instantiated | InitializationMode)))
        snprintf(hint, sizeof hint, " (doStep refused: the instance is not initialised; call "
                 "fmi2EnterInitializationMode and fmi2ExitInitializationMode first)");
    else if (state == Terminated)
        snprintf(hint, sizeof hint, " (the instance is terminated: allowed only fmi2Reset, the "
                 "getters and fmi2FreeInstance)");
    else if (state == StepFailed)
        snprintf(hint, sizeof hint, " (after a discarded step: allowed fmi2SetFMUstate, "
                 "fmi2Terminate or fmi2Reset)");
    rt_fail(rt, "%s is not allowed in state %s: allowed in %s%s", function, rt_state_name(state),
            states, hint);
    return 0;
}

/* ------------------------------------------------- resource location */
static int hex_digit(int ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* (bytes >= 0x80 and spaces are taken as they are; '?' and '#' start a query or fragment,
 * which a resource location has not: refused, in a path they are written %3F and %23) */
const char *rt_decode_resource_uri(const char *uri, char **path, char *why, size_t n) {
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

/* ------------------------------------------------------ fmi2Instantiate */
int rt_instantiate(RtInstance *rt, fmi2String name, fmi2Type type, fmi2String guid,
                   const char *expected_guid, fmi2String res, int need_resources,
                   const fmi2CallbackFunctions *cb, fmi2Boolean logging) {
    memset(rt, 0, sizeof *rt);
    if (!cb || !cb->logger) return -1; /* no way to say why */
    const char *shown = name ? name : "";
    if (!name || !name[0]) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: instanceName = %s is invalid: allowed a non-empty "
                   "name", name ? "\"\"" : "NULL");
        return -1;
    }
    if (!guid || type != fmi2CoSimulation || strcmp(guid, expected_guid) != 0) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: instance name %s, guid %s or type %d is invalid: "
                   "allowed a name, %s, fmi2CoSimulation (%d)", name, guid ? guid : "NULL",
                   (int)type, expected_guid, (int)fmi2CoSimulation);
        return -1;
    }
    char why[256], *resources = NULL;
    if (rt_decode_resource_uri(res, &resources, why, sizeof why)) {
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate refused: fmi2ResourceLocation = %.600s is invalid (%s): "
                   "allowed NULL or a file: URI (file:/path, file:///path or "
                   "file://localhost/path, RFC 3986 percent-encoded)", res, why);
        return -1;
    }
    if (need_resources) {
        DIR *dir;
        if (!resources) {
            cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                       "fmi2Instantiate refused: fmi2ResourceLocation = %s is invalid: allowed "
                       "the file: URI of the FMU's resources folder (the slave's Python code "
                       "is there)", res ? "\"\"" : "NULL");
            return -1;
        }
        /* opendir, not stat: stat is GLIBC_2.33 when built on a new glibc (docs/design.md §2) */
        if (!(dir = opendir(resources))) {
            cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                       "fmi2Instantiate refused: fmi2ResourceLocation = %.600s is invalid: its "
                       "path %.600s is not an existing folder: allowed the file: URI of the "
                       "FMU's resources folder", res, resources);
            free(resources);
            return -1;
        }
        closedir(dir);
    }
    rt->name = malloc(strlen(name) + 1);
    if (!rt->name) {
        free(resources);
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return -1;
    }
    strcpy(rt->name, name);
    rt->resources = resources;
    rt->cb = *cb;
    rt->logging = logging != fmi2False;
    rt->state = Instantiated;
    return 0;
}

void rt_release(RtInstance *rt) {
    for (RtBox *s = rt->boxes, *next; s; s = next) { next = s->next; free(s); }
    rt->boxes = NULL;
    free(rt->name);
    free(rt->resources);
    rt->name = rt->resources = NULL;
}

/* ------------------------------------------------------ FMU-state handles */
RtBox *rt_box_new(RtInstance *rt, size_t size) {
    RtBox *s = malloc(sizeof(RtBox) + size);
    if (!s) return NULL;
    s->next = rt->boxes;
    rt->boxes = s;
    return s;
}

RtBox *rt_box_find(const RtInstance *rt, const void *handle) {
    for (RtBox *s = rt->boxes; s; s = s->next)
        if ((const void *)s == handle) return s;
    return NULL;
}

void rt_box_drop(RtInstance *rt, RtBox *box) {
    for (RtBox **p = &rt->boxes; *p; p = &(*p)->next)
        if (*p == box) { *p = box->next; free(box); return; }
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
static fmi2Status undefined_kind(RtInstance *rt, const char *function, fmi2StatusKind s,
                                 const char *allowed_kinds) {
    rt_log(rt, fmi2Discard, "%s(%s (%d)) is not defined: allowed %s", function, kind_name(s),
           (int)s, allowed_kinds);
    return fmi2Discard;
}

#define QUERY(function, v) \
    if (!rt_allowed(rt, #function, MASK_##function)) return fmi2Error; \
    if (!(v)) return rt_fail(rt, "%s: value = NULL is invalid: allowed a valid pointer", #function)

fmi2Status rt_get_status(RtInstance *rt, fmi2StatusKind s, fmi2Status *v) {
    QUERY(fmi2GetStatus, v);
    if (s != fmi2DoStepStatus) return undefined_kind(rt, "fmi2GetStatus", s, "fmi2DoStepStatus");
    *v = fmi2OK; /* doStep is synchronous: never pending */
    return fmi2OK;
}

fmi2Status rt_get_real_status(RtInstance *rt, fmi2StatusKind s, fmi2Real *v) {
    QUERY(fmi2GetRealStatus, v);
    if (s != fmi2LastSuccessfulTime)
        return undefined_kind(rt, "fmi2GetRealStatus", s, "fmi2LastSuccessfulTime");
    *v = rt->time;
    return fmi2OK;
}

fmi2Status rt_get_integer_status(RtInstance *rt, fmi2StatusKind s, fmi2Integer *v) {
    QUERY(fmi2GetIntegerStatus, v);
    return undefined_kind(rt, "fmi2GetIntegerStatus", s, "none");
}

fmi2Status rt_get_boolean_status(RtInstance *rt, fmi2StatusKind s, fmi2Boolean *v) {
    QUERY(fmi2GetBooleanStatus, v);
    if (s != fmi2Terminated) return undefined_kind(rt, "fmi2GetBooleanStatus", s, "fmi2Terminated");
    /* after a refused step (StepFailed) the slave cannot go on by itself: it asks the
     * master to end (fmpy's simulate_fmu then stops at fmi2LastSuccessfulTime) */
    *v = rt->state & (StepFailed | Terminated) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status rt_get_string_status(RtInstance *rt, fmi2StatusKind s, fmi2String *v) {
    QUERY(fmi2GetStringStatus, v);
    return undefined_kind(rt, "fmi2GetStringStatus", s, "none (doStep is never pending)");
}

/* ------------------------------------------ entry points shared by every backend */
/* Each backend's Instance begins with its RtInstance, so these need nothing else of it. */
fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    if (!rt_live(comp)) return fmi2Error;
    RtInstance *rt = comp;
    if (!rt_allowed(rt, "fmi2SetDebugLogging", MASK_fmi2SetDebugLogging)) return fmi2Error;
    if (n > 0 && !cats)
        return rt_fail(rt, "%s: %s = NULL is invalid: allowed a valid pointer",
                       "fmi2SetDebugLogging", "categories[]");
    rt->logging = on != fmi2False; /* every category: the messages are few */
    rt_log(rt, fmi2OK, "fmi2SetDebugLogging: logging on for instance %s (resources at %s)",
           rt->name, rt->resources ? rt->resources : "none: fmi2ResourceLocation was NULL or empty");
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    if (!rt_live(comp)) return fmi2Error;
    /* never StepInProgress (doStep is synchronous): the state machine refuses it */
    if (!rt_allowed((RtInstance *)comp, "fmi2CancelStep", MASK_fmi2CancelStep)) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *v) {
    return rt_live(comp) ? rt_get_status((RtInstance *)comp, s, v) : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *v) {
    return rt_live(comp) ? rt_get_real_status((RtInstance *)comp, s, v) : fmi2Error;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *v) {
    return rt_live(comp) ? rt_get_integer_status((RtInstance *)comp, s, v) : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *v) {
    return rt_live(comp) ? rt_get_boolean_status((RtInstance *)comp, s, v) : fmi2Error;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *v) {
    return rt_live(comp) ? rt_get_string_status((RtInstance *)comp, s, v) : fmi2Error;
}
