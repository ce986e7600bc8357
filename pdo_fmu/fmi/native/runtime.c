/*
 * pdo-fmu C runtime, the part independent of the FMI version (runtime.h): instance core,
 * lifecycle states, logging, live instances, resource-URI decoding, FMU-state handles.
 * docs/design.md §2 (interface and error policy), §3 (calling sequence).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime.h"

#ifdef _WIN32
/* a slim reader/writer lock of KERNEL32 (Vista and later): no pthread DLL (libwinpthread) that
 * a user's PC may lack, and the same code for any Windows compiler */
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
typedef SRWLOCK RtLock;
#define RT_LOCK_INIT SRWLOCK_INIT
#define rt_lock(l) AcquireSRWLockExclusive(l)
#define rt_unlock(l) ReleaseSRWLockExclusive(l)
#else
#include <pthread.h>
typedef pthread_mutex_t RtLock;
#define RT_LOCK_INIT PTHREAD_MUTEX_INITIALIZER
#define rt_lock(l) pthread_mutex_lock(l)
#define rt_unlock(l) pthread_mutex_unlock(l)
#endif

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
const char *rt_category(int s) {
    switch (s) {
    case RT_WARNING: return "logStatusWarning";
    case RT_DISCARD: return "logStatusDiscard";
    case RT_ERROR: return "logStatusError";
    case RT_FATAL: return "logStatusFatal";
    default: return "logAll";
    }
}

void rt_log_text(RtInstance *rt, int status, const char *cat, const char *text) {
    if (rt->emit && (rt->logging || status >= RT_DISCARD)) {
        rt->in_logger++; /* the logger may call back into this instance (not free it) */
        rt->emit(rt, status, cat ? cat : rt_category(status), text);
        rt->in_logger--;
    }
}

/* ------------------------------------------------------ live instances */
/* Slots in chunks of LIVE_CHUNK, the first static, more appended when needed and never freed
 * (at most one chunk per LIVE_CHUNK instances alive at once), so a reader never meets freed
 * memory: rt_live reads the slots below the high-water mark with atomic loads and no lock (a
 * few ns per call; every call of the API asks). rt_register and rt_unregister change slots under
 * the lock (pthread_mutex_lock/unlock: in libc at GLIBC_2.2.5; Windows: an SRW lock), so of two
 * concurrent FreeInstance of one instance exactly one finds it. */
#define LIVE_CHUNK 64
typedef struct LiveChunk {
    const void *slot[LIVE_CHUNK];
    size_t used;                /* the high-water mark of slot[] (read atomically) */
    struct LiveChunk *next;     /* set once, atomically */
} LiveChunk;
static LiveChunk live_first;
static RtLock live_lock = RT_LOCK_INIT;

int rt_register(const void *comp) {
    int ok = -1;
    rt_lock(&live_lock);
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
    rt_unlock(&live_lock);
    return ok;
}

int rt_unregister(const void *comp) {
    int found = 0;
    if (!comp) return 0;
    rt_lock(&live_lock);
    for (LiveChunk *ch = &live_first; ch && !found; ch = ch->next)
        for (size_t k = 0; k < ch->used; k++)
            if (ch->slot[k] == comp) {
                __atomic_store_n(&ch->slot[k], NULL, __ATOMIC_RELEASE);
                found = 1;
                break;
            }
    rt_unlock(&live_lock);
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

static void vlog(RtInstance *rt, int status, const char *fmt, va_list ap) {
    char buf[1024];
    vsnprintf(buf, sizeof buf, fmt, ap);
    rt_log_text(rt, status, NULL, buf);
}

void rt_log(RtInstance *rt, int status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(rt, status, fmt, ap);
    va_end(ap);
}

int rt_fail(RtInstance *rt, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    rt_log_text(rt, RT_ERROR, NULL, buf);
    if (!rt->failure[0]) { /* kept (truncated) for the refusals after it */
        size_t len = strlen(buf);
        if (len >= sizeof rt->failure) len = sizeof rt->failure - 1;
        memcpy(rt->failure, buf, len);
        rt->failure[len] = 0;
    }
    rt->state = Error;
    return RT_ERROR;
}

/* ------------------------------------------------------ the state machine */
const char *rt_state_name(const RtInstance *rt, int state) {
    for (int k = 0; k < RT_N_STATES; k++)
        if (state == 1 << k) return rt->api->state_names[k];
    return "unknown";
}

static void mask_names(const RtInstance *rt, int mask, char *buf, size_t n) {
    buf[0] = 0;
    for (int k = 0; k < RT_N_STATES; k++)
        if (mask & (1 << k)) {
            size_t used = strlen(buf);
            snprintf(buf + used, n - used, "%s%s", used ? ", " : "", rt->api->state_names[k]);
        }
}

int rt_allowed(RtInstance *rt, const char *function, int mask) {
    int state = rt->state;
    if (state & mask) return 1;
    char states[256], hint[600] = "";
    mask_names(rt, mask, states, sizeof states);
    if (state == Error && rt->failure[0])
        snprintf(hint, sizeof hint, " (after an earlier error: %s)", rt->failure);
    else if (mask == StepComplete && (state & (Instantiated | InitializationMode)))
        snprintf(hint, sizeof hint, " (doStep refused: the instance is not initialised; %s)",
                 rt->api->hint_not_initialised);
    else if (state == Terminated)
        snprintf(hint, sizeof hint, " (the instance is terminated: %s)", rt->api->hint_terminated);
    else if (state == StepFailed)
        snprintf(hint, sizeof hint, " (after a discarded step: %s)", rt->api->hint_step_failed);
    rt_fail(rt, "%s is not allowed in state %s: allowed in %s%s", function, rt_state_name(rt, state),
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

char *rt_strdup(const char *text) {
    char *copy = malloc(strlen(text) + 1);
    if (copy) strcpy(copy, text);
    return copy;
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
