/*
 * pdo-fmu: the FMI 2.0 co-simulation export binary of the pythonfmu FMUs, on the
 * shared C runtime (fmi2_runtime.h). It replaces pythonfmu 0.7's libpythonfmu-export.so in
 * our FMUs; the Python side is pythonfmu's (the Fmi2Slave API, resources/slavemodule.txt, the
 * builder's layout) and unchanged. docs/design.md §2 (interface and error policy), §3
 * (calling sequence), §5 (why our own binary).
 *
 * Python: like pythonfmu's binary this library does not link libpython, the host provides it
 * (a Python importer such as fmpy; a C host loads libpython first). If the interpreter is
 * not running it is started once (Py_InitializeEx(0), then the GIL released) and never
 * finalised (numpy cannot be re-initialised); every call that runs Python holds the GIL
 * (PyGILState_Ensure/Release), so instances may be used from any thread. The binary is built
 * against one Python's headers: fmi2Instantiate refuses, naming both versions, when the
 * host's Python has another major.minor (python_mismatch), before any other Python call.
 * Instances are in the runtime's registry of live instances (rt_live): a freed or unknown
 * component is answered fmi2Error without being read.
 *
 * The slave: the module named in resources/slavemodule.txt is imported from the decoded
 * resources folder with the import system -- once per process: a later instance (of this
 * FMU, or one unpacked elsewhere) takes the module from sys.modules, nothing is executed
 * again -- and its Fmi2Slave subclass (the one defined in it, deepest in the hierarchy) is
 * taken; its GUID attribute, when it has one, must be this FMU's. Each instance owns exactly
 * one reference to its slave object (and to the class, its bound methods and its log queue),
 * released by fmi2FreeInstance; fmi2Reset replaces the slave by a fresh one.
 *
 * Errors: every FMI function first passes the runtime's state machine (a call in a state
 * FMI 2.0 does not allow: fmi2Error and a log line naming the function and the state). A
 * Python exception in any call becomes fmi2Error with a log line "<fmi2 function>: <type>:
 * <message>" and moves the instance to Error (FMI 2.0 §4.2.4: the getters, fmi2SetFMUstate,
 * fmi2Reset and fmi2FreeInstance remain); nothing is left half-released and nothing is ever
 * fatal. do_step returning False is a refused step: fmi2Discard, state StepFailed. The
 * slave's log queue is forwarded to the importer after every call (with '%' never read as a
 * format) and emptied.
 *
 * FMU states: a handle is a runtime box holding one reference to the object of the slave's
 * _get_fmu_state (or _fmu_state_from_bytes), with the lifecycle state it was taken in (in
 * the object, LIFECYCLE_KEY: serialised with it) and the time; a handle passed back to fmi2GetFMUstate or fmi2DeSerializeFMUstate is reused, foreign or
 * freed handles are refused without reading through them, and the remaining ones are freed
 * with the instance. Serialised bytes are the slave's _fmu_state_to_bytes.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_runtime.h"
#include "fmi2_python_config.h" /* MODEL_NAME, MODEL_GUID (pdo_fmu.fmi.build_pythonfmu) */

typedef struct {
    RtInstance rt;               /* name, resources, logging, state, time, failure, handles */
    PyObject *cls, *slave;       /* owned: the Fmi2Slave subclass, this instance's slave */
    PyObject *queue;             /* owned: the slave's log_queue (a list) */
    PyObject *m_get_real, *m_set_real, *m_get_integer, *m_set_integer, *m_do_step;
    PyObject *strings;           /* owned: the values of the last fmi2GetString (kept alive) */
} Instance;
/* the shared entry points of fmi2_runtime.c read an Instance as its RtInstance */
typedef char rt_comes_first[offsetof(Instance, rt) == 0 ? 1 : -1];

/* the payload of an FMU-state box */
typedef struct {
    PyObject *obj;               /* owned: the slave's state object (with its "lifecycle") */
    PyObject *blob;              /* owned: its serialised bytes, made on demand (or NULL) */
    int recorded;                /* time below is the one it was taken at */
    double time;
} PyState;

/* The lifecycle state is the binary's, not the slave's: fmi2GetFMUstate writes its FMI 2.0
 * name into the slave's state (a dict) as "lifecycle", so that it is serialised with the
 * rest; the slave checks it (one of the states fmi2GetFMUstate is allowed in, consistent
 * with the slave's initialisation) and fmi2SetFMUstate restores it -- also into a fresh
 * instance (docs/robustness.md). */
#define LIFECYCLE_KEY "lifecycle"

/* the state bit of a checked state object's lifecycle name; 0 if it has none */
static int lifecycle_of(Instance *c, PyObject *obj) {
    PyObject *name = PyDict_Check(obj) ? PyDict_GetItemString(obj, LIFECYCLE_KEY) : NULL;
    const char *text = name && PyUnicode_Check(name) ? PyUnicode_AsUTF8(name) : NULL;
    PyErr_Clear();
    if (!text) return 0;
    for (int k = 0; k < RT_N_STATES; k++)
        if (strcmp(text, rt_state_name(&c->rt, 1 << k)) == 0) return 1 << k;
    return 0;
}

#define PYSTATE(box) ((PyState *)(void *)(box)->bytes)
#define CHECK(comp, function) RT_CHECK(Instance, comp, function)
#define NOT_NULL(p, function, what) RT_NOT_NULL(p, function, what)
#define NUM(v) PDO_REPR(v)

/* ------------------------------------------------------------ Python */
/* The Python ABI: this binary is compiled against the headers of one Python major.minor
 * (PY_MAJOR_VERSION, PY_MINOR_VERSION); run by another its structures and macros are wrong
 * (undefined behaviour). fmi2Instantiate compares the running interpreter's Py_GetVersion()
 * ("3.11.2 (main, ...)") with them and refuses on a mismatch. Py_GetVersion is referenced
 * weakly: a host without Python at all is refused too, before any other Python call.
 * PDO_PY_MINOR_OVERRIDE: a build for tests that claims another minor version. */
#ifdef PDO_PY_MINOR_OVERRIDE
#define PDO_PY_MINOR PDO_PY_MINOR_OVERRIDE
#else
#define PDO_PY_MINOR PY_MINOR_VERSION
#endif
#pragma weak Py_GetVersion

/* NULL if the running Python is the one built for, else why (in buf) */
static const char *python_mismatch(char *buf, size_t n) {
    if (!Py_GetVersion) {
        snprintf(buf, n, "no Python interpreter in the host process: allowed a host that "
                 "provides Python %d.%d (libpython%d.%d), e.g. fmpy on that Python",
                 PY_MAJOR_VERSION, PDO_PY_MINOR, PY_MAJOR_VERSION, PDO_PY_MINOR);
        return buf;
    }
    const char *v = Py_GetVersion();
    char *end;
    long major = strtol(v, &end, 10), minor = -1;
    if (end != v && *end == '.') {
        const char *p = end + 1;
        minor = strtol(p, &end, 10);
        if (end == p) minor = -1;
    }
    if (major == PY_MAJOR_VERSION && minor == PDO_PY_MINOR) return NULL;
    snprintf(buf, n, "the host's Python is %.*s: allowed Python %d.%d (the Python this binary "
             "was built for; rebuild the FMU with that Python's pdo-fmu)",
             (int)strcspn(v, " "), v, PY_MAJOR_VERSION, PDO_PY_MINOR);
    return buf;
}

/* start the interpreter if the host has not (once, whichever thread comes first) */
static pthread_mutex_t init_lock = PTHREAD_MUTEX_INITIALIZER;
static void ensure_python(void) {
    pthread_mutex_lock(&init_lock);
    if (!Py_IsInitialized()) { /* a C host that loaded libpython but did not start it */
        Py_InitializeEx(0);
        PyEval_SaveThread(); /* release the GIL: every call below takes it */
    }
    pthread_mutex_unlock(&init_lock);
}

/* Forward the slave's log queue to the importer and empty it; the number of messages. The
 * messages are taken out of the queue first (a new list, the queue emptied), then logged:
 * the importer's logger may call back into this instance (and drain the queue again). */
static Py_ssize_t drain_log(Instance *c) {
    PyObject *q = c->queue;
    if (!q || !PyList_Check(q) || PyList_GET_SIZE(q) == 0) return 0;
    PyObject *saved_t, *saved_v, *saved_tb; /* a pending exception is kept for the caller */
    PyErr_Fetch(&saved_t, &saved_v, &saved_tb);
    Py_ssize_t n = PyList_GET_SIZE(q);
    PyObject *items = PyList_GetSlice(q, 0, n); /* owned: the messages, detached */
    if (!items || PyList_SetSlice(q, 0, n, NULL) < 0) {
        Py_XDECREF(items);
        PyErr_Clear();
        PyErr_Restore(saved_t, saved_v, saved_tb);
        return 0;
    }
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *m = PyList_GET_ITEM(items, i);
        PyObject *st = PyObject_GetAttrString(m, "status");
        PyObject *cat = PyObject_GetAttrString(m, "category");
        PyObject *msg = PyObject_GetAttrString(m, "msg");
        long status = st ? PyLong_AsLong(st) : (long)fmi2Error;
        PyObject *smsg = msg ? PyObject_Str(msg) : NULL;
        const char *ccat = cat && PyUnicode_Check(cat) ? PyUnicode_AsUTF8(cat) : NULL;
        const char *cmsg = smsg ? PyUnicode_AsUTF8(smsg) : NULL;
        PyErr_Clear();
        if (status < fmi2OK || status > fmi2Pending) status = fmi2Error;
        rt_log_text(&c->rt, (fmi2Status)status, ccat, cmsg ? cmsg : "(a log message that is not text)");
        Py_XDECREF(st); Py_XDECREF(cat); Py_XDECREF(msg); Py_XDECREF(smsg);
        PyErr_Clear();
    }
    Py_DECREF(items);
    PyErr_Restore(saved_t, saved_v, saved_tb);
    return n;
}

/* the pending Python exception as "<type>: <message>" into buf; clears it */
static void exception_text(char *buf, size_t n) {
    PyObject *t, *v, *tb, *s = NULL;
    const char *text = NULL, *tname = "an error without an exception";
    PyErr_Fetch(&t, &v, &tb);
    PyErr_NormalizeException(&t, &v, &tb);
    if (t && PyType_Check(t)) tname = ((PyTypeObject *)t)->tp_name;
    if (v && (s = PyObject_Str(v)) != NULL) text = PyUnicode_AsUTF8(s);
    if (!text) { PyErr_Clear(); text = "(no message)"; }
    snprintf(buf, n, "%s: %s", tname, text);
    Py_XDECREF(s); Py_XDECREF(t); Py_XDECREF(v); Py_XDECREF(tb);
}

/* a Python exception in `function`: the slave's messages, then fmi2Error naming both */
static fmi2Status py_fail(Instance *c, const char *function) {
    char text[900];
    drain_log(c);
    exception_text(text, sizeof text);
    return rt_fail(&c->rt, "%s: %s", function, text);
}

/* the Fmi2Slave subclass defined in `module` (deepest in the hierarchy), new reference */
static PyObject *find_class(PyObject *module, const char *modname) {
    PyObject *pf = PyImport_ImportModule("pythonfmu.fmi2slave"), *base, *best = NULL;
    if (!pf) return NULL;
    base = PyObject_GetAttrString(pf, "Fmi2Slave");
    Py_DECREF(pf);
    if (!base) return NULL;
    PyObject *dict = PyModule_GetDict(module), *key, *val; /* borrowed */
    Py_ssize_t pos = 0, depth = -1;
    while (PyDict_Next(dict, &pos, &key, &val)) {
        if (!PyType_Check(val) || val == base || PyObject_IsSubclass(val, base) != 1) {
            PyErr_Clear();
            continue;
        }
        PyObject *mod = PyObject_GetAttrString(val, "__module__");
        const char *mname = mod && PyUnicode_Check(mod) ? PyUnicode_AsUTF8(mod) : NULL;
        int own = mname && strcmp(mname, modname) == 0;
        Py_XDECREF(mod);
        PyErr_Clear();
        Py_ssize_t d = PyTuple_GET_SIZE(((PyTypeObject *)val)->tp_mro);
        if (own && d > depth) { depth = d; best = val; }
    }
    Py_DECREF(base);
    if (!best) {
        PyErr_Format(PyExc_LookupError, "module %s defines no subclass of pythonfmu's Fmi2Slave",
                     modname);
        return NULL;
    }
    Py_INCREF(best);
    return best;
}

/* import the slave module (once per process) and take its class; 0 or -1 (exception set) */
static int load_class(Instance *c) {
    char modname[256] = {0};
    size_t len = strlen(c->rt.resources) + sizeof "/slavemodule.txt";
    char *path = malloc(len); /* any length of folder name */
    if (!path) { PyErr_NoMemory(); return -1; }
    snprintf(path, len, "%s/slavemodule.txt", c->rt.resources);
    FILE *f = fopen(path, "r");
    if (!f) {
        PyErr_Format(PyExc_FileNotFoundError, "cannot read %s (the name of the slave module)", path);
        free(path);
        return -1;
    }
    if (!fgets(modname, sizeof modname, f)) modname[0] = 0;
    fclose(f);
    modname[strcspn(modname, "\r\n")] = 0;
    if (!modname[0]) {
        PyErr_Format(PyExc_ValueError, "%s names no module", path);
        free(path);
        return -1;
    }
    free(path);
    PyObject *name = PyUnicode_FromString(modname);
    if (!name) return -1;
    PyObject *module = PyImport_GetModule(name); /* already imported: taken as it is */
    if (!module && !PyErr_Occurred()) {
        PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
        PyObject *dir = PyUnicode_DecodeFSDefault(c->rt.resources);
        int added = 0;
        if (dir && sys_path && PyList_Check(sys_path) && PySequence_Contains(sys_path, dir) == 0)
            added = PyList_Insert(sys_path, 0, dir) == 0;
        if (dir && sys_path) module = PyImport_Import(name);
        if (added) { /* the module knows its folder now; sys.path stays as the host had it */
            PyObject *t, *v, *tb;
            PyErr_Fetch(&t, &v, &tb);
            Py_ssize_t k = PySequence_Index(sys_path, dir);
            if (k >= 0) PySequence_DelItem(sys_path, k);
            PyErr_Clear();
            PyErr_Restore(t, v, tb);
        }
        Py_XDECREF(dir);
    }
    Py_DECREF(name);
    if (!module) return -1;
    c->cls = find_class(module, modname);
    Py_DECREF(module);
    if (!c->cls) return -1;
    PyObject *guid = PyObject_GetAttrString(c->cls, "GUID");
    if (!guid) PyErr_Clear();
    else if (PyUnicode_Check(guid) && PyUnicode_CompareWithASCIIString(guid, MODEL_GUID) != 0) {
        PyErr_Format(PyExc_ValueError, "the slave class has GUID %U, not this FMU's %s (another "
                     "build's module %s)", guid, MODEL_GUID, modname);
        Py_DECREF(guid);
        return -1;
    }
    Py_XDECREF(guid);
    return 0;
}

static void drop_slave(Instance *c) {
    Py_CLEAR(c->slave);
    Py_CLEAR(c->queue);
    Py_CLEAR(c->m_get_real);
    Py_CLEAR(c->m_set_real);
    Py_CLEAR(c->m_get_integer);
    Py_CLEAR(c->m_set_integer);
    Py_CLEAR(c->m_do_step);
    Py_CLEAR(c->strings);
}

/* A fresh slave object of the class (instantiate, reset); 0 or -1 (exception set). All or
 * nothing: the instance takes the new slave and its bound methods only when every one was
 * found (a failure keeps the previous slave, or none). The instance name (UTF-8 by FMI 2.0;
 * other bytes replaced) and the resources folder (the file system's encoding, any bytes:
 * PyUnicode_DecodeFSDefault, as os.fsdecode) are passed as str. */
static int new_slave(Instance *c) {
    PyObject *args = PyTuple_New(0);
    PyObject *name = PyUnicode_DecodeUTF8(c->rt.name, (Py_ssize_t)strlen(c->rt.name), "replace");
    PyObject *res = name ? PyUnicode_DecodeFSDefault(c->rt.resources) : NULL;
    PyObject *kwargs = res ? Py_BuildValue("{s:O,s:O,s:O}", "instance_name", name, "resources",
                                           res, "visible", Py_False) : NULL;
    PyObject *slave = args && kwargs ? PyObject_Call(c->cls, args, kwargs) : NULL;
    Py_XDECREF(args);
    Py_XDECREF(kwargs);
    Py_XDECREF(name);
    Py_XDECREF(res);
    if (!slave) return -1;
    PyObject *queue = PyObject_GetAttrString(slave, "log_queue");
    if (queue && !PyList_Check(queue)) Py_CLEAR(queue);
    PyErr_Clear();
    PyObject *m[5] = {NULL};
    static const char *const names[5] = {"get_real", "set_real", "get_integer", "set_integer",
                                         "do_step"};
    for (int k = 0; k < 5; k++)
        if (!(m[k] = PyObject_GetAttrString(slave, names[k]))) {
            for (int j = 0; j < k; j++) Py_DECREF(m[j]);
            Py_XDECREF(queue);
            Py_DECREF(slave);
            return -1;
        }
    drop_slave(c);
    c->slave = slave;
    c->queue = queue;
    c->m_get_real = m[0];
    c->m_set_real = m[1];
    c->m_get_integer = m[2];
    c->m_set_integer = m[3];
    c->m_do_step = m[4];
    return 0;
}

/* the slave (or a bound method) is missing -- never expected (new_slave is all or nothing),
 * but a NULL is never passed to Python: a RuntimeError naming what is missing */
static int missing(const void *p, const char *what) {
    if (p) return 0;
    PyErr_Format(PyExc_RuntimeError, "the slave has no %s (its creation failed): allowed "
                 "fmi2Reset or fmi2FreeInstance", what);
    return 1;
}

/* slave.method(*args): a new reference, or NULL with the exception set */
static PyObject *call_method(Instance *c, const char *method, PyObject *args) {
    if (!args) return NULL;
    if (missing(c->slave, "object")) { Py_DECREF(args); return NULL; }
    PyObject *m = PyObject_GetAttrString(c->slave, method);
    PyObject *r = m ? PyObject_Call(m, args, NULL) : NULL;
    Py_XDECREF(m);
    Py_DECREF(args);
    return r;
}

/* run a slave method without a result of interest; fmi2OK or fmi2Error */
static fmi2Status simple(Instance *c, const char *function, const char *method, PyObject *args) {
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *r = call_method(c, method, args ? args : PyTuple_New(0));
    fmi2Status st = fmi2OK;
    if (!r) st = py_fail(c, function);
    else { Py_DECREF(r); drain_log(c); }
    PyGILState_Release(gil);
    return st;
}

static void free_boxes(Instance *c) {
    for (RtBox *b = c->rt.boxes; b; b = b->next) {
        Py_CLEAR(PYSTATE(b)->obj);
        Py_CLEAR(PYSTATE(b)->blob);
    }
}

static void free_instance(Instance *c) {
    if (Py_IsInitialized()) {
        PyGILState_STATE gil = PyGILState_Ensure();
        free_boxes(c);
        drop_slave(c);
        Py_CLEAR(c->cls);
        PyGILState_Release(gil);
    }
    rt_release(&c->rt);
    free(c);
}

/* ------------------------------------------------------ FMI 2.0 API */
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)visible;
    RtInstance rt;
    if (rt_instantiate(&rt, name, type, guid, MODEL_GUID, res, 1, cb, logging) != 0) return NULL;
    Instance *c = calloc(1, sizeof *c);
    if (!c) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: out of memory");
        rt_release(&rt);
        return NULL;
    }
    c->rt = rt;
    char why[400];
    if (python_mismatch(why, sizeof why)) { /* before any other Python call (docs/design.md §2) */
        rt_log(&c->rt, fmi2Error, "fmi2Instantiate refused: %s", why);
        rt_release(&c->rt);
        free(c);
        return NULL;
    }
    ensure_python();
    PyGILState_STATE gil = PyGILState_Ensure();
    if (load_class(c) != 0 || new_slave(c) != 0) {
        char text[900];
        drain_log(c);
        exception_text(text, sizeof text);
        rt_log(&c->rt, fmi2Error, "fmi2Instantiate refused: the slave of %s could not be made "
               "from %s: %s", MODEL_NAME, c->rt.resources, text);
        PyGILState_Release(gil);
        free_instance(c);
        return NULL;
    }
    drain_log(c);
    PyGILState_Release(gil);
    if (rt_register(c) != 0) { /* every later call checks the registry (rt_live) */
        rt_log(&c->rt, fmi2Error, "fmi2Instantiate: out of memory");
        free_instance(c);
        return NULL;
    }
    return c;
}

/* a second fmi2FreeInstance, or any call after it, is refused by the registry (rt_live) */
void fmi2FreeInstance(fmi2Component comp) { RT_FREE_INSTANCE(Instance, comp, free_instance); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    CHECK(comp, fmi2SetupExperiment);
    if (!isfinite(start))
        return rt_fail(&c->rt, "fmi2SetupExperiment: startTime = %s is invalid: allowed a finite "
                       "real number", NUM(start));
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *args = Py_BuildValue("(dNN)", start,
                                   stopDef ? PyFloat_FromDouble(stop) : Py_NewRef(Py_None),
                                   tolDef ? PyFloat_FromDouble(tol) : Py_NewRef(Py_None));
    PyGILState_Release(gil);
    fmi2Status st = simple(c, "fmi2SetupExperiment", "setup_experiment", args);
    if (st == fmi2OK) c->rt.time = start;
    return st;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2EnterInitializationMode);
    fmi2Status st = simple(c, "fmi2EnterInitializationMode", "enter_initialization_mode", NULL);
    if (st == fmi2OK) c->rt.state = InitializationMode;
    return st;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    CHECK(comp, fmi2ExitInitializationMode);
    fmi2Status st = simple(c, "fmi2ExitInitializationMode", "exit_initialization_mode", NULL);
    if (st == fmi2OK) c->rt.state = StepComplete;
    return st;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    CHECK(comp, fmi2Terminate);
    fmi2Status st = simple(c, "fmi2Terminate", "terminate", NULL);
    if (st == fmi2OK) c->rt.state = Terminated;
    return st;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    CHECK(comp, fmi2Reset);
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status st = fmi2OK;
    if (new_slave(c) != 0) st = py_fail(c, "fmi2Reset");
    else {
        drain_log(c);
        c->rt.state = Instantiated;
        c->rt.time = 0.0;
        c->rt.failure[0] = 0;
    }
    PyGILState_Release(gil);
    return st;
}

/* --------------------------------------------------- get and set */
static PyObject *vr_list(const fmi2ValueReference vr[], size_t n) {
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; ++i) {
        PyObject *x = PyLong_FromUnsignedLong(vr[i]);
        if (!x) { Py_CLEAR(l); break; }
        PyList_SET_ITEM(l, (Py_ssize_t)i, x);
    }
    return l;
}

enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };

static PyObject *value_list(int type, const void *v, size_t n) {
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; ++i) {
        PyObject *x;
        switch (type) {
        case T_REAL: x = PyFloat_FromDouble(((const fmi2Real *)v)[i]); break;
        case T_INTEGER: x = PyLong_FromLong(((const fmi2Integer *)v)[i]); break;
        case T_BOOLEAN: x = PyBool_FromLong(((const fmi2Boolean *)v)[i]); break;
        default: {
            const char *s = ((const fmi2String *)v)[i];
            if (!s) {
                PyErr_Format(PyExc_ValueError, "value[%zu] = NULL is invalid: allowed a string", i);
                x = NULL;
            } else x = PyUnicode_FromString(s);
        }
        }
        if (!x) { Py_CLEAR(l); break; }
        PyList_SET_ITEM(l, (Py_ssize_t)i, x);
    }
    return l;
}

static fmi2Status set_values(Instance *c, const char *function, PyObject *method,
                             const char *name, int type, const fmi2ValueReference vr[], size_t n,
                             const void *v) {
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, function, "vr[]");
    NOT_NULL(v, function, "value[]");
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *vrs = vr_list(vr, n), *vals = vrs ? value_list(type, v, n) : NULL, *r = NULL;
    if (vals) {
        if (method) r = PyObject_CallFunctionObjArgs(method, vrs, vals, NULL);
        else r = call_method(c, name, PyTuple_Pack(2, vrs, vals));
    }
    Py_XDECREF(vrs);
    Py_XDECREF(vals);
    fmi2Status st = fmi2OK;
    if (!r) st = py_fail(c, function);
    else { Py_DECREF(r); drain_log(c); }
    PyGILState_Release(gil);
    return st;
}

static int take_value(int type, PyObject *item, void *v, size_t i, PyObject *keep) {
    switch (type) {
    case T_REAL: {
        double x = PyFloat_AsDouble(item);
        if (x == -1.0 && PyErr_Occurred()) return -1;
        ((fmi2Real *)v)[i] = x;
        return 0;
    }
    case T_INTEGER: {
        long x = PyLong_AsLong(item);
        if (x == -1 && PyErr_Occurred()) return -1;
        if (x < -2147483647L - 1 || x > 2147483647L) {
            PyErr_Format(PyExc_OverflowError, "%ld is not an fmi2Integer", x);
            return -1;
        }
        ((fmi2Integer *)v)[i] = (fmi2Integer)x;
        return 0;
    }
    case T_BOOLEAN: {
        int x = PyObject_IsTrue(item);
        if (x < 0) return -1;
        ((fmi2Boolean *)v)[i] = x ? fmi2True : fmi2False;
        return 0;
    }
    default: {
        const char *s = PyUnicode_Check(item) ? PyUnicode_AsUTF8(item) : NULL;
        if (!s) {
            if (!PyErr_Occurred()) PyErr_Format(PyExc_TypeError, "%R is not a string", item);
            return -1;
        }
        (void)keep; /* the list holding the strings is kept by the instance */
        ((fmi2String *)v)[i] = s;
        return 0;
    }
    }
}

static fmi2Status get_values(Instance *c, const char *function, PyObject *method,
                             const char *name, int type, const fmi2ValueReference vr[], size_t n,
                             void *v) {
    if (n == 0) return fmi2OK;
    NOT_NULL(vr, function, "vr[]");
    NOT_NULL(v, function, "value[]");
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *vrs = vr_list(vr, n), *r = NULL;
    if (vrs) {
        if (method) r = PyObject_CallOneArg(method, vrs);
        else r = call_method(c, name, PyTuple_Pack(1, vrs));
    }
    Py_XDECREF(vrs);
    if (r && (!PyList_Check(r) || (size_t)PyList_GET_SIZE(r) != n)) {
        PyErr_Format(PyExc_TypeError, "%s returned %.200R: allowed a list of %zu values", name,
                     r, n);
        Py_CLEAR(r);
    }
    for (size_t i = 0; r && i < n; ++i)
        if (take_value(type, PyList_GET_ITEM(r, (Py_ssize_t)i), v, i, r) != 0) Py_CLEAR(r);
    fmi2Status st = fmi2OK;
    if (!r) st = py_fail(c, function);
    else {
        if (type == T_STRING) Py_XSETREF(c->strings, r); /* valid until the next call */
        else Py_DECREF(r);
        drain_log(c);
    }
    PyGILState_Release(gil);
    return st;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CHECK(comp, fmi2GetReal);
    return get_values(c, "fmi2GetReal", c->m_get_real, "get_real", T_REAL, vr, n, v);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    CHECK(comp, fmi2GetInteger);
    return get_values(c, "fmi2GetInteger", c->m_get_integer, "get_integer", T_INTEGER, vr, n, v);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    CHECK(comp, fmi2GetBoolean);
    return get_values(c, "fmi2GetBoolean", NULL, "get_boolean", T_BOOLEAN, vr, n, v);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    CHECK(comp, fmi2GetString);
    return get_values(c, "fmi2GetString", NULL, "get_string", T_STRING, vr, n, (void *)v);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    CHECK(comp, fmi2SetReal);
    return set_values(c, "fmi2SetReal", c->m_set_real, "set_real", T_REAL, vr, n, v);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    CHECK(comp, fmi2SetInteger);
    return set_values(c, "fmi2SetInteger", c->m_set_integer, "set_integer", T_INTEGER, vr, n, v);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    CHECK(comp, fmi2SetBoolean);
    return set_values(c, "fmi2SetBoolean", NULL, "set_boolean", T_BOOLEAN, vr, n, v);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    CHECK(comp, fmi2SetString);
    return set_values(c, "fmi2SetString", NULL, "set_string", T_STRING, vr, n, (const void *)v);
}

/* ------------------------------------------------------------ step */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    (void)noPrior;
    CHECK(comp, fmi2DoStep);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *pt = PyFloat_FromDouble(t), *ph = PyFloat_FromDouble(h), *r = NULL;
    if (pt && ph && !missing(c->m_do_step, "do_step method"))
        r = PyObject_CallFunctionObjArgs(c->m_do_step, pt, ph, NULL);
    Py_XDECREF(pt);
    Py_XDECREF(ph);
    int ok = r ? PyObject_IsTrue(r) : -1;
    Py_XDECREF(r);
    fmi2Status st;
    if (ok < 0) st = py_fail(c, "fmi2DoStep");
    else if (ok) {
        drain_log(c);
        c->rt.time += h;
        st = fmi2OK;
    } else {
        if (drain_log(c) == 0) /* the slave said nothing: say at least what was refused */
            rt_log(&c->rt, fmi2Discard, "fmi2DoStep refused: the slave's do_step(%s, %s) returned "
                   "False (the step is not taken)", NUM(t), NUM(h));
        c->rt.state = StepFailed;
        st = fmi2Discard;
    }
    PyGILState_Release(gil);
    return st;
}

/* ------------------------------------------------- not provided */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    CHECK(comp, fmi2SetRealInputDerivatives);
    return rt_fail(&c->rt, "fmi2SetRealInputDerivatives is invalid: allowed never "
                   "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    CHECK(comp, fmi2GetRealOutputDerivatives);
    return rt_fail(&c->rt, "fmi2GetRealOutputDerivatives is invalid: allowed never "
                   "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    CHECK(comp, fmi2GetDirectionalDerivative);
    return rt_fail(&c->rt, "fmi2GetDirectionalDerivative is invalid: allowed never "
                   "(providesDirectionalDerivative = false)");
}

/* ------------------------------------------------------ FMU states */
static RtBox *new_box(Instance *c) {
    RtBox *b = rt_box_new(&c->rt, sizeof(PyState));
    if (b) memset(PYSTATE(b), 0, sizeof(PyState));
    return b;
}

static void drop_box(Instance *c, RtBox *b) {
    Py_CLEAR(PYSTATE(b)->obj);
    Py_CLEAR(PYSTATE(b)->blob);
    rt_box_drop(&c->rt, b);
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2GetFMUstate);
    NOT_NULL(state, "fmi2GetFMUstate", "FMUstate");
    RtBox *b = NULL;
    if (*state && !(b = rt_box_find(&c->rt, *state))) /* a state of ours is overwritten (FMI 2.0 §2.1.8) */
        return rt_fail(&c->rt, "fmi2GetFMUstate: *FMUstate = %p " RT_NOT_OURS " (or NULL)", *state);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *obj = call_method(c, "_get_fmu_state", PyTuple_New(0));
    if (obj && PyDict_Check(obj)) {
        PyObject *name = PyUnicode_FromString(rt_state_name(&c->rt, c->rt.state));
        if (!name || PyDict_SetItemString(obj, LIFECYCLE_KEY, name) < 0) Py_CLEAR(obj);
        Py_XDECREF(name);
    }
    fmi2Status st = fmi2OK;
    if (!obj) st = py_fail(c, "fmi2GetFMUstate");
    else if (!b && !(b = new_box(c))) {
        Py_DECREF(obj);
        st = rt_fail(&c->rt, "fmi2GetFMUstate: out of memory");
    } else {
        PyState *p = PYSTATE(b);
        Py_XSETREF(p->obj, obj); /* a handle passed back is reused */
        Py_CLEAR(p->blob);
        p->recorded = 1;
        p->time = c->rt.time;
        *state = b;
        drain_log(c);
    }
    PyGILState_Release(gil);
    return st;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    CHECK(comp, fmi2SetFMUstate);
    if (!state)
        return rt_fail(&c->rt, "fmi2SetFMUstate is invalid with a null state: allowed a state "
                       "from fmi2GetFMUstate");
    RtBox *b = rt_box_find(&c->rt, state);
    if (!b) return rt_fail(&c->rt, "fmi2SetFMUstate: FMUstate = %p " RT_NOT_OURS, state);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyState *p = PYSTATE(b);
    PyObject *r = call_method(c, "_set_fmu_state", PyTuple_Pack(1, p->obj));
    fmi2Status st = fmi2OK;
    if (!r) st = py_fail(c, "fmi2SetFMUstate");
    else {
        Py_DECREF(r);
        drain_log(c);
        int lifecycle = lifecycle_of(c, p->obj); /* checked by the slave's _set_fmu_state */
        if (p->recorded) c->rt.time = p->time;
        else { /* deserialised bytes: the slave's own time */
            PyObject *t = PyObject_GetAttrString(c->slave, "time");
            double x = t ? PyFloat_AsDouble(t) : NAN;
            Py_XDECREF(t);
            PyErr_Clear();
            if (isfinite(x)) c->rt.time = x;
        }
        if (lifecycle) c->rt.state = lifecycle;
        else if (!(c->rt.state & (Instantiated | InitializationMode))) /* (a foreign slave) */
            c->rt.state = StepComplete;
        c->rt.failure[0] = 0;
        if (c->rt.state == Error)
            snprintf(c->rt.failure, sizeof c->rt.failure,
                     "(restored from an FMU state taken in state Error)");
    }
    PyGILState_Release(gil);
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    CHECK(comp, fmi2FreeFMUstate);
    if (!state || !*state) return fmi2OK;
    RtBox *b = rt_box_find(&c->rt, *state);
    if (!b)
        return rt_fail(&c->rt, "fmi2FreeFMUstate: *FMUstate = %p " RT_NOT_OURS " (nothing is freed)",
                       *state);
    PyGILState_STATE gil = PyGILState_Ensure();
    drop_box(c, b);
    PyGILState_Release(gil);
    *state = NULL;
    return fmi2OK;
}

/* the serialised bytes of a box (made once, kept with it): borrowed, or NULL with an exception */
static PyObject *state_blob(Instance *c, RtBox *b) {
    PyState *p = PYSTATE(b);
    if (!p->blob) {
        PyObject *f = PyObject_GetAttrString(c->cls, "_fmu_state_to_bytes");
        PyObject *r = f ? PyObject_CallOneArg(f, p->obj) : NULL;
        Py_XDECREF(f);
        if (r && !PyBytes_Check(r)) {
            PyErr_Format(PyExc_TypeError, "_fmu_state_to_bytes returned %.200R: allowed bytes", r);
            Py_CLEAR(r);
        }
        p->blob = r;
    }
    return p->blob;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    CHECK(comp, fmi2SerializedFMUstateSize);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    NOT_NULL(state, "fmi2SerializedFMUstateSize", "FMUstate");
    RtBox *b = rt_box_find(&c->rt, state);
    if (!b) return rt_fail(&c->rt, "fmi2SerializedFMUstateSize: FMUstate = %p " RT_NOT_OURS, state);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *blob = state_blob(c, b);
    fmi2Status st = fmi2OK;
    if (!blob) st = py_fail(c, "fmi2SerializedFMUstateSize");
    else *size = (size_t)PyBytes_GET_SIZE(blob);
    PyGILState_Release(gil);
    return st;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(comp, fmi2SerializeFMUstate);
    NOT_NULL(state, "fmi2SerializeFMUstate", "FMUstate");
    NOT_NULL(bytes, "fmi2SerializeFMUstate", "serializedState[]");
    RtBox *b = rt_box_find(&c->rt, state);
    if (!b) return rt_fail(&c->rt, "fmi2SerializeFMUstate: FMUstate = %p " RT_NOT_OURS, state);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *blob = state_blob(c, b);
    fmi2Status st = fmi2OK;
    if (!blob) st = py_fail(c, "fmi2SerializeFMUstate");
    else if ((size_t)PyBytes_GET_SIZE(blob) > size)
        st = rt_fail(&c->rt, "fmi2SerializeFMUstate size = %zu is invalid: allowed %zu (from "
                     "fmi2SerializedFMUstateSize)", size, (size_t)PyBytes_GET_SIZE(blob));
    else memcpy(bytes, PyBytes_AS_STRING(blob), (size_t)PyBytes_GET_SIZE(blob));
    PyGILState_Release(gil);
    return st;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    CHECK(comp, fmi2DeSerializeFMUstate);
    NOT_NULL(bytes, "fmi2DeSerializeFMUstate", "serializedState[]");
    NOT_NULL(state, "fmi2DeSerializeFMUstate", "FMUstate");
    RtBox *b = *state ? rt_box_find(&c->rt, *state) : NULL; /* a state of ours: reused */
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *blob = PyBytes_FromStringAndSize(bytes, (Py_ssize_t)size), *obj = NULL;
    if (blob) {
        PyObject *f = PyObject_GetAttrString(c->cls, "_fmu_state_from_bytes");
        obj = f ? PyObject_CallOneArg(f, blob) : NULL;
        Py_XDECREF(f);
    }
    fmi2Status st = fmi2OK;
    if (!obj) st = py_fail(c, "fmi2DeSerializeFMUstate");
    else if (!b && !(b = new_box(c))) st = rt_fail(&c->rt, "fmi2DeSerializeFMUstate: out of memory");
    else {
        PyState *p = PYSTATE(b);
        Py_XSETREF(p->obj, obj);
        Py_XSETREF(p->blob, blob);
        blob = obj = NULL;
        p->recorded = 0;
        *state = b;
        drain_log(c);
    }
    Py_XDECREF(obj);
    Py_XDECREF(blob);
    PyGILState_Release(gil);
    return st;
}
