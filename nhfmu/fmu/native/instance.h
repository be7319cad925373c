/* What the FMI 2.0 and the FMI 3.0 plumbing of the native FMUs share, in the manner of the
 * Reference FMUs' cosimulation.c: the instance, its modes, the variable values and their checks,
 * the messages, the Co-Simulation step, the Model Exchange calls, the directional (and adjoint)
 * derivatives and the FMU states with their serialized format. fmi2Functions.c and
 * fmi3Functions.c translate their standard's signatures into these functions and name the
 * calling FMI function in every message; neither holds any of this logic itself, and the model is
 * reached through model.h only.
 *
 * It behaves as the pythonfmu FMU of nhfmu (nhfmu.fmu.python.slave.ModelSlave behind
 * nhfmu/fmu/python/resources/fmu_shim.c), with the same messages: an invalid value is refused
 * with an error and a message naming the variable and its range (the instance lives on with the
 * previous value); a fixed parameter cannot change after initialization; tunable changes wait
 * for the next step, inputs take effect from it; a failing step is discarded and the FMU
 * terminates (reset it or restore a state). */
#ifndef NH_INSTANCE_H
#define NH_INSTANCE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "model.h"

/* the values of fmi2Status and fmi3Status alike */
typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEP,       /* Co-Simulation after initialization */
    MODE_EVENT,      /* Model Exchange */
    MODE_CONTINUOUS, /* Model Exchange */
    MODE_TERMINATED  /* after fmiXTerminate */
} Mode;

typedef struct Instance Instance;

/* what the shared code says and does differently for each FMI version */
typedef struct {
    const char* standard;      /* "FMI 2.0": the state machine a call in the wrong mode breaks */
    const char* prefix;        /* "fmi2": of the status and function names in messages */
    /* of TYPE_REAL, TYPE_INTEGER and TYPE_BOOLEAN: "Real", "Integer", "Integer" (FMI 2.0 has the
     * flags as Integer 0/1) */
    const char* type_names[3];
    const char* get_state;     /* the function that makes FMU states */
    const char* state_name;    /* "FMUstate" (FMI 2.0), "FMUState" (FMI 3.0) */
    const char* seed_name;     /* the directional derivative's seed argument */
    /* a saved state records its interface as this + 0 (ME) or + 1 (CS): a state of the other
     * version is foreign (FMI 2.0: 0, its fmi2Type) */
    int32_t state_interface;
    /* FMI 3.0: value reference NUMBER_OF_VARIABLES is the independent variable (time) */
    bool has_time_variable;
    /* hand a message to the host */
    void (*log)(Instance* c, Status status, const char* category, const char* message);
    /* FMI 3.0: the TYPE_BOOLEAN variables are Boolean (FMI 2.0: Integer) */
    bool has_boolean;
} FmiVersion;

/* A version's plumbing allocates its own instance type with an Instance as its first member
 * (instance_new) and adds the host's callbacks to it. */
struct Instance {
    const FmiVersion* fmi;
    char* name;
    bool model_exchange;
    bool logging_on;
    Mode mode;
    double t0;
    double values[NUMBER_OF_VARIABLES];
    bool pending[NUMBER_OF_VARIABLES]; /* tunable changes waiting for the next step */
    int n_pending;
    bool inputs_dirty;               /* input values not yet given to the runtime */
    bool fresh[NUMBER_OF_VARIABLES]; /* calculated values that are those of the current point */
    bool terminated;                 /* a failed step: the FMU cannot go on */
    double last_successful_time;
    char failed[NH_MESSAGE_SIZE]; /* why the initialization was refused */
    ModelRuntime* rt;
    char message[NH_MESSAGE_SIZE];
};

/* --- instances and messages ------------------------------------------------------------------ */
/* a zeroed block of `size` bytes (the version's instance type) with its Instance set up, or NULL */
NH_INTERNAL Instance* instance_new(size_t size, const FmiVersion* fmi, const char* name, bool model_exchange,
                                   bool logging_on);
NH_INTERNAL void instance_free(Instance* c);
/* a message to the host (status OK only with logging on); category NULL: the status's */
NH_INTERNAL void instance_log(Instance* c, Status status, const char* category, const char* message);
NH_INTERNAL Status instance_refuse(Instance* c, Status status, const char* message);
/* "<function>: <what>" refused with STATUS_ERROR */
NH_INTERNAL Status instance_refuse_call(Instance* c, const char* function, const char* what);

/* --- the state machine ----------------------------------------------------------------------- */
/* the start (and a defined stop) time before initialization: both finite, else an error */
NH_INTERNAL Status instance_setup(Instance* c, const char* function, double start_time, bool stop_time_defined,
                                  double stop_time);
NH_INTERNAL Status instance_enter_initialization(Instance* c, const char* function);
NH_INTERNAL Status instance_exit_initialization(Instance* c, const char* function);
NH_INTERNAL void instance_terminate(Instance* c);
NH_INTERNAL void instance_reset(Instance* c);

/* --- values (as doubles: the version converts its integer types) ----------------------------- */
NH_INTERNAL Status instance_get(Instance* c, const unsigned vr[], size_t nvr, double* out, VariableType type,
                                const char* function);
NH_INTERNAL Status instance_set(Instance* c, const unsigned vr[], size_t nvr, const double* value, VariableType type,
                                const char* function);
/* a call of a type this FMU has no variables of: OK for none, else an error */
NH_INTERNAL Status instance_no_variables(Instance* c, size_t nvr, const char* function, const char* type_name);

/* --- Co-Simulation --------------------------------------------------------------------------- */
NH_INTERNAL Status instance_do_step(Instance* c, const char* function, double current_communication_point,
                                    double communication_step_size);

/* --- Model Exchange -------------------------------------------------------------------------- */
/* OK in Event or Continuous-Time Mode of an initialized Model Exchange instance, else an error */
NH_INTERNAL Status instance_me_ready(Instance* c, const char* function);
/* instance_me_ready and in `mode` (MODE_EVENT or MODE_CONTINUOUS): the calls of one mode only */
NH_INTERNAL Status instance_me_in(Instance* c, const char* function, Mode mode);
NH_INTERNAL Status instance_set_time(Instance* c, const char* function, double time);
NH_INTERNAL Status instance_set_states(Instance* c, const char* function, const double x[], size_t nx);
NH_INTERNAL Status instance_get_states(Instance* c, const char* function, double x[], size_t nx);
NH_INTERNAL Status instance_nominals(Instance* c, const char* function, double x_nominal[], size_t nx);
NH_INTERNAL Status instance_derivatives(Instance* c, const char* function, double derivatives[], size_t nx);
/* the event indicators' values (ni of them: the modelDescription's number) */
NH_INTERNAL Status instance_event_indicators(Instance* c, const char* function, double indicators[], size_t ni);
/* Event Mode (from Continuous-Time Mode, or fmiXEnterEventMode in it) and Continuous-Time Mode
 * (from Event Mode): the discrete outputs change in Event Mode only */
NH_INTERNAL Status instance_enter_event_mode(Instance* c, const char* function);
NH_INTERNAL Status instance_enter_continuous_time_mode(Instance* c, const char* function);

/* --- partial derivatives --------------------------------------------------------------------- */
/* sensitivity = J seed (n_knowns seeds, n_unknowns results) */
NH_INTERNAL Status instance_directional_derivative(Instance* c, const char* function, const unsigned unknowns[],
                                                   size_t n_unknowns, const unsigned knowns[], size_t n_knowns,
                                                   const double seed[], double sensitivity[]);
/* sensitivity^T = seed^T J (n_unknowns seeds, n_knowns results): one directional derivative a
 * known */
NH_INTERNAL Status instance_adjoint_derivative(Instance* c, const char* function, const unsigned unknowns[],
                                               size_t n_unknowns, const unsigned knowns[], size_t n_knowns,
                                               const double seed[], double sensitivity[]);

/* --- FMU states: one block of bytes, the serialized form itself ------------------------------ */
NH_INTERNAL Status instance_get_state(Instance* c, const char* function, void** state);
NH_INTERNAL Status instance_set_state(Instance* c, const char* function, void* state);
NH_INTERNAL Status instance_free_state(Instance* c, const char* function, void** state);
NH_INTERNAL Status instance_serialized_size(Instance* c, const char* function, void* state, size_t* size);
NH_INTERNAL Status instance_serialize(Instance* c, const char* function, void* state, unsigned char* bytes,
                                      size_t size);
NH_INTERNAL Status instance_deserialize(Instance* c, const char* function, const unsigned char* bytes, size_t size,
                                        void** state);

#endif
