/*
 * pdo-fmu native runtime: the part of the glue of a native model that is the same in FMI 2.0
 * (fmi2_glue.c) and FMI 3.0 (fmi3_glue.c) -- docs/design.md §2 (interface and error policy),
 * §3 (calling sequence).
 *
 * It owns the parameters: their values (par[], the order of PARAMETERS), the checks at the
 * end of initialisation against the limits of pdo_fmu.core.limits (the same messages as the
 * Python core), the refusal of a fixed parameter after initialisation and of an input that
 * is not finite or out of its bound. It owns the FMU states: bytes of values only (a header
 * {magic, format version, size, checksum, GUID hash, model name, counts}, then the lifecycle
 * state, time, step count, parameters, the clock (FMI 3.0) and the model's values as
 * doubles): no pointers, no names, no message text. Every field is checked when a state is
 * used (SetFMUState, DeserializeFMUState), the parameters against the limits, the model's
 * values by the model, and the model is rebuilt from the parameters: a refused state changes
 * nothing. The handles an instance gave out are kept in its list: a handle passed back is
 * recognised (and reused by GetFMUState) without reading through it, and freed with the
 * instance. Each function that can refuse takes the name of the FMI function it serves, for
 * its messages, and answers an RT_* status (rt_fail: Error, the instance moves to Error).
 */
#ifndef PDO_NATIVE_GLUE_H
#define PDO_NATIVE_GLUE_H

#include <stddef.h>

#include "runtime.h"
#include "model.h"

typedef struct {
    int built;                   /* the model is built from par[] (after initialisation) */
    double steps;                /* successful doSteps since the start (an integer) */
    double par[N_PARAMETERS];    /* parameter values, PARAMETERS order */
    int clock;                   /* FMI 3.0 clocked: the input clock is active (Event Mode) */
} Core;

/* An FMU state (GetFMUState, DeserializeFMUState) is an RtBox of the runtime holding its
 * serialised bytes (NG_STATE_BYTES), in the list of the instance that made it. */
typedef struct {
    RtInstance rt;               /* name, resources, logging, state, time, failure, handles */
    Core core;
    ModelData *model, *scratch;  /* the model's data, and room to check a state before it is used */
    ModelData *ticked;           /* FMI 3.0 clocked: the model after the active clock's tick */
    int evaluated;               /* ticked holds the tick of the present inputs */
    int event_mode_used;         /* FMI 3.0: instantiated with eventModeUsed */
    int stale;                   /* before initialisation: a parameter was set since the model
                                  * was last built (ng_follow_parameters) */
} Instance;

/* The lifecycle states an FMU state may record: exactly those of this FMI version that
 * GetFMUState is allowed in (FMI 2.0 §4.2.4: StepCanceled, no Event Mode; FMI 3.0 §4.2:
 * Event Mode, no StepCanceled); the glues check that their mask is this one. */
#if FMI_MAJOR == 3
#define NG_SNAPSHOT_STATES (Instantiated | InitializationMode | EventMode | StepComplete \
                            | StepFailed | Terminated | Error)
#else
#define NG_SNAPSHOT_STATES (Instantiated | InitializationMode | StepComplete | StepFailed \
                            | StepCanceled | Terminated | Error)
#endif

/* a new instance around *rt (taken over), with the start values; registered as live.
 * NULL when out of memory (rt released). */
Instance *ng_new(const RtInstance *rt);
void ng_free(Instance *c);
/* start values, a model built from them, the inputs at their starts (instantiate, reset) */
void ng_defaults(Instance *c);
/* after initialisation (the parameters are fixed) */
int ng_initialised(const Instance *c);
/* the end of initialisation: every parameter checked, the model built aside and checked;
 * RT_OK (state StepComplete) or a refusal that changes nothing */
int ng_exit_initialization(Instance *c, const char *function);

/* Before a read: values read before initialisation follow the parameters set there (docs/
 * design.md §6). After a parameter was set the model is built again from the parameters
 * (and the inputs as set) -- once every parameter passes its limit and the built model is
 * finite; else the read is refused naming the parameter (`function` in the message). */
int ng_follow_parameters(Instance *c, const char *function);

/* the descriptor of a scalar (FMI 2.0 style) value reference, NULL if none */
const VariableDesc *ng_variable(unsigned vr);
/* a scalar's value (parameters from par[], the rest from the model m, c->model or a tick of
 * it): 0, or -1 if unknown */
int ng_read_real(const Instance *c, const ModelData *m, unsigned vr, double *v);
int ng_read_integer(const Instance *c, const ModelData *m, unsigned vr, int *v);
/* a parameter or input: may `v` be set now? 0, or 1 with the refusal in why */
int ng_check_real(const Instance *c, const VariableDesc *var, double v, char *why, size_t n);
int ng_check_integer(const Instance *c, const VariableDesc *var, int v, char *why, size_t n);
/* set a checked value */
void ng_write_real(Instance *c, unsigned vr, double v);
void ng_write_integer(Instance *c, unsigned vr, int v);

/* a communication step 0 < h <= STEP_MAX: RT_OK, or RT_DISCARD with a log line (the state
 * is unchanged, the instance moves to StepFailed) */
int ng_do_step(Instance *c, const char *function, double h);

/* FMU states (names: the FMI function, for messages) */
int ng_get_state(Instance *c, const char *function, void **state);
int ng_set_state(Instance *c, const char *function, void *state);
int ng_free_state(Instance *c, const char *function, void **state);
int ng_state_size(Instance *c, const char *function, void *state, size_t *size);
int ng_serialize(Instance *c, const char *function, void *state, unsigned char *bytes,
                 size_t size);
int ng_deserialize(Instance *c, const char *function, const unsigned char *bytes, size_t size,
                   void **state);

#define NUM(v) PDO_REPR(v)

#endif
