/* The FMI 3.0 native column FMU's paths from C, for valgrind and the sanitizers
 * (tests/fmu/test_native_fmu.py): Co-Simulation and Model Exchange instances of 1000 steps each, a
 * refused value, tunable and input changes, FMU states (get, set, serialize, deserialize, a
 * corrupted and a truncated copy), a failing step, reset, and freeing everything. Exits 0 when
 * every call returned the expected status.
 *
 *   fmi3_exercise <unzipped-fmu-dir> <modelIdentifier> <instantiationToken>
 *
 * Build: gcc -O1 -g -I <fmpy>/c-code fmi3_exercise.c -o fmi3_exercise -ldl
 * Value references are those of the N = 2 FMU (as in native_exercise.c). */

#include "fmi3Functions.h"
#include "exercise.h"

enum { VR_M1 = 2, VR_F = 20, VR_OMEGA_START1 = 25, VR_TORQUE1 = 30, VR_THETA1 = 32, VR_OMEGA1 = 34, VR_P = 38,
       N_STATES = 7 };

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env, (void)status, (void)category, (void)message;
}

int main(int argc, char** argv)
{
    void* lib = open_binary(argc, argv, "x86_64-linux", "instantiationToken");
    if (!lib) return 2;
    char resources[4200];
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3InstantiateModelExchange) LOAD(fmi3FreeInstance)
    LOAD(fmi3EnterInitializationMode) LOAD(fmi3ExitInitializationMode) LOAD(fmi3DoStep) LOAD(fmi3GetFloat64)
    LOAD(fmi3SetFloat64) LOAD(fmi3Reset) LOAD(fmi3Terminate) LOAD(fmi3GetFMUState) LOAD(fmi3SetFMUState)
    LOAD(fmi3FreeFMUState) LOAD(fmi3SerializedFMUStateSize) LOAD(fmi3SerializeFMUState)
    LOAD(fmi3DeserializeFMUState) LOAD(fmi3EnterContinuousTimeMode) LOAD(fmi3SetContinuousStates)
    LOAD(fmi3GetContinuousStateDerivatives) LOAD(fmi3SetTime) LOAD(fmi3GetContinuousStates)
    fmi3ValueReference vr;
    fmi3Float64 value, values[3], again[3];
    fmi3ValueReference outputs[3] = {VR_THETA1, VR_OMEGA1, VR_P};
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
#define STEP(instance, t, h) fmi3DoStep(instance, t, h, fmi3False, &event, &terminate, &early, &last)

    /* co-simulation: a refused value, 1000 steps with changes, states, a failing step, reset */
    fmi3Instance cs = fmi3InstantiateCoSimulation("cs", argv[3], resources, fmi3False, fmi3True, fmi3False,
                                                  fmi3False, NULL, 0, NULL, logger, NULL);
    if (!cs) return 3;
    EXPECT(fmi3EnterInitializationMode(cs, fmi3False, 0.0, 0.0, fmi3False, 0.0), fmi3OK);
    vr = VR_M1, value = -1.0;
    EXPECT(fmi3SetFloat64(cs, &vr, 1, &value, 1), fmi3Error);
    EXPECT(fmi3ExitInitializationMode(cs), fmi3OK);
    double t = 0.0;
    for (int k = 0; k < 800; k++, t += 0.01) EXPECT(STEP(cs, t, 0.01), fmi3OK);
    fmi3ValueReference changes[2] = {VR_F, VR_TORQUE1};
    fmi3Float64 changed[2] = {70.0, 0.2};
    EXPECT(fmi3SetFloat64(cs, changes, 2, changed, 2), fmi3OK);
    fmi3FMUState state = NULL;
    EXPECT(fmi3GetFMUState(cs, &state), fmi3OK);
    EXPECT(fmi3GetFMUState(cs, &state), fmi3OK); /* overwrite in place */
    double t_saved = t;
    for (int k = 0; k < 100; k++, t += 0.013) EXPECT(STEP(cs, t, 0.013), fmi3OK);
    EXPECT(fmi3GetFloat64(cs, outputs, 3, values, 3), fmi3OK);
    size_t size = 0;
    EXPECT(fmi3SerializedFMUStateSize(cs, state, &size), fmi3OK);
    fmi3Byte* bytes = (fmi3Byte*)malloc(size);
    EXPECT(fmi3SerializeFMUState(cs, state, bytes, size), fmi3OK);
    EXPECT(fmi3FreeFMUState(cs, &state), fmi3OK);
    EXPECT(fmi3DeserializeFMUState(cs, bytes, size, &state), fmi3OK);
    EXPECT(fmi3SetFMUState(cs, state), fmi3OK);
    EXPECT(fmi3DeserializeFMUState(cs, bytes, size - 1, &state), fmi3Error); /* truncated */
    bytes[size / 2] ^= 1;
    EXPECT(fmi3DeserializeFMUState(cs, bytes, size, &state), fmi3Error); /* a flipped bit */
    EXPECT(fmi3FreeFMUState(cs, &state), fmi3OK);
    free(bytes);
    t = t_saved;
    for (int k = 0; k < 100; k++, t += 0.013) EXPECT(STEP(cs, t, 0.013), fmi3OK);
    EXPECT(fmi3GetFloat64(cs, outputs, 3, again, 3), fmi3OK);
    if (memcmp(values, again, sizeof values) != 0) {
        fprintf(stderr, "the restored state did not continue identically\n");
        failures++;
    }
    vr = VR_F, value = 1e300;
    EXPECT(fmi3SetFloat64(cs, &vr, 1, &value, 1), fmi3OK);
    EXPECT(STEP(cs, t, 0.01), fmi3Discard); /* overflow: terminated */
    EXPECT(STEP(cs, t, 0.01), fmi3Error);
    EXPECT(fmi3Reset(cs), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(cs, fmi3False, 0.0, 0.0, fmi3False, 0.0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(cs), fmi3OK);
    EXPECT(STEP(cs, 0.0, 0.01), fmi3OK);
    EXPECT(fmi3Terminate(cs), fmi3OK);
    fmi3FreeInstance(cs);

    /* model exchange: 1000 explicit Euler steps, a serialized state round trip, reset */
    fmi3Instance me = fmi3InstantiateModelExchange("me", argv[3], resources, fmi3False, fmi3True, NULL, logger);
    if (!me) return 3;
    EXPECT(fmi3EnterInitializationMode(me, fmi3False, 0.0, 0.0, fmi3False, 0.0), fmi3OK);
    vr = VR_OMEGA_START1, value = 0.2;
    EXPECT(fmi3SetFloat64(me, &vr, 1, &value, 1), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(me), fmi3OK);
    EXPECT(fmi3EnterContinuousTimeMode(me), fmi3OK);
    fmi3Float64 x[N_STATES], dx[N_STATES];
    double time = 0.0;
    for (int k = 0; k < 1000; k++) {
        EXPECT(fmi3GetContinuousStates(me, x, N_STATES), fmi3OK);
        EXPECT(fmi3GetContinuousStateDerivatives(me, dx, N_STATES), fmi3OK);
        for (int i = 0; i < N_STATES; i++) x[i] += 1e-3 * dx[i];
        time += 1e-3;
        EXPECT(fmi3SetTime(me, time), fmi3OK);
        EXPECT(fmi3SetContinuousStates(me, x, N_STATES), fmi3OK);
    }
    EXPECT(fmi3GetFloat64(me, outputs, 3, values, 3), fmi3OK);
    EXPECT(fmi3GetFMUState(me, &state), fmi3OK);
    EXPECT(fmi3SerializedFMUStateSize(me, state, &size), fmi3OK);
    bytes = (fmi3Byte*)malloc(size);
    EXPECT(fmi3SerializeFMUState(me, state, bytes, size), fmi3OK);
    EXPECT(fmi3FreeFMUState(me, &state), fmi3OK);
    x[0] = 1.0;
    EXPECT(fmi3SetContinuousStates(me, x, N_STATES), fmi3OK);
    EXPECT(fmi3DeserializeFMUState(me, bytes, size, &state), fmi3OK);
    EXPECT(fmi3SetFMUState(me, state), fmi3OK);
    EXPECT(fmi3FreeFMUState(me, &state), fmi3OK);
    free(bytes);
    EXPECT(fmi3GetFloat64(me, outputs, 3, again, 3), fmi3OK);
    if (memcmp(values, again, sizeof values) != 0) {
        fprintf(stderr, "the restored Model Exchange state gave other outputs\n");
        failures++;
    }
    EXPECT(fmi3Reset(me), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(me, fmi3False, 0.0, 0.0, fmi3False, 0.0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(me), fmi3OK);
    EXPECT(fmi3EnterContinuousTimeMode(me), fmi3OK);
    EXPECT(fmi3GetContinuousStateDerivatives(me, dx, N_STATES), fmi3OK);
    EXPECT(fmi3Terminate(me), fmi3OK);
    fmi3FreeInstance(me);
    if (fmi3InstantiateCoSimulation("wrong", "{not-this-token}", resources, fmi3False, fmi3False, fmi3False,
                                    fmi3False, NULL, 0, NULL, logger, NULL) != NULL) {
        fprintf(stderr, "an instance for a wrong instantiation token\n");
        failures++;
    }
    dlclose(lib);
    return failures == 0 ? 0 : 1;
}
