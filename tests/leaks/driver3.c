/* The FMI 3.0 side of the valgrind run (tests/leaks/run.sh): loads the packed FMI 3 FMU's
 * library with dlopen and drives it the way a C importer does.
 *   driver3 LIB TOKEN VR_M_P VR_THETA lifecycle N   N x (instantiate, initialize, a push, a
 *       fall with early return, FMU state get/serialize/deserialize/set/free, terminate, free)
 *   driver3 LIB TOKEN VR_M_P VR_THETA threads N     N threads at once, each one lifecycle;
 *       every thread's final theta must equal the single-threaded one bit for bit.
 * The FMI 3 types are declared here as fmi3PlatformTypes.h / fmi3FunctionTypes.h do (the
 * official headers are not vendored). Exit 0 on success; valgrind reports the rest. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi3Instance;
typedef void *fmi3FMUState;
typedef int fmi3Status;
typedef void (*LogMessage)(void *env, fmi3Status status, const char *category, const char *message);
typedef fmi3Instance (*InstantiateCS)(const char *, const char *, const char *, bool, bool, bool, bool,
                                      const uint32_t *, size_t, void *, LogMessage, void *);
typedef void (*FreeInstance)(fmi3Instance);
typedef fmi3Status (*EnterInit)(fmi3Instance, bool, double, double, bool, double);
typedef fmi3Status (*Plain)(fmi3Instance);
typedef fmi3Status (*GetSetF64)(fmi3Instance, const uint32_t *, size_t, double *, size_t);
typedef fmi3Status (*DoStep)(fmi3Instance, double, double, bool, bool *, bool *, bool *, double *);
typedef fmi3Status (*GetState)(fmi3Instance, fmi3FMUState *);
typedef fmi3Status (*SetState)(fmi3Instance, fmi3FMUState);
typedef fmi3Status (*StateSize)(fmi3Instance, fmi3FMUState, size_t *);
typedef fmi3Status (*Serialize)(fmi3Instance, fmi3FMUState, uint8_t *, size_t);
typedef fmi3Status (*Deserialize)(fmi3Instance, const uint8_t *, size_t, fmi3FMUState *);

static struct {
    InstantiateCS instantiate; FreeInstance free_instance; EnterInit enter_init; Plain exit_init, terminate;
    GetSetF64 get, set; DoStep step; GetState get_state; SetState set_state; GetState free_state;
    StateSize size; Serialize serialize; Deserialize deserialize;
} f;
static const char *token;
static uint32_t vr_m_p, vr_theta;

static void quiet(void *env, fmi3Status status, const char *category, const char *message) {
    (void)env; (void)category;
    if (status > 1) fprintf(stderr, "FMU: %s\n", message);
}

#define CHECK(call) do { fmi3Status s_ = (call); if (s_ > 1) { fprintf(stderr, "%s: status %d\n", #call, s_); exit(2); } } while (0)

/* One run: a push that makes the body fall (kp = 0), early return at the fall, a state
 * round trip through bytes. Returns theta at the end. */
static double lifecycle(const char *name) {
    fmi3Instance c = f.instantiate(name, token, NULL, false, false, false, true, NULL, 0, NULL, quiet, NULL);
    if (!c) { fprintf(stderr, "instantiate failed\n"); exit(2); }
    CHECK(f.enter_init(c, false, 0.0, 0.0, false, 0.0));
    CHECK(f.exit_init(c));
    double t = 0.0, h = 0.01, last = 0.0, theta = 0.0;
    bool event, terminate = false, early;
    fmi3FMUState state = NULL;
    for (int n = 0; n < 300 && !terminate; n++) {
        double m_p = (n >= 10 && n < 60) ? 2000.0 : 0.0; /* a push far beyond what the reflexes hold */
        CHECK(f.set(c, &vr_m_p, 1, &m_p, 1));
        CHECK(f.step(c, t, h, false, &event, &terminate, &early, &last));
        t = last;
        CHECK(f.get(c, &vr_theta, 1, &theta, 1));
        if (n == 15) CHECK(f.get_state(c, &state));
    }
    if (!terminate || !early) { fprintf(stderr, "%s: the body did not fall (terminateSimulation %d, earlyReturn %d)\n", name, terminate, early); exit(2); }
    size_t size = 0;
    CHECK(f.size(c, state, &size));
    uint8_t *bytes = malloc(size);
    CHECK(f.serialize(c, state, bytes, size));
    fmi3FMUState back = NULL;
    CHECK(f.deserialize(c, bytes, size, &back));
    CHECK(f.set_state(c, back));
    CHECK(f.free_state(c, &back));
    CHECK(f.free_state(c, &state));
    free(bytes);
    CHECK(f.terminate(c));
    f.free_instance(c);
    return theta;
}

static double expected;
static void *thread_main(void *arg) {
    char name[32];
    snprintf(name, sizeof name, "thread %ld", (long)(intptr_t)arg);
    double theta = lifecycle(name);
    if (memcmp(&theta, &expected, sizeof theta) != 0) {
        fprintf(stderr, "%s: theta %.17g, single-threaded %.17g\n", name, theta, expected);
        exit(3);
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 7) { fprintf(stderr, "usage: driver3 LIB TOKEN VR_M_P VR_THETA lifecycle|threads N\n"); return 1; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
#define LOAD(field, name) *(void **)&f.field = dlsym(lib, name); if (!f.field) { fprintf(stderr, "missing %s\n", name); return 1; }
    LOAD(instantiate, "fmi3InstantiateCoSimulation") LOAD(free_instance, "fmi3FreeInstance")
    LOAD(enter_init, "fmi3EnterInitializationMode") LOAD(exit_init, "fmi3ExitInitializationMode")
    LOAD(terminate, "fmi3Terminate") LOAD(get, "fmi3GetFloat64") LOAD(set, "fmi3SetFloat64") LOAD(step, "fmi3DoStep")
    LOAD(get_state, "fmi3GetFMUState") LOAD(set_state, "fmi3SetFMUState") LOAD(free_state, "fmi3FreeFMUState")
    LOAD(size, "fmi3SerializedFMUStateSize") LOAD(serialize, "fmi3SerializeFMUState") LOAD(deserialize, "fmi3DeserializeFMUState")
    token = argv[2];
    vr_m_p = (uint32_t)strtoul(argv[3], NULL, 10);
    vr_theta = (uint32_t)strtoul(argv[4], NULL, 10);
    int n = atoi(argv[6]);
    expected = lifecycle("reference");
    if (strcmp(argv[5], "lifecycle") == 0) {
        for (int k = 0; k < n; k++) {
            double theta = lifecycle("run");
            if (memcmp(&theta, &expected, sizeof theta) != 0) { fprintf(stderr, "run %d differs\n", k); return 3; }
        }
    } else {
        pthread_t *threads = calloc((size_t)n, sizeof *threads);
        for (int k = 0; k < n; k++) pthread_create(&threads[k], NULL, thread_main, (void *)(intptr_t)k);
        for (int k = 0; k < n; k++) pthread_join(threads[k], NULL);
        free(threads);
    }
    dlclose(lib);
    printf("fmi3 %s x %d: ok (final theta %.6g rad)\n", argv[5], n, expected);
    return 0;
}
