/* Every path of the native FMU once, from C, for valgrind (tests/fmu/test_native_fmu.py): co-simulation
 * and model exchange instances (1000 steps each), refused values and initializations, tunable and
 * input changes, FMU states (get, set, serialize, deserialize, a corrupted copy), directional
 * derivatives, a failing step, reset, and freeing everything. Exits 0 when every call returned the
 * expected status.
 *
 *   native_exercise <unzipped-fmu-dir> <modelIdentifier> <guid>
 *
 * Build: gcc -O1 -g -I <fmpy>/c-code native_exercise.c -o native_exercise -ldl
 * Value references are those of the N = 2 FMU. */
#include <math.h>

#include "fmi2Functions.h"
#include "exercise.h"

enum { VR_M1 = 2, VR_F = 20, VR_K = 21, VR_LOADING = 19, VR_OMEGA_START1 = 25, VR_F_IN = 29, VR_TORQUE1 = 30,
       VR_THETA1 = 32, VR_OMEGA1 = 34, VR_P = 38, VR_DER_OMEGA1 = 61, N_STATES = 7 };

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
}

int main(int argc, char** argv)
{
    void* lib = open_binary(argc, argv, "linux64", "guid");
    if (!lib) return 2;
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal) LOAD(fmi2SetInteger)
    LOAD(fmi2Reset) LOAD(fmi2Terminate) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate)
    LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate) LOAD(fmi2DeSerializeFMUstate)
    LOAD(fmi2GetDirectionalDerivative) LOAD(fmi2EnterContinuousTimeMode) LOAD(fmi2SetContinuousStates)
    LOAD(fmi2GetDerivatives) LOAD(fmi2SetTime) LOAD(fmi2GetContinuousStates)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr;
    fmi2Real value, values[4];
    fmi2Integer code;

    /* co-simulation: a refused value, steps, changes, states, derivatives, a failing step, reset */
    fmi2Component cs = fmi2Instantiate("cs", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2True);
    if (!cs) return 3;
    EXPECT(fmi2SetupExperiment(cs, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(cs), fmi2OK);
    vr = VR_M1, value = -1.0;
    EXPECT(fmi2SetReal(cs, &vr, 1, &value), fmi2Error);
    vr = VR_THETA1;
    EXPECT(fmi2GetReal(cs, &vr, 1, &value), fmi2OK); /* provisional outputs */
    EXPECT(fmi2ExitInitializationMode(cs), fmi2OK);
    double t = 0.0;
    for (int k = 0; k < 800; k++, t += 0.01) EXPECT(fmi2DoStep(cs, t, 0.01, fmi2True), fmi2OK);
    fmi2ValueReference changes[2] = {VR_F, VR_TORQUE1};
    fmi2Real changed[2] = {70.0, 0.2};
    EXPECT(fmi2SetReal(cs, changes, 2, changed), fmi2OK);
    fmi2FMUstate state = NULL;
    EXPECT(fmi2GetFMUstate(cs, &state), fmi2OK);
    EXPECT(fmi2GetFMUstate(cs, &state), fmi2OK); /* overwrite in place */
    double t_saved = t;
    for (int k = 0; k < 100; k++, t += 0.013) EXPECT(fmi2DoStep(cs, t, 0.013, fmi2True), fmi2OK);
    fmi2ValueReference outputs[4] = {VR_THETA1, VR_OMEGA1, VR_P, VR_DER_OMEGA1};
    EXPECT(fmi2GetReal(cs, outputs, 4, values), fmi2OK);
    size_t size = 0;
    EXPECT(fmi2SerializedFMUstateSize(cs, state, &size), fmi2OK);
    fmi2Byte* bytes = (fmi2Byte*)malloc(size);
    EXPECT(fmi2SerializeFMUstate(cs, state, bytes, size), fmi2OK);
    EXPECT(fmi2FreeFMUstate(cs, &state), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(cs, bytes, size, &state), fmi2OK);
    EXPECT(fmi2SetFMUstate(cs, state), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(cs, bytes, size / 2, &state), fmi2Error); /* truncated: refused */
    bytes[size / 3] ^= 4; /* a flipped bit: refused by the checksum */
    EXPECT(fmi2DeSerializeFMUstate(cs, bytes, size, &state), fmi2Error);
    EXPECT(fmi2FreeFMUstate(cs, &state), fmi2OK);
    free(bytes);
    t = t_saved;
    fmi2Real again[4];
    for (int k = 0; k < 100; k++, t += 0.013) EXPECT(fmi2DoStep(cs, t, 0.013, fmi2True), fmi2OK);
    EXPECT(fmi2GetReal(cs, outputs, 4, again), fmi2OK);
    if (memcmp(values, again, sizeof values) != 0) {
        fprintf(stderr, "the restored state did not continue identically\n");
        failures++;
    }
    fmi2ValueReference unknown = VR_DER_OMEGA1, known = VR_THETA1;
    fmi2Real seed = 1.0, derivative = 0.0;
    EXPECT(fmi2GetDirectionalDerivative(cs, &unknown, 1, &known, 1, &seed, &derivative), fmi2OK);
    vr = VR_F, value = 1e300;
    EXPECT(fmi2SetReal(cs, &vr, 1, &value), fmi2OK);
    EXPECT(fmi2DoStep(cs, t, 0.01, fmi2True), fmi2Discard); /* overflow: terminated */
    EXPECT(fmi2DoStep(cs, t, 0.01, fmi2True), fmi2Error);
    EXPECT(fmi2Reset(cs), fmi2OK);
    EXPECT(fmi2SetupExperiment(cs, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(cs), fmi2OK);
    vr = VR_LOADING, code = 2;
    EXPECT(fmi2SetInteger(cs, &vr, 1, &code), fmi2OK);
    vr = VR_K, value = 0.0;
    EXPECT(fmi2SetReal(cs, &vr, 1, &value), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(cs), fmi2Error); /* K = 0 with spring loading */
    EXPECT(fmi2DoStep(cs, 0.0, 0.01, fmi2True), fmi2Discard);
    EXPECT(fmi2GetFMUstate(cs, &state), fmi2OK); /* a state without a simulation */
    EXPECT(fmi2SetFMUstate(cs, state), fmi2OK);
    EXPECT(fmi2FreeFMUstate(cs, &state), fmi2OK);
    EXPECT(fmi2Terminate(cs), fmi2OK);
    fmi2FreeInstance(cs);

    /* model exchange: states, derivatives, directional derivatives, a state round trip */
    fmi2Component me = fmi2Instantiate("me", fmi2ModelExchange, argv[3], uri, &cb, fmi2False, fmi2True);
    if (!me) return 3;
    EXPECT(fmi2SetupExperiment(me, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(me), fmi2OK);
    vr = VR_OMEGA_START1, value = 0.2;
    EXPECT(fmi2SetReal(me, &vr, 1, &value), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(me), fmi2OK);
    EXPECT(fmi2EnterContinuousTimeMode(me), fmi2OK);
    fmi2Real x[N_STATES] = {0.1, -0.2, 0.05, 0.3, 0.1, 0.0, 0.0}, dx[N_STATES];
    EXPECT(fmi2SetTime(me, 0.5), fmi2OK);
    EXPECT(fmi2SetContinuousStates(me, x, N_STATES), fmi2OK);
    vr = VR_F_IN, value = 0.4;
    EXPECT(fmi2SetReal(me, &vr, 1, &value), fmi2OK);
    EXPECT(fmi2GetDerivatives(me, dx, N_STATES), fmi2OK);
    EXPECT(fmi2GetDirectionalDerivative(me, &unknown, 1, &known, 1, &seed, &derivative), fmi2OK);
    EXPECT(fmi2GetReal(me, outputs, 4, values), fmi2OK);
    /* 1000 explicit Euler steps through the derivatives, then a serialized state round trip */
    double time = 0.5;
    for (int k = 0; k < 1000; k++) {
        EXPECT(fmi2GetContinuousStates(me, x, N_STATES), fmi2OK);
        EXPECT(fmi2GetDerivatives(me, dx, N_STATES), fmi2OK);
        for (int i = 0; i < N_STATES; i++) x[i] += 1e-3 * dx[i];
        time += 1e-3;
        EXPECT(fmi2SetTime(me, time), fmi2OK);
        EXPECT(fmi2SetContinuousStates(me, x, N_STATES), fmi2OK);
    }
    EXPECT(fmi2GetFMUstate(me, &state), fmi2OK);
    EXPECT(fmi2SerializedFMUstateSize(me, state, &size), fmi2OK);
    bytes = (fmi2Byte*)malloc(size);
    EXPECT(fmi2SerializeFMUstate(me, state, bytes, size), fmi2OK);
    EXPECT(fmi2FreeFMUstate(me, &state), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(me, bytes, size, &state), fmi2OK);
    free(bytes);
    x[0] = 1.0;
    EXPECT(fmi2SetContinuousStates(me, x, N_STATES), fmi2OK);
    EXPECT(fmi2SetFMUstate(me, state), fmi2OK);
    EXPECT(fmi2GetContinuousStates(me, x, N_STATES), fmi2OK);
    EXPECT(fmi2FreeFMUstate(me, &state), fmi2OK);
    x[1] = acos(-1.0) / 2; /* the skate across the guide: no derivative */
    EXPECT(fmi2SetContinuousStates(me, x, N_STATES), fmi2OK);
    EXPECT(fmi2GetDerivatives(me, dx, N_STATES), fmi2Discard); /* cannot be computed there */
    EXPECT(fmi2Reset(me), fmi2OK);
    EXPECT(fmi2SetupExperiment(me, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(me), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(me), fmi2OK);
    EXPECT(fmi2EnterContinuousTimeMode(me), fmi2OK);
    EXPECT(fmi2GetDerivatives(me, dx, N_STATES), fmi2OK);
    EXPECT(fmi2Terminate(me), fmi2OK);
    fmi2FreeInstance(me);
    fmi2FreeInstance(fmi2Instantiate("unused", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2False));
    if (fmi2Instantiate("wrong", fmi2CoSimulation, "{not-this-guid}", uri, &cb, fmi2False, fmi2False) != NULL) {
        fprintf(stderr, "an instance for a wrong GUID\n");
        failures++;
    }
    dlclose(lib);
    return failures == 0 ? 0 : 1;
}
