/*
 * A closed-loop host for the native PDO FMUs on every platform (test asset of
 * tests/fmi/test_platforms.py): FMI 2.0, FMI 3.0 in Step Mode, and the clocked FMI 3.0 pair
 * through Event Mode, in the calling sequences of docs/design.md §3 and §6. It is plain C99
 * on the C library and the system's loader only (dlopen, or LoadLibrary on Windows), so the
 * same file is cross-built for each platform and run there (natively, under wine, under
 * qemu-user) with no Python anywhere in the process.
 *
 * usage: platform_host SPEC   (SPEC: a text file of cases, one setting per line)
 *
 *   case NAME                 start a case (forgets the settings of the one before)
 *   fmi 2|3                   FMI major version of both FMUs
 *   clocked 0|1               FMI 3.0 only: the clocked pair (Event Mode at every tick)
 *   lib beam|ctrl PATH        the shared library of the ModalBeam / PulseController FMU
 *   token beam|ctrl TEXT      its GUID (FMI 2.0) or instantiationToken (FMI 3.0)
 *   resources beam|ctrl URI   fmi2ResourceLocation / resourcePath (default: none)
 *   m M                       number of modes (elements of x, xdot, v)
 *   n N | k K | ts HEX        N samples of Ts, K communication steps each
 *   record R                  print the states at samples n <= R (and at n = N)
 *   vr NAME VR                value references: beam_y beam_impulse beam_x beam_xdot beam_v
 *                             ctrl_y ctrl_impulse ctrl_b (FMI 2.0: x, xdot, v by their first
 *                             element; FMI 3.0: the arrays) beam_clock ctrl_clock (clocked)
 *   set beam|ctrl r|i VR COUNT V1 ... VCOUNT   a parameter (r: doubles, i: integers);
 *                             FMI 2.0: COUNT 1; set after setupExperiment / in
 *                             Initialization Mode, as the master does
 *   flips 0|1                 1: after the loop, every bit of each FMU's serialised state
 *                             flipped in turn and deserialised, then the state restored
 *                             into a fresh instance (docs/robustness.md)
 *   run                       run the case
 *
 * Doubles (HEX) are the 16 hex digits of their IEEE 754 bits, in the SPEC and the output, so
 * that no C runtime's decimal or %a conversion is involved and platforms compare bit for bit.
 * Output per case: "case NAME", "bits" and the N+1 bits (1 for b = +1, 0 for -1), a line
 * "row n x[1..M] xdot[1..M] v[1..M]" (HEX) per printed sample, "interval HEX Q" (clocked: the
 * controller's fmi3GetIntervalDecimal), "us_per_step T" (the loop only), with flips "flips
 * beam|ctrl BITS ACCEPTED UNLOGGED RESTORED" (the flips deserialised with OK, those refused
 * without a log line, the status of restoring the good bytes after them) and "fresh
 * beam|ctrl STATUS SAME" (the state in a fresh instance: the status of restoring it and
 * stepping once more in both, 1 if beam y / controller impulse read the same bits in both
 * before and after that step), and "end".
 * Exit status 0, or 2 for a bad SPEC, 3 for a library or function that cannot be loaded,
 * 4 for an FMI call answered above Warning (named on stderr).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
#include <dlfcn.h>
#include <time.h>
#endif

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define MAX_MODES 16
#define MAX_SETS 64
#define MAX_VALUES 32

/* ------------------------------------------------------------------ platform */
static void *open_library(const char *path) {
#ifdef _WIN32
    return (void *)LoadLibraryA(path);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

static void *symbol(void *lib, const char *name) {
#ifdef _WIN32
    void *p = (void *)GetProcAddress((HMODULE)lib, name);
#else
    void *p = dlsym(lib, name);
#endif
    if (!p) {
        fprintf(stderr, "missing function %s\n", name);
        exit(3);
    }
    return p;
}

static double seconds(void) {
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
#endif
}

/* the bits of a double in hex, written by hand (no %a or %llx: their support differs
 * between C runtimes) */
static void put_hex(double v) {
    uint64_t u;
    char text[17];
    memcpy(&u, &v, sizeof u);
    for (int i = 15; i >= 0; i--, u >>= 4) text[i] = "0123456789abcdef"[u & 15];
    text[16] = 0;
    fputs(text, stdout);
}

/* a double from the 16 hex digits of its IEEE 754 bits (as put_hex writes them) */
static double get_hex(const char *text) {
    uint64_t u = 0;
    double v;
    for (const char *c = text; *c; c++) {
        int d = *c >= '0' && *c <= '9' ? *c - '0' : *c >= 'a' && *c <= 'f' ? *c - 'a' + 10 : -1;
        if (d < 0 || c - text >= 16) { fprintf(stderr, "bad hex double: %s\n", text); exit(2); }
        u = u << 4 | (uint64_t)d;
    }
    memcpy(&v, &u, sizeof v);
    return v;
}

/* ------------------------------------------------------------------ the case */
typedef struct {
    int fmu;                  /* 0 beam, 1 ctrl */
    int real;                 /* 1: r (Float64 / Real), 0: i (Int32 / Integer) */
    unsigned vr;
    int count;
    double r[MAX_VALUES];
    int i[MAX_VALUES];
} Setting;

typedef struct {
    char name[128];
    int fmi, clocked, m, k;
    long n, record;
    double ts;
    char lib[2][4096], token[2][512], resources[2][4096];
    unsigned beam_y, beam_impulse, beam_x, beam_xdot, beam_v, ctrl_y, ctrl_impulse, ctrl_b;
    unsigned beam_clock, ctrl_clock;
    int flips;
    int n_sets;
    Setting sets[MAX_SETS];
} Case;

/* the log lines so far; while `quiet` (the flips) they are counted, not printed */
static long n_logged;
static int quiet;

static void fail(const char *what, long j, int status) {
    fprintf(stderr, "%s returned status %d at communication point %ld\n", what, status, j);
    exit(4);
}

#define CHECK(call, what, j) do { int st_ = (int)(call); if (st_ > 1) fail(what, j, st_); } while (0)

static char *bits_buffer(long n) {
    char *bits = malloc((size_t)n + 2);
    if (!bits) { fprintf(stderr, "out of memory\n"); exit(2); }
    bits[n + 1] = 0;
    return bits;
}

static void print_row(long n, int m, const double *x, const double *xdot, const double *v) {
    printf("row %ld", n);
    const double *parts[3] = {x, xdot, v};
    for (int p = 0; p < 3; p++)
        for (int i = 0; i < m; i++) { putchar(' '); put_hex(parts[p][i]); }
    putchar('\n');
}

/* the bits, the recorded rows (row n for n <= record, then row record + 1 holding n = N) */
static void print_results(const Case *cs, const char *bits, const double *rows) {
    const int m = cs->m;
    printf("bits %s\n", bits);
    for (long n = 0; n <= cs->record && n <= cs->n; n++) {
        const double *r = rows + 3 * m * n;
        print_row(n, m, r, r + m, r + 2 * m);
    }
    if (cs->n > cs->record) {
        const double *r = rows + 3 * m * (cs->record + 1);
        print_row(cs->n, m, r, r + m, r + 2 * m);
    }
}

/* ------------------------------------------------------------------ FMI 2.0 */
static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                    fmi2String cat, fmi2String msg, ...) {
    (void)env; (void)cat;
    n_logged++;
    if (!quiet) fprintf(stderr, "[%s %d] %s\n", name, (int)s, msg);
}

typedef struct {
    fmi2Component c;
    fmi2SetRealTYPE *setReal;
    fmi2GetRealTYPE *getReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2GetIntegerTYPE *getInteger;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2GetFMUstateTYPE *getState;
    fmi2SetFMUstateTYPE *setState;
    fmi2FreeFMUstateTYPE *freeState;
    fmi2SerializedFMUstateSizeTYPE *stateSize;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2InstantiateTYPE *instantiate;
} Fmu2;

static fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

static Fmu2 load2(const Case *cs, int which) {
    static const char *ids[2] = {"ModalBeam", "PulseController"};
    Fmu2 f;
    void *lib = open_library(cs->lib[which]);
    if (!lib) { fprintf(stderr, "cannot load %s\n", cs->lib[which]); exit(3); }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    f.instantiate = instantiate;
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ =
        (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    f.setReal = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    f.getReal = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    f.setInteger = (fmi2SetIntegerTYPE *)symbol(lib, "fmi2SetInteger");
    f.getInteger = (fmi2GetIntegerTYPE *)symbol(lib, "fmi2GetInteger");
    f.doStep = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    f.terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    f.freeInstance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");
    f.getState = (fmi2GetFMUstateTYPE *)symbol(lib, "fmi2GetFMUstate");
    f.setState = (fmi2SetFMUstateTYPE *)symbol(lib, "fmi2SetFMUstate");
    f.freeState = (fmi2FreeFMUstateTYPE *)symbol(lib, "fmi2FreeFMUstate");
    f.stateSize = (fmi2SerializedFMUstateSizeTYPE *)symbol(lib, "fmi2SerializedFMUstateSize");
    f.serialize = (fmi2SerializeFMUstateTYPE *)symbol(lib, "fmi2SerializeFMUstate");
    f.deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol(lib, "fmi2DeSerializeFMUstate");
    const char *res = cs->resources[which][0] ? cs->resources[which] : NULL;
    f.c = instantiate(ids[which], fmi2CoSimulation, cs->token[which], res, &callbacks2,
                      fmi2False, fmi2False);
    if (!f.c) fail("fmi2Instantiate", 0, 3);
    CHECK(setup(f.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment", 0);
    for (int s = 0; s < cs->n_sets; s++) {
        const Setting *p = &cs->sets[s];
        if (p->fmu != which) continue;
        fmi2ValueReference vr = p->vr;
        if (p->real) CHECK(f.setReal(f.c, &vr, 1, p->r), "fmi2SetReal (parameter)", 0);
        else CHECK(f.setInteger(f.c, &vr, 1, p->i), "fmi2SetInteger (parameter)", 0);
    }
    CHECK(enter(f.c), "fmi2EnterInitializationMode", 0);
    CHECK(exit_(f.c), "fmi2ExitInitializationMode", 0);
    return f;
}

static unsigned char *bytes_buffer(size_t n) {
    unsigned char *p = malloc(n ? n : 1);
    if (!p) { fprintf(stderr, "out of memory\n"); exit(2); }
    return p;
}

/* every bit of the instance's serialised state flipped in turn and deserialised */
/* the good bytes in a fresh instance (instantiated only): the status of deserialise + set,
 * and whether `out` (value reference) reads the same there as in f, before and after one
 * more step of h in both */
static void fresh2(const Case *cs, int which, Fmu2 *f, const char *role, const unsigned char *good,
                   size_t size, fmi2ValueReference out, double t, double h) {
    static const char *ids[2] = {"ModalBeam", "PulseController"};
    const char *res = cs->resources[which][0] ? cs->resources[which] : NULL;
    fmi2Component g = f->instantiate(ids[which], fmi2CoSimulation, cs->token[which], res,
                                     &callbacks2, fmi2False, fmi2False);
    if (!g) fail("fmi2Instantiate (fresh)", 0, 3);
    fmi2FMUstate t_ = NULL;
    int st = f->deserialize(g, (const fmi2Byte *)good, size, &t_);
    if (st == fmi2OK) st = f->setState(g, t_);
    double a[2] = {0.0, 0.0}, b[2] = {1.0, 1.0};
    int same = 0;
    if (st == fmi2OK) {
        st |= f->getReal(f->c, &out, 1, &a[0]) | f->getReal(g, &out, 1, &b[0]);
        st |= f->doStep(f->c, t, h, fmi2True) | f->doStep(g, t, h, fmi2True);
        st |= f->getReal(f->c, &out, 1, &a[1]) | f->getReal(g, &out, 1, &b[1]);
        same = memcmp(a, b, sizeof a) == 0;
    }
    printf("fresh %s %d %d\n", role, st, same);
    f->freeState(g, &t_);
    f->freeInstance(g);
}

static void flips2(Fmu2 *f, const char *role) {
    fmi2FMUstate s = NULL, t = NULL;
    size_t size = 0;
    CHECK(f->getState(f->c, &s), "fmi2GetFMUstate", 0);
    CHECK(f->stateSize(f->c, s, &size), "fmi2SerializedFMUstateSize", 0);
    unsigned char *good = bytes_buffer(size), *bad = bytes_buffer(size);
    CHECK(f->serialize(f->c, s, (fmi2Byte *)good, size), "fmi2SerializeFMUstate", 0);
    long accepted = 0, unlogged = 0;
    quiet = 1;
    for (size_t bit = 0; bit < 8 * size; bit++) {
        memcpy(bad, good, size);
        bad[bit / 8] ^= (unsigned char)(1u << (bit % 8));
        long before = n_logged;
        t = NULL;
        if (f->deserialize(f->c, (const fmi2Byte *)bad, size, &t) == fmi2OK) {
            accepted++;
            f->freeState(f->c, &t);
        } else if (n_logged == before) unlogged++;
    }
    quiet = 0;
    t = NULL;
    int restored = f->deserialize(f->c, (const fmi2Byte *)good, size, &t);
    if (restored == fmi2OK) restored = f->setState(f->c, t);
    printf("flips %s %ld %ld %ld %d\n", role, (long)(8 * size), accepted, unlogged, restored);
    f->freeState(f->c, &t);
    f->freeState(f->c, &s);
    free(good);
    free(bad);
}

static void run2(const Case *cs) {
    Fmu2 beam = load2(cs, 0), ctrl = load2(cs, 1);
    const int m = cs->m, k = cs->k;
    const long total = cs->n * k;
    const double h = cs->ts / k;
    fmi2ValueReference states[3 * MAX_MODES];
    for (int i = 0; i < m; i++) {
        states[i] = cs->beam_x + (unsigned)i;
        states[m + i] = cs->beam_xdot + (unsigned)i;
        states[2 * m + i] = cs->beam_v + (unsigned)i;
    }
    const fmi2ValueReference by = cs->beam_y, bi = cs->beam_impulse;
    const fmi2ValueReference cy = cs->ctrl_y, ci = cs->ctrl_impulse, cb = cs->ctrl_b;
    char *bits = bits_buffer(cs->n);
    double *rows = malloc(sizeof(double) * 3 * (size_t)m * (size_t)(cs->record + 2));
    if (!rows) { fprintf(stderr, "out of memory\n"); exit(2); }
    double t0 = seconds();
    for (long j = 0; j <= total; j++) {
        double y, imp;
        fmi2Integer b;
        long n = j / k;
        int sample = j % k == 0;
        CHECK(beam.getReal(beam.c, &by, 1, &y), "fmi2GetReal (beam y)", j);
        if (sample && (n <= cs->record || n == cs->n)) {
            long row = n <= cs->record ? n : cs->record + 1;
            CHECK(beam.getReal(beam.c, states, (size_t)(3 * m), rows + 3 * m * row),
                  "fmi2GetReal (beam states)", j);
        }
        CHECK(ctrl.setReal(ctrl.c, &cy, 1, &y), "fmi2SetReal (controller y)", j);
        CHECK(ctrl.getInteger(ctrl.c, &cb, 1, &b), "fmi2GetInteger (controller b)", j);
        CHECK(ctrl.getReal(ctrl.c, &ci, 1, &imp), "fmi2GetReal (controller impulse)", j);
        CHECK(beam.setReal(beam.c, &bi, 1, &imp), "fmi2SetReal (beam impulse)", j);
        if (sample) bits[n] = b > 0 ? '1' : '0';
        if (j < total) {
            CHECK(beam.doStep(beam.c, j * h, h, fmi2True), "fmi2DoStep (beam)", j);
            CHECK(ctrl.doStep(ctrl.c, j * h, h, fmi2True), "fmi2DoStep (controller)", j);
        }
    }
    double secs = seconds() - t0;
    print_results(cs, bits, rows);
    printf("us_per_step %.6f\n", total ? secs / (double)total * 1e6 : 0.0);
    if (cs->flips) {
        flips2(&beam, "beam");
        flips2(&ctrl, "ctrl");
        for (int w = 0; w < 2; w++) { /* the restored state, in a fresh instance */
            Fmu2 *f = w ? &ctrl : &beam;
            fmi2FMUstate s = NULL;
            size_t size = 0;
            CHECK(f->getState(f->c, &s), "fmi2GetFMUstate", 0);
            CHECK(f->stateSize(f->c, s, &size), "fmi2SerializedFMUstateSize", 0);
            unsigned char *good = bytes_buffer(size);
            CHECK(f->serialize(f->c, s, (fmi2Byte *)good, size), "fmi2SerializeFMUstate", 0);
            fresh2(cs, w, f, w ? "ctrl" : "beam", good, size, w ? ci : by, total * h, h);
            f->freeState(f->c, &s);
            free(good);
        }
    }
    beam.terminate(beam.c);
    ctrl.terminate(ctrl.c);
    beam.freeInstance(beam.c);
    ctrl.freeInstance(ctrl.c);
    free(bits);
    free(rows);
}

/* ------------------------------------------------------------------ FMI 3.0 */
static void logger3(fmi3InstanceEnvironment env, fmi3Status s, fmi3String cat, fmi3String msg) {
    n_logged++;
    if (!quiet) fprintf(stderr, "[%s %d %s] %s\n", (const char *)env, (int)s, cat, msg);
}

typedef struct {
    fmi3Instance c;
    fmi3SetFloat64TYPE *setF64;
    fmi3GetFloat64TYPE *getF64;
    fmi3SetInt32TYPE *setI32;
    fmi3GetInt32TYPE *getI32;
    fmi3DoStepTYPE *doStep;
    fmi3SetClockTYPE *setClock;
    fmi3UpdateDiscreteStatesTYPE *update;
    fmi3EnterStepModeTYPE *enterStep;
    fmi3EnterEventModeTYPE *enterEvent;
    fmi3GetIntervalDecimalTYPE *interval;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *freeInstance;
    fmi3GetFMUStateTYPE *getState;
    fmi3SetFMUStateTYPE *setState;
    fmi3FreeFMUStateTYPE *freeState;
    fmi3SerializedFMUStateSizeTYPE *stateSize;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3InstantiateCoSimulationTYPE *instantiate;
} Fmu3;

static Fmu3 load3(const Case *cs, int which) {
    static const char *ids[2] = {"ModalBeam", "PulseController"};
    Fmu3 f;
    void *lib = open_library(cs->lib[which]);
    if (!lib) { fprintf(stderr, "cannot load %s\n", cs->lib[which]); exit(3); }
    fmi3InstantiateCoSimulationTYPE *instantiate =
        (fmi3InstantiateCoSimulationTYPE *)symbol(lib, "fmi3InstantiateCoSimulation");
    f.instantiate = instantiate;
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)symbol(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_ =
        (fmi3ExitInitializationModeTYPE *)symbol(lib, "fmi3ExitInitializationMode");
    f.setF64 = (fmi3SetFloat64TYPE *)symbol(lib, "fmi3SetFloat64");
    f.getF64 = (fmi3GetFloat64TYPE *)symbol(lib, "fmi3GetFloat64");
    f.setI32 = (fmi3SetInt32TYPE *)symbol(lib, "fmi3SetInt32");
    f.getI32 = (fmi3GetInt32TYPE *)symbol(lib, "fmi3GetInt32");
    f.doStep = (fmi3DoStepTYPE *)symbol(lib, "fmi3DoStep");
    f.setClock = (fmi3SetClockTYPE *)symbol(lib, "fmi3SetClock");
    f.update = (fmi3UpdateDiscreteStatesTYPE *)symbol(lib, "fmi3UpdateDiscreteStates");
    f.enterStep = (fmi3EnterStepModeTYPE *)symbol(lib, "fmi3EnterStepMode");
    f.enterEvent = (fmi3EnterEventModeTYPE *)symbol(lib, "fmi3EnterEventMode");
    f.interval = (fmi3GetIntervalDecimalTYPE *)symbol(lib, "fmi3GetIntervalDecimal");
    f.terminate = (fmi3TerminateTYPE *)symbol(lib, "fmi3Terminate");
    f.freeInstance = (fmi3FreeInstanceTYPE *)symbol(lib, "fmi3FreeInstance");
    f.getState = (fmi3GetFMUStateTYPE *)symbol(lib, "fmi3GetFMUState");
    f.setState = (fmi3SetFMUStateTYPE *)symbol(lib, "fmi3SetFMUState");
    f.freeState = (fmi3FreeFMUStateTYPE *)symbol(lib, "fmi3FreeFMUState");
    f.stateSize = (fmi3SerializedFMUStateSizeTYPE *)symbol(lib, "fmi3SerializedFMUStateSize");
    f.serialize = (fmi3SerializeFMUStateTYPE *)symbol(lib, "fmi3SerializeFMUState");
    f.deserialize = (fmi3DeserializeFMUStateTYPE *)symbol(lib, "fmi3DeserializeFMUState");
    const char *res = cs->resources[which][0] ? cs->resources[which] : NULL;
    f.c = instantiate(ids[which], cs->token[which], res, fmi3False, fmi3False,
                      cs->clocked ? fmi3True : fmi3False, fmi3False, NULL, 0,
                      (fmi3InstanceEnvironment)ids[which], logger3, NULL);
    if (!f.c) fail("fmi3InstantiateCoSimulation", 0, 3);
    CHECK(enter(f.c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode", 0);
    for (int s = 0; s < cs->n_sets; s++) {
        const Setting *p = &cs->sets[s];
        if (p->fmu != which) continue;
        fmi3ValueReference vr = p->vr;
        if (p->real) CHECK(f.setF64(f.c, &vr, 1, p->r, (size_t)p->count),
                           "fmi3SetFloat64 (parameter)", 0);
        else CHECK(f.setI32(f.c, &vr, 1, p->i, (size_t)p->count), "fmi3SetInt32 (parameter)", 0);
    }
    CHECK(exit_(f.c), "fmi3ExitInitializationMode", 0);
    return f;
}

static void update3(Fmu3 *f, const char *what, long j) {
    fmi3Boolean need = fmi3True, term = fmi3False, nominals, values, defined;
    fmi3Float64 next;
    for (int it = 0; need && it < 10; it++) {
        CHECK(f->update(f->c, &need, &term, &nominals, &values, &defined, &next), what, j);
        if (term) fail(what, j, 99);
    }
    if (need) fail(what, j, 98);
}

static void step3(Fmu3 *f, double t, double h, const char *what, long j) {
    fmi3Boolean event, term, early;
    fmi3Float64 last;
    CHECK(f->doStep(f->c, t, h, fmi3True, &event, &term, &early, &last), what, j);
    if (term || early) fail(what, j, 97);
}

/* as fresh2; clocked: the state is taken in Event Mode, both enter Step Mode first */
static void fresh3(const Case *cs, int which, Fmu3 *f, const char *role, const unsigned char *good,
                   size_t size, fmi3ValueReference out, double t, double h) {
    static const char *ids[2] = {"ModalBeam", "PulseController"};
    const char *res = cs->resources[which][0] ? cs->resources[which] : NULL;
    fmi3Instance g = f->instantiate(ids[which], cs->token[which], res, fmi3False, fmi3False,
                                    cs->clocked ? fmi3True : fmi3False, fmi3False, NULL, 0,
                                    (fmi3InstanceEnvironment)ids[which], logger3, NULL);
    if (!g) fail("fmi3InstantiateCoSimulation (fresh)", 0, 3);
    fmi3FMUState t_ = NULL;
    int st = f->deserialize(g, (const fmi3Byte *)good, size, &t_);
    if (st == fmi3OK) st = f->setState(g, t_);
    double a[2] = {0.0, 0.0}, b[2] = {1.0, 1.0};
    int same = 0;
    if (st == fmi3OK) {
        fmi3Boolean event, term, early;
        fmi3Float64 last;
        st |= f->getF64(f->c, &out, 1, &a[0], 1) | f->getF64(g, &out, 1, &b[0], 1);
        if (cs->clocked) st |= f->enterStep(f->c) | f->enterStep(g);
        st |= f->doStep(f->c, t, h, fmi3True, &event, &term, &early, &last);
        st |= f->doStep(g, t, h, fmi3True, &event, &term, &early, &last);
        st |= f->getF64(f->c, &out, 1, &a[1], 1) | f->getF64(g, &out, 1, &b[1], 1);
        same = memcmp(a, b, sizeof a) == 0;
    }
    printf("fresh %s %d %d\n", role, st, same);
    f->freeState(g, &t_);
    f->freeInstance(g);
}

static void flips3(Fmu3 *f, const char *role) {
    fmi3FMUState s = NULL, t = NULL;
    size_t size = 0;
    CHECK(f->getState(f->c, &s), "fmi3GetFMUState", 0);
    CHECK(f->stateSize(f->c, s, &size), "fmi3SerializedFMUStateSize", 0);
    unsigned char *good = bytes_buffer(size), *bad = bytes_buffer(size);
    CHECK(f->serialize(f->c, s, (fmi3Byte *)good, size), "fmi3SerializeFMUState", 0);
    long accepted = 0, unlogged = 0;
    quiet = 1;
    for (size_t bit = 0; bit < 8 * size; bit++) {
        memcpy(bad, good, size);
        bad[bit / 8] ^= (unsigned char)(1u << (bit % 8));
        long before = n_logged;
        t = NULL;
        if (f->deserialize(f->c, (const fmi3Byte *)bad, size, &t) == fmi3OK) {
            accepted++;
            f->freeState(f->c, &t);
        } else if (n_logged == before) unlogged++;
    }
    quiet = 0;
    t = NULL;
    int restored = f->deserialize(f->c, (const fmi3Byte *)good, size, &t);
    if (restored == fmi3OK) restored = f->setState(f->c, t);
    printf("flips %s %ld %ld %ld %d\n", role, (long)(8 * size), accepted, unlogged, restored);
    f->freeState(f->c, &t);
    f->freeState(f->c, &s);
    free(good);
    free(bad);
}

static void run3(const Case *cs) {
    Fmu3 beam = load3(cs, 0), ctrl = load3(cs, 1);
    const int m = cs->m, k = cs->k;
    const long total = cs->n * k;
    const double h = cs->ts / k;
    const fmi3ValueReference by = cs->beam_y, bi = cs->beam_impulse;
    const fmi3ValueReference cy = cs->ctrl_y, ci = cs->ctrl_impulse, cb = cs->ctrl_b;
    const fmi3ValueReference states[3] = {cs->beam_x, cs->beam_xdot, cs->beam_v};
    const fmi3ValueReference bclock = cs->beam_clock, cclock = cs->ctrl_clock;
    const fmi3Clock active = fmi3True;
    char *bits = bits_buffer(cs->n);
    double *rows = malloc(sizeof(double) * 3 * (size_t)m * (size_t)(cs->record + 2));
    if (!rows) { fprintf(stderr, "out of memory\n"); exit(2); }
    if (cs->clocked) {
        fmi3Float64 iv;
        fmi3IntervalQualifier q;
        CHECK(ctrl.interval(ctrl.c, &cclock, 1, &iv, &q), "fmi3GetIntervalDecimal", 0);
        printf("interval ");
        put_hex(iv);
        printf(" %d\n", (int)q);
    }
    double t0 = seconds();
    for (long j = 0; j <= total; j++) {
        double y, imp;
        fmi3Int32 b;
        long n = j / k;
        int sample = j % k == 0;
        if (cs->clocked && !sample) continue; /* between ticks: only the steps below */
        CHECK(beam.getF64(beam.c, &by, 1, &y, 1), "fmi3GetFloat64 (beam y)", j);
        if (sample && (n <= cs->record || n == cs->n)) {
            long row = n <= cs->record ? n : cs->record + 1;
            CHECK(beam.getF64(beam.c, states, 3, rows + 3 * m * row, (size_t)(3 * m)),
                  "fmi3GetFloat64 (beam states)", j);
        }
        CHECK(ctrl.setF64(ctrl.c, &cy, 1, &y, 1), "fmi3SetFloat64 (controller y)", j);
        if (cs->clocked) {
            CHECK(ctrl.setClock(ctrl.c, &cclock, 1, &active), "fmi3SetClock (sample)", j);
            update3(&ctrl, "fmi3UpdateDiscreteStates (controller)", j);
        }
        CHECK(ctrl.getI32(ctrl.c, &cb, 1, &b, 1), "fmi3GetInt32 (controller b)", j);
        CHECK(ctrl.getF64(ctrl.c, &ci, 1, &imp, 1), "fmi3GetFloat64 (controller impulse)", j);
        CHECK(beam.setF64(beam.c, &bi, 1, &imp, 1), "fmi3SetFloat64 (beam impulse)", j);
        if (cs->clocked) {
            CHECK(beam.setClock(beam.c, &bclock, 1, &active), "fmi3SetClock (kick)", j);
            update3(&beam, "fmi3UpdateDiscreteStates (beam)", j);
        }
        if (sample) bits[n] = b > 0 ? '1' : '0';
        if (j == total) break;
        if (cs->clocked) {
            CHECK(beam.enterStep(beam.c), "fmi3EnterStepMode (beam)", j);
            CHECK(ctrl.enterStep(ctrl.c), "fmi3EnterStepMode (controller)", j);
            for (int s = 0; s < k; s++) {
                step3(&beam, (j + s) * h, h, "fmi3DoStep (beam)", j + s);
                step3(&ctrl, (j + s) * h, h, "fmi3DoStep (controller)", j + s);
            }
            CHECK(beam.enterEvent(beam.c), "fmi3EnterEventMode (beam)", j);
            CHECK(ctrl.enterEvent(ctrl.c), "fmi3EnterEventMode (controller)", j);
        } else {
            step3(&beam, j * h, h, "fmi3DoStep (beam)", j);
            step3(&ctrl, j * h, h, "fmi3DoStep (controller)", j);
        }
    }
    double secs = seconds() - t0;
    print_results(cs, bits, rows);
    printf("us_per_step %.6f\n", total ? secs / (double)total * 1e6 : 0.0);
    if (cs->flips) {
        flips3(&beam, "beam");
        flips3(&ctrl, "ctrl");
        for (int w = 0; w < 2; w++) { /* the restored state, in a fresh instance */
            Fmu3 *f = w ? &ctrl : &beam;
            fmi3FMUState s = NULL;
            size_t size = 0;
            CHECK(f->getState(f->c, &s), "fmi3GetFMUState", 0);
            CHECK(f->stateSize(f->c, s, &size), "fmi3SerializedFMUStateSize", 0);
            unsigned char *good = bytes_buffer(size);
            CHECK(f->serialize(f->c, s, (fmi3Byte *)good, size), "fmi3SerializeFMUState", 0);
            fresh3(cs, w, f, w ? "ctrl" : "beam", good, size, w ? ci : by, total * h, h);
            f->freeState(f->c, &s);
            free(good);
        }
    }
    beam.terminate(beam.c);
    ctrl.terminate(ctrl.c);
    beam.freeInstance(beam.c);
    ctrl.freeInstance(ctrl.c);
    free(bits);
    free(rows);
}

/* ------------------------------------------------------------------ the spec */
static void bad(const char *line) {
    fprintf(stderr, "bad spec line: %s\n", line);
    exit(2);
}

static int which_fmu(const char *word, const char *line) {
    if (strcmp(word, "beam") == 0) return 0;
    if (strcmp(word, "ctrl") == 0) return 1;
    bad(line);
    return -1;
}

static unsigned *vr_slot(Case *cs, const char *name) {
    static const char *names[] = {"beam_y", "beam_impulse", "beam_x", "beam_xdot", "beam_v",
                                  "ctrl_y", "ctrl_impulse", "ctrl_b", "beam_clock", "ctrl_clock"};
    unsigned *slots[] = {&cs->beam_y, &cs->beam_impulse, &cs->beam_x, &cs->beam_xdot,
                         &cs->beam_v, &cs->ctrl_y, &cs->ctrl_impulse, &cs->ctrl_b,
                         &cs->beam_clock, &cs->ctrl_clock};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(name, names[i]) == 0) return slots[i];
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 2) { fprintf(stderr, "usage: %s SPEC\n", argv[0]); return 2; }
    FILE *f = fopen(argv[1], "r");
    if (!f) { fprintf(stderr, "cannot read %s\n", argv[1]); return 2; }
    static Case cs;
    static char line[1 << 16];
    while (fgets(line, sizeof line, f)) {
        char *save = line, *word;
        line[strcspn(line, "\r\n")] = 0;
        char copy[256]; /* the start of the line, for a message */
        memcpy(copy, line, sizeof copy - 1);
        copy[sizeof copy - 1] = 0;
        word = strtok(save, " ");
        if (!word) continue;
        char *a = strtok(NULL, " "), *b = a ? strtok(NULL, " ") : NULL;
        if (strcmp(word, "case") == 0 && a) {
            memset(&cs, 0, sizeof cs);
            cs.k = 1;
            snprintf(cs.name, sizeof cs.name, "%s", a);
        } else if (strcmp(word, "fmi") == 0 && a) cs.fmi = atoi(a);
        else if (strcmp(word, "clocked") == 0 && a) cs.clocked = atoi(a);
        else if (strcmp(word, "m") == 0 && a) cs.m = atoi(a);
        else if (strcmp(word, "n") == 0 && a) cs.n = atol(a);
        else if (strcmp(word, "k") == 0 && a) cs.k = atoi(a);
        else if (strcmp(word, "record") == 0 && a) cs.record = atol(a);
        else if (strcmp(word, "flips") == 0 && a) cs.flips = atoi(a);
        else if (strcmp(word, "ts") == 0 && a) cs.ts = get_hex(a);
        else if (strcmp(word, "lib") == 0 && b) snprintf(cs.lib[which_fmu(a, copy)], 4096, "%s", b);
        else if (strcmp(word, "token") == 0 && b)
            snprintf(cs.token[which_fmu(a, copy)], 512, "%s", b);
        else if (strcmp(word, "resources") == 0 && b)
            snprintf(cs.resources[which_fmu(a, copy)], 4096, "%s", b);
        else if (strcmp(word, "vr") == 0 && b) {
            unsigned *slot = vr_slot(&cs, a);
            if (!slot) bad(copy);
            *slot = (unsigned)strtoul(b, NULL, 10);
        } else if (strcmp(word, "set") == 0 && b) {
            if (cs.n_sets == MAX_SETS) bad(copy);
            Setting *s = &cs.sets[cs.n_sets++];
            s->fmu = which_fmu(a, copy);
            s->real = strcmp(b, "r") == 0;
            char *vr = strtok(NULL, " "), *count = vr ? strtok(NULL, " ") : NULL;
            if (!count) bad(copy);
            s->vr = (unsigned)strtoul(vr, NULL, 10);
            s->count = atoi(count);
            if (s->count < 1 || s->count > MAX_VALUES) bad(copy);
            for (int i = 0; i < s->count; i++) {
                char *v = strtok(NULL, " ");
                if (!v) bad(copy);
                if (s->real) s->r[i] = get_hex(v);
                else s->i[i] = atoi(v);
            }
        } else if (strcmp(word, "run") == 0) {
            if (cs.m < 1 || cs.m > MAX_MODES || cs.n < 1 || cs.k < 1 || cs.record < 0
                || !(cs.ts > 0.0) || (cs.fmi != 2 && cs.fmi != 3))
                bad("run (incomplete case)");
            printf("case %s\n", cs.name);
            if (cs.fmi == 2) run2(&cs);
            else run3(&cs);
            printf("end\n");
            fflush(stdout);
        } else bad(copy);
    }
    fclose(f);
    return 0;
}
