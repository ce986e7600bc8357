/*
 * pdo-fmu native runtime: the model contract (docs/design.md §2).
 *
 * The generic glue -- native_glue.c (common to both standards), under fmi2_glue.c (FMI 2.0,
 * on fmi2_runtime.h) or fmi3_glue.c (FMI 3.0), all on runtime.h -- owns everything the
 * standards define: the parameters (their values, the checks at the end of initialisation,
 * the refusals of fixed ones after it and of a wrong-type set), the FMU states and their
 * serialisation, time, clocks and the status queries. A model (modal_beam.c,
 * pulse_controller.c) provides only its physics through the functions below; its generated
 * config.h (pdo_fmu.fmi.build_native, from the interface table pdo_fmu.core.interface and
 * pdo_fmu.core.limits) provides the value references, the variable and parameter
 * descriptors and the constants. Value references here are the scalar ones of FMI 2.0 (the
 * position in pdo_fmu.core.interface.expand); the FMI 3.0 glue maps its array variables onto
 * them (VARIABLES3 in config.h).
 *
 * Rules for a model:
 *  - ModelData is plain data (no pointers): the glue allocates MODEL_DATA_SIZE
 *    bytes for it and copies it byte-wise.
 *  - Parameters reach the model only through model_build(par), which the glue
 *    calls with the start values (instantiate, reset) and with the checked
 *    values (end of initialisation, a restored state); par[P_<NAME>] in
 *    config.h order, Integer parameters as exact doubles. model_build leaves
 *    the inputs alone.
 *  - model_get_* / model_set_* see only non-parameter variables (calculated
 *    parameters, inputs, outputs) and return 0, or -1 for a value reference
 *    they do not know; the glue has already checked type and causality, and
 *    that a Real input is finite and within its bound (VariableDesc.bound).
 *  - model_do_step advances by 0 < h <= STEP_MAX (checked by the glue); it
 *    returns 0, or 1 with a message in why and the model unchanged (the step is
 *    refused: Discard), in particular when its result would not be finite.
 *  - Clocked builds (CLOCKED 1, FMI 3.0): the discrete change of the sampling instant
 *    happens in model_tick (the glue calls it in fmi3UpdateDiscreteStates when the input
 *    clock was activated), not in model_do_step; 0, or 1 with why and the model unchanged.
 *    A model whose clock has a fixed interval (CLOCK_FIXED_INTERVAL 1) gives it with
 *    model_clock_interval.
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

#include "runtime.h"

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
    unsigned vr;
    int type;           /* TYPE_REAL, TYPE_INTEGER */
    double start;
    int has_lo, has_hi, lo_open, hi_open;
    double lo, hi;
    int n_choices;      /* > 0: allowed values are choices[0 .. n_choices-1] */
    int choices[4];
} ParameterDesc;

/* FMI 3.0: one variable of the FMU (an array is one variable), by FMI 3.0 value reference */
enum { KIND3_TIME = 0, KIND3_ELEMENTS = 1, KIND3_STRUCTURAL = 2, KIND3_CLOCK = 3 };
typedef struct {
    const char *name;   /* FMI 3.0 name, e.g. "x0" */
    int kind;           /* KIND3_*: time, array/scalar of VARIABLES, the structural M, the clock */
    unsigned first;     /* KIND3_ELEMENTS: the scalar value reference of element 1 */
    unsigned count;     /* number of elements (1 for scalars) */
} Variable3Desc;

#include "config.h"

#ifndef FMI_MAJOR
#define FMI_MAJOR 2
#endif
#ifndef CLOCKED
#define CLOCKED 0
#endif

typedef struct ModelData ModelData;

/* sizeof(ModelData): the glue allocates and copies the model's data */
extern const size_t MODEL_DATA_SIZE;
/* the number of values model_save writes */
extern const unsigned MODEL_N_VALUES;

/* derived quantities and the initial state from the parameter values par[] */
void model_build(ModelData *m, const double *par);

int model_get_real(const ModelData *m, unsigned vr, double *value);
int model_get_integer(const ModelData *m, unsigned vr, int *value);
int model_set_real(ModelData *m, unsigned vr, double value);
int model_set_integer(ModelData *m, unsigned vr, int value);

int model_do_step(ModelData *m, double h, char *why, size_t n);
int model_check(const ModelData *m, char *why, size_t n);

#if CLOCKED
int model_tick(ModelData *m, char *why, size_t n);
#if CLOCK_FIXED_INTERVAL
double model_clock_interval(const ModelData *m);
#endif
#endif

void model_save(const ModelData *m, double *values);
int model_load(ModelData *m, const double *values, char *why, size_t n);

/* pdo_repr / PDO_REPR (a double as Python's repr writes it) come from runtime.h */

#endif
