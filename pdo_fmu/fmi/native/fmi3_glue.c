/*
 * pdo-fmu native runtime: the generic FMI 3.0 co-simulation glue (no model code; the model
 * contract is model.h, the model's constants and descriptors are in its generated config.h,
 * whose VARIABLES3 lists the FMI 3.0 variables: time, one per row of the interface table --
 * an array is one variable over the scalars of VARIABLES --, the structural parameter
 * n_modes and, in a clocked build, the input clock). docs/design.md §2, §3 and §6 (FMI 3.0).
 *
 * The FMI 3.0 API on the glue common to both standards (native_glue.h: parameters, inputs,
 * steps, FMU states; the same checks and messages as FMI 2.0) and the version-independent
 * runtime (runtime.h: instance core, state machine, logging, live registry, state handles).
 * Every fmi3* function of fmi3Functions.h is defined and exported (an importer such as fmpy
 * resolves all of them); those this FMU does not provide (Model Exchange, Scheduled
 * Execution, derivatives, dependencies, other types' variables) answer fmi3Error with a log
 * line naming what is allowed. A function called in a state the standard does not allow it
 * in is refused the same way (the masks below, as in the Reference FMUs' fmi3Functions.c);
 * any fmi3Error moves the instance to Error (then only the getters, fmi3SetFMUState,
 * fmi3Reset and fmi3FreeInstance).
 *
 * Plain build (CLOCKED 0): Step Mode with the semantics of the FMI 2.0 FMUs. Clocked build
 * (CLOCKED 1): the input clock (VR3_CLOCK) is activated by fmi3SetClock in Event Mode; the
 * tick (model_tick: the controller samples and emits J_n, the beam takes the kick) is
 * evaluated on a copy of the model when a variable is read in Event Mode and committed by
 * fmi3UpdateDiscreteStates, which deactivates the clock -- so an importer may read the
 * clocked outputs before or after the update (FMI 3.0 §2.2.8). A clocked FMU needs an
 * importer that uses Event Mode (eventModeUsed = true, else instantiation is refused).
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "native_glue.h"

#if FMI_MAJOR != 3
#error "fmi3_glue.c needs the config.h of an FMI 3.0 build (FMI_MAJOR 3)"
#endif

/* the numbers of the statuses are those of runtime.h */
typedef char rt_same_status[(int)fmi3OK == RT_OK && (int)fmi3Warning == RT_WARNING
                            && (int)fmi3Discard == RT_DISCARD && (int)fmi3Error == RT_ERROR
                            && (int)fmi3Fatal == RT_FATAL ? 1 : -1];

#define StepMode StepComplete
#define StepDiscarded StepFailed

static const char *const STATE_NAMES[RT_N_STATES] = {
    "StartAndEnd", "Instantiated", "InitializationMode", "StepMode", "StepInProgress",
    "StepDiscarded", "StepCanceled", "Terminated", "Error", "Fatal", "EventMode",
    "ConfigurationMode"};

#define NOT_OURS "is not an FMU state of this instance: allowed a state from its " \
                 "fmi3GetFMUState or fmi3DeserializeFMUState, not yet freed"

static const RtApi API3 = {
    STATE_NAMES,
    "call fmi3EnterInitializationMode and fmi3ExitInitializationMode first",
    "allowed only fmi3Reset, the getters and fmi3FreeInstance",
    "allowed fmi3SetFMUState, fmi3Terminate or fmi3Reset",
    NOT_OURS,
    "fmi3GetFMUState",
    "FMUState"};

/* ---------------------------------------------------------------- state masks (CS) */
#define LIVE (Instantiated | InitializationMode | EventMode | StepMode | StepDiscarded \
              | Terminated | Error | ConfigurationMode)
#define MASK_fmi3SetDebugLogging LIVE
#define MASK_fmi3Reset LIVE
#define MASK_fmi3EnterInitializationMode Instantiated
#define MASK_fmi3ExitInitializationMode InitializationMode
#define MASK_fmi3EnterConfigurationMode Instantiated
#define MASK_fmi3ExitConfigurationMode ConfigurationMode
#define MASK_fmi3EnterEventMode StepMode
#define MASK_fmi3EnterStepMode EventMode
#define MASK_fmi3UpdateDiscreteStates EventMode
#define MASK_fmi3Terminate (EventMode | StepMode | StepDiscarded)
#define MASK_fmi3DoStep StepMode
#define MASK_GET (InitializationMode | EventMode | StepMode | StepDiscarded | Terminated | Error)
#define MASK_SET (Instantiated | InitializationMode | EventMode | StepMode | ConfigurationMode)
/* the structural parameter n_modes: also read and set before initialisation */
#define MASK_GET_STRUCTURAL (MASK_GET | Instantiated | ConfigurationMode)
#define MASK_SET_STRUCTURAL (Instantiated | ConfigurationMode)
#define MASK_CLOCK EventMode
#define MASK_INTERVAL (InitializationMode | EventMode | StepMode)
#define MASK_STATE (Instantiated | InitializationMode | EventMode | StepMode | StepDiscarded \
                    | Terminated | Error)
/* the states an FMU state records are those fmi3GetFMUState is allowed in */
typedef char ng_snapshot_states[NG_SNAPSHOT_STATES == MASK_STATE ? 1 : -1];
/* what an unknown instance's call is answered with: nothing is read (runtime.h) */
#define CHECK_MASK(function, mask) \
    Instance *c = (Instance *)(instance); \
    if (!rt_live(c)) return fmi3Error; \
    if (!rt_allowed(&c->rt, function, mask)) return fmi3Error
#define CHECK(function) CHECK_MASK(#function, MASK_##function)
#define fail(c, ...) rt_fail(&(c)->rt, __VA_ARGS__)
#define NOT_NULL(p, function, what) RT_NOT_NULL(p, function, what)

/* ---------------------------------------------------------------- the instance */
static void emit3(const RtInstance *rt, int status, const char *category, const char *text) {
    ((fmi3LogMessageCallback)rt->logger)(rt->env, (fmi3Status)status, category, text);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

/* refusals at instantiation go straight to the importer's logger (there is no instance) */
static void refuse(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *text) {
    if (log) log(env, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequired,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate = false: never called */
    char text[1024];
    if (!name || !name[0]) {
        snprintf(text, sizeof text, "fmi3InstantiateCoSimulation refused: instanceName = %s is "
                 "invalid: allowed a non-empty name", name ? "\"\"" : "NULL");
        refuse(env, logMessage, text);
        return NULL;
    }
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        snprintf(text, sizeof text, "fmi3InstantiateCoSimulation refused: instantiationToken = "
                 "%.200s is invalid: allowed %s (the token of this FMU's modelDescription.xml)",
                 !token ? "NULL" : token[0] ? token : "\"\"", MODEL_GUID);
        refuse(env, logMessage, text);
        return NULL;
    }
    if (nRequired > 0) {
        snprintf(text, sizeof text, "fmi3InstantiateCoSimulation refused: "
                 "nRequiredIntermediateVariables = %zu is invalid: allowed 0 "
                 "(providesIntermediateUpdate = false)", nRequired);
        refuse(env, logMessage, text);
        return NULL;
    }
#if !CLOCKED
    /* FMI 3.0: eventModeUsed may be true only if hasEventMode is (here false) */
    if (eventModeUsed) {
        snprintf(text, sizeof text, "fmi3InstantiateCoSimulation refused: eventModeUsed = true "
                 "is invalid for the plain %s (hasEventMode = false): allowed false (for Event "
                 "Mode and clocks use the FMU built with --clocks)", MODEL_NAME);
        refuse(env, logMessage, text);
        return NULL;
    }
#else
    if (!eventModeUsed) {
        snprintf(text, sizeof text, "fmi3InstantiateCoSimulation refused: eventModeUsed = false "
                 "is invalid for the clocked %s: allowed true (its sampling instants are clock "
                 "ticks in Event Mode; for an importer without Event Mode use the FMU built "
                 "without --clocks)", MODEL_NAME);
        refuse(env, logMessage, text);
        return NULL;
    }
#endif
    RtInstance rt;
    memset(&rt, 0, sizeof rt);
    rt.api = &API3;
    rt.name = rt_strdup(name);
    /* FMI 3.0 passes a path (with a trailing separator), not a URI; kept for messages */
    rt.resources = resourcePath && resourcePath[0] ? rt_strdup(resourcePath) : NULL;
    if (!rt.name || (resourcePath && resourcePath[0] && !rt.resources)) {
        rt_release(&rt);
        refuse(env, logMessage, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    if (logMessage) {
        rt.emit = emit3;
        rt.env = env;
        rt.logger = (void (*)(void))logMessage;
    }
    rt.logging = loggingOn != fmi3False;
    Instance *c = ng_new(&rt); /* registered: every later call checks the registry (rt_live) */
    if (!c) {
        refuse(env, logMessage, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    c->event_mode_used = eventModeUsed != fmi3False;
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage) {
    (void)name; (void)token; (void)res; (void)visible; (void)loggingOn;
    refuse(env, logMessage, "fmi3InstantiateModelExchange is invalid: allowed "
           "fmi3InstantiateCoSimulation (this FMU is Co-Simulation only)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)res; (void)visible; (void)loggingOn; (void)clockUpdate;
    (void)lock; (void)unlock;
    refuse(env, logMessage, "fmi3InstantiateScheduledExecution is invalid: allowed "
           "fmi3InstantiateCoSimulation (this FMU is Co-Simulation only)");
    return NULL;
}

/* a second fmi3FreeInstance, or any call after it, is refused by the registry (rt_live) */
void fmi3FreeInstance(fmi3Instance instance) {
    RT_FREE_INSTANCE_AS(Instance, instance, ng_free, "fmi3FreeInstance");
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    CHECK(fmi3SetDebugLogging);
    if (n > 0 && !categories)
        return fail(c, "fmi3SetDebugLogging: categories[] = NULL is invalid: allowed a valid "
                    "pointer");
    c->rt.logging = on != fmi3False; /* every category: the messages are few */
    rt_log(&c->rt, RT_OK, "fmi3SetDebugLogging: logging on for instance %s (resources at %s)",
           c->rt.name, c->rt.resources ? c->rt.resources : "none: resourcePath was NULL or empty");
    return fmi3OK;
}

/* ---------------------------------------------------------------- lifecycle */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK(fmi3EnterInitializationMode);
    if (!isfinite(startTime))
        return fail(c, "fmi3EnterInitializationMode: startTime = %s is invalid: allowed a finite "
                    "real number", NUM(startTime));
    c->rt.time = startTime;
    c->rt.state = InitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK(fmi3ExitInitializationMode);
    int st = ng_exit_initialization(c, "fmi3ExitInitializationMode");
    /* with Event Mode the FMU is in Event Mode now (FMI 3.0 §4.1.2) */
    if (st == RT_OK && c->event_mode_used) c->rt.state = EventMode;
    return (fmi3Status)st;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK(fmi3EnterEventMode);
    if (!c->event_mode_used)
        return fail(c, "fmi3EnterEventMode is invalid: allowed only when instantiated with "
                    "eventModeUsed = true");
    c->rt.state = EventMode;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK(fmi3EnterStepMode);
#if CLOCKED
    /* a tick set but not committed would be lost (or applied at the next Event Mode) */
    if (c->core.clock)
        return fail(c, "fmi3EnterStepMode is refused: the clock %s is active and its tick at "
                    "t = %s is not committed: allowed after fmi3UpdateDiscreteStates (or "
                    "fmi3SetClock(%s, false))", VARIABLES3[VR3_CLOCK].name, NUM(c->rt.time),
                    VARIABLES3[VR3_CLOCK].name);
#endif
    c->rt.state = StepMode;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK(fmi3Terminate);
    c->rt.state = Terminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK(fmi3Reset);
    ng_defaults(c);
    return fmi3OK;
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    CHECK(fmi3EnterConfigurationMode);
    c->rt.state = ConfigurationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    CHECK(fmi3ExitConfigurationMode);
    c->rt.state = Instantiated;
    return fmi3OK;
}

/* ---------------------------------------------------------------- clocks */
#if CLOCKED
/* the tick of the active clock on a copy of the model (once per set of inputs) */
static int evaluate(Instance *c, const char *function) {
    if (!c->core.clock || c->evaluated) return RT_OK;
    char why[512];
    memcpy(c->ticked, c->model, MODEL_DATA_SIZE);
    if (model_tick(c->ticked, why, sizeof why) != 0)
        return fail(c, "%s: the tick of clock %s at t = %s is refused (the state is unchanged): "
                    "%s", function, VARIABLES3[VR3_CLOCK].name, NUM(c->rt.time), why);
    c->evaluated = 1;
    return RT_OK;
}
#endif

/* the model the getters read: in Event Mode with the clock active, its tick */
static const ModelData *view(Instance *c, const char *function, int *status) {
    *status = RT_OK;
#if CLOCKED
    if (c->rt.state == EventMode && c->core.clock) {
        *status = evaluate(c, function);
        return c->ticked;
    }
#else
    (void)function;
#endif
    return c->model;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock values[]) {
    CHECK_MASK("fmi3SetClock", MASK_CLOCK);
    if (n == 0) return fmi3OK;
    NOT_NULL(vr, "fmi3SetClock", "valueReferences[]");
    NOT_NULL(values, "fmi3SetClock", "values[]");
    for (size_t k = 0; k < n; k++) {
#if CLOCKED
        if (vr[k] == VR3_CLOCK) continue;
#endif
#if CLOCKED
        return fail(c, "value reference %u is invalid for fmi3SetClock: allowed %u (the input "
                    "clock %s)", vr[k], (unsigned)VR3_CLOCK, VARIABLES3[VR3_CLOCK].name);
#else
        return fail(c, "value reference %u is invalid for fmi3SetClock: allowed none (this FMU "
                    "has no clocks; build with --clocks for the clocked variant)", vr[k]);
#endif
    }
#if CLOCKED
    for (size_t k = 0; k < n; k++)
        if (values[k] != c->core.clock) {
            c->core.clock = values[k] != fmi3False;
            c->evaluated = 0;
        }
#endif
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Clock values[]) {
    (void)vr; (void)values;
    CHECK_MASK("fmi3GetClock", MASK_CLOCK);
    if (n == 0) return fmi3OK;
    return fail(c, "fmi3GetClock is invalid: allowed only for output clocks (this FMU has "
                "%s)", CLOCKED ? "one input clock, set with fmi3SetClock" : "no clocks");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined,
                                    fmi3Float64 *nextTime) {
    CHECK(fmi3UpdateDiscreteStates);
    NOT_NULL(needUpdate, "fmi3UpdateDiscreteStates", "discreteStatesNeedUpdate");
    NOT_NULL(terminate, "fmi3UpdateDiscreteStates", "terminateSimulation");
    NOT_NULL(nominalsChanged, "fmi3UpdateDiscreteStates", "nominalsOfContinuousStatesChanged");
    NOT_NULL(valuesChanged, "fmi3UpdateDiscreteStates", "valuesOfContinuousStatesChanged");
    NOT_NULL(nextDefined, "fmi3UpdateDiscreteStates", "nextEventTimeDefined");
    NOT_NULL(nextTime, "fmi3UpdateDiscreteStates", "nextEventTime");
    *needUpdate = *terminate = *nominalsChanged = *valuesChanged = fmi3False;
    /* the ticks are the importer's (input clocks): no time events of the FMU's own */
    *nextDefined = fmi3False;
    *nextTime = 0.0;
#if CLOCKED
    if (c->core.clock) {
        int st = evaluate(c, "fmi3UpdateDiscreteStates");
        if (st != RT_OK) return (fmi3Status)st;
        ModelData *m = c->model; /* the tick committed */
        c->model = c->ticked;
        c->ticked = m;
        c->core.clock = 0;
        c->evaluated = 0;
        *valuesChanged = fmi3True;
    }
#endif
    return fmi3OK;
}

static fmi3Status interval(Instance *c, const char *function, const fmi3ValueReference vr[],
                           size_t n, fmi3Float64 out[], fmi3IntervalQualifier q[], int shift) {
    if (n == 0) return fmi3OK;
    NOT_NULL(vr, function, "valueReferences[]");
    NOT_NULL(out, function, shift ? "shifts[]" : "intervals[]");
    if (!shift) NOT_NULL(q, function, "qualifiers[]");
    for (size_t k = 0; k < n; k++) {
#if CLOCKED && CLOCK_FIXED_INTERVAL
        if (vr[k] == VR3_CLOCK) {
            /* a time-based periodic clock of fixed interval Ts, ticks at t = n Ts (shift 0) */
            out[k] = shift ? 0.0 : model_clock_interval(c->model);
            if (!shift) q[k] = fmi3IntervalChanged;
            continue;
        }
#endif
#if CLOCKED && CLOCK_FIXED_INTERVAL
        return fail(c, "value reference %u is invalid for %s: allowed %u (the clock %s, whose "
                    "interval is the parameter Ts)", vr[k], function, (unsigned)VR3_CLOCK,
                    VARIABLES3[VR3_CLOCK].name);
#elif CLOCKED
        return fail(c, "value reference %u is invalid for %s: allowed none (the clock %s is "
                    "triggered: it has no interval)", vr[k], function, VARIABLES3[VR3_CLOCK].name);
#else
        return fail(c, "value reference %u is invalid for %s: allowed none (this FMU has no "
                    "clocks)", vr[k], function);
#endif
    }
    return fmi3OK;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t n, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    CHECK_MASK("fmi3GetIntervalDecimal", MASK_INTERVAL);
    /* the interval is a derived value (Ts): it follows a Ts set in Initialization Mode */
    if (n > 0 && ng_follow_parameters(c, "fmi3GetIntervalDecimal") != RT_OK) return fmi3Error;
    return interval(c, "fmi3GetIntervalDecimal", vr, n, intervals, qualifiers, 0);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 shifts[]) {
    CHECK_MASK("fmi3GetShiftDecimal", MASK_INTERVAL);
    return interval(c, "fmi3GetShiftDecimal", vr, n, shifts, NULL, 1);
}

/* ---------------------------------------------------------------- get and set */
static const Variable3Desc *variable3(fmi3ValueReference vr) {
    return vr < N_VARIABLES3 ? &VARIABLES3[vr] : NULL;
}

static const char *type3(const Variable3Desc *v) {
    switch (v->kind) {
    case KIND3_TIME: return "Float64";
    case KIND3_STRUCTURAL: return "UInt64";
    case KIND3_CLOCK: return "Clock";
    default: return VARIABLES[v->first].type == TYPE_REAL ? "Float64" : "Int32";
    }
}

/* "a Float64", "an Int32" */
static const char *article(const char *type) {
    return strchr("AEIOUaeiou", type[0]) ? "an" : "a";
}

/* the FMI 3.0 variable at vr if it is of `type` (else a refusal naming what it is) */
static const Variable3Desc *typed(Instance *c, const char *function, fmi3ValueReference vr,
                                  const char *type) {
    const Variable3Desc *v = variable3(vr);
    if (!v) {
        fail(c, "value reference %u is invalid for %s: allowed 0 ... %d (%s %s variable)", vr,
             function, N_VARIABLES3 - 1, article(type), type);
        return NULL;
    }
    if (strcmp(type3(v), type) != 0) {
        fail(c, "value reference %u (%s) is invalid for %s: allowed %s %s variable (%s is %s)",
             vr, v->name, function, article(type), type, v->name, type3(v));
        return NULL;
    }
    return v;
}

/* the number of values the variables vr[] hold, or (size_t)-1 after a refusal */
static size_t values_of(Instance *c, const char *function, const fmi3ValueReference vr[],
                        size_t n, const char *type, size_t n_values) {
    size_t total = 0;
    for (size_t k = 0; k < n; k++) {
        const Variable3Desc *v = typed(c, function, vr[k], type);
        if (!v) return (size_t)-1;
        total += v->count;
    }
    if (total != n_values) {
        fail(c, "%s: nValues = %zu is invalid: allowed %zu (the sizes of the %zu variables "
             "given, arrays element by element)", function, n_values, total, n);
        return (size_t)-1;
    }
    return total;
}

#define GET_PROLOGUE(function, type) \
    if (nvr == 0 && nValues == 0) return fmi3OK; \
    NOT_NULL(vr, function, "valueReferences[]"); \
    NOT_NULL(values, function, "values[]"); \
    if (values_of(c, function, vr, nvr, type, nValues) == (size_t)-1) return fmi3Error

/* before a getter reads the model (view): values of the model follow the parameters set
 * before initialisation (ng_follow_parameters); a parameter itself is read as set */
static int model_values_read(Instance *c, const char *function, const fmi3ValueReference vr[],
                             size_t nvr) {
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        if (v->kind == KIND3_ELEMENTS && VARIABLES[v->first].parameter < 0)
            return ng_follow_parameters(c, function);
    }
    return RT_OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    CHECK_MASK("fmi3GetFloat64", MASK_GET);
    GET_PROLOGUE("fmi3GetFloat64", "Float64");
    if (model_values_read(c, "fmi3GetFloat64", vr, nvr) != RT_OK) return fmi3Error;
    int st;
    const ModelData *m = view(c, "fmi3GetFloat64", &st);
    if (st != RT_OK) return (fmi3Status)st;
    size_t at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        if (v->kind == KIND3_TIME) { values[at++] = c->rt.time; continue; }
        for (unsigned e = 0; e < v->count; e++)
            if (ng_read_real(c, m, v->first + e, &values[at++]) != 0)
                return fail(c, "fmi3GetFloat64: %s cannot be read", VARIABLES[v->first + e].name);
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    CHECK_MASK("fmi3GetInt32", MASK_GET);
    GET_PROLOGUE("fmi3GetInt32", "Int32");
    if (model_values_read(c, "fmi3GetInt32", vr, nvr) != RT_OK) return fmi3Error;
    int st;
    const ModelData *m = view(c, "fmi3GetInt32", &st);
    if (st != RT_OK) return (fmi3Status)st;
    size_t at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        for (unsigned e = 0; e < v->count; e++) {
            int x;
            if (ng_read_integer(c, m, v->first + e, &x) != 0)
                return fail(c, "fmi3GetInt32: %s cannot be read", VARIABLES[v->first + e].name);
            values[at++] = x;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3UInt64 values[], size_t nValues) {
    CHECK_MASK("fmi3GetUInt64", MASK_GET_STRUCTURAL);
    GET_PROLOGUE("fmi3GetUInt64", "UInt64");
#ifdef N_MODES
    for (size_t k = 0; k < nvr; k++) values[k] = N_MODES; /* n_modes, the one UInt64 */
#endif
    return fmi3OK;
}

/* a set refused as a whole when the variable is not settable (in this state) */
static int settable3(Instance *c, const char *function, const Variable3Desc *v,
                     fmi3ValueReference vr) {
    if (v->kind == KIND3_ELEMENTS) {
        int causality = VARIABLES[v->first].causality;
        if (causality == CAUSALITY_PARAMETER || causality == CAUSALITY_INPUT) return 1;
    }
    fail(c, "value reference %u (%s) cannot be set with %s: allowed a parameter or input", vr,
         v->name, function);
    return 0;
}

/* Every value is checked before any is used: a refused set changes nothing. */
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    CHECK_MASK("fmi3SetFloat64", MASK_SET);
    GET_PROLOGUE("fmi3SetFloat64", "Float64");
    char why[512];
    size_t at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        if (!settable3(c, "fmi3SetFloat64", v, vr[k])) return fmi3Error;
        for (unsigned e = 0; e < v->count; e++)
            if (ng_check_real(c, &VARIABLES[v->first + e], values[at++], why, sizeof why))
                return fail(c, "%s", why);
    }
    at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        for (unsigned e = 0; e < v->count; e++) ng_write_real(c, v->first + e, values[at++]);
    }
    c->evaluated = 0; /* a tick is evaluated again with the new inputs */
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    CHECK_MASK("fmi3SetInt32", MASK_SET);
    GET_PROLOGUE("fmi3SetInt32", "Int32");
    char why[512];
    size_t at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        if (!settable3(c, "fmi3SetInt32", v, vr[k])) return fmi3Error;
        for (unsigned e = 0; e < v->count; e++)
            if (ng_check_integer(c, &VARIABLES[v->first + e], values[at++], why, sizeof why))
                return fail(c, "%s", why);
    }
    at = 0;
    for (size_t k = 0; k < nvr; k++) {
        const Variable3Desc *v = &VARIABLES3[vr[k]];
        for (unsigned e = 0; e < v->count; e++) ng_write_integer(c, v->first + e, values[at++]);
    }
    c->evaluated = 0;
    return fmi3OK;
}

/* n_modes is fixed when the FMU is built: only its own value is taken */
fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3UInt64 values[], size_t nValues) {
    CHECK_MASK("fmi3SetUInt64", MASK_SET_STRUCTURAL);
    GET_PROLOGUE("fmi3SetUInt64", "UInt64");
#ifdef N_MODES
    for (size_t k = 0; k < nvr; k++)
        if (values[k] != N_MODES)
            return fail(c, "n_modes = %llu is invalid: allowed %d (M is fixed when the FMU is "
                        "built: pdo-fmu build --modes %llu makes an FMU with M = %llu)",
                        (unsigned long long)values[k], N_MODES, (unsigned long long)values[k],
                        (unsigned long long)values[k]);
#endif
    return fmi3OK;
}

/* the types this FMU has no variable of: n = 0 is fine, anything else refused */
#ifdef N_MODES
#define TYPES_TEXT "Float64, Int32 and UInt64 (n_modes)"
#else
#define TYPES_TEXT "Float64 and Int32"
#endif
#define NO_VARIABLES(Function, Type, Name, Const) \
    fmi3Status Function(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                        Const Type values[], size_t nValues) { \
        (void)vr; (void)values; \
        CHECK_MASK(#Function, LIVE); \
        if (nvr == 0 && nValues == 0) return fmi3OK; \
        return fail(c, "%s is invalid: allowed none (this FMU has no %s variables; it has " \
                    TYPES_TEXT ")", #Function, Name); \
    }
NO_VARIABLES(fmi3GetFloat32, fmi3Float32, "Float32", )
NO_VARIABLES(fmi3GetInt8, fmi3Int8, "Int8", )
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, "UInt8", )
NO_VARIABLES(fmi3GetInt16, fmi3Int16, "Int16", )
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, "UInt16", )
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, "UInt32", )
NO_VARIABLES(fmi3GetInt64, fmi3Int64, "Int64", )
NO_VARIABLES(fmi3GetBoolean, fmi3Boolean, "Boolean", )
NO_VARIABLES(fmi3GetString, fmi3String, "String", )
NO_VARIABLES(fmi3SetFloat32, fmi3Float32, "Float32", const)
NO_VARIABLES(fmi3SetInt8, fmi3Int8, "Int8", const)
NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, "UInt8", const)
NO_VARIABLES(fmi3SetInt16, fmi3Int16, "Int16", const)
NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, "UInt16", const)
NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, "UInt32", const)
NO_VARIABLES(fmi3SetInt64, fmi3Int64, "Int64", const)
NO_VARIABLES(fmi3SetBoolean, fmi3Boolean, "Boolean", const)
NO_VARIABLES(fmi3SetString, fmi3String, "String", const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
    (void)vr; (void)sizes; (void)values;
    CHECK_MASK("fmi3GetBinary", LIVE);
    if (nvr == 0 && nValues == 0) return fmi3OK;
    return fail(c, "fmi3GetBinary is invalid: allowed none (this FMU has no Binary variables)");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)sizes; (void)values;
    CHECK_MASK("fmi3SetBinary", LIVE);
    if (nvr == 0 && nValues == 0) return fmi3OK;
    return fail(c, "fmi3SetBinary is invalid: allowed none (this FMU has no Binary variables)");
}

/* ---------------------------------------------------------------- step */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)t; (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(fmi3DoStep);
    NOT_NULL(eventHandlingNeeded, "fmi3DoStep", "eventHandlingNeeded");
    NOT_NULL(terminateSimulation, "fmi3DoStep", "terminateSimulation");
    NOT_NULL(earlyReturn, "fmi3DoStep", "earlyReturn");
    NOT_NULL(lastSuccessfulTime, "fmi3DoStep", "lastSuccessfulTime");
    int st = ng_do_step(c, "fmi3DoStep", h);
    /* the clock is an input clock: the importer knows its ticks, the FMU raises no event */
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    /* after a refused step the FMU cannot go on by itself: it asks the importer to end */
    *terminateSimulation = st == RT_OK ? fmi3False : fmi3True;
    *lastSuccessfulTime = c->rt.time;
    return (fmi3Status)st;
}

/* ---------------------------------------------------------------- FMU states */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    CHECK_MASK("fmi3GetFMUState", MASK_STATE);
    return (fmi3Status)ng_get_state(c, "fmi3GetFMUState", state);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    CHECK_MASK("fmi3SetFMUState", MASK_STATE);
    int st = ng_set_state(c, "fmi3SetFMUState", state);
    /* a state of an FMU with Event Mode used, restored into one without: Step Mode */
    if (st == RT_OK && c->rt.state == EventMode && !c->event_mode_used) {
        c->rt.state = StepMode;
        c->core.clock = 0;
    }
    return (fmi3Status)st;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    CHECK_MASK("fmi3FreeFMUState", MASK_STATE);
    return (fmi3Status)ng_free_state(c, "fmi3FreeFMUState", state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    CHECK_MASK("fmi3SerializedFMUStateSize", MASK_STATE);
    return (fmi3Status)ng_state_size(c, "fmi3SerializedFMUStateSize", state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size) {
    CHECK_MASK("fmi3SerializeFMUState", MASK_STATE);
    return (fmi3Status)ng_serialize(c, "fmi3SerializeFMUState", state, bytes, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    CHECK_MASK("fmi3DeserializeFMUState", MASK_STATE);
    return (fmi3Status)ng_deserialize(c, "fmi3DeserializeFMUState", bytes, size, state);
}

/* ---------------------------------------------------------------- not provided */
/* Each answers fmi3Error with a log line saying why (the capability flag or the interface
 * type that rules it out), on a live instance; an unknown one gets fmi3Error unread. */
#define NOT_PROVIDED(function, why) \
    do { \
        Instance *c = (Instance *)(instance); \
        if (!rt_live(c)) return fmi3Error; \
        return fail(c, "%s is invalid: allowed never (%s)", function, why); \
    } while (0)
#define ME_ONLY "a Model Exchange function; this FMU is Co-Simulation only"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr,
                                               size_t *n) {
    (void)vr; (void)n;
    NOT_PROVIDED("fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies = "
                 "false; the dependencies are in the modelDescription's ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t n) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)n;
    NOT_PROVIDED("fmi3GetVariableDependencies", "providesPerElementDependencies = false; the "
                 "dependencies are in the modelDescription's ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                        size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    NOT_PROVIDED("fmi3GetDirectionalDerivative", "providesDirectionalDerivatives = false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                    size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[],
                                    size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    NOT_PROVIDED("fmi3GetAdjointDerivative", "providesAdjointDerivatives = false");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    NOT_PROVIDED("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t n, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)qualifiers;
    NOT_PROVIDED("fmi3GetIntervalFraction", "the interval is a Float64 parameter (Ts): allowed "
                 "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3GetShiftFraction", "allowed fmi3GetShiftDecimal");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t n, const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    NOT_PROVIDED("fmi3SetIntervalDecimal", "no clock of this FMU is tunable, changing or "
                 "countdown: the sampling period is the parameter Ts");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t n, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetIntervalFraction", "no clock of this FMU is tunable, changing or "
                 "countdown: the sampling period is the parameter Ts");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NOT_PROVIDED("fmi3SetShiftDecimal", "the clock's shift is 0 (ticks at t = n Ts)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetShiftFraction", "the clock's shift is 0 (ticks at t = n Ts)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    NOT_PROVIDED("fmi3EvaluateDiscreteStates", "a Model Exchange / Scheduled Execution "
                 "function; this FMU is Co-Simulation only");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NOT_PROVIDED("fmi3EnterContinuousTimeMode", ME_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePrior,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePrior; (void)enterEventMode; (void)terminateSimulation;
    NOT_PROVIDED("fmi3CompletedIntegratorStep", ME_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NOT_PROVIDED("fmi3SetTime", ME_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED("fmi3SetContinuousStates", ME_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 d[], size_t n) {
    (void)d; (void)n;
    NOT_PROVIDED("fmi3GetContinuousStateDerivatives", ME_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t n) {
    (void)z; (void)n;
    NOT_PROVIDED("fmi3GetEventIndicators", ME_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED("fmi3GetContinuousStates", ME_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED("fmi3GetNominalsOfContinuousStates", ME_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)n;
    NOT_PROVIDED("fmi3GetNumberOfEventIndicators", ME_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)n;
    NOT_PROVIDED("fmi3GetNumberOfContinuousStates", ME_ONLY);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock,
                                      fmi3Float64 activationTime) {
    (void)clock; (void)activationTime;
    NOT_PROVIDED("fmi3ActivateModelPartition", "a Scheduled Execution function; this FMU is "
                 "Co-Simulation only");
}
