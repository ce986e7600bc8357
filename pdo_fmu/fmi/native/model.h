/*
 * pdo-fmu native runtime: the model contract (docs/design.md §2).
 *
 * The generic FMI 2.0 glue (fmi2_glue.c), on the shared runtime fmi2_runtime.h
 * (instance core, call-order state machine, logging, instantiate checks, resource
 * URI, status queries, state handles), owns everything the standard defines: the parameters (their
 * values, the checks at fmi2ExitInitializationMode, the refusals of fixed ones
 * after it and of a wrong-type set), the FMU states and their serialisation,
 * time and the status queries. A model (modal_beam.c, pulse_controller.c)
 * provides only its physics through the functions below; its generated
 * config.h (pdo_fmu.fmi.native_build, from the interface table
 * pdo_fmu.core.interface and pdo_fmu.core.limits) provides the value
 * references, the variable and parameter descriptors and the constants.
 *
 * Rules for a model:
 *  - ModelData is plain data (no pointers): the glue allocates MODEL_DATA_SIZE
 *    bytes for it and copies it byte-wise.
 *  - Parameters reach the model only through model_build(par), which the glue
 *    calls with the start values (instantiate, reset) and with the checked
 *    values (fmi2ExitInitializationMode, a restored state); par[P_<NAME>] in
 *    config.h order, Integer parameters as exact doubles. model_build leaves
 *    the inputs alone.
 *  - model_get_* / model_set_* see only non-parameter variables (calculated
 *    parameters, inputs, outputs) and return 0, or -1 for a value reference
 *    they do not know; the glue has already checked type and causality, and
 *    that a Real input is finite and within its bound (VariableDesc.bound).
 *  - model_do_step advances by 0 < h <= STEP_MAX (checked by the glue); it
 *    returns 0, or 1 with a message in why and the model unchanged (the step is
 *    refused: fmi2Discard), in particular when its result would not be finite.
 *  - model_check: 0 if every output of the model is finite, else 1 and why
 *    (the glue refuses an initialisation or a restored state with it).
 *  - FMU states: model_save writes the MODEL_N_VALUES values that, with the
 *    parameters, are the model's whole state (inputs included; nothing derived);
 *    model_load takes them into a model just built from the parameters, checking
 *    every one (0, or 1 and why naming the value and what is allowed).
 */
#ifndef PDO_MODEL_H
#define PDO_MODEL_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "fmi2_runtime.h"

/* ---- descriptor types filled in by the generated config.h ---- */
enum { TYPE_REAL = 0, TYPE_INTEGER = 1 };
enum { CAUSALITY_PARAMETER = 0, CAUSALITY_CALCULATED = 1, CAUSALITY_INPUT = 2, CAUSALITY_OUTPUT = 3 };

/* one FMI variable, indexed by value reference */
typedef struct {
    const char *name;   /* FMI name, e.g. "x0[2]" */
    int type;           /* TYPE_REAL, TYPE_INTEGER */
    int causality;      /* CAUSALITY_* */
    int parameter;      /* index into PARAMETERS (and par[]) for parameters, else -1 */
    double start;       /* start value of inputs (set at instantiate and reset) */
    double bound;       /* inputs: > 0: allowed |value| <= bound; 0: any finite value */
} VariableDesc;

/* one parameter element, with its limit from pdo_fmu.core.limits.LIMITS */
typedef struct {
    const char *name;   /* FMI name, e.g. "x0[2]" (the name in messages) */
    fmi2ValueReference vr;
    int type;           /* TYPE_REAL, TYPE_INTEGER */
    double start;
    int has_lo, has_hi, lo_open, hi_open;
    double lo, hi;
    int n_choices;      /* > 0: allowed values are choices[0 .. n_choices-1] */
    int choices[4];
} ParameterDesc;

#include "config.h"

typedef struct ModelData ModelData;

/* sizeof(ModelData): the glue allocates and copies the model's data */
extern const size_t MODEL_DATA_SIZE;
/* the number of values model_save writes */
extern const unsigned MODEL_N_VALUES;

/* derived quantities and the initial state from the parameter values par[] */
void model_build(ModelData *m, const double *par);

int model_get_real(const ModelData *m, fmi2ValueReference vr, double *value);
int model_get_integer(const ModelData *m, fmi2ValueReference vr, int *value);
int model_set_real(ModelData *m, fmi2ValueReference vr, double value);
int model_set_integer(ModelData *m, fmi2ValueReference vr, int value);

int model_do_step(ModelData *m, double h, char *why, size_t n);
int model_check(const ModelData *m, char *why, size_t n);

void model_save(const ModelData *m, double *values);
int model_load(ModelData *m, const double *values, char *why, size_t n);

/* pdo_repr / PDO_REPR (a double as Python's repr writes it) come from fmi2_runtime.h */

#endif
