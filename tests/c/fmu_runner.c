/* A small FMI 2.0 / 3.0 Co-Simulation importer, compiled for each platform the FMU ships
   (natively, with mingw-w64 for Windows, with aarch64-linux-gnu-gcc for ARM Linux) and run
   there (natively, under wine64, under qemu-aarch64) by tests/python/test_fmu_platforms.py.
   It loads the FMU's library with LoadLibrary or dlopen and runs the commands of a script
   read from stdin, printing one line per command and one per logged message, so the runs on
   every platform can be compared line by line.

   Every floating-point number in and out is the 16 hexadecimal digits of its IEEE 754 bits:
   no run-time library parses or prints a decimal (msvcrt's and glibc's differ in the last
   digits), so equal output means equal bits.

   Usage: fmu_runner LIBRARY 2|3 GUID-OR-TOKEN RESOURCE-LOCATION < SCRIPT
   Script lines:
     instantiate NAME         FMI 2 fmi2Instantiate (Co-Simulation, loggingOn) / FMI 3
                              fmi3InstantiateCoSimulation
     set VR BITS              one Real / Float64                   -> set STATUS
     init TOL START           setup experiment, enter and exit initialization mode
                                                                   -> init STATUS STATUS [STATUS]
     get VR...                                                     -> get STATUS BITS...
     steps T0 H K0 K1 VR...   doStep from T0 + k*H to T0 + (k+1)*H for k = K0..K1-1 (the
                              communication points fmpy's simulate_fmu uses); after each step
                              -> row k STATUS BITS... ; stops at the first step that does not
                              end OK, with -> stop k STATUS TERMINATED LAST-SUCCESSFUL-TIME
     save                     get the FMU state and serialize it   -> save STATUS SIZE FNV1A64
     restore                  deserialize the saved bytes and set the state -> restore STATUS
     free                     terminate and free the instance      -> free STATUS
     echo WORD...             -> the words (marks where a part of the script begins)
     strict                   from here on, end at the first call whose status is not OK, as
                              fmusim does               -> strict stop CALL STATUS (exit 3)
   Log lines: log STATUS CATEGORY MESSAGE */

#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
#endif

static Library library;
static int version;
static const char *token;
static const char *resources;
static void *instance;
static unsigned char *saved;
static int strict;

/* In strict mode, ends the run at the first status other than OK, as fmusim does. */
static int checked(int status, const char *call) {
    if (strict && status != 0) {
        printf("strict stop %s %d\n", call, status);
        fflush(stdout);
        exit(3);
    }
    return status;
}
static size_t saved_size;

static void *need(const char *name) {
    void *f = symbol(library, name);
    if (!f) {
        printf("error missing symbol %s\n", name);
        exit(2);
    }
    return f;
}
#define CALL(type, name) ((type *)need(#name))

static double from_bits(const char *text) {
    uint64_t bits = strtoull(text, NULL, 16);
    double value;
    memcpy(&value, &bits, sizeof value);
    return value;
}

static void print_bits(double value) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    printf(" %016" PRIx64, bits);
}

static void print_log(int status, const char *category, const char *message) {
    printf("log %d %s ", status, category ? category : "(null)");
    for (const char *c = message ? message : "(null)"; *c; c++) putchar(*c == '\n' ? ' ' : *c);
    putchar('\n');
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    (void)env;
    (void)name;
    print_log(status, category, text);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    print_log(status, category, message);
}

static fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

static int set_real(unsigned vr, double value) {
    if (version == 2) return checked(CALL(fmi2SetRealTYPE, fmi2SetReal)(instance, &vr, 1, &value), "fmi2SetReal");
    return checked(CALL(fmi3SetFloat64TYPE, fmi3SetFloat64)(instance, &vr, 1, &value, 1), "fmi3SetFloat64");
}

static int get_reals(const unsigned *vrs, size_t n, double *values) {
    if (version == 2) return checked(CALL(fmi2GetRealTYPE, fmi2GetReal)(instance, vrs, n, values), "fmi2GetReal");
    return checked(CALL(fmi3GetFloat64TYPE, fmi3GetFloat64)(instance, vrs, n, values, n), "fmi3GetFloat64");
}

/* One step; on a status other than OK or a terminated simulation, says so and returns 0. */
static int step(double t, double h, long k) {
    int status, terminated = 0;
    double last = t + h;
    if (version == 2) {
        status = CALL(fmi2DoStepTYPE, fmi2DoStep)(instance, t, h, fmi2True);
        if (status == fmi2Discard) {
            fmi2Boolean flag = fmi2False;
            CALL(fmi2GetBooleanStatusTYPE, fmi2GetBooleanStatus)(instance, fmi2Terminated, &flag);
            CALL(fmi2GetRealStatusTYPE, fmi2GetRealStatus)(instance, fmi2LastSuccessfulTime, &last);
            terminated = flag;
        }
    } else {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        status = CALL(fmi3DoStepTYPE, fmi3DoStep)(instance, t, h, fmi3True, &event, &terminate, &early, &last);
        terminated = terminate;
    }
    checked(status, version == 2 ? "fmi2DoStep" : "fmi3DoStep");
    if (status != 0 || terminated) {
        printf("stop %ld %d %d", k, status, terminated);
        print_bits(last);
        putchar('\n');
        return 0;
    }
    return 1;
}

static uint64_t fnv1a(const unsigned char *bytes, size_t n) {
    uint64_t hash = 14695981039346656037ULL;
    for (size_t i = 0; i < n; i++) hash = (hash ^ bytes[i]) * 1099511628211ULL;
    return hash;
}

static int save(void) {
    int status;
    free(saved);
    saved = NULL;
    saved_size = 0;
    if (version == 2) {
        fmi2FMUstate state = NULL;
        status = CALL(fmi2GetFMUstateTYPE, fmi2GetFMUstate)(instance, &state);
        if (status == 0) status = CALL(fmi2SerializedFMUstateSizeTYPE, fmi2SerializedFMUstateSize)(instance, state, &saved_size);
        if (status == 0) {
            saved = malloc(saved_size);
            status = CALL(fmi2SerializeFMUstateTYPE, fmi2SerializeFMUstate)(instance, state, (fmi2Byte *)saved, saved_size);
        }
        CALL(fmi2FreeFMUstateTYPE, fmi2FreeFMUstate)(instance, &state);
    } else {
        fmi3FMUState state = NULL;
        status = CALL(fmi3GetFMUStateTYPE, fmi3GetFMUState)(instance, &state);
        if (status == 0) status = CALL(fmi3SerializedFMUStateSizeTYPE, fmi3SerializedFMUStateSize)(instance, state, &saved_size);
        if (status == 0) {
            saved = malloc(saved_size);
            status = CALL(fmi3SerializeFMUStateTYPE, fmi3SerializeFMUState)(instance, state, saved, saved_size);
        }
        CALL(fmi3FreeFMUStateTYPE, fmi3FreeFMUState)(instance, &state);
    }
    return status;
}

static int restore(void) {
    int status, freed;
    if (version == 2) {
        fmi2FMUstate state = NULL;
        status = CALL(fmi2DeSerializeFMUstateTYPE, fmi2DeSerializeFMUstate)(instance, (const fmi2Byte *)saved, saved_size, &state);
        if (status == 0) status = CALL(fmi2SetFMUstateTYPE, fmi2SetFMUstate)(instance, state);
        freed = CALL(fmi2FreeFMUstateTYPE, fmi2FreeFMUstate)(instance, &state);
    } else {
        fmi3FMUState state = NULL;
        status = CALL(fmi3DeserializeFMUStateTYPE, fmi3DeserializeFMUState)(instance, saved, saved_size, &state);
        if (status == 0) status = CALL(fmi3SetFMUStateTYPE, fmi3SetFMUState)(instance, state);
        freed = CALL(fmi3FreeFMUStateTYPE, fmi3FreeFMUState)(instance, &state);
    }
    return status > freed ? status : freed;
}

int main(int argc, char **argv) {
    char line[65536];
    if (argc != 5) {
        fprintf(stderr, "usage: %s LIBRARY 2|3 GUID-OR-TOKEN RESOURCE-LOCATION < SCRIPT\n", argv[0]);
        return 2;
    }
    version = atoi(argv[2]);
    token = argv[3];
    resources = argv[4];
    library = open_library(argv[1]);
    if (!library) {
        printf("error cannot load %s\n", argv[1]);
        return 2;
    }
    setvbuf(stdout, NULL, _IOFBF, 1 << 16);
    while (fgets(line, sizeof line, stdin)) {
        char *words[512];
        int n = 0;
        for (char *w = strtok(line, " \r\n"); w && n < 512; w = strtok(NULL, " \r\n")) words[n++] = w;
        if (n == 0) continue;
        const char *command = words[0];
        if (!strcmp(command, "strict")) {
            strict = 1;
        } else if (!strcmp(command, "echo")) {
            for (int i = 1; i < n; i++) printf(i > 1 ? " %s" : "%s", words[i]);
            putchar('\n');
        } else if (!strcmp(command, "instantiate") && n == 2) {
            if (version == 2)
                instance = CALL(fmi2InstantiateTYPE, fmi2Instantiate)(words[1], fmi2CoSimulation, token, resources, &callbacks2,
                                                                   fmi2False, fmi2True);
            else
                instance = CALL(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation)(
                    words[1], token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
            printf("instantiate %s\n", instance ? "ok" : "null");
            if (!instance) break;
        } else if (!strcmp(command, "set") && n == 3) {
            printf("set %d\n", set_real((unsigned)strtoul(words[1], NULL, 10), from_bits(words[2])));
        } else if (!strcmp(command, "init") && n == 3) {
            double tolerance = from_bits(words[1]), start = from_bits(words[2]);
            if (version == 2) {
                int a = checked(CALL(fmi2SetupExperimentTYPE, fmi2SetupExperiment)(instance, fmi2True, tolerance, start, fmi2False, 0.0), "fmi2SetupExperiment");
                int b = checked(CALL(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)(instance), "fmi2EnterInitializationMode");
                int c = checked(CALL(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)(instance), "fmi2ExitInitializationMode");
                printf("init %d %d %d\n", a, b, c);
            } else {
                int a = checked(CALL(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode)(instance, fmi3True, tolerance, start, fmi3False, 0.0), "fmi3EnterInitializationMode");
                int b = checked(CALL(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode)(instance), "fmi3ExitInitializationMode");
                printf("init %d %d\n", a, b);
            }
        } else if (!strcmp(command, "get") && n >= 2) {
            unsigned vrs[511];
            double values[511];
            for (int i = 1; i < n; i++) vrs[i - 1] = (unsigned)strtoul(words[i], NULL, 10);
            int status = get_reals(vrs, (size_t)(n - 1), values);
            printf("get %d", status);
            for (int i = 0; i < n - 1; i++) print_bits(values[i]);
            putchar('\n');
        } else if (!strcmp(command, "steps") && n >= 5) {
            double t0 = from_bits(words[1]), h = from_bits(words[2]);
            long k0 = strtol(words[3], NULL, 10), k1 = strtol(words[4], NULL, 10);
            unsigned vrs[507];
            double values[507];
            size_t nvr = (size_t)(n - 5);
            for (size_t i = 0; i < nvr; i++) vrs[i] = (unsigned)strtoul(words[5 + i], NULL, 10);
            for (long k = k0; k < k1; k++) {
                double t = t0 + (double)k * h;
                if (!step(t, (t0 + (double)(k + 1) * h) - t, k)) break;
                int status = nvr ? get_reals(vrs, nvr, values) : 0;
                printf("row %ld %d", k, status);
                for (size_t i = 0; i < nvr; i++) print_bits(values[i]);
                putchar('\n');
            }
        } else if (!strcmp(command, "save")) {
            int status = checked(save(), "save");
            printf("save %d %lu %016" PRIx64 "\n", status, (unsigned long)saved_size, saved ? fnv1a(saved, saved_size) : 0);
        } else if (!strcmp(command, "restore")) {
            printf("restore %d\n", checked(restore(), "restore"));
        } else if (!strcmp(command, "free")) {
            int status = checked(version == 2 ? CALL(fmi2TerminateTYPE, fmi2Terminate)(instance) : CALL(fmi3TerminateTYPE, fmi3Terminate)(instance),
                                 "terminate");
            if (version == 2) CALL(fmi2FreeInstanceTYPE, fmi2FreeInstance)(instance);
            else CALL(fmi3FreeInstanceTYPE, fmi3FreeInstance)(instance);
            instance = NULL;
            printf("free %d\n", status);
        } else {
            printf("error unknown command %s\n", command);
            return 2;
        }
    }
    fflush(stdout);
    return 0;
}
