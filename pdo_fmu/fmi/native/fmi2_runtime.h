/*
 * pdo-fmu C runtime, the FMI 2.0 part (docs/design.md §2, §3), on the version-independent
 * runtime.h. Used by both FMI 2.0 backends:
 *  - fmi2_glue.c   the native models (native_glue.h, model.h, config.h);
 *  - fmi2_python.c the pythonfmu slaves (embedding glue replacing pythonfmu's export binary).
 *
 * One place for: the FMI 2.0 state machine (the MASK_fmi2XXX of the states the standard
 * allows each function in, as in the Modelica Association's Reference FMUs), the
 * NULL/GUID/type checks of fmi2Instantiate and the logger of fmi2CallbackFunctions, the
 * status queries (FMI 2.0 §4.2.3), fmi2SetDebugLogging and fmi2CancelStep.
 */
#ifndef PDO_FMI2_RUNTIME_H
#define PDO_FMI2_RUNTIME_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "runtime.h"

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

/* the FMI 2.0 names of the states and the hints of rt_allowed */
extern const RtApi RT_API2;

/* a backend's instance starts with `RtInstance rt`: these work on it */
#define RT_CHECK(Type, comp, function) \
    Type *c = (Type *)(comp); \
    if (!rt_live(c)) return fmi2Error; \
    if (!rt_allowed(&c->rt, #function, MASK_##function)) return fmi2Error

/* fmi2FreeInstance of both backends (runtime.h: RT_FREE_INSTANCE_AS, never refused by state) */
#define RT_FREE_INSTANCE(Type, comp, free_fn) \
    RT_FREE_INSTANCE_AS(Type, comp, free_fn, "fmi2FreeInstance")

/* The checks of fmi2Instantiate, each refusal logged through cb->logger naming the argument:
 * callbacks and logger, a non-empty name, fmuType fmi2CoSimulation, guid == expected_guid,
 * the resource URI (decoded; with need_resources a location is required and must be an
 * existing folder). Fills *rt (state Instantiated, time 0) and returns 0, or returns -1 with
 * nothing allocated. */
int rt_instantiate(RtInstance *rt, fmi2String name, fmi2Type type, fmi2String guid,
                   const char *expected_guid, fmi2String resource_location, int need_resources,
                   const fmi2CallbackFunctions *cb, fmi2Boolean logging);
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

#endif
