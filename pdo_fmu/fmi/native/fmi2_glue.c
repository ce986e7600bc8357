/*
 * pdo-fmu native runtime: the generic FMI 2.0 co-simulation glue (no model code; the model
 * contract is model.h, the model's constants, value references and descriptors are in its
 * generated config.h).
 *
 * This file maps the FMI 2.0 API onto the glue common to both standards (native_glue.h:
 * parameters, inputs, steps, FMU states and their serialisation, the same checks and
 * messages in FMI 2.0 and 3.0) and the FMI 2.0 runtime (fmi2_runtime.h: the state machine
 * -- every function a MASK_fmi2XXX of the states the standard allows it in, as in the
 * Modelica Association's Reference FMUs; a call in another state is refused with fmi2Error
 * and a log line naming the function and the state --, logging, the fmi2Instantiate checks,
 * the resource URI, the status queries), which the pythonfmu FMUs' glue (fmi2_python.c)
 * uses as well. Any fmi2Error moves the instance to Error (FMI 2.0 §4.2.4: then only the
 * getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance); the first error's text is
 * kept for later refusals. A refused step (bad h, or one the model refuses) returns
 * fmi2Discard and moves to StepFailed. docs/design.md §2 (interface and error policy), §3
 * (calling sequence).
 *
 * Numbers: inputs are finite (and within their bound in config.h, e.g. the impulse
 * |J| <= IMPULSE_MAX), a step is 0 < h <= STEP_MAX, and a step whose result would not be
 * finite is refused by the model (fmi2Discard, the state unchanged): finite inputs give
 * finite outputs or a refusal.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_runtime.h"
#include "native_glue.h"

/* the states an FMU state records are those fmi2GetFMUstate is allowed in */
typedef char ng_snapshot_states[NG_SNAPSHOT_STATES == MASK_fmi2GetFMUstate ? 1 : -1];

/* the shared entry points of fmi2_runtime.c read an Instance as its RtInstance */
typedef char rt_comes_first[offsetof(Instance, rt) == 0 ? 1 : -1];

#define fail(c, ...) rt_fail(&(c)->rt, __VA_ARGS__)
#define CHECK(comp, function) RT_CHECK(Instance, comp, function)
#define NOT_NULL(p, function, what) RT_NOT_NULL(p, function, what)

/* ------------------------------------------------------ FMI 2.0 API */
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)visible;
    RtInstance rt;
    if (rt_instantiate(&rt, name, type, guid, MODEL_GUID, res, 0, cb, logging) != 0) return NULL;
    Instance *c = ng_new(&rt); /* registered: every later call checks the registry (rt_live) */
    if (!c)
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
    return c;
}

/* a second fmi2FreeInstance, or any call after it, is refused by the registry (rt_live) */
void fmi2FreeInstance(fmi2Component comp) { RT_FREE_INSTANCE(Instance, comp, ng_free); }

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
    return ng_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    CHECK(comp, fmi2Terminate);
    c->rt.state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    CHECK(comp, fmi2Reset);
    ng_defaults(c);
    return fmi2OK;
}

/* --------------------------------------------------- get and set */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CHECK(comp, fmi2GetReal);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetReal", "vr[]");
    NOT_NULL(v, "fmi2GetReal", "value[]");
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = ng_variable(vr[k]); /* a model value: after the parameters */
        if (var && var->parameter < 0 && ng_follow_parameters(c, "fmi2GetReal") != RT_OK)
            return fmi2Error;
        if (ng_read_real(c, c->model, vr[k], &v[k]) != 0)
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
        const VariableDesc *var = ng_variable(vr[k]); /* a model value: after the parameters */
        if (var && var->parameter < 0 && ng_follow_parameters(c, "fmi2GetInteger") != RT_OK)
            return fmi2Error;
        if (ng_read_integer(c, c->model, vr[k], &v[k]) != 0)
            return fail(c, "value reference %u is invalid for fmi2GetInteger: allowed an Integer "
                        "variable", vr[k]);
    }
    return fmi2OK;
}

static int settable(const VariableDesc *var) {
    return var && (var->causality == CAUSALITY_PARAMETER || var->causality == CAUSALITY_INPUT);
}

/* Every value is checked before any is used: a refused set changes nothing. */
fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    CHECK(comp, fmi2SetReal);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2SetReal", "vr[]");
    NOT_NULL(v, "fmi2SetReal", "value[]");
    char why[512];
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = ng_variable(vr[k]);
        if (settable(var) && var->type == TYPE_INTEGER)
            return fail(c, "%s = %s set with fmi2SetReal is refused: %s (value reference %u) is of "
                        "type Integer, allowed only with fmi2SetInteger", var->name, NUM(v[k]),
                        var->name, vr[k]);
        if (!settable(var))
            return fail(c, "value reference %u (value %s) cannot be set with fmi2SetReal: allowed "
                        "a Real parameter or input", vr[k], NUM(v[k]));
        if (ng_check_real(c, var, v[k], why, sizeof why)) return fail(c, "%s", why);
    }
    for (size_t k = 0; k < n; k++) ng_write_real(c, vr[k], v[k]);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    CHECK(comp, fmi2SetInteger);
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2SetInteger", "vr[]");
    NOT_NULL(v, "fmi2SetInteger", "value[]");
    char why[512];
    for (size_t k = 0; k < n; k++) {
        const VariableDesc *var = ng_variable(vr[k]);
        if (settable(var) && var->type == TYPE_REAL)
            return fail(c, "%s = %d set with fmi2SetInteger is refused: %s (value reference %u) is "
                        "of type Real, allowed only with fmi2SetReal", var->name, v[k], var->name,
                        vr[k]);
        if (!settable(var))
            return fail(c, "value reference %u (value %d) cannot be set with fmi2SetInteger: "
                        "allowed an Integer parameter", vr[k], v[k]);
        if (ng_check_integer(c, var, v[k], why, sizeof why)) return fail(c, "%s", why);
    }
    for (size_t k = 0; k < n; k++) ng_write_integer(c, vr[k], v[k]);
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
    return ng_do_step(c, "fmi2DoStep", h);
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
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2GetFMUstate);
    return ng_get_state(c, "fmi2GetFMUstate", state);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    CHECK(comp, fmi2SetFMUstate);
    return ng_set_state(c, "fmi2SetFMUstate", state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2FreeFMUstate);
    return ng_free_state(c, "fmi2FreeFMUstate", state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    CHECK(comp, fmi2SerializedFMUstateSize);
    return ng_state_size(c, "fmi2SerializedFMUstateSize", state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(comp, fmi2SerializeFMUstate);
    return ng_serialize(c, "fmi2SerializeFMUstate", state, (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    CHECK(comp, fmi2DeSerializeFMUstate);
    return ng_deserialize(c, "fmi2DeSerializeFMUstate", (const unsigned char *)bytes, size, state);
}
