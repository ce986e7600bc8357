/*
 * pdo-fmu C runtime, the part independent of the FMI version (docs/design.md §2, §3).
 * Used by every FMU binary of pdo-fmu:
 *  - fmi2_runtime.c (FMI 2.0: its state masks, fmi2Instantiate checks, status queries), under
 *    fmi2_glue.c (native models) and fmi2_python.c (pythonfmu slaves);
 *  - fmi3_glue.c (FMI 3.0, native models).
 *
 * One place for: the instance core (the importer's logger, name, decoded resources, logging
 * flag, lifecycle state, time, the first error's text, the FMU-state handle list), the
 * lifecycle states of both standards as bits (a function's mask is the states it is allowed
 * in, as in the Modelica Association's Reference FMUs) and rt_allowed, logging that never
 * passes our text to the importer's logger as a format ('%'-safe), the registry of live
 * instances, the RFC 3986 / RFC 8089 decoding of the resource location, the bookkeeping of
 * FMU-state handles (a handle is recognised without reading through it, reused, freed with
 * its instance) and numbers as Python's repr writes them.
 */
#ifndef PDO_RUNTIME_H
#define PDO_RUNTIME_H

#include <stddef.h>

/* statuses: the same numbers in FMI 2.0 (fmi2Status) and FMI 3.0 (fmi3Status) */
enum { RT_OK = 0, RT_WARNING = 1, RT_DISCARD = 2, RT_ERROR = 3, RT_FATAL = 4 };

/* ------------------------------------------------------------ lifecycle states */
/* FMI 2.0 §4.2.4 and FMI 3.0 §4.2 (co-simulation). FMI 3.0's Step Mode is the bit of FMI
 * 2.0's StepComplete and its StepDiscarded that of StepFailed; each standard names them in
 * its RtApi. */
enum {
    StartAndEnd = 1 << 0,
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete = 1 << 3,        /* FMI 3.0: StepMode */
    StepInProgress = 1 << 4,
    StepFailed = 1 << 5,          /* FMI 3.0: StepDiscarded */
    StepCanceled = 1 << 6,
    Terminated = 1 << 7,
    Error = 1 << 8,
    Fatal = 1 << 9,
    EventMode = 1 << 10,          /* FMI 3.0 only */
    ConfigurationMode = 1 << 11   /* FMI 3.0 only */
};
#define RT_N_STATES 12

/* what differs between the standards in the runtime's messages */
typedef struct {
    const char *const *state_names;  /* RT_N_STATES names, by bit */
    const char *hint_not_initialised; /* after "doStep refused: the instance is not initialised" */
    const char *hint_terminated;      /* what is allowed after Terminate */
    const char *hint_step_failed;     /* what is allowed after a discarded step */
    const char *not_ours;             /* the text of a foreign FMU-state handle */
    const char *get_state;            /* the name of GetFMUState */
    const char *state_arg;            /* the name of its FMU-state argument */
} RtApi;

/* ------------------------------------------------------------ FMU-state handles */
/* One FMU state given out by an instance: `bytes` (8-byte aligned) belong to the backend
 * (the native glue's serialised state, the Python glue's object reference). */
typedef struct RtBox {
    struct RtBox *next;
    unsigned char bytes[];
} RtBox;

/* ------------------------------------------------------------ the instance core */
struct RtInstance;
/* passes one message to the importer's logger (of its standard's signature) */
typedef void (*RtEmit)(const struct RtInstance *rt, int status, const char *category,
                       const char *text);

typedef struct RtInstance {
    RtEmit emit;        /* NULL: no logger */
    void *env;          /* the importer's environment pointer for its logger */
    void (*logger)(void); /* the importer's logger (cast back by emit) */
    const RtApi *api;
    char *name;         /* the instance name (a copy) */
    char *resources;    /* the decoded path of the resource location, NULL if none */
    int logging;        /* OK messages reach the importer only when on */
    int state;          /* one of the states above */
    double time;        /* start time + the sizes of the successful steps */
    char failure[512];  /* the first error's message ("" if none); never serialised */
    RtBox *boxes;       /* the FMU states of this instance (freed with it) */
    int in_logger;      /* > 0 while the importer's logger runs for this instance */
} RtInstance;

/* The live instances of this binary (each FMU's .so has its own): instantiate registers an
 * instance before handing it out, FreeInstance unregisters it before freeing it, and every
 * function taking an instance first asks rt_live. An unknown instance (NULL, freed, another
 * FMU's or garbage) is answered Error without being read -- and without a log line: there
 * are no callbacks to log through (the last known logger is not used). rt_live reads without
 * a lock (atomic loads of slots that are never freed); rt_register and rt_unregister take a
 * lock (pthread_mutex_lock/unlock: in libc at GLIBC_2.2.5; Windows: an SRW lock of KERNEL32).
 * rt_register: 0, or -1 when out of memory; rt_unregister: 1 if comp was live (exactly one of
 * two concurrent calls gets 1), else 0. */
int rt_register(const void *comp);
int rt_unregister(const void *comp);
int rt_live(const void *comp);

const char *rt_state_name(const RtInstance *rt, int state);

/* Log to the importer: the text is formatted here and passed to the logger as a plain
 * message (FMI 2.0: as ("%s", text)), so a '%' in it (a path, a Python message) is never
 * read as a format. Messages of status Discard and above always reach the importer, OK
 * and Warning ones when logging is on. */
void rt_log(RtInstance *rt, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* the same with the category given (e.g. the one a Python slave chose); NULL: from status */
void rt_log_text(RtInstance *rt, int status, const char *category, const char *text);
/* the category of a status (logStatusError, ...; logAll for OK) */
const char *rt_category(int status);

/* log an error, move to Error (keeping the first error's text) and answer RT_ERROR */
int rt_fail(RtInstance *rt, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* is `function` allowed in the instance's state (mask)? If not: an error logged naming the
 * function, the state and the allowed states (with a hint), the instance moves to Error */
int rt_allowed(RtInstance *rt, const char *function, int mask);

/* FreeInstance of every backend and standard (`function` its name): the instance leaves the
 * registry (once) and the backend frees it -- in every lifecycle state (FMI 2.0 §4.2.4, FMI
 * 3.0 §4.2: FreeInstance is the way out of each; a state the state machine does not know,
 * however reached, must not leak the instance). The one refusal: a call from inside the
 * instance's own logger callback (rt->in_logger), with a log line: the call that is logging
 * would go on with a freed instance. */
#define RT_FREE_INSTANCE_AS(Type, comp, free_fn, function) \
    do { \
        Type *c_ = (Type *)(comp); \
        if (!rt_live(c_)) return; \
        if (c_->rt.in_logger) { \
            rt_log(&c_->rt, RT_ERROR, "%s is not allowed from inside the instance's own " \
                   "logger callback: the instance is not freed (free it after the callback " \
                   "has returned)", function); \
            return; \
        } \
        if (rt_unregister(c_)) free_fn(c_); \
    } while (0)

#define RT_NOT_NULL(p, function, what) \
    if (!(p)) return rt_fail(&c->rt, "%s: %s = NULL is invalid: allowed a valid pointer", \
                             function, what)

/* The resource location as a local path (RFC 3986, RFC 8089): file:/p, file:///p and
 * file://localhost/p, percent-decoded. NULL or "" is no location (*path = NULL). Returns
 * NULL, or why the URI is refused (in why). */
const char *rt_decode_resource_uri(const char *uri, char **path, char *why, size_t n);

/* a copy of the instance name (NULL: out of memory) */
char *rt_strdup(const char *text);

/* frees what instantiate allocated (name, resources) and the boxes' memory (a backend
 * releases what its boxes hold first) */
void rt_release(RtInstance *rt);

/* FMU-state handles: a new box of `size` bytes in the instance's list (NULL: out of memory),
 * the box of the instance at `handle` (found without reading through it; NULL if foreign or
 * freed), and unlink + free */
RtBox *rt_box_new(RtInstance *rt, size_t size);
RtBox *rt_box_find(const RtInstance *rt, const void *handle);
void rt_box_drop(RtInstance *rt, RtBox *box);

/* a double as Python's repr writes it (0.0, 1e-05, nan): messages read the same on both
 * backends */
const char *pdo_repr(char *buf, size_t n, double v);
#define PDO_REPR(v) pdo_repr((char[40]){0}, 40, (v))

#endif
