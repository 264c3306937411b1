/* Loads an FMU's shared library, runs instances on two threads, unloads it; N times.
 * For valgrind (memcheck, leak check full): no loss per load, no invalid access.
 *
 * Usage: cycle LIBRARY.so GUID CYCLES STEPS
 * Each cycle: dlopen, then two threads each instantiate (logging on), set up, initialise,
 * take STEPS steps of 4 ms (reading every Real output), save and restore the FMU state,
 * terminate and free; then dlclose. Exit status 0 when every call returned fmi2OK or
 * fmi2Warning. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef int fmi2Status;
typedef void (*fmi2CallbackLogger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *, int, int);
typedef fmi2Status (*Setup)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*Simple)(fmi2Component);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, int);
typedef fmi2Status (*GetReal)(fmi2Component, const unsigned *, size_t, double *);
typedef fmi2Status (*GetState)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetState)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeState)(fmi2Component, fmi2FMUstate *);
typedef void (*FreeInstance)(fmi2Component);

static void logger(void *env, const char *name, fmi2Status s, const char *cat, const char *fmt, ...) {
    (void)env;
    if (s >= 2) { /* warnings and worse, to stderr; the rest is discarded */
        va_list ap;
        va_start(ap, fmt);
        fprintf(stderr, "[%s %d %s] ", name, s, cat);
        vfprintf(stderr, fmt, ap);
        fprintf(stderr, "\n");
        va_end(ap);
    }
}

struct Api {
    Instantiate instantiate;
    Setup setup;
    Simple enter, exit, terminate;
    DoStep step;
    GetReal get_real;
    GetState get_state;
    SetState set_state;
    FreeState free_state;
    FreeInstance free_instance;
    const char *guid;
    int steps;
    int failed;
};

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > 1) { fprintf(stderr, "%s -> %d\n", #call, s_); a->failed = 1; goto out; } } while (0)

static void *run(void *arg) {
    struct Api *a = arg;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = a->instantiate("cycle", 1, a->guid, NULL, &cb, 0, 1);
    fmi2FMUstate st = NULL;
    unsigned vr[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    double y[8];
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        a->failed = 1;
        return NULL;
    }
    CHECK(a->setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(a->enter(c));
    CHECK(a->exit(c));
    double t = 0.0;
    for (int k = 0; k < a->steps; k++) {
        CHECK(a->get_real(c, vr, 8, y));
        CHECK(a->step(c, t, 0.004, 1));
        t += 0.004;
        if (k == a->steps / 2) CHECK(a->get_state(c, &st));
    }
    if (st) {
        CHECK(a->set_state(c, st));
        CHECK(a->free_state(c, &st));
    }
    CHECK(a->terminate(c));
out:
    a->free_instance(c);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s LIBRARY.so GUID CYCLES STEPS\n", argv[0]);
        return 2;
    }
    int cycles = atoi(argv[3]);
    int failed = 0;
    for (int i = 0; i < cycles; i++) {
        void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            fprintf(stderr, "dlopen: %s\n", dlerror());
            return 2;
        }
        struct Api a = {
            sym(lib, "fmi2Instantiate"), sym(lib, "fmi2SetupExperiment"),
            sym(lib, "fmi2EnterInitializationMode"), sym(lib, "fmi2ExitInitializationMode"),
            sym(lib, "fmi2Terminate"), sym(lib, "fmi2DoStep"), sym(lib, "fmi2GetReal"),
            sym(lib, "fmi2GetFMUstate"), sym(lib, "fmi2SetFMUstate"), sym(lib, "fmi2FreeFMUstate"),
            sym(lib, "fmi2FreeInstance"), argv[2], atoi(argv[4]), 0};
        struct Api b = a;
        pthread_t t1, t2;
        pthread_create(&t1, NULL, run, &a);
        pthread_create(&t2, NULL, run, &b);
        pthread_join(t1, NULL);
        pthread_join(t2, NULL);
        failed |= a.failed | b.failed;
        if (dlclose(lib) != 0) {
            fprintf(stderr, "dlclose: %s\n", dlerror());
            return 2;
        }
    }
    return failed;
}
