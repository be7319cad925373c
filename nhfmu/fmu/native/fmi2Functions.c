/* The FMI 2.0 plumbing of the native FMUs (Co-Simulation and Model Exchange in one binary), as the
 * Reference FMUs keep it in fmi2Functions.c: every fmi2 function, translated into the shared
 * instance functions (instance.h) that both FMI versions call. What is FMI 2.0's own lives here:
 * fmi2Instantiate's checks, the host's variadic logger, the status inquiries and the event info. */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

typedef struct {
    Instance base; /* first: an Instance* is a Fmi2Instance* */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
} Fmi2Instance;

/* pass a message to the host: as it is, or through "%s" when a formatting host would misread a '%' */
static void fmi2_log(Instance* instance, Status status, const char* category, const char* message)
{
    Fmi2Instance* c = (Fmi2Instance*)instance;
    if (c->logger == NULL) return;
    if (strchr(message, '%')) c->logger(c->environment, instance->name, (fmi2Status)status, category, "%s", message);
    else c->logger(c->environment, instance->name, (fmi2Status)status, category, message);
}

static const FmiVersion FMI2 = {
    "FMI 2.0", "fmi2", {"Real", "Integer", "Integer"}, "fmi2GetFMUstate", "FMUstate", "dvKnown", 0, false, fmi2_log,
    false,
};

#define INSTANCE(component)                   \
    Instance* c = (Instance*)(component);     \
    if (c == NULL) return fmi2Error

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    const char* name = instanceName ? instanceName : "";
    char refusal[512];
    refusal[0] = '\0';
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)
        snprintf(refusal, sizeof refusal,
                 "fmi2Instantiate: fmuType = %d is invalid: allowed fmi2ModelExchange (= 0) or fmi2CoSimulation (= 1)",
                 (int)fmuType);
    else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0)
        snprintf(refusal, sizeof refusal, "fmi2Instantiate: the GUID %.200s is not this FMU's (%s)",
                 fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
    if (refusal[0]) { /* formatted here: a host's logger need not format (fmpy's does not) */
        if (logger) {
            if (strchr(refusal, '%'))
                logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", "%s", refusal);
            else logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", refusal);
        }
        return NULL;
    }
    Fmi2Instance* c = (Fmi2Instance*)instance_new(sizeof(Fmi2Instance), &FMI2, name, fmuType == fmi2ModelExchange,
                                                  loggingOn != fmi2False);
    if (c == NULL) return NULL;
    c->logger = logger;
    c->environment = functions ? functions->componentEnvironment : NULL;
    return (fmi2Component)c;
}

void fmi2FreeInstance(fmi2Component component)
{
    instance_free((Instance*)component);
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INSTANCE(component);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(component);
    (void)toleranceDefined; /* the integrator's tolerance is the parameter rtol */
    (void)tolerance;
    return (fmi2Status)instance_setup(c, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    INSTANCE(component);
    return (fmi2Status)instance_enter_initialization(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    INSTANCE(component);
    return (fmi2Status)instance_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    INSTANCE(component);
    instance_terminate(c);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component)
{
    INSTANCE(component);
    instance_reset(c);
    return fmi2OK;
}

/* --- values ---------------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    INSTANCE(component);
    return (fmi2Status)instance_get(c, vr, nvr, value, TYPE_REAL, "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    INSTANCE(component);
    Status status = STATUS_OK;
    for (size_t i = 0; i < nvr && status <= STATUS_WARNING; i++) {
        double v = 0.0;
        Status got = instance_get(c, &vr[i], 1, &v, TYPE_INTEGER, "fmi2GetInteger");
        status = got > status ? got : status;
        value[i] = (fmi2Integer)v;
    }
    return (fmi2Status)status;
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    INSTANCE(component);
    (void)vr;
    (void)value;
    return (fmi2Status)instance_no_variables(c, nvr, "fmi2GetBoolean", "Boolean");
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    INSTANCE(component);
    (void)vr;
    (void)value;
    return (fmi2Status)instance_no_variables(c, nvr, "fmi2GetString", "String");
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    INSTANCE(component);
    return (fmi2Status)instance_set(c, vr, nvr, value, TYPE_REAL, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    INSTANCE(component);
    Status status = STATUS_OK;
    for (size_t i = 0; i < nvr; i++) {
        double v = (double)value[i];
        Status set = instance_set(c, &vr[i], 1, &v, TYPE_INTEGER, "fmi2SetInteger");
        status = set > status ? set : status;
    }
    return (fmi2Status)status;
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    INSTANCE(component);
    (void)vr;
    (void)value;
    return (fmi2Status)instance_no_variables(c, nvr, "fmi2SetBoolean", "Boolean");
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    INSTANCE(component);
    (void)vr;
    (void)value;
    return (fmi2Status)instance_no_variables(c, nvr, "fmi2SetString", "String");
}

/* --- Co-Simulation ----------------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(component);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)instance_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    INSTANCE(component);
    return (fmi2Status)instance_refuse_call(c, "fmi2CancelStep", "fmi2DoStep never runs asynchronously here");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(component);
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0 ? fmi2OK
                    : (fmi2Status)instance_refuse_call(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    INSTANCE(component);
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0 ? fmi2OK
                    : (fmi2Status)instance_refuse_call(c, "fmi2GetRealOutputDerivatives",
                                                       "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status* value)
{
    INSTANCE(component);
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = c->terminated ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real* value)
{
    INSTANCE(component);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer* value)
{
    (void)component;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean* value)
{
    INSTANCE(component);
    if (s != fmi2Terminated) return fmi2Discard;
    *value = c->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String* value)
{
    (void)component;
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* --- Model Exchange ---------------------------------------------------------------------------- */
fmi2Status fmi2EnterEventMode(fmi2Component component)
{
    INSTANCE(component);
    return (fmi2Status)instance_enter_event_mode(c, "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo* eventInfo)
{
    INSTANCE(component);
    Status status = instance_me_in(c, "fmi2NewDiscreteStates", MODE_EVENT);
    /* the discrete outputs (the stability flags) follow the current point in Event Mode: one
     * iteration settles them; no time events, the continuous states unchanged */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component)
{
    INSTANCE(component);
    return (fmi2Status)instance_enter_continuous_time_mode(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation)
{
    INSTANCE(component);
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return (fmi2Status)instance_me_in(c, "fmi2CompletedIntegratorStep", MODE_CONTINUOUS);
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time)
{
    INSTANCE(component);
    return (fmi2Status)instance_set_time(c, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx)
{
    INSTANCE(component);
    return (fmi2Status)instance_set_states(c, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx)
{
    INSTANCE(component);
    return (fmi2Status)instance_get_states(c, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[], size_t nx)
{
    INSTANCE(component);
    return (fmi2Status)instance_nominals(c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx)
{
    INSTANCE(component);
    return (fmi2Status)instance_derivatives(c, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real eventIndicators[], size_t ni)
{
    INSTANCE(component);
    return (fmi2Status)instance_event_indicators(c, "fmi2GetEventIndicators", eventIndicators, ni);
}

/* --- directional derivatives ------------------------------------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    INSTANCE(component);
    return (fmi2Status)instance_directional_derivative(c, "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown,
                                                       vKnown_ref, nKnown, dvKnown, dvUnknown);
}

/* --- FMU states -------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate* FMUstate)
{
    INSTANCE(component);
    return (fmi2Status)instance_get_state(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate)
{
    INSTANCE(component);
    return (fmi2Status)instance_set_state(c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate* FMUstate)
{
    INSTANCE(component);
    return (fmi2Status)instance_free_state(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t* size)
{
    INSTANCE(component);
    return (fmi2Status)instance_serialized_size(c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    INSTANCE(component);
    return (fmi2Status)instance_serialize(c, "fmi2SerializeFMUstate", FMUstate, (unsigned char*)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate)
{
    INSTANCE(component);
    return (fmi2Status)instance_deserialize(c, "fmi2DeSerializeFMUstate", (const unsigned char*)serializedState, size,
                                            FMUstate);
}
