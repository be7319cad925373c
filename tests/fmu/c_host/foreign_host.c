/* An FMI 2.0 / 3.0 co-simulation host in C for every platform the native FMUs carry binaries for
 * (tests/fmu/test_foreign_platforms.py): compiled by gcc for Linux x86-64 and by zig for Windows
 * x86-64 (run under wine) and Linux aarch64 (run under qemu-user), it loads the binary (dlopen or
 * LoadLibrary), and prints every double as the 16 hex digits of its bits (exact, and the same text
 * on every C runtime):
 *
 *   J0 <bits...>   the directional derivatives d unknowns / d knowns (one row a known) in
 *                  Initialization Mode, then J0x after exitInitializationMode, J1 at the end
 *   R <k> <bits>   the outputs after step k (t = k h), inputs set before each step
 *   S <k> <bits>   the same steps again from the state saved after step n/2 (fmiXSetFMUState)
 *   X <k> <bits>   the same steps from a serialized state read from a file (another platform's)
 *
 *   foreign_host <2|3> <library> <guid> <stop> <step> <outputs> <inputs> <unknowns> <knowns>
 *                <state in|-> <state out>
 *
 * <outputs> ... <knowns>: comma-separated value references ("-": none); input i (from 0) is set to
 * (i + 1) 1e-2 t - 1e-3 t^2 (exact arithmetic of the same doubles on every platform). Any call
 * that does not return OK ends the host with exit status 1 and the call on stderr. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define LOAD_LIBRARY(path) ((void*)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void*)GetProcAddress((HMODULE)(lib), name))
#else
#include <dlfcn.h>
#define LOAD_LIBRARY(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#endif

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAX_VRS 64

static void* lib;
static int fmi;

static void* symbol(const char* name)
{
    void* f = SYMBOL(lib, name);
    if (f == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(2);
    }
    return f;
}

static void check(int status, const char* call)
{
    if (status == 0) return;
    fprintf(stderr, "%s returned %d\n", call, status);
    exit(1);
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    (void)env, (void)name;
    fprintf(stderr, "[%d][%s] %s\n", (int)status, category ? category : "", message);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%d][%s] %s\n", (int)status, category ? category : "", message);
}

static size_t parse_vrs(const char* text, unsigned* vrs)
{
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char* copy = (char*)malloc(strlen(text) + 1);
    strcpy(copy, text);
    for (char* token = strtok(copy, ","); token != NULL && n < MAX_VRS; token = strtok(NULL, ","))
        vrs[n++] = (unsigned)strtoul(token, NULL, 10);
    free(copy);
    return n;
}

static void print_bits(double x)
{
    unsigned long long bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016llx", bits);
}

/* --- the calls of either version ------------------------------------------------------------ */
static void* instance;

static void get_reals(const unsigned* vrs, size_t n, double* values)
{
    if (fmi == 2)
        check(((fmi2GetRealTYPE*)symbol("fmi2GetReal"))(instance, vrs, n, values), "fmiGetReal");
    else check(((fmi3GetFloat64TYPE*)symbol("fmi3GetFloat64"))(instance, vrs, n, values, n), "fmiGetFloat64");
}

static void set_reals(const unsigned* vrs, size_t n, const double* values)
{
    if (fmi == 2)
        check(((fmi2SetRealTYPE*)symbol("fmi2SetReal"))(instance, vrs, n, values), "fmiSetReal");
    else check(((fmi3SetFloat64TYPE*)symbol("fmi3SetFloat64"))(instance, vrs, n, values, n), "fmiSetFloat64");
}

static void do_step(double t, double h)
{
    if (fmi == 2) {
        check(((fmi2DoStepTYPE*)symbol("fmi2DoStep"))(instance, t, h, fmi2True), "fmi2DoStep");
        return;
    }
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    check(((fmi3DoStepTYPE*)symbol("fmi3DoStep"))(instance, t, h, fmi3True, &event, &terminate, &early, &last),
          "fmi3DoStep");
}

static void print_jacobian(const char* tag, const unsigned* unknowns, size_t nu, const unsigned* knowns, size_t nk)
{
    double seed = 1.0, column[MAX_VRS];
    printf("%s", tag);
    for (size_t k = 0; k < nk; k++) {
        if (fmi == 2)
            check(((fmi2GetDirectionalDerivativeTYPE*)symbol("fmi2GetDirectionalDerivative"))(
                      instance, unknowns, nu, &knowns[k], 1, &seed, column),
                  "fmi2GetDirectionalDerivative");
        else
            check(((fmi3GetDirectionalDerivativeTYPE*)symbol("fmi3GetDirectionalDerivative"))(
                      instance, unknowns, nu, &knowns[k], 1, &seed, 1, column, nu),
                  "fmi3GetDirectionalDerivative");
        for (size_t i = 0; i < nu; i++) print_bits(column[i]);
    }
    printf("\n");
}

static void* get_state(void)
{
    void* state = NULL;
    if (fmi == 2) check(((fmi2GetFMUstateTYPE*)symbol("fmi2GetFMUstate"))(instance, &state), "fmi2GetFMUstate");
    else check(((fmi3GetFMUStateTYPE*)symbol("fmi3GetFMUState"))(instance, &state), "fmi3GetFMUState");
    return state;
}

static void set_state(void* state)
{
    if (fmi == 2) check(((fmi2SetFMUstateTYPE*)symbol("fmi2SetFMUstate"))(instance, state), "fmi2SetFMUstate");
    else check(((fmi3SetFMUStateTYPE*)symbol("fmi3SetFMUState"))(instance, state), "fmi3SetFMUState");
}

static void write_state(void* state, const char* path)
{
    size_t size = 0;
    if (fmi == 2)
        check(((fmi2SerializedFMUstateSizeTYPE*)symbol("fmi2SerializedFMUstateSize"))(instance, state, &size),
              "fmi2SerializedFMUstateSize");
    else
        check(((fmi3SerializedFMUStateSizeTYPE*)symbol("fmi3SerializedFMUStateSize"))(instance, state, &size),
              "fmi3SerializedFMUStateSize");
    unsigned char* bytes = (unsigned char*)malloc(size);
    if (fmi == 2)
        check(((fmi2SerializeFMUstateTYPE*)symbol("fmi2SerializeFMUstate"))(instance, state, (fmi2Byte*)bytes, size),
              "fmi2SerializeFMUstate");
    else
        check(((fmi3SerializeFMUStateTYPE*)symbol("fmi3SerializeFMUState"))(instance, state, bytes, size),
              "fmi3SerializeFMUState");
    FILE* f = fopen(path, "wb");
    if (f == NULL || fwrite(bytes, 1, size, f) != size) check(1, "writing the state");
    fclose(f);
    free(bytes);
}

static void* read_state(const char* path)
{
    FILE* f = fopen(path, "rb");
    if (f == NULL) check(1, "opening the state");
    unsigned char* bytes = (unsigned char*)malloc(1 << 20);
    size_t size = fread(bytes, 1, 1 << 20, f);
    fclose(f);
    void* state = NULL;
    if (fmi == 2)
        check(((fmi2DeSerializeFMUstateTYPE*)symbol("fmi2DeSerializeFMUstate"))(instance, (const fmi2Byte*)bytes,
                                                                                 size, &state),
              "fmi2DeSerializeFMUstate");
    else
        check(((fmi3DeserializeFMUStateTYPE*)symbol("fmi3DeserializeFMUState"))(instance, bytes, size, &state),
              "fmi3DeserializeFMUState");
    free(bytes);
    return state;
}

/* steps first..n (t = k h), each after setting the inputs at its start; rows tagged `tag` */
static void run(const char* tag, long first, long n, double h, const unsigned* outputs, size_t no,
                const unsigned* inputs, size_t ni)
{
    double values[MAX_VRS];
    for (long k = first; k <= n; k++) {
        double t = (double)(k - 1) * h;
        for (size_t i = 0; i < ni; i++) values[i] = (double)(i + 1) * 1e-2 * t - 1e-3 * t * t;
        if (ni > 0) set_reals(inputs, ni, values);
        do_step(t, h);
        get_reals(outputs, no, values);
        printf("%s %ld", tag, k);
        for (size_t i = 0; i < no; i++) print_bits(values[i]);
        printf("\n");
    }
}

int main(int argc, char** argv)
{
    if (argc != 12) {
        fprintf(stderr, "usage: foreign_host 2|3 library guid stop step outputs inputs unknowns knowns "
                        "state-in|- state-out\n");
        return 2;
    }
    fmi = atoi(argv[1]);
    lib = LOAD_LIBRARY(argv[2]);
    if (lib == NULL) {
        fprintf(stderr, "cannot load %s\n", argv[2]);
        return 2;
    }
    double stop = atof(argv[4]), h = atof(argv[5]);
    long n = (long)(stop / h + 0.5);
    unsigned outputs[MAX_VRS], inputs[MAX_VRS], unknowns[MAX_VRS], knowns[MAX_VRS];
    size_t no = parse_vrs(argv[6], outputs), ni = parse_vrs(argv[7], inputs);
    size_t nu = parse_vrs(argv[8], unknowns), nk = parse_vrs(argv[9], knowns);
    if (fmi == 2) {
        static fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
        instance = ((fmi2InstantiateTYPE*)symbol("fmi2Instantiate"))("foreign", fmi2CoSimulation, argv[3], NULL,
                                                                      &callbacks, fmi2False, fmi2False);
        if (instance == NULL) check(1, "fmi2Instantiate");
        check(((fmi2SetupExperimentTYPE*)symbol("fmi2SetupExperiment"))(instance, fmi2False, 0.0, 0.0, fmi2True,
                                                                        stop),
              "fmi2SetupExperiment");
        check(((fmi2EnterInitializationModeTYPE*)symbol("fmi2EnterInitializationMode"))(instance),
              "fmi2EnterInitializationMode");
    } else {
        instance = ((fmi3InstantiateCoSimulationTYPE*)symbol("fmi3InstantiateCoSimulation"))(
            "foreign", argv[3], NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
        if (instance == NULL) check(1, "fmi3InstantiateCoSimulation");
        check(((fmi3EnterInitializationModeTYPE*)symbol("fmi3EnterInitializationMode"))(instance, fmi3False, 0.0,
                                                                                        0.0, fmi3True, stop),
              "fmi3EnterInitializationMode");
    }
    print_jacobian("J0", unknowns, nu, knowns, nk);
    if (fmi == 2)
        check(((fmi2ExitInitializationModeTYPE*)symbol("fmi2ExitInitializationMode"))(instance),
              "fmi2ExitInitializationMode");
    else
        check(((fmi3ExitInitializationModeTYPE*)symbol("fmi3ExitInitializationMode"))(instance),
              "fmi3ExitInitializationMode");
    print_jacobian("J0x", unknowns, nu, knowns, nk);
    long middle = n / 2;
    run("R", 1, middle, h, outputs, no, inputs, ni);
    void* saved = get_state();
    write_state(saved, argv[11]);
    run("R", middle + 1, n, h, outputs, no, inputs, ni);
    print_jacobian("J1", unknowns, nu, knowns, nk);
    set_state(saved);
    run("S", middle + 1, n, h, outputs, no, inputs, ni);
    if (strcmp(argv[10], "-") != 0) {
        set_state(read_state(argv[10]));
        run("X", middle + 1, n, h, outputs, no, inputs, ni);
    }
    if (fmi == 2) {
        ((fmi2TerminateTYPE*)symbol("fmi2Terminate"))(instance);
        ((fmi2FreeInstanceTYPE*)symbol("fmi2FreeInstance"))(instance);
    } else {
        ((fmi3TerminateTYPE*)symbol("fmi3Terminate"))(instance);
        ((fmi3FreeInstanceTYPE*)symbol("fmi3FreeInstance"))(instance);
    }
    return 0;
}
