/* The FMI 3.0 plumbing of the native FMUs (Co-Simulation and Model Exchange in one binary), as the
 * Reference FMUs keep it in fmi3Functions.c: every fmi3 function, translated into the shared
 * instance functions (instance.h) that the FMI 2.0 plumbing calls too. What is FMI 3.0's own
 * lives here: the instantiation functions and their checks, the host's logMessage (no format, '#'
 * escaped), the Float64/Int32 access with its nValues, the step's return flags, the discrete
 * state update, and the refusals of what this FMU does not provide (Scheduled Execution, clocks,
 * event mode in Co-Simulation, structural parameters, the other variable types).
 *
 * The FMU declares no event mode in Co-Simulation (hasEventMode = false): after initialization a
 * Co-Simulation instance is in Step Mode. Its independent variable `time` has the value
 * reference NUMBER_OF_VARIABLES (after every variable of the FMI 2.0 FMU, whose value references
 * it keeps). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

typedef struct {
    Instance base; /* first: an Instance* is a Fmi3Instance* */
    fmi3LogMessageCallback log_message;
    fmi3InstanceEnvironment environment;
} Fmi3Instance;

/* pass a message to the host, '#' written '##' (FMI 3.0, 2.3.1: '#<vr>#' references a variable) */
static void fmi3_log(Instance* instance, Status status, const char* category, const char* message)
{
    Fmi3Instance* c = (Fmi3Instance*)instance;
    if (c->log_message == NULL) return;
    if (strchr(message, '#') == NULL) {
        c->log_message(c->environment, (fmi3Status)status, category, message);
        return;
    }
    size_t n = strlen(message);
    char* escaped = (char*)malloc(2 * n + 1);
    if (escaped == NULL) return;
    char* out = escaped;
    for (const char* p = message; *p; p++) {
        if (*p == '#') *out++ = '#';
        *out++ = *p;
    }
    *out = '\0';
    c->log_message(c->environment, (fmi3Status)status, category, escaped);
    free(escaped);
}

static const FmiVersion FMI3 = {
    "FMI 3.0", "fmi3", {"Float64", "Int32", "Boolean"}, "fmi3GetFMUState", "FMUState", "seed", 0x300, true, fmi3_log,
    true,
};

#define INSTANCE(instance)                    \
    Instance* c = (Instance*)(instance);      \
    if (c == NULL) return fmi3Error

/* the instance, or NULL with the refusal given to the host */
static fmi3Instance instantiate(fmi3String function, fmi3String instanceName, fmi3String instantiationToken,
                                fmi3Boolean loggingOn, bool model_exchange, const char* refusal,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage)
{
    char text[512];
    text[0] = '\0';
    if (refusal != NULL) snprintf(text, sizeof text, "%s: %s", function, refusal);
    else if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0)
        snprintf(text, sizeof text, "%s: the instantiationToken %.200s is not this FMU's (%s)", function,
                 instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
    Fmi3Instance* c = NULL;
    if (text[0] == '\0') {
        c = (Fmi3Instance*)instance_new(sizeof(Fmi3Instance), &FMI3, instanceName ? instanceName : "", model_exchange,
                                        loggingOn != fmi3False);
        if (c == NULL) snprintf(text, sizeof text, "%s: out of memory", function);
    }
    if (c == NULL) {
        if (logMessage) logMessage(environment, fmi3Error, "logStatusError", text);
        return NULL;
    }
    c->log_message = logMessage;
    c->environment = environment;
    return (fmi3Instance)c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, loggingOn, true, NULL,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    const char* refusal = NULL;
    if (eventModeUsed) refusal = "eventModeUsed = fmi3True is invalid: this FMU has no event mode (hasEventMode false)";
    else if (nRequiredIntermediateVariables > 0)
        refusal = "no variable is available in intermediate updates (providesIntermediateUpdate false)";
    return instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, loggingOn, false, refusal,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)resourcePath;
    (void)visible;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return instantiate("fmi3InstantiateScheduledExecution", instanceName, instantiationToken, loggingOn, false,
                       "this FMU does not provide Scheduled Execution", instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance)
{
    instance_free((Instance*)instance);
}

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE(instance);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn != fmi3False;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    INSTANCE(instance);
    (void)toleranceDefined; /* the integrator's tolerance is the parameter rtol */
    (void)tolerance;
    const char* function = "fmi3EnterInitializationMode";
    Status status = instance_setup(c, function, startTime, stopTimeDefined != fmi3False, stopTime);
    return (fmi3Status)(status == STATUS_OK ? instance_enter_initialization(c, function) : status);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_exit_initialization(c, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_enter_event_mode(c, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE(instance);
    instance_terminate(c);
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE(instance);
    instance_reset(c);
    return fmi3OK;
}

/* --- values ---------------------------------------------------------------------------------- */
/* scalar variables only: one value a value reference */
static Status check_count(Instance* c, const char* function, size_t nValueReferences, size_t nValues)
{
    if (nValues == nValueReferences) return STATUS_OK;
    return instance_refuse_call(c, function, "nValues differs from nValueReferences (every variable is a scalar)");
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3GetFloat64";
    Status status = check_count(c, function, nValueReferences, nValues);
    if (status != STATUS_OK) return (fmi3Status)status;
    return (fmi3Status)instance_get(c, valueReferences, nValueReferences, values, TYPE_REAL, function);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3SetFloat64";
    Status status = check_count(c, function, nValueReferences, nValues);
    if (status != STATUS_OK) return (fmi3Status)status;
    return (fmi3Status)instance_set(c, valueReferences, nValueReferences, values, TYPE_REAL, function);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3GetInt32";
    Status status = check_count(c, function, nValueReferences, nValues);
    for (size_t i = 0; i < nValueReferences && status <= STATUS_WARNING; i++) {
        double v = 0.0;
        Status got = instance_get(c, &valueReferences[i], 1, &v, TYPE_INTEGER, function);
        status = got > status ? got : status;
        values[i] = (fmi3Int32)v;
    }
    return (fmi3Status)status;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3SetInt32";
    Status status = check_count(c, function, nValueReferences, nValues);
    if (status != STATUS_OK) return (fmi3Status)status;
    for (size_t i = 0; i < nValueReferences; i++) {
        double v = (double)values[i];
        Status set = instance_set(c, &valueReferences[i], 1, &v, TYPE_INTEGER, function);
        status = set > status ? set : status;
    }
    return (fmi3Status)status;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3GetBoolean";
    Status status = check_count(c, function, nValueReferences, nValues);
    for (size_t i = 0; i < nValueReferences && status <= STATUS_WARNING; i++) {
        double v = 0.0;
        Status got = instance_get(c, &valueReferences[i], 1, &v, TYPE_BOOLEAN, function);
        status = got > status ? got : status;
        values[i] = v != 0.0;
    }
    return (fmi3Status)status;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues)
{
    INSTANCE(instance);
    const char* function = "fmi3SetBoolean";
    Status status = check_count(c, function, nValueReferences, nValues);
    if (status != STATUS_OK) return (fmi3Status)status;
    for (size_t i = 0; i < nValueReferences; i++) {
        double v = values[i] ? 1.0 : 0.0;
        Status set = instance_set(c, &valueReferences[i], 1, &v, TYPE_BOOLEAN, function);
        status = set > status ? set : status;
    }
    return (fmi3Status)status;
}

/* the types this FMU has no variables of */
#define NO_VARIABLES(function, type, value_type, qualifier)                                                        \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        qualifier value_type values[], size_t nValues)                                            \
    {                                                                                                              \
        INSTANCE(instance);                                                                                        \
        (void)valueReferences;                                                                                     \
        (void)values;                                                                                              \
        (void)nValues;                                                                                             \
        return (fmi3Status)instance_no_variables(c, nValueReferences, #function, type);                          \
    }

#define GETTER_AND_SETTER(type, value_type)                                       \
    NO_VARIABLES(fmi3Get##type, #type, value_type, /* writable */)               \
    NO_VARIABLES(fmi3Set##type, #type, value_type, const)

GETTER_AND_SETTER(Float32, fmi3Float32)
GETTER_AND_SETTER(Int8, fmi3Int8)
GETTER_AND_SETTER(UInt8, fmi3UInt8)
GETTER_AND_SETTER(Int16, fmi3Int16)
GETTER_AND_SETTER(UInt16, fmi3UInt16)
GETTER_AND_SETTER(UInt32, fmi3UInt32)
GETTER_AND_SETTER(Int64, fmi3Int64)
GETTER_AND_SETTER(UInt64, fmi3UInt64)
GETTER_AND_SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)instance_no_variables(c, nValueReferences, "fmi3GetBinary", "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)instance_no_variables(c, nValueReferences, "fmi3SetBinary", "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)values;
    return (fmi3Status)instance_no_variables(c, nValueReferences, "fmi3GetClock", "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)values;
    return (fmi3Status)instance_no_variables(c, nValueReferences, "fmi3SetClock", "Clock");
}

/* --- variable dependencies: the modelDescription's ModelStructure holds them ------------------- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t* nDependencies)
{
    INSTANCE(instance);
    (void)valueReference;
    (void)nDependencies;
    return (fmi3Status)instance_refuse_call(c, "fmi3GetNumberOfVariableDependencies",
                                            "not provided: the modelDescription's ModelStructure lists them");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    INSTANCE(instance);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return (fmi3Status)instance_refuse_call(c, "fmi3GetVariableDependencies",
                                            "not provided: the modelDescription's ModelStructure lists them");
}

/* --- FMU states ------------------------------------------------------------------------------ */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)instance_get_state(c, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)instance_set_state(c, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)instance_free_state(c, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size)
{
    INSTANCE(instance);
    return (fmi3Status)instance_serialized_size(c, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    INSTANCE(instance);
    return (fmi3Status)instance_serialize(c, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)instance_deserialize(c, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* --- partial derivatives --------------------------------------------------------------------- */
/* scalar variables only: one seed a seeded variable, one sensitivity a result */
static Status check_lengths(Instance* c, const char* function, size_t n_seeded, size_t nSeed, size_t n_results,
                            size_t nSensitivity)
{
    if (nSeed == n_seeded && nSensitivity == n_results) return STATUS_OK;
    return instance_refuse_call(c, function, "nSeed or nSensitivity differs from the number of (scalar) variables");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    INSTANCE(instance);
    const char* function = "fmi3GetDirectionalDerivative";
    Status status = check_lengths(c, function, nKnowns, nSeed, nUnknowns, nSensitivity);
    if (status != STATUS_OK) return (fmi3Status)status;
    return (fmi3Status)instance_directional_derivative(c, function, unknowns, nUnknowns, knowns, nKnowns, seed,
                                                       sensitivity);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    INSTANCE(instance);
    const char* function = "fmi3GetAdjointDerivative";
    Status status = check_lengths(c, function, nUnknowns, nSeed, nKnowns, nSensitivity);
    if (status != STATUS_OK) return (fmi3Status)status;
    return (fmi3Status)instance_adjoint_derivative(c, function, unknowns, nUnknowns, knowns, nKnowns, seed,
                                                   sensitivity);
}

/* --- configuration mode and clocks: not provided ---------------------------------------------- */
#define NOT_PROVIDED(function, parameters, what)                              \
    fmi3Status function parameters                                             \
    {                                                                          \
        INSTANCE(instance);                                                    \
        return (fmi3Status)instance_refuse_call(c, #function, what);           \
    }

#define NO_STRUCTURAL "this FMU has no structural parameters"
NOT_PROVIDED(fmi3EnterConfigurationMode, (fmi3Instance instance), NO_STRUCTURAL)
NOT_PROVIDED(fmi3ExitConfigurationMode, (fmi3Instance instance), NO_STRUCTURAL)

/* the clock functions: their arguments are not read, the call is refused */
static fmi3Status clock_call(fmi3Instance instance, const char* function, size_t nValueReferences)
{
    INSTANCE(instance);
    return (fmi3Status)instance_no_variables(c, nValueReferences, function, "Clock");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)intervals;
    (void)qualifiers;
    return clock_call(instance, "fmi3GetIntervalDecimal", nValueReferences);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return clock_call(instance, "fmi3GetIntervalFraction", nValueReferences);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)shifts;
    return clock_call(instance, "fmi3GetShiftDecimal", nValueReferences);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return clock_call(instance, "fmi3GetShiftFraction", nValueReferences);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)intervals;
    return clock_call(instance, "fmi3SetIntervalDecimal", nValueReferences);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return clock_call(instance, "fmi3SetIntervalFraction", nValueReferences);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)shifts;
    return clock_call(instance, "fmi3SetShiftDecimal", nValueReferences);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return clock_call(instance, "fmi3SetShiftFraction", nValueReferences);
}

/* --- discrete states: there are none --------------------------------------------------------- */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_me_ready(c, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
                                    fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
                                    fmi3Float64* nextEventTime)
{
    INSTANCE(instance);
    Status status = instance_me_in(c, "fmi3UpdateDiscreteStates", MODE_EVENT);
    if (status != STATUS_OK) return (fmi3Status)status;
    /* the discrete outputs (the stability flags) follow the current point in Event Mode: one
     * iteration settles them; no time events, the continuous states unchanged */
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return (fmi3Status)status;
}

/* --- Model Exchange -------------------------------------------------------------------------- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)instance_enter_continuous_time_mode(c, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation)
{
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return (fmi3Status)instance_me_in(c, "fmi3CompletedIntegratorStep", MODE_CONTINUOUS);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    INSTANCE(instance);
    return (fmi3Status)instance_set_time(c, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)instance_set_states(c, "fmi3SetContinuousStates", continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)instance_derivatives(c, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    INSTANCE(instance);
    return (fmi3Status)instance_event_indicators(c, "fmi3GetEventIndicators", eventIndicators, nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)instance_get_states(c, "fmi3GetContinuousStates", continuousStates, nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)instance_nominals(c, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators)
{
    INSTANCE(instance);
    const unsigned* vrs;
    *nEventIndicators = c->model_exchange ? model_event_indicators(&vrs) : 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates)
{
    INSTANCE(instance);
    *nContinuousStates = NUMBER_OF_STATES;
    return fmi3OK;
}

/* --- Co-Simulation --------------------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    INSTANCE(instance);
    /* from Event Mode of an FMU with event mode only: after initialization this one steps */
    return (fmi3Status)instance_refuse_call(c, "fmi3EnterStepMode",
                                            "this FMU has no event mode: it is in Step Mode after initialization");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return nValueReferences == 0
               ? fmi3OK
               : (fmi3Status)instance_refuse_call(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                      fmi3Float64* lastSuccessfulTime)
{
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    Status status = instance_do_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = c->terminated ? fmi3True : fmi3False; /* a failed step: fmi3Terminate next */
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->last_successful_time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    INSTANCE(instance);
    (void)clockReference;
    (void)activationTime;
    return (fmi3Status)instance_refuse_call(c, "fmi3ActivateModelPartition",
                                            "this FMU does not provide Scheduled Execution");
}
