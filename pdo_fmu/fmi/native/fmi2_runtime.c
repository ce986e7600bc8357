/*
 * pdo-fmu C runtime, the FMI 2.0 part (fmi2_runtime.h): state names, fmi2Instantiate checks,
 * the importer's logger, status queries, fmi2SetDebugLogging and fmi2CancelStep.
 * docs/design.md §2 (interface and error policy), §3 (calling sequence).
 */
#define _POSIX_C_SOURCE 200809L /* opendir */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>

#include "fmi2_runtime.h"

/* the numbers of the statuses are those of runtime.h */
typedef char rt_same_status[(int)fmi2OK == RT_OK && (int)fmi2Warning == RT_WARNING
                            && (int)fmi2Discard == RT_DISCARD && (int)fmi2Error == RT_ERROR
                            && (int)fmi2Fatal == RT_FATAL ? 1 : -1];

static const char *const STATE_NAMES[RT_N_STATES] = {
    "StartAndEnd", "Instantiated", "InitializationMode", "StepComplete", "StepInProgress",
    "StepFailed", "StepCanceled", "Terminated", "Error", "Fatal", "EventMode",
    "ConfigurationMode"};

const RtApi RT_API2 = {
    STATE_NAMES,
    "call fmi2EnterInitializationMode and fmi2ExitInitializationMode first",
    "allowed only fmi2Reset, the getters and fmi2FreeInstance",
    "allowed fmi2SetFMUstate, fmi2Terminate or fmi2Reset",
    RT_NOT_OURS,
    "fmi2GetFMUstate",
    "FMUstate"};

/* the importer's fmi2CallbackLogger, our text as the argument of "%s" */
static void emit2(const RtInstance *rt, int status, const char *category, const char *text) {
    ((fmi2CallbackLogger)rt->logger)(rt->env, rt->name ? rt->name : "", (fmi2Status)status,
                                     category, "%s", text);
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
    rt->name = rt_strdup(name);
    if (!rt->name) {
        free(resources);
        cb->logger(cb->componentEnvironment, shown, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        return -1;
    }
    rt->resources = resources;
    rt->emit = emit2;
    rt->env = cb->componentEnvironment;
    rt->logger = (void (*)(void))cb->logger;
    rt->api = &RT_API2;
    rt->logging = logging != fmi2False;
    rt->state = Instantiated;
    return 0;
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
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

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
