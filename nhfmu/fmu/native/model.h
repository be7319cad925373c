/* The model contract, in the manner of the Reference FMUs' model.h: the interface between the
 * FMI plumbing (instance.c, shared by both FMI versions, behind fmi2Functions.c and
 * fmi3Functions.c) and a model file (column_fmu.c, lqr_controller.c). The plumbing owns the
 * instance, its modes, the variable values (one double per value reference, described by the
 * generated table model_variables[]), their checks, the messages and the FMU states; the model file
 * owns what it computes (its runtime) and implements the functions below, knowing no FMI version.
 * Another model (another FMU) reuses the plumbing with its own model file and generated
 * model_config.h / model_variables.c.
 *
 * model_config.h defines MODEL_IDENTIFIER_STRING, MODEL_GUID, NUMBER_OF_VARIABLES,
 * NUMBER_OF_STATES (continuous states of Model Exchange) and MODEL_TUNABLE_NAMES. */
#ifndef NH_MODEL_H
#define NH_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "model_config.h"
#include "nh_common.h"
#include "pyformat.h"
#include "variables.h"

/* A model whose outputs follow its inputs at once in Co-Simulation too (direct feedthrough, as a
 * controller's) defines MODEL_INPUTS_FEED_THROUGH 1 in model_config.h: an input set then makes
 * the calculated values stale, as in Model Exchange. */
#ifndef MODEL_INPUTS_FEED_THROUGH
#define MODEL_INPUTS_FEED_THROUGH 0
#endif

typedef struct ModelRuntime ModelRuntime;

/* where a model's informational messages go (status OK, category logAll) */
typedef struct {
    void (*log)(void* instance, const char* message);
    void* instance;
} ModelLog;

/* The runtime of the current values (all NUMBER_OF_VARIABLES, by value reference) from time t0:
 * when initialization mode ends, and for the outputs before it. NULL with the refusal in `why`. */
NH_INTERNAL ModelRuntime* model_start(const double* values, double t0, bool model_exchange, ModelLog log, Text* why);
NH_INTERNAL void model_free(ModelRuntime* rt);
/* bring the calculated values (outputs, calculated locals) the host asks for (`requested`, value
 * references) to the current point, and mark every value it brought there in `fresh` (it may
 * bring more: a host reading states only need not pay for the whole model) */
NH_INTERNAL bool model_calculate(ModelRuntime* rt, double* values, const unsigned* requested, size_t n_requested,
                                 bool* fresh, Text* why);
/* the input values in `values` take effect (Co-Simulation: from the next step; Model Exchange: now) */
NH_INTERNAL int model_set_inputs(ModelRuntime* rt, const double* values, Text* why);
/* the tunable parameter values in `values` take effect: NH_OK, NH_REFUSED (an invalid
 * combination: nothing changed) or NH_FAILED (the model cannot continue) */
NH_INTERNAL int model_set_tunables(ModelRuntime* rt, const double* values, Text* why);
/* the value in effect of a parameter (to restore a refused pending change) */
NH_INTERNAL double model_parameter(const ModelRuntime* rt, unsigned vr);

/* Co-Simulation: advance the communication time to t_end */
NH_INTERNAL bool model_advance(ModelRuntime* rt, double t_end, Text* why);
NH_INTERNAL double model_time(const ModelRuntime* rt);

/* Model Exchange: the NUMBER_OF_STATES continuous states (set: false with a message naming the
 * state for a value that is not finite, nothing changed; `function` is the caller's FMI function,
 * the message's first word), the time, the state derivatives
 * (EVAL_NONFINITE: the state is too large; EVAL_FAILED: no derivative there; dx is written only
 * with EVAL_OK) */
NH_INTERNAL void model_get_states(const ModelRuntime* rt, double* x);
NH_INTERNAL bool model_set_states(ModelRuntime* rt, const double* x, const char* function, Text* why);
NH_INTERNAL void model_set_time(ModelRuntime* rt, double t);
NH_INTERNAL EvalStatus model_derivatives(ModelRuntime* rt, double* dx, Text* why);

/* Model Exchange: the value references of the event indicators (local Real variables, read
 * through model_calculate), their number returned */
NH_INTERNAL size_t model_event_indicators(const unsigned** vrs);
/* Model Exchange: Continuous-Time Mode begins (`continuous`: the discrete outputs keep the values
 * of the event that ends now until the next event) or Event Mode does (they follow the current
 * point again) */
NH_INTERNAL void model_continuous_time(ModelRuntime* rt, bool continuous);

/* d(unknowns)/d(knowns) . seed at the current point: unknowns are state derivatives or outputs,
 * knowns are states or inputs (value references; the seed is finite: the plumbing checks it);
 * false with a message (its first word `function`) for other variables */
NH_INTERNAL bool model_directional_derivative(ModelRuntime* rt, const unsigned* unknowns, size_t n_unknowns,
                                              const unsigned* knowns, size_t n_knowns, const double* seed,
                                              double* result, const char* function, Text* why);

/* the runtime's whole future as bytes */
NH_INTERNAL size_t model_state_size(bool model_exchange);
NH_INTERNAL void model_save(const ModelRuntime* rt, unsigned char* bytes);
/* a runtime from saved bytes (of model_save, checked by the plumbing for size) */
NH_INTERNAL ModelRuntime* model_restore(const unsigned char* bytes, bool model_exchange, ModelLog log, Text* why);

#endif
