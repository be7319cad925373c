/* The binary of the NonholonomicColumn FMU: a thin C layer in front of pythonfmu's
 * libpythonfmu-export (shipped next to it as pythonfmu-export.so).
 *
 * 1. Loading: pythonfmu's binary leaves every Python symbol undefined, so a non-Python host
 *    needs libpython loaded globally (pythonfmu's README: LD_PRELOAD). When the process has no
 *    Python yet, this layer's constructor dlopen()s the building machine's libpython with
 *    RTLD_GLOBAL before pythonfmu's binary (and later numpy's extension modules) are loaded.
 *    It also sets PYTHONHOME (if unset) to the building interpreter's prefix, so the embedded
 *    interpreter uses the matching standard library. In a Python host (fmpy) the process's own
 *    Python is used and nothing is loaded or set.
 * 2. Statuses: pythonfmu maps a Python exception to fmi2Fatal (killing the instance) and a
 *    False from do_step to fmi2Discard. The slave instead logs an Error and returns normally;
 *    this layer returns the worst status logged during a call (an invalid parameter gives
 *    fmi2Error and the instance lives on). It also answers fmi2GetBooleanStatus(fmi2Terminated)
 *    and fmi2GetRealStatus(fmi2LastSuccessfulTime), so a master knows when to stop after a
 *    discarded step (a message of category "logTerminate" marks the FMU as terminated).
 *
 * Compiled by nhfmu.fmu_build at build time:  gcc -shared -fPIC -O2 -DNHFMU_LIBPYTHON=... -ldl
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef NHFMU_LIBPYTHON
#define NHFMU_LIBPYTHON "libpython3.so"
#endif
#ifndef NHFMU_PYTHONHOME
#define NHFMU_PYTHONHOME ""
#endif
#define INNER_NAME "pythonfmu-export.so"

static void* inner_lib = NULL;
static void* own_python = NULL;  /* libpython when this layer loaded it (non-Python host) */
static char load_error[2048] = "";

#define INNER_FUNCTIONS(X) \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetDebugLogging) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) \
    X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) \
    X(fmi2GetStringStatus)

#define DECLARE(name) static name##TYPE* p_##name = NULL;
INNER_FUNCTIONS(DECLARE)

/* pythonfmu's binary resets its static interpreter holder from a destructor that runs after the
 * C++ static destructors at exit (a use-after-free that corrupts the heap). Resetting it first,
 * from an exit handler registered after pythonfmu's, makes both later calls no-ops. */
static void inner_finalize(void)
{
    void (*fin)(void) = inner_lib ? (void (*)(void))dlsym(inner_lib, "finalizePythonInterpreter") : NULL;
    if (fin) fin();
}

__attribute__((constructor)) static void nhfmu_load(void)
{
    Dl_info info;
    char path[4096];
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        /* no Python in the process: make libpython's symbols global for pythonfmu and numpy */
        /* the embedded interpreter would guess its prefix from the host program (and may pick
         * another Python's standard library): point it at the building interpreter's, unless the
         * environment already says otherwise */
        if (NHFMU_PYTHONHOME[0]) setenv("PYTHONHOME", NHFMU_PYTHONHOME, 0);
        if ((own_python = dlopen(NHFMU_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) == NULL) {
            snprintf(load_error, sizeof load_error, "cannot load %s: %s", NHFMU_LIBPYTHON, dlerror());
            return;
        }
    }
    if (!dladdr((void*)&nhfmu_load, &info) || info.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "cannot locate the FMU binary");
        return;
    }
    snprintf(path, sizeof path, "%s", info.dli_fname);
    char* slash = strrchr(path, '/');
    if (slash) slash[1] = '\0'; else path[0] = '\0';
    strncat(path, INNER_NAME, sizeof path - strlen(path) - 1);
    inner_lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (inner_lib == NULL) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
        return;
    }
#define RESOLVE(name) p_##name = (name##TYPE*)dlsym(inner_lib, #name);
    INNER_FUNCTIONS(RESOLVE)
    atexit(inner_finalize);
}

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;  /* the host's callbacks */
    fmi2CallbackFunctions mine;  /* what pythonfmu gets: our logger, ourselves as environment */
    char* name;
    int worst;                   /* worst status logged during the current call */
    int logging_on;
    int terminated;
    double last_successful_time;
} Shim;

/* pass a message on: as it is (most hosts, fmpy included, print it without formatting), or through
 * "%s" when it contains a '%' that a formatting host would misread */
static void host_log(const fmi2CallbackFunctions* f, fmi2String name, fmi2Status status, fmi2String category,
                     fmi2String message)
{
    if (f == NULL || f->logger == NULL || message == NULL) return;
    if (strchr(message, '%')) f->logger(f->componentEnvironment, name, status, category, "%s", message);
    else f->logger(f->componentEnvironment, name, status, category, message);
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    Shim* s = (Shim*)env;
    if ((int)status > s->worst) s->worst = (int)status;
    if (category != NULL && strcmp(category, "logTerminate") == 0) s->terminated = 1;
    if (s->host.logger != NULL && (status != fmi2OK || s->logging_on))
        host_log(&s->host, instanceName, status, category, message);
}

static fmi2Status merged(Shim* s, fmi2Status st)
{
    if (st == fmi2OK && s->worst >= fmi2Error) return fmi2Error;
    if (st == fmi2OK && s->worst == fmi2Warning) return fmi2Warning;
    return st;
}

/* In a non-Python host, start the interpreter here (no signal handlers, GIL released) rather than
 * letting pythonfmu do it: pythonfmu then leaves it alone and never runs Py_Finalize at unload,
 * which with numpy/scipy loaded corrupts the heap at process exit (seen under valgrind). The
 * interpreter lives until the process ends, as usual for embedded numpy. */
static void ensure_python(void)
{
    if (own_python == NULL) return;
    int (*is_init)(void) = (int (*)(void))dlsym(own_python, "Py_IsInitialized");
    void (*init_ex)(int) = (void (*)(int))dlsym(own_python, "Py_InitializeEx");
    void* (*save_thread)(void) = (void* (*)(void))dlsym(own_python, "PyEval_SaveThread");
    if (is_init && init_ex && save_thread && !is_init()) {
        init_ex(0);
        save_thread();
    }
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (inner_lib == NULL || p_fmi2Instantiate == NULL) {
        host_log(functions, instanceName, fmi2Fatal, "logStatusFatal",
                 load_error[0] ? load_error : "pythonfmu binary not loaded");
        return NULL;
    }
    ensure_python();
    Shim* s = (Shim*)calloc(1, sizeof(Shim));
    if (s == NULL) return NULL;
    if (functions) s->host = *functions;
    s->mine = s->host;
    s->mine.logger = shim_logger;
    s->mine.componentEnvironment = s;
    s->logging_on = loggingOn;
    s->name = strdup(instanceName ? instanceName : "");
    s->inner = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->mine, visible, fmi2True);
    if (s->inner == NULL) {
        free(s->name);
        free(s);
        return NULL;
    }
    /* pythonfmu's logger forwards only with debug logging on: we filter for the host ourselves */
    p_fmi2SetDebugLogging(s->inner, fmi2True, 0, NULL);
    return (fmi2Component)s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Shim* s = (Shim*)c;
    if (s == NULL) return;
    p_fmi2FreeInstance(s->inner);
    free(s->name);
    free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    ((Shim*)c)->logging_on = loggingOn;
    return fmi2OK;
}

#define S ((Shim*)c)
#define WRAP(call) do { S->worst = fmi2OK; fmi2Status st_ = (call); return merged(S, st_); } while (0)

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1)
{
    S->last_successful_time = t0;
    WRAP(p_fmi2SetupExperiment(S->inner, td, tol, t0, sd, t1));
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { WRAP(p_fmi2EnterInitializationMode(S->inner)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { WRAP(p_fmi2ExitInitializationMode(S->inner)); }
fmi2Status fmi2Terminate(fmi2Component c) { WRAP(p_fmi2Terminate(S->inner)); }
fmi2Status fmi2Reset(fmi2Component c)
{
    S->terminated = 0;
    WRAP(p_fmi2Reset(S->inner));
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) { WRAP(p_fmi2GetReal(S->inner, vr, n, v)); }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { WRAP(p_fmi2GetInteger(S->inner, vr, n, v)); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { WRAP(p_fmi2GetBoolean(S->inner, vr, n, v)); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { WRAP(p_fmi2GetString(S->inner, vr, n, v)); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) { WRAP(p_fmi2SetReal(S->inner, vr, n, v)); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { WRAP(p_fmi2SetInteger(S->inner, vr, n, v)); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { WRAP(p_fmi2SetBoolean(S->inner, vr, n, v)); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { WRAP(p_fmi2SetString(S->inner, vr, n, v)); }

/* an FMU state carries this layer's flags too */
typedef struct { fmi2FMUstate inner; int terminated; double last_successful_time; } ShimState;

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    ShimState* st = (ShimState*)calloc(1, sizeof(ShimState));
    if (st == NULL) return fmi2Error;
    S->worst = fmi2OK;
    fmi2Status r = merged(S, p_fmi2GetFMUstate(S->inner, &st->inner));
    if (r > fmi2Warning) { free(st); return r; }
    st->terminated = S->terminated;
    st->last_successful_time = S->last_successful_time;
    *state = (fmi2FMUstate)st;
    return r;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ShimState* st = (ShimState*)state;
    if (st == NULL) return fmi2Error;
    S->terminated = st->terminated;
    S->last_successful_time = st->last_successful_time;
    WRAP(p_fmi2SetFMUstate(S->inner, st->inner));
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (state == NULL || *state == NULL) return fmi2OK;
    ShimState* st = (ShimState*)*state;
    S->worst = fmi2OK;
    fmi2Status r = merged(S, p_fmi2FreeFMUstate(S->inner, &st->inner));
    free(st);
    *state = NULL;
    return r;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    WRAP(p_fmi2SerializedFMUstateSize(S->inner, ((ShimState*)state)->inner, size));
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    WRAP(p_fmi2SerializeFMUstate(S->inner, ((ShimState*)state)->inner, bytes, size));
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state)
{
    ShimState* st = (ShimState*)calloc(1, sizeof(ShimState));
    if (st == NULL) return fmi2Error;
    S->worst = fmi2OK;
    fmi2Status r = merged(S, p_fmi2DeSerializeFMUstate(S->inner, bytes, size, &st->inner));
    if (r > fmi2Warning) { free(st); return r; }
    st->last_successful_time = S->last_successful_time;
    *state = (fmi2FMUstate)st;
    return r;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    WRAP(p_fmi2GetDirectionalDerivative(S->inner, u, nu, z, nz, dv, dz));
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    WRAP(p_fmi2SetRealInputDerivatives(S->inner, vr, n, order, v));
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    WRAP(p_fmi2GetRealOutputDerivatives(S->inner, vr, n, order, v));
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    if (S->terminated) {
        shim_logger(S, S->name, fmi2Error, "logStatusError",
                    "fmi2DoStep refused: the FMU has terminated (see the earlier message); reset it or restore a state");
        return fmi2Error;
    }
    S->worst = fmi2OK;
    fmi2Status st = p_fmi2DoStep(S->inner, t, h, noSetPrior);
    if (st == fmi2OK) {
        if (S->worst >= fmi2Error) return fmi2Error;
        S->last_successful_time = t + h;
    }
    return st == fmi2OK ? merged(S, st) : st;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value)
{
    if (s == fmi2DoStepStatus) { *value = S->terminated ? fmi2Discard : fmi2OK; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    if (s == fmi2LastSuccessfulTime) { *value = S->last_successful_time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value)
{
    if (s == fmi2Terminated) { *value = S->terminated ? fmi2True : fmi2False; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) { return fmi2Discard; }
