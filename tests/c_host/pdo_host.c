/*
 * A minimal FMI 2.0 co-simulation host for the native PDO FMUs (test asset of
 * tests/fmi/test_native.py): dlopens ModalBeam and PulseController, runs the closed
 * loop in the order of docs/design.md §3 for N steps of Ts, and prints the number of
 * +1 bits, a hash of the bitstream, the final modal positions (hex) and the time
 * per step. No Python anywhere in this process.
 *
 * usage: pdo_host BEAM_DIR CTRL_DIR N TS  (the *_DIR are extracted FMUs)
 */
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2GetRealTYPE *getReal;
    fmi2SetRealTYPE *setReal;
    fmi2GetIntegerTYPE *getInteger;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *freeInstance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                   fmi2String cat, fmi2String msg, ...) {
    (void)env; (void)cat;
    fprintf(stderr, "[%s %d] %s\n", name, (int)s, msg);
}

static char *read_guid(const char *dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    static char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    char *g = strstr(buf, "guid=\"");
    if (!g) return NULL;
    g += 6;
    char *e = strchr(g, '"');
    *e = 0;
    return g;
}

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) { fprintf(stderr, "missing %s\n", name); exit(3); }
    return p;
}

static Fmu load(const char *dir, const char *id, fmi2CallbackFunctions *cb) {
    Fmu f;
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    f.lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f.lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); exit(2); }
    f.instantiate = sym(f.lib, "fmi2Instantiate");
    f.setup = sym(f.lib, "fmi2SetupExperiment");
    f.enter = sym(f.lib, "fmi2EnterInitializationMode");
    f.exit_ = sym(f.lib, "fmi2ExitInitializationMode");
    f.getReal = sym(f.lib, "fmi2GetReal");
    f.setReal = sym(f.lib, "fmi2SetReal");
    f.getInteger = sym(f.lib, "fmi2GetInteger");
    f.doStep = sym(f.lib, "fmi2DoStep");
    f.terminate = sym(f.lib, "fmi2Terminate");
    f.freeInstance = sym(f.lib, "fmi2FreeInstance");
    char *guid = read_guid(dir);
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f.c = f.instantiate(id, fmi2CoSimulation, guid, uri, cb, fmi2False, fmi2False);
    if (!f.c) { fprintf(stderr, "instantiate %s failed\n", id); exit(4); }
    if (f.setup(f.c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning
        || f.enter(f.c) > fmi2Warning || f.exit_(f.c) > fmi2Warning) {
        fprintf(stderr, "initialisation of %s failed\n", id);
        exit(5);
    }
    return f;
}

int main(int argc, char **argv) {
    if (argc != 5) { fprintf(stderr, "usage: %s BEAM_DIR CTRL_DIR N TS\n", argv[0]); return 1; }
    long n = atol(argv[3]);
    double ts = strtod(argv[4], NULL);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    Fmu beam = load(argv[1], "ModalBeam", &cb);
    Fmu ctrl = load(argv[2], "PulseController", &cb);
    /* value references: the interface table's layout for M = 2 (checked by the test) */
    const fmi2ValueReference b_y = (fmi2ValueReference)atoi(getenv("VR_BEAM_Y") ? getenv("VR_BEAM_Y") : "11");
    const fmi2ValueReference b_imp = b_y - 1, b_x1 = b_y + 2;
    const fmi2ValueReference c_y = 6, c_imp = 7, c_b = 8;
    uint64_t hash = 1469598103934665603ull;
    long ones = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long j = 0; j <= n; j++) {
        double y, imp;
        fmi2Integer b;
        beam.getReal(beam.c, &b_y, 1, &y);
        ctrl.setReal(ctrl.c, &c_y, 1, &y);
        ctrl.getInteger(ctrl.c, &c_b, 1, &b);
        ctrl.getReal(ctrl.c, &c_imp, 1, &imp);
        beam.setReal(beam.c, &b_imp, 1, &imp);
        ones += b > 0;
        hash = (hash ^ (uint64_t)(b > 0)) * 1099511628211ull;
        if (j < n) {
            if (beam.doStep(beam.c, j * ts, ts, fmi2True) != fmi2OK
                || ctrl.doStep(ctrl.c, j * ts, ts, fmi2True) != fmi2OK) {
                fprintf(stderr, "doStep failed at %ld\n", j);
                return 6;
            }
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double x[2];
    fmi2ValueReference xs[2] = {b_x1, b_x1 + 1};
    beam.getReal(beam.c, xs, 2, x);
    double secs = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    printf("ones %ld\nhash %llu\nx1 %a\nx2 %a\nus_per_step %.6f\n", ones,
           (unsigned long long)hash, x[0], x[1], secs / n * 1e6);
    beam.terminate(beam.c); ctrl.terminate(ctrl.c);
    beam.freeInstance(beam.c); ctrl.freeInstance(ctrl.c);
    return 0;
}
