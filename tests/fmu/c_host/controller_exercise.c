/* The LQR controller FMU's paths from C, for valgrind and the sanitizers
 * (tests/fmu/test_native_fmu.py): 1000 steps with new inputs at each (the output checked against
 * -K x), a refused input, a tunable gain, FMU states (get, set, serialize, deserialize, a corrupted
 * copy), reset, and freeing everything. Exits 0 when every call returned the expected status.
 *
 *   controller_exercise <unzipped-fmu-dir> <modelIdentifier> <guid>
 *
 * Build: gcc -O1 -g -I <fmpy>/c-code controller_exercise.c -o controller_exercise -ldl -lm
 * Value references are those of the controller of the N = 2 column: K[1,1..4] 0-3, t_on 8,
 * theta[1..2], omega[1..2] 9-12, torque[1] 13. */
#include <math.h>

#include "fmi2Functions.h"
#include "exercise.h"

enum { VR_K11 = 0, VR_INPUTS = 9, VR_TORQUE = 13, N_INPUTS = 4 };

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)status, (void)category, (void)message;
}

int main(int argc, char** argv)
{
    void* lib = open_binary(argc, argv, "linux64", "guid");
    if (!lib) return 2;
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal) LOAD(fmi2Reset)
    LOAD(fmi2Terminate) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate)
    LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate) LOAD(fmi2DeSerializeFMUstate)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference inputs[N_INPUTS] = {VR_INPUTS, VR_INPUTS + 1, VR_INPUTS + 2, VR_INPUTS + 3};
    fmi2ValueReference gains[N_INPUTS] = {VR_K11, VR_K11 + 1, VR_K11 + 2, VR_K11 + 3}, vr = VR_TORQUE;
    fmi2Real K[N_INPUTS], x[N_INPUTS], torque, saved_torque = NAN, value;

    fmi2Component c = fmi2Instantiate("controller", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2True);
    if (!c) return 3;
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
    EXPECT(fmi2GetReal(c, gains, N_INPUTS, K), fmi2OK);
    double t = 0.0;
    fmi2FMUstate state = NULL;
    for (int k = 0; k < 1000; k++, t += 0.01) {
        for (int i = 0; i < N_INPUTS; i++) x[i] = 0.1 * sin(0.01 * k + i);
        EXPECT(fmi2SetReal(c, inputs, N_INPUTS, x), fmi2OK);
        EXPECT(fmi2GetReal(c, &vr, 1, &torque), fmi2OK);
        double expected = 0.0;
        for (int i = 0; i < N_INPUTS; i++) expected -= K[i] * x[i];
        if (fabs(torque - expected) > 1e-12 * (1.0 + fabs(expected))) {
            fprintf(stderr, "step %d: torque %.17g, not -K x = %.17g\n", k, torque, expected);
            failures++;
        }
        if (k == 500) {
            EXPECT(fmi2GetFMUstate(c, &state), fmi2OK);
            saved_torque = torque;
        }
        EXPECT(fmi2DoStep(c, t, 0.01, fmi2True), fmi2OK);
    }
    value = NAN;
    EXPECT(fmi2SetReal(c, inputs, 1, &value), fmi2Error); /* a NaN input: refused */
    value = 0.0;
    EXPECT(fmi2SetReal(c, gains, 1, &value), fmi2OK); /* a tunable gain */
    EXPECT(fmi2DoStep(c, t, 0.01, fmi2True), fmi2OK);
    size_t size = 0;
    EXPECT(fmi2SerializedFMUstateSize(c, state, &size), fmi2OK);
    fmi2Byte* bytes = (fmi2Byte*)malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, state, bytes, size), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &state), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &state), fmi2OK);
    EXPECT(fmi2SetFMUstate(c, state), fmi2OK);
    EXPECT(fmi2GetReal(c, &vr, 1, &torque), fmi2OK);
    if (torque != saved_torque) {
        fprintf(stderr, "the restored state gave the torque %.17g, not %.17g\n", torque, saved_torque);
        failures++;
    }
    EXPECT(fmi2FreeFMUstate(c, &state), fmi2OK);
    bytes[size - 1] ^= 0x80; /* a flipped bit in the checksum: refused */
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &state), fmi2Error);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, 3, &state), fmi2Error);
    free(bytes);
    EXPECT(fmi2Reset(c), fmi2OK);
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
    EXPECT(fmi2DoStep(c, 0.0, 0.01, fmi2True), fmi2OK);
    EXPECT(fmi2Terminate(c), fmi2OK);
    fmi2FreeInstance(c);
    dlclose(lib);
    return failures == 0 ? 0 : 1;
}
