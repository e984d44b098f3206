/* A plain C importer for the leak and many-instance checks: dlopens the FMU's binary and
 * drives it through the FMI 2.0 C API the way a master does.
 *
 *   driver LIB.so GUID MODE N
 *     instantiate  N instantiate/free cycles
 *     lifecycle    N cycles of instantiate, setup, init, 20 steps with a push, terminate, free
 *     state        N cycles of get/set/serialize/deserialize/free FMU state on a running instance
 *     threads      N instances in N threads, each a 1 s pulse run; compared bit for bit
 *                  with the same run done sequentially
 * Exit status 0 when every call returned what it should.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static const char *GUID;
static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} api;

static int failures = 0;
#define CHECK(cond, ...) do { if (!(cond)) { fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); failures++; } } while (0)

/* Set around calls that must fail, so that their (expected) messages stay quiet. */
static int expect_error = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status > fmi2Warning && !expect_error) fprintf(stderr, "[%s] %d %s: %s\n", name, status, category, message);
}

static const fmi2CallbackFunctions callbacks = {logger, NULL, NULL, NULL, NULL};

/* Value references of M_p and theta, found by name in modelDescription.xml by the script. */
static fmi2ValueReference VR_M_P, VR_THETA;

static fmi2Component make(const char *name) {
    fmi2Component c = api.instantiate(name, fmi2CoSimulation, GUID, "file:///tmp", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL, "fmi2Instantiate failed");
    return c;
}

static void initialize(fmi2Component c) {
    CHECK(api.setup(c, fmi2True, 1e-6, 0.0, fmi2False, 0.0) == fmi2OK, "setup");
    CHECK(api.enter(c) == fmi2OK, "enter");
    CHECK(api.exit_init(c) == fmi2OK, "exit");
}

/* n steps of h with a 10 N.m push on [0.1, 0.2) s; theta after each step into out (may be NULL). */
static void pulse(fmi2Component c, int n, double h, double *out) {
    for (int k = 0; k < n; k++) {
        double t = k * h;
        double m = (t + 1e-12 >= 0.1 && t + 1e-12 < 0.2) ? 10.0 : 0.0;
        CHECK(api.set_real(c, &VR_M_P, 1, &m) == fmi2OK, "set M_p");
        CHECK(api.do_step(c, t, h, fmi2True) == fmi2OK, "step at %g", t);
        if (out) CHECK(api.get_real(c, &VR_THETA, 1, &out[k]) == fmi2OK, "get theta");
    }
}

struct job { int id; int steps; double *theta; };

static void *run_job(void *arg) {
    struct job *job = arg;
    char name[32];
    snprintf(name, sizeof name, "thread %d", job->id);
    fmi2Component c = make(name);
    if (!c) return NULL;
    initialize(c);
    pulse(c, job->steps, 0.01, job->theta);
    api.terminate(c);
    api.free_instance(c);
    return NULL;
}

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) { fprintf(stderr, "missing symbol %s\n", name); exit(2); }
    return p;
}

int main(int argc, char **argv) {
    if (argc != 7) { fprintf(stderr, "usage: driver LIB.so GUID VR_M_P VR_THETA MODE N\n"); return 2; }
    GUID = argv[2];
    VR_M_P = (fmi2ValueReference)atoi(argv[3]);
    VR_THETA = (fmi2ValueReference)atoi(argv[4]);
    const char *mode = argv[5];
    int n = atoi(argv[6]);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    api.instantiate = sym(lib, "fmi2Instantiate");
    api.free_instance = sym(lib, "fmi2FreeInstance");
    api.setup = sym(lib, "fmi2SetupExperiment");
    api.enter = sym(lib, "fmi2EnterInitializationMode");
    api.exit_init = sym(lib, "fmi2ExitInitializationMode");
    api.terminate = sym(lib, "fmi2Terminate");
    api.set_real = sym(lib, "fmi2SetReal");
    api.get_real = sym(lib, "fmi2GetReal");
    api.do_step = sym(lib, "fmi2DoStep");
    api.get_state = sym(lib, "fmi2GetFMUstate");
    api.set_state = sym(lib, "fmi2SetFMUstate");
    api.free_state = sym(lib, "fmi2FreeFMUstate");
    api.state_size = sym(lib, "fmi2SerializedFMUstateSize");
    api.serialize = sym(lib, "fmi2SerializeFMUstate");
    api.deserialize = sym(lib, "fmi2DeSerializeFMUstate");

    if (!strcmp(mode, "instantiate")) {
        for (int i = 0; i < n; i++) api.free_instance(make("cycle"));
    } else if (!strcmp(mode, "lifecycle")) {
        for (int i = 0; i < n; i++) {
            fmi2Component c = make("lifecycle");
            initialize(c);
            pulse(c, 20, 0.01, NULL);
            CHECK(api.terminate(c) == fmi2OK, "terminate");
            api.free_instance(c);
        }
    } else if (!strcmp(mode, "state")) {
        fmi2Component c = make("state"), other = make("other");
        initialize(c);
        pulse(c, 20, 0.01, NULL);
        for (int i = 0; i < n; i++) {
            fmi2FMUstate s = NULL, restored = NULL;
            size_t size = 0;
            CHECK(api.get_state(c, &s) == fmi2OK, "get state");
            CHECK(api.get_state(c, &s) == fmi2OK, "get state again into the same slot");
            CHECK(api.state_size(c, s, &size) == fmi2OK && size > 0, "size");
            fmi2Byte *bytes = malloc(size);
            CHECK(api.serialize(c, s, bytes, size) == fmi2OK, "serialize");
            CHECK(api.deserialize(other, bytes, size, &restored) == fmi2OK, "deserialize");
            expect_error = 1;
            CHECK(api.deserialize(other, bytes, size / 2, &restored) == fmi2Error, "a truncated state is refused");
            expect_error = 0;
            CHECK(api.set_state(other, restored) == fmi2OK, "set state in another instance");
            CHECK(api.set_state(c, s) == fmi2OK, "set state");
            free(bytes);
            CHECK(api.free_state(c, &s) == fmi2OK && s == NULL, "free state");
            CHECK(api.free_state(other, &restored) == fmi2OK && restored == NULL, "free restored");
        }
        api.free_instance(other);
        api.free_instance(c);
    } else if (!strcmp(mode, "threads")) {
        const int steps = 100;
        double *expected = calloc(steps, sizeof(double));
        struct job reference = {0, steps, expected};
        run_job(&reference);
        pthread_t *threads = calloc(n, sizeof(pthread_t));
        struct job *jobs = calloc(n, sizeof(struct job));
        for (int i = 0; i < n; i++) {
            jobs[i] = (struct job){i + 1, steps, calloc(steps, sizeof(double))};
            pthread_create(&threads[i], NULL, run_job, &jobs[i]);
        }
        for (int i = 0; i < n; i++) {
            pthread_join(threads[i], NULL);
            CHECK(memcmp(jobs[i].theta, expected, steps * sizeof(double)) == 0, "thread %d differs from the sequential run", i + 1);
            free(jobs[i].theta);
        }
        free(jobs);
        free(threads);
        free(expected);
    } else {
        fprintf(stderr, "unknown mode %s\n", mode);
        return 2;
    }
    dlclose(lib);
    printf("%s x %d: %d failures\n", mode, n, failures);
    return failures ? 1 : 0;
}
