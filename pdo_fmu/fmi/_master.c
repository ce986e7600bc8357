/* The compiled co-simulation master (pdo_fmu.fmi.compiled): the loops of
 * pdo_fmu/fmi/loop2.py and loop3.py -- the calling sequences of docs/design.md §3
 * (FMI 2.0) and §6 (FMI 3.0 plain and clocked) -- with the same calls in the same order,
 * from C. Python reads the modelDescriptions, extracts the FMUs, plans the parameter calls
 * and passes value references and preallocated buffers; nothing here knows a variable.
 *
 * Instance: one FMU binary (dlopen / LoadLibrary) and one instance of it, instantiated as
 * fmpy instantiates (visible off, logging on; FMI 2.0: fmi2CoSimulation, calloc/free;
 * FMI 3.0: eventModeUsed for the clocked variant, no early return). Its logger files every
 * message in the instance's own list (FMI 2.0: formatted into 2048 bytes, as fmpy's logger
 * proxy does); Python reads it with messages().
 *
 * Statuses: every call is checked; above fmi2Warning / fmi3Warning (as fmpy) the call
 * raises CallError(function, status, point) -- point -1 outside the loop -- which
 * pdo_fmu.fmi.compiled turns into fmpy's FMICallException with the communication point.
 *
 * The GIL is released around every FMU call sequence: the FMUs run no Python of ours,
 * and our pythonfmu binary takes the GIL itself for each call (PyGILState_Ensure in
 * pdo_fmu/fmi/native/fmi2_python.c), as it does under fmpy, whose ctypes calls release it
 * too. The loop takes the GIL back every SIGNAL_EVERY communication points to run
 * Python's signal handlers (Ctrl-C ends the run as a KeyboardInterrupt).
 *
 * A crash inside an FMU is outside the master's power (it takes the process down). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#include "native/include/fmi2FunctionTypes.h"
#include "native/include/fmi3FunctionTypes.h"

/* communication points between two checks for signals (Ctrl-C) */
#define SIGNAL_EVERY 65536
/* the buffer of fmpy's FMI 2.0 logger proxy (fmpy/logging/logging.c) */
#define LOG_TEXT 2048

static PyObject *CallError;
static PyObject *LoadError;

/* ------------------------------------------------------------------ the log */
typedef struct {
    int status;
    char *category, *message;
} Entry;

typedef struct {
    Entry *e;
    size_t n, cap;
    size_t lost; /* messages not kept (out of memory) */
} Log;

static char *copy_text(const char *s) {
    size_t n = strlen(s ? s : "") + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s ? s : "", n);
    return d;
}

static void log_add(Log *log, int status, const char *category, const char *message) {
    if (log->n == log->cap) {
        size_t cap = log->cap ? 2 * log->cap : 16;
        Entry *e = realloc(log->e, cap * sizeof *e);
        if (!e) { log->lost++; return; }
        log->e = e;
        log->cap = cap;
    }
    Entry *e = &log->e[log->n];
    e->category = copy_text(category);
    e->message = copy_text(message);
    if (!e->category || !e->message) {
        free(e->category);
        free(e->message);
        log->lost++;
        return;
    }
    e->status = status;
    log->n++;
}

static void log_free(Log *log) {
    for (size_t i = 0; i < log->n; i++) {
        free(log->e[i].category);
        free(log->e[i].message);
    }
    free(log->e);
    memset(log, 0, sizeof *log);
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    (void)name;
    char text[LOG_TEXT];
    va_list ap;
    va_start(ap, message);
    if (message) vsnprintf(text, sizeof text, message, ap);
    else text[0] = '\0';
    va_end(ap);
    log_add((Log *)env, (int)status, category, text);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    log_add((Log *)env, (int)status, category, message);
}

/* ------------------------------------------------------------------ libraries */
#ifdef _WIN32
static void *lib_open(const char *path) { return (void *)LoadLibraryA(path); }
static void *lib_sym(void *lib, const char *name) {
    return (void *)GetProcAddress((HMODULE)lib, name);
}
static void lib_close(void *lib) { FreeLibrary((HMODULE)lib); }
static const char *lib_error(void) { return "LoadLibrary failed"; }
#else
static void *lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(void *lib, const char *name) { return dlsym(lib, name); }
static void lib_close(void *lib) { dlclose(lib); }
static const char *lib_error(void) {
    const char *e = dlerror();
    return e ? e : "unknown error";
}
#endif

/* ------------------------------------------------------------------ Instance */
typedef struct {
    PyObject_HEAD
    int fmi3, event_mode;
    void *lib;
    void *c; /* fmi2Component / fmi3Instance */
    int instantiated, initialized;
    char *name, *token, *resources, *model;
    Log log;
    fmi2CallbackFunctions cb2;
    /* FMI 2.0 */
    fmi2InstantiateTYPE *instantiate2;
    fmi2SetupExperimentTYPE *setup2;
    fmi2EnterInitializationModeTYPE *enter_init2;
    fmi2ExitInitializationModeTYPE *exit_init2;
    fmi2TerminateTYPE *terminate2;
    fmi2FreeInstanceTYPE *free2;
    fmi2GetRealTYPE *get_real2;
    fmi2SetRealTYPE *set_real2;
    fmi2GetIntegerTYPE *get_int2;
    fmi2SetIntegerTYPE *set_int2;
    fmi2SetBooleanTYPE *set_bool2;
    fmi2DoStepTYPE *step2;
    /* FMI 3.0 */
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3EnterInitializationModeTYPE *enter_init3;
    fmi3ExitInitializationModeTYPE *exit_init3;
    fmi3TerminateTYPE *terminate3;
    fmi3FreeInstanceTYPE *free3;
    fmi3GetFloat64TYPE *get_f64;
    fmi3SetFloat64TYPE *set_f64;
    fmi3GetInt32TYPE *get_i32;
    fmi3SetInt32TYPE *set_i32;
    fmi3SetUInt64TYPE *set_u64;
    fmi3SetBooleanTYPE *set_bool3;
    fmi3DoStepTYPE *step3;
    fmi3SetClockTYPE *set_clock;
    fmi3UpdateDiscreteStatesTYPE *update;
    fmi3EnterStepModeTYPE *step_mode;
    fmi3EnterEventModeTYPE *event_mode_fn;
    fmi3GetIntervalDecimalTYPE *interval;
} Instance;

static PyTypeObject InstanceType;

static PyObject *call_error(const char *function, int status, long long point) {
    PyObject *e = Py_BuildValue("(siL)", function, status, point);
    if (e) {
        PyErr_SetObject(CallError, e);
        Py_DECREF(e);
    }
    return NULL;
}

static void release(Instance *s) {
    if (s->instantiated) {
        Py_BEGIN_ALLOW_THREADS
        if (s->fmi3) {
            if (s->initialized) (void)s->terminate3(s->c); /* an error: freed all the same */
            s->free3(s->c);
        } else {
            if (s->initialized) (void)s->terminate2(s->c);
            s->free2(s->c);
        }
        Py_END_ALLOW_THREADS
    }
    s->instantiated = s->initialized = 0;
    s->c = NULL;
    if (s->lib) lib_close(s->lib);
    s->lib = NULL;
}

static void Instance_dealloc(Instance *s) {
    release(s);
    log_free(&s->log);
    free(s->name);
    free(s->token);
    free(s->resources);
    free(s->model);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

#define SYM(field, text)                                                          \
    do {                                                                          \
        *(void **)(&s->field) = lib_sym(s->lib, text);                            \
        if (!s->field) {                                                          \
            PyErr_Format(LoadError, "%s: undefined symbol: %s", path, text);      \
            return -1;                                                            \
        }                                                                         \
    } while (0)

static int load_symbols(Instance *s, const char *path) {
    if (s->fmi3) {
        SYM(instantiate3, "fmi3InstantiateCoSimulation");
        SYM(enter_init3, "fmi3EnterInitializationMode");
        SYM(exit_init3, "fmi3ExitInitializationMode");
        SYM(terminate3, "fmi3Terminate");
        SYM(free3, "fmi3FreeInstance");
        SYM(get_f64, "fmi3GetFloat64");
        SYM(set_f64, "fmi3SetFloat64");
        SYM(get_i32, "fmi3GetInt32");
        SYM(set_i32, "fmi3SetInt32");
        SYM(set_u64, "fmi3SetUInt64");
        SYM(set_bool3, "fmi3SetBoolean");
        SYM(step3, "fmi3DoStep");
        SYM(set_clock, "fmi3SetClock");
        SYM(update, "fmi3UpdateDiscreteStates");
        SYM(step_mode, "fmi3EnterStepMode");
        SYM(event_mode_fn, "fmi3EnterEventMode");
        SYM(interval, "fmi3GetIntervalDecimal");
    } else {
        SYM(instantiate2, "fmi2Instantiate");
        SYM(setup2, "fmi2SetupExperiment");
        SYM(enter_init2, "fmi2EnterInitializationMode");
        SYM(exit_init2, "fmi2ExitInitializationMode");
        SYM(terminate2, "fmi2Terminate");
        SYM(free2, "fmi2FreeInstance");
        SYM(get_real2, "fmi2GetReal");
        SYM(set_real2, "fmi2SetReal");
        SYM(get_int2, "fmi2GetInteger");
        SYM(set_int2, "fmi2SetInteger");
        SYM(set_bool2, "fmi2SetBoolean");
        SYM(step2, "fmi2DoStep");
    }
    return 0;
}

/* Instance(library, fmi_version, model, instance_name, token, resources, event_mode):
 * loads the binary and its functions; instantiate() makes the instance. */
static int Instance_init(Instance *s, PyObject *args, PyObject *kw) {
    const char *path, *model, *name, *token, *resources;
    int version, event_mode;
    static char *kwlist[] = {"library", "fmi_version", "model", "instance_name", "token",
                             "resources", "event_mode", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kw, "sissssp", kwlist, &path, &version, &model,
                                     &name, &token, &resources, &event_mode))
        return -1;
    if (s->lib || s->name) {
        PyErr_SetString(PyExc_RuntimeError, "Instance is already initialised");
        return -1;
    }
    if (version != 2 && version != 3) {
        PyErr_Format(PyExc_ValueError, "fmi_version = %d is invalid: allowed 2 or 3", version);
        return -1;
    }
    s->fmi3 = version == 3;
    s->event_mode = event_mode;
    s->name = copy_text(name);
    s->token = copy_text(token);
    s->resources = copy_text(resources);
    s->model = copy_text(model);
    if (!s->name || !s->token || !s->resources || !s->model) {
        PyErr_NoMemory();
        return -1;
    }
    s->lib = lib_open(path);
    if (!s->lib) { /* fmpy's text */
        PyErr_Format(LoadError, "Failed to load shared library %s. %s", path, lib_error());
        return -1;
    }
    return load_symbols(s, path);
}

static PyObject *Instance_instantiate(Instance *s, PyObject *unused) {
    (void)unused;
    if (!s->lib || s->instantiated) {
        PyErr_SetString(PyExc_RuntimeError, "instantiate: no library, or instantiated already");
        return NULL;
    }
    void *c;
    if (s->fmi3) {
        static const fmi3ValueReference none[1] = {0};
        Py_BEGIN_ALLOW_THREADS
        c = s->instantiate3(s->name, s->token, s->resources, fmi3False, fmi3True,
                            s->event_mode ? fmi3True : fmi3False, fmi3False, none, 0,
                            &s->log, logger3, NULL);
        Py_END_ALLOW_THREADS
    } else {
        s->cb2.logger = logger2;
        s->cb2.allocateMemory = calloc;
        s->cb2.freeMemory = free;
        s->cb2.stepFinished = NULL;
        s->cb2.componentEnvironment = &s->log;
        Py_BEGIN_ALLOW_THREADS
        c = s->instantiate2(s->name, fmi2CoSimulation, s->token, s->resources, &s->cb2,
                            fmi2False, fmi2True);
        Py_END_ALLOW_THREADS
    }
    if (!c) { /* fmpy's texts */
        PyErr_SetString(LoadError, s->fmi3 ? "Failed to instantiate FMU"
                                           : "Failed to instantiate model");
        return NULL;
    }
    s->c = c;
    s->instantiated = 1;
    Py_RETURN_NONE;
}

static int ready(Instance *s) {
    if (!s->instantiated) {
        PyErr_SetString(PyExc_RuntimeError, "the instance is not instantiated (or freed)");
        return 0;
    }
    return 1;
}

/* enter_initialization(start_time): FMI 2.0 fmi2SetupExperiment, FMI 3.0
 * fmi3EnterInitializationMode (tolerance and stop time undefined, as fmpy) */
static PyObject *Instance_enter_initialization(Instance *s, PyObject *args) {
    double start;
    if (!PyArg_ParseTuple(args, "d", &start) || !ready(s)) return NULL;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = s->fmi3 ? (int)s->enter_init3(s->c, fmi3False, 0.0, start, fmi3False, 0.0)
                 : (int)s->setup2(s->c, fmi2False, 0.0, start, fmi2False, 0.0);
    Py_END_ALLOW_THREADS
    if (st > 1) return call_error(s->fmi3 ? "fmi3EnterInitializationMode"
                                          : "fmi2SetupExperiment", st, -1);
    Py_RETURN_NONE;
}

/* exit_initialization(): FMI 2.0 enter and exit initialisation mode, FMI 3.0 exit */
static PyObject *Instance_exit_initialization(Instance *s, PyObject *unused) {
    (void)unused;
    if (!ready(s)) return NULL;
    int st = 0;
    const char *what;
    Py_BEGIN_ALLOW_THREADS
    if (s->fmi3) {
        what = "fmi3ExitInitializationMode";
        st = (int)s->exit_init3(s->c);
    } else {
        what = "fmi2EnterInitializationMode";
        st = (int)s->enter_init2(s->c);
        if (st <= 1) {
            what = "fmi2ExitInitializationMode";
            st = (int)s->exit_init2(s->c);
        }
    }
    Py_END_ALLOW_THREADS
    if (st > 1) return call_error(what, st, -1);
    s->initialized = 1;
    Py_RETURN_NONE;
}

/* set(kind, vrs, values): one setter call; kind 'r' Real/Float64, 'i' Integer/Int32,
 * 'u' UInt64 (FMI 3.0), 'b' Boolean; vrs the value references (unsigned int), values the
 * bytes of the standard's array type (Python packs them with ctypes, as fmpy does) */
static PyObject *Instance_set(Instance *s, PyObject *args) {
    int kind;
    Py_buffer vrs, vals;
    if (!PyArg_ParseTuple(args, "Cy*y*", &kind, &vrs, &vals)) return NULL;
    PyObject *out = NULL;
    if (!ready(s)) goto done;
    size_t nvr = (size_t)vrs.len / sizeof(unsigned int);
    size_t width = kind == 'r' ? sizeof(double)
                 : kind == 'i' ? sizeof(int32_t)
                 : kind == 'u' ? sizeof(uint64_t)
                 : kind == 'b' ? (s->fmi3 ? sizeof(fmi3Boolean) : sizeof(fmi2Boolean)) : 0;
    if (!width || (kind == 'u' && !s->fmi3)) {
        PyErr_Format(PyExc_ValueError, "kind = %c is invalid: allowed r, i, b (and u for "
                     "FMI 3.0)", kind);
        goto done;
    }
    if ((size_t)vals.len % width || (!s->fmi3 && (size_t)vals.len / width != nvr)) {
        PyErr_SetString(PyExc_ValueError, "set: values do not match the value references");
        goto done;
    }
    size_t nv = (size_t)vals.len / width;
    const unsigned int *vr = vrs.buf;
    const char *what = "";
    int st = 0;
    Py_BEGIN_ALLOW_THREADS
    if (s->fmi3) {
        switch (kind) {
        case 'r': what = "fmi3SetFloat64"; st = (int)s->set_f64(s->c, vr, nvr, vals.buf, nv); break;
        case 'i': what = "fmi3SetInt32"; st = (int)s->set_i32(s->c, vr, nvr, vals.buf, nv); break;
        case 'u': what = "fmi3SetUInt64"; st = (int)s->set_u64(s->c, vr, nvr, vals.buf, nv); break;
        default: what = "fmi3SetBoolean"; st = (int)s->set_bool3(s->c, vr, nvr, vals.buf, nv);
        }
    } else {
        switch (kind) {
        case 'r': what = "fmi2SetReal"; st = (int)s->set_real2(s->c, vr, nvr, vals.buf); break;
        case 'i': what = "fmi2SetInteger"; st = (int)s->set_int2(s->c, vr, nvr, vals.buf); break;
        default: what = "fmi2SetBoolean"; st = (int)s->set_bool2(s->c, vr, nvr, vals.buf);
        }
    }
    Py_END_ALLOW_THREADS
    if (st > 1) call_error(what, st, -1);
    else out = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&vrs);
    PyBuffer_Release(&vals);
    return out;
}

/* interval(vr) -> (interval, qualifier): fmi3GetIntervalDecimal of one clock */
static PyObject *Instance_interval(Instance *s, PyObject *args) {
    unsigned int vr;
    if (!PyArg_ParseTuple(args, "I", &vr) || !ready(s)) return NULL;
    if (!s->fmi3) {
        PyErr_SetString(PyExc_ValueError, "interval: an FMI 3.0 instance only");
        return NULL;
    }
    fmi3ValueReference v = vr;
    fmi3Float64 interval = 0.0;
    fmi3IntervalQualifier q = fmi3IntervalNotYetKnown;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = (int)s->interval(s->c, &v, 1, &interval, &q);
    Py_END_ALLOW_THREADS
    if (st > 1) return call_error("fmi3GetIntervalDecimal", st, -1);
    return Py_BuildValue("(di)", interval, (int)q);
}

static PyObject *Instance_close(Instance *s, PyObject *unused) {
    (void)unused;
    release(s);
    Py_RETURN_NONE;
}

/* messages() -> [(status, category bytes, message bytes)], what the instance logged */
static PyObject *Instance_messages(Instance *s, PyObject *unused) {
    (void)unused;
    PyObject *list = PyList_New((Py_ssize_t)s->log.n);
    if (!list) return NULL;
    for (size_t i = 0; i < s->log.n; i++) {
        PyObject *t = Py_BuildValue("(iyy)", s->log.e[i].status, s->log.e[i].category,
                                    s->log.e[i].message);
        if (!t) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, (Py_ssize_t)i, t);
    }
    return list;
}

static PyMethodDef Instance_methods[] = {
    {"instantiate", (PyCFunction)Instance_instantiate, METH_NOARGS, "Instantiate the FMU."},
    {"enter_initialization", (PyCFunction)Instance_enter_initialization, METH_VARARGS,
     "FMI 2.0 setupExperiment / FMI 3.0 enterInitializationMode."},
    {"exit_initialization", (PyCFunction)Instance_exit_initialization, METH_NOARGS,
     "FMI 2.0 enter+exit initialisation mode / FMI 3.0 exit."},
    {"set", (PyCFunction)Instance_set, METH_VARARGS, "One setter call."},
    {"interval", (PyCFunction)Instance_interval, METH_VARARGS, "fmi3GetIntervalDecimal."},
    {"close", (PyCFunction)Instance_close, METH_NOARGS,
     "Terminate (if initialised), free the instance, unload the library."},
    {"messages", (PyCFunction)Instance_messages, METH_NOARGS, "The logged messages."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject InstanceType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "pdo_fmu.fmi._master.Instance",
    .tp_basicsize = sizeof(Instance),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "One FMU binary and one instance of it.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Instance_init,
    .tp_dealloc = (destructor)Instance_dealloc,
    .tp_methods = Instance_methods,
};

/* ------------------------------------------------------------------ the loops */
typedef struct {
    const char *function; /* the failing call, or NULL */
    char text[320];       /* a composed function text (flags, iterations) */
    int status;
    long long point;
    int interrupted;
} Failure;

#define FAIL(fn, st)                                                              \
    do {                                                                          \
        fail->function = (fn);                                                    \
        fail->status = (st);                                                      \
        fail->point = j;                                                          \
        return -1;                                                                \
    } while (0)
#define CHECK(fn, call)                                                           \
    do {                                                                          \
        int st_ = (int)(call);                                                    \
        if (st_ > 1) FAIL(fn, st_);                                               \
    } while (0)

typedef struct {
    Instance *b, *c;
    const unsigned int *vr_rec;
    size_t n_rec_vr, n_vals;
    unsigned int vr_y, vr_imp, vr_cy, vr_cimp, vr_b, vr_sample, vr_kick;
    long long n, k, every, total;
    double h;
    int max_iter;
    size_t n_outs;
    double **outs;         /* the recorded outputs, one array each (row-major n_rec x width) */
    const size_t *widths;  /* their widths: 1, or M for the per-mode ones */
    double *vals;          /* one recorded row, as the getter returns it */
    int8_t *bits;
    double *imp;
} Loop;

/* the row just read (L->vals) into the output arrays, row ``row`` */
static void scatter(const Loop *L, long long row) {
    const double *v = L->vals;
    for (size_t o = 0; o < L->n_outs; o++) {
        size_t w = L->widths[o];
        memcpy(L->outs[o] + (size_t)row * w, v, w * sizeof *v);
        v += w;
    }
}

/* every SIGNAL_EVERY points: the GIL back for Python's signal handlers */
static int signals(PyThreadState **ts, Failure *fail) {
    PyEval_RestoreThread(*ts);
    int r = PyErr_CheckSignals();
    *ts = PyEval_SaveThread();
    if (r) fail->interrupted = 1;
    return r;
}

static int loop2(const Loop *L, Failure *fail, PyThreadState **ts) {
    Instance *b = L->b, *c = L->c;
    long long j = 0, row = 0;
    double y, impv;
    fmi2Integer bit;
    for (j = 0; j <= L->total; j++) {
        if (j % L->every == 0) {
            double *vals = L->vals;
            CHECK("fmi2GetReal", b->get_real2(b->c, L->vr_rec, L->n_rec_vr, vals));
            CHECK("fmi2SetReal", c->set_real2(c->c, &L->vr_cy, 1, vals)); /* vals[0] is y */
            CHECK("fmi2GetInteger", c->get_int2(c->c, &L->vr_b, 1, &bit));
            CHECK("fmi2GetReal", c->get_real2(c->c, &L->vr_cimp, 1, &impv));
            CHECK("fmi2SetReal", b->set_real2(b->c, &L->vr_imp, 1, &impv));
            scatter(L, row);
            L->bits[row] = (int8_t)bit;
            L->imp[row] = impv;
            row++;
        } else {
            CHECK("fmi2GetReal", b->get_real2(b->c, &L->vr_y, 1, &y));
            CHECK("fmi2SetReal", c->set_real2(c->c, &L->vr_cy, 1, &y));
            CHECK("fmi2GetInteger", c->get_int2(c->c, &L->vr_b, 1, &bit));
            CHECK("fmi2GetReal", c->get_real2(c->c, &L->vr_cimp, 1, &impv));
            CHECK("fmi2SetReal", b->set_real2(b->c, &L->vr_imp, 1, &impv));
        }
        if (j < L->total) {
            double t = (double)j * L->h;
            CHECK("fmi2DoStep", b->step2(b->c, t, L->h, fmi2True));
            CHECK("fmi2DoStep", c->step2(c->c, t, L->h, fmi2True));
        }
        if ((j & (SIGNAL_EVERY - 1)) == SIGNAL_EVERY - 1 && signals(ts, fail)) return -1;
    }
    return 0;
}

/* the outputs of fmi3DoStep and fmi3UpdateDiscreteStates, shared by both instances (as
 * loop3._Flags) */
typedef struct {
    fmi3Boolean event, terminate, early, need, nominals, values, next_defined;
    fmi3Float64 last, next_time;
} Flags;

static int flags_fail(Failure *fail, const Flags *fl, const char *call, const char *model,
                      long long j) {
    snprintf(fail->text, sizeof fail->text, "%s of %s (%s = true, not supported by this "
             "master)", call, model, fl->terminate ? "terminateSimulation" : "earlyReturn");
    fail->function = fail->text;
    fail->status = 3;
    fail->point = j;
    return -1;
}

static int step_pair(const Loop *L, Flags *fl, double t, Failure *fail, long long j) {
    Instance *b = L->b, *c = L->c;
    CHECK("fmi3DoStep", b->step3(b->c, t, L->h, fmi3True, &fl->event, &fl->terminate,
                                 &fl->early, &fl->last));
    if (fl->terminate || fl->early) return flags_fail(fail, fl, "fmi3DoStep", b->model, j);
    CHECK("fmi3DoStep", c->step3(c->c, t, L->h, fmi3True, &fl->event, &fl->terminate,
                                 &fl->early, &fl->last));
    if (fl->terminate || fl->early) return flags_fail(fail, fl, "fmi3DoStep", c->model, j);
    return 0;
}

static int loop3_plain(const Loop *L, Failure *fail, PyThreadState **ts) {
    Instance *b = L->b, *c = L->c;
    Flags fl = {0};
    long long j = 0, row = 0;
    double y, impv;
    fmi3Int32 bit;
    for (j = 0; j <= L->total; j++) {
        if (j % L->every == 0) {
            double *vals = L->vals;
            CHECK("fmi3GetFloat64", b->get_f64(b->c, L->vr_rec, L->n_rec_vr, vals, L->n_vals));
            CHECK("fmi3SetFloat64", c->set_f64(c->c, &L->vr_cy, 1, vals, 1));
            CHECK("fmi3GetInt32", c->get_i32(c->c, &L->vr_b, 1, &bit, 1));
            CHECK("fmi3GetFloat64", c->get_f64(c->c, &L->vr_cimp, 1, &impv, 1));
            CHECK("fmi3SetFloat64", b->set_f64(b->c, &L->vr_imp, 1, &impv, 1));
            scatter(L, row);
            L->bits[row] = (int8_t)bit;
            L->imp[row] = impv;
            row++;
        } else {
            CHECK("fmi3GetFloat64", b->get_f64(b->c, &L->vr_y, 1, &y, 1));
            CHECK("fmi3SetFloat64", c->set_f64(c->c, &L->vr_cy, 1, &y, 1));
            CHECK("fmi3GetInt32", c->get_i32(c->c, &L->vr_b, 1, &bit, 1));
            CHECK("fmi3GetFloat64", c->get_f64(c->c, &L->vr_cimp, 1, &impv, 1));
            CHECK("fmi3SetFloat64", b->set_f64(b->c, &L->vr_imp, 1, &impv, 1));
        }
        if (j < L->total && step_pair(L, &fl, (double)j * L->h, fail, j)) return -1;
        if ((j & (SIGNAL_EVERY - 1)) == SIGNAL_EVERY - 1 && signals(ts, fail)) return -1;
    }
    return 0;
}

/* fmi3UpdateDiscreteStates while the instance asks for it (at most max_iter calls) */
static int update(const Loop *L, Instance *s, Flags *fl, Failure *fail, long long j) {
    for (int i = 0; i < L->max_iter; i++) {
        CHECK("fmi3UpdateDiscreteStates",
              s->update(s->c, &fl->need, &fl->terminate, &fl->nominals, &fl->values,
                        &fl->next_defined, &fl->next_time));
        if (fl->terminate) return flags_fail(fail, fl, "fmi3UpdateDiscreteStates", s->model, j);
        if (!fl->need) return 0;
    }
    snprintf(fail->text, sizeof fail->text, "fmi3UpdateDiscreteStates of %s "
             "(discreteStatesNeedUpdate still true after %d calls)", s->model, L->max_iter);
    fail->function = fail->text;
    fail->status = 3;
    fail->point = j;
    return -1;
}

static int loop3_clocked(const Loop *L, Failure *fail, PyThreadState **ts) {
    Instance *b = L->b, *c = L->c;
    Flags fl = {0};
    const fmi3Boolean active = fmi3True;
    long long j = 0, row = 0, k = L->k, every = L->every;
    double y, impv;
    fmi3Int32 bit = 0;
    double *vals = L->vals;
    for (long long n = 0; n <= L->n; n++) {
        j = n * k;
        /* Event Mode at the tick: beam outputs before the kick */
        int recorded = j % every == 0;
        if (recorded) {
            CHECK("fmi3GetFloat64", b->get_f64(b->c, L->vr_rec, L->n_rec_vr, vals, L->n_vals));
            CHECK("fmi3SetFloat64", c->set_f64(c->c, &L->vr_cy, 1, vals, 1));
        } else {
            CHECK("fmi3GetFloat64", b->get_f64(b->c, &L->vr_y, 1, &y, 1));
            CHECK("fmi3SetFloat64", c->set_f64(c->c, &L->vr_cy, 1, &y, 1));
        }
        CHECK("fmi3SetClock", c->set_clock(c->c, &L->vr_sample, 1, &active));
        if (update(L, c, &fl, fail, j)) return -1;
        CHECK("fmi3GetInt32", c->get_i32(c->c, &L->vr_b, 1, &bit, 1));
        CHECK("fmi3GetFloat64", c->get_f64(c->c, &L->vr_cimp, 1, &impv, 1));
        CHECK("fmi3SetFloat64", b->set_f64(b->c, &L->vr_imp, 1, &impv, 1));
        CHECK("fmi3SetClock", b->set_clock(b->c, &L->vr_kick, 1, &active));
        if (update(L, b, &fl, fail, j)) return -1;
        if (recorded) {
            scatter(L, row);
            L->bits[row] = (int8_t)bit;
            L->imp[row] = impv;
            row++;
        }
        if (n == L->n) break;
        CHECK("fmi3EnterStepMode", b->step_mode(b->c));
        CHECK("fmi3EnterStepMode", c->step_mode(c->c));
        for (long long s = 0; s < k; s++) {
            if (step_pair(L, &fl, (double)j * L->h, fail, j)) return -1;
            j += 1;
            if (s < k - 1 && j % every == 0) { /* between ticks: no impulse, b held */
                CHECK("fmi3GetFloat64",
                      b->get_f64(b->c, L->vr_rec, L->n_rec_vr, vals, L->n_vals));
                scatter(L, row);
                L->bits[row] = (int8_t)bit;
                L->imp[row] = 0.0;
                row++;
            }
        }
        CHECK("fmi3EnterEventMode", b->event_mode_fn(b->c));
        CHECK("fmi3EnterEventMode", c->event_mode_fn(c->c));
        if ((n & (SIGNAL_EVERY / 16 - 1)) == SIGNAL_EVERY / 16 - 1 && signals(ts, fail))
            return -1;
    }
    return 0;
}

static int writable(Py_buffer *buf, Py_ssize_t need, const char *name) {
    if (buf->len < need) {
        PyErr_Format(PyExc_ValueError, "%s holds %zd bytes: allowed at least %zd", name,
                     buf->len, need);
        return 0;
    }
    return 1;
}

/* run(kind, beam, ctrl, vr_rec, vrs, n, k, every, h, max_iter, outs, bits, imp):
 * kind 0 FMI 2.0, 1 FMI 3.0 plain, 2 FMI 3.0 clocked; vrs = (beam y, beam impulse,
 * controller y, controller impulse, controller b, controller clock, beam clock); outs the
 * recorded outputs' arrays (writable float64, n_rec x width, in record order: the getter's
 * values are their widths end to end), bits int8 and imp float64 of n_rec */
static PyObject *run(PyObject *self, PyObject *args) {
    (void)self;
    int kind, max_iter;
    Instance *b, *c;
    Py_buffer vr_rec, bits, imp;
    PyObject *outs_obj;
    long long n, k, every;
    double h;
    unsigned int v[7];
    if (!PyArg_ParseTuple(args, "iO!O!y*(IIIIIII)LLLdiO!w*w*", &kind, &InstanceType, &b,
                          &InstanceType, &c, &vr_rec, &v[0], &v[1], &v[2], &v[3], &v[4],
                          &v[5], &v[6], &n, &k, &every, &h, &max_iter, &PyTuple_Type,
                          &outs_obj, &bits, &imp))
        return NULL;
    PyObject *out = NULL;
    Py_ssize_t n_outs = PyTuple_GET_SIZE(outs_obj), got = 0;
    Py_buffer *bufs = calloc((size_t)n_outs + 1, sizeof *bufs);
    double **outs = calloc((size_t)n_outs + 1, sizeof *outs);
    size_t *widths = calloc((size_t)n_outs + 1, sizeof *widths);
    double *vals = NULL;
    if (!bufs || !outs || !widths) {
        PyErr_NoMemory();
        goto done;
    }
    if (kind < 0 || kind > 2 || n < 0 || k < 1 || every < 1 || max_iter < 1 || n_outs < 1 ||
        vr_rec.len < (Py_ssize_t)sizeof(unsigned int)) {
        PyErr_SetString(PyExc_ValueError, "run: invalid loop arguments");
        goto done;
    }
    if (!ready(b) || !ready(c)) goto done;
    if ((kind == 0) == (b->fmi3 || c->fmi3)) {
        PyErr_SetString(PyExc_ValueError, "run: kind does not match the instances' FMI version");
        goto done;
    }
    long long total = n * k;
    Py_ssize_t n_rec = (Py_ssize_t)(total / every + 1);
    size_t n_vals = 0;
    for (; got < n_outs; got++) {
        if (PyObject_GetBuffer(PyTuple_GET_ITEM(outs_obj, got), &bufs[got],
                               PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0)
            goto done;
        Py_ssize_t row_bytes = n_rec * (Py_ssize_t)sizeof(double);
        if (bufs[got].len < row_bytes || bufs[got].len % row_bytes) {
            PyErr_Format(PyExc_ValueError, "run: output %zd holds %zd bytes: allowed a "
                         "multiple of %zd", got, bufs[got].len, row_bytes);
            got++;
            goto done;
        }
        outs[got] = bufs[got].buf;
        widths[got] = (size_t)(bufs[got].len / row_bytes);
        n_vals += widths[got];
    }
    size_t n_rec_vr = (size_t)vr_rec.len / sizeof(unsigned int);
    if (kind == 0 && n_rec_vr != n_vals) {
        PyErr_SetString(PyExc_ValueError, "run: FMI 2.0 reads one value per reference");
        goto done;
    }
    if (!writable(&bits, n_rec, "bits") ||
        !writable(&imp, n_rec * (Py_ssize_t)sizeof(double), "impulse"))
        goto done;
    vals = calloc(n_vals, sizeof *vals);
    if (!vals) {
        PyErr_NoMemory();
        goto done;
    }
    Loop L = {.b = b, .c = c, .vr_rec = vr_rec.buf, .n_rec_vr = n_rec_vr, .n_vals = n_vals,
              .vr_y = v[0], .vr_imp = v[1], .vr_cy = v[2], .vr_cimp = v[3], .vr_b = v[4],
              .vr_sample = v[5], .vr_kick = v[6], .n = n, .k = k, .every = every,
              .total = total, .h = h, .max_iter = max_iter, .n_outs = (size_t)n_outs,
              .outs = outs, .widths = widths, .vals = vals, .bits = bits.buf,
              .imp = imp.buf};
    Failure fail = {0};
    int r;
    PyThreadState *ts = PyEval_SaveThread();
    r = kind == 0 ? loop2(&L, &fail, &ts)
      : kind == 1 ? loop3_plain(&L, &fail, &ts) : loop3_clocked(&L, &fail, &ts);
    PyEval_RestoreThread(ts);
    if (r == 0) out = Py_NewRef(Py_None);
    else if (!fail.interrupted) call_error(fail.function, fail.status, fail.point);
    /* interrupted: the exception of the signal handler is set */
done:
    for (Py_ssize_t i = 0; i < got; i++)
        if (bufs[i].obj) PyBuffer_Release(&bufs[i]);
    free(bufs);
    free(outs);
    free(widths);
    free(vals);
    PyBuffer_Release(&vr_rec);
    PyBuffer_Release(&bits);
    PyBuffer_Release(&imp);
    return out;
}

/* self_test() -> 0: the logger formats as fmpy's proxy (a check at import) */
static PyObject *self_test(PyObject *self, PyObject *unused) {
    (void)self;
    (void)unused;
    Log log = {0};
    logger2(&log, "t", fmi2Error, "cat", "%s = %d", "x", 42);
    logger3(&log, fmi3Warning, "c3", "m3");
    int bad = !(log.n == 2 && strcmp(log.e[0].message, "x = 42") == 0 &&
                log.e[0].status == 3 && strcmp(log.e[0].category, "cat") == 0 &&
                strcmp(log.e[1].message, "m3") == 0 && log.e[1].status == 1);
    log_free(&log);
    return PyLong_FromLong(bad);
}

static PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, "Run the closed loop of two initialised instances."},
    {"self_test", self_test, METH_NOARGS, "0 when the logger works."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_master",
                                    "The compiled co-simulation master (pdo_fmu.fmi.compiled).",
                                    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__master(void) {
    if (PyType_Ready(&InstanceType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    CallError = PyErr_NewException("pdo_fmu.fmi._master.CallError", NULL, NULL);
    LoadError = PyErr_NewException("pdo_fmu.fmi._master.LoadError", NULL, NULL);
    if (!CallError || !LoadError || PyModule_AddObjectRef(m, "CallError", CallError) < 0 ||
        PyModule_AddObjectRef(m, "LoadError", LoadError) < 0 ||
        PyModule_AddObjectRef(m, "Instance", (PyObject *)&InstanceType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
