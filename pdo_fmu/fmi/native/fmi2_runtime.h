/*
 * pdo-fmu shared C runtime: the model- and backend-independent part of an FMI 2.0
 * co-simulation FMU (docs/design.md §2, §3). Used by both backends:
 *  - fmi2_glue.c   the native models (model.h, config.h);
 *  - fmi2_python.c the pythonfmu slaves (embedding glue replacing pythonfmu's export binary).
 *
 * One place for: the instance core (callbacks, name, decoded resources, logging flag,
 * lifecycle state, time, the first error's text, the FMU-state handle list), the FMI 2.0
 * state machine (the MASK_fmi2XXX of the states the standard allows each function in, as in
 * the Modelica Association's Reference FMUs, and rt_allowed), logging that never passes our
 * text to the importer's printf-like logger as a format ('%'-safe), the NULL/GUID/type
 * checks of fmi2Instantiate, the RFC 3986 / RFC 8089 decoding of fmi2ResourceLocation, the
 * status queries (FMI 2.0 §4.2.3) and the bookkeeping of FMU-state handles (a handle is
 * recognised without reading through it, reused, freed with its instance).
 */
#ifndef PDO_FMI2_RUNTIME_H
#define PDO_FMI2_RUNTIME_H

#include <stddef.h>

#include "fmi2Functions.h"

/* ------------------------------------------------------------ states (FMI 2.0 §4.2.4) */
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
#define RT_N_STATES 10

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

/* ------------------------------------------------------------ FMU-state handles */
/* One FMU state given out by an instance: `bytes` (8-byte aligned) belong to the backend
 * (the native glue's serialised state, the Python glue's object reference). */
typedef struct RtBox {
    struct RtBox *next;
    unsigned char bytes[];
} RtBox;

/* ------------------------------------------------------------ the instance core */
typedef struct {
    fmi2CallbackFunctions cb;
    char *name;         /* the instance name (a copy) */
    char *resources;    /* the decoded path of fmi2ResourceLocation, NULL if none */
    int logging;        /* fmi2OK messages reach the importer only when on */
    int state;          /* one of the states above */
    double time;        /* start time + the sizes of the successful steps */
    char failure[512];  /* the first error's message ("" if none); never serialised */
    RtBox *boxes;       /* the FMU states of this instance (freed with it) */
    int in_logger;      /* > 0 while the importer's logger runs for this instance */
} RtInstance;

/* The live instances of this binary (each FMU's .so has its own): fmi2Instantiate registers
 * an instance before handing it out, fmi2FreeInstance unregisters it before freeing it, and
 * every fmi2* function taking a component first asks rt_live. An unknown component (NULL,
 * freed, another FMU's or garbage) is answered fmi2Error without being read -- and without a
 * log line: there are no callbacks to log through (the last known logger is not used).
 * rt_live reads without a lock (atomic loads of slots that are never freed); rt_register and
 * rt_unregister take a mutex (pthread_mutex_lock/unlock: in libc at GLIBC_2.2.5).
 * rt_register: 0, or -1 when out of memory; rt_unregister: 1 if comp was live (exactly one
 * of two concurrent calls gets 1), else 0. */
int rt_register(const void *comp);
int rt_unregister(const void *comp);
int rt_live(const void *comp);

/* a backend's instance starts with `RtInstance rt`: these work on it */
#define RT_CHECK(Type, comp, function) \
    Type *c = (Type *)(comp); \
    if (!rt_live(c)) return fmi2Error; \
    if (!rt_allowed(&c->rt, #function, MASK_##function)) return fmi2Error

/* fmi2FreeInstance of both backends: the instance leaves the registry (once) and the backend
 * frees it. A call from inside the instance's own logger callback (rt->in_logger) is refused
 * with a log line: the call that is logging would go on with a freed instance. */
#define RT_FREE_INSTANCE(Type, comp, free_fn) \
    do { \
        Type *c_ = (Type *)(comp); \
        if (!rt_live(c_)) return; \
        if (c_->rt.in_logger) { \
            rt_log(&c_->rt, fmi2Error, "fmi2FreeInstance is not allowed from inside the " \
                   "instance's own logger callback: the instance is not freed (free it after " \
                   "the callback has returned)"); \
            return; \
        } \
        if (!rt_allowed(&c_->rt, "fmi2FreeInstance", MASK_fmi2FreeInstance)) return; \
        if (rt_unregister(c_)) free_fn(c_); \
    } while (0)

#define RT_NOT_NULL(p, function, what) \
    if (!(p)) return rt_fail(&c->rt, "%s: %s = NULL is invalid: allowed a valid pointer", \
                             function, what)

const char *rt_state_name(int state);

/* Log to the importer: the text is formatted here and passed as ("%s", text), so a '%' in it
 * (a path, a Python message) is never read as a format. Messages of status fmi2Discard and
 * above always reach the importer, fmi2OK and fmi2Warning ones when logging is on. */
void rt_log(RtInstance *rt, fmi2Status status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* the same with the category given (e.g. the one a Python slave chose); NULL: from status */
void rt_log_text(RtInstance *rt, fmi2Status status, const char *category, const char *text);

/* log an error, move to Error (keeping the first error's text) and answer fmi2Error */
fmi2Status rt_fail(RtInstance *rt, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* is `function` allowed in the instance's state (mask)? If not: fmi2Error logged naming the
 * function, the state and the allowed states (with a hint), the instance moves to Error */
int rt_allowed(RtInstance *rt, const char *function, int mask);

/* fmi2ResourceLocation as a local path (RFC 3986, RFC 8089): file:/p, file:///p and
 * file://localhost/p, percent-decoded. NULL or "" is no location (*path = NULL). Returns
 * NULL, or why the URI is refused (in why). */
const char *rt_decode_resource_uri(const char *uri, char **path, char *why, size_t n);

/* The checks of fmi2Instantiate, each refusal logged through cb->logger naming the argument:
 * callbacks and logger, a non-empty name, fmuType fmi2CoSimulation, guid == expected_guid,
 * the resource URI (decoded; with need_resources a location is required and must be an
 * existing folder). Fills *rt (state Instantiated, time 0) and returns 0, or returns -1 with
 * nothing allocated. */
int rt_instantiate(RtInstance *rt, fmi2String name, fmi2Type type, fmi2String guid,
                   const char *expected_guid, fmi2String resource_location, int need_resources,
                   const fmi2CallbackFunctions *cb, fmi2Boolean logging);
/* frees what rt_instantiate allocated (name, resources) and the boxes' memory (a backend
 * releases what its boxes hold first) */
void rt_release(RtInstance *rt);

/* FMU-state handles: a new box of `size` bytes in the instance's list (NULL: out of memory),
 * the box of the instance at `handle` (found without reading through it; NULL if foreign or
 * freed), and unlink + free */
RtBox *rt_box_new(RtInstance *rt, size_t size);
RtBox *rt_box_find(const RtInstance *rt, const void *handle);
void rt_box_drop(RtInstance *rt, RtBox *box);
#define RT_NOT_OURS "is not an FMU state of this instance: allowed a state from its " \
                    "fmi2GetFMUstate or fmi2DeSerializeFMUstate, not yet freed"

/* The status queries (FMI 2.0 §4.2.3; the state machine checked here): doStep is
 * synchronous (fmi2DoStepStatus fmi2OK), fmi2LastSuccessfulTime = rt->time, fmi2Terminated
 * true after a refused step or fmi2Terminate; an undefined kind: fmi2Discard and a log line,
 * the instance stays usable */
fmi2Status rt_get_status(RtInstance *rt, fmi2StatusKind s, fmi2Status *v);
fmi2Status rt_get_real_status(RtInstance *rt, fmi2StatusKind s, fmi2Real *v);
fmi2Status rt_get_integer_status(RtInstance *rt, fmi2StatusKind s, fmi2Integer *v);
fmi2Status rt_get_boolean_status(RtInstance *rt, fmi2StatusKind s, fmi2Boolean *v);
fmi2Status rt_get_string_status(RtInstance *rt, fmi2StatusKind s, fmi2String *v);

/* a double as Python's repr writes it (0.0, 1e-05, nan): messages read the same on both
 * backends */
const char *pdo_repr(char *buf, size_t n, double v);
#define PDO_REPR(v) pdo_repr((char[40]){0}, 40, (v))

#endif
