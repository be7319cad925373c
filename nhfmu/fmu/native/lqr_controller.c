/* The model file of the native LqrController FMU: a static state feedback u = -K (x - x_eq)
 * behind the FMI plumbing of both versions (model.h). The inputs are the column's state outputs
 * (theta[i], X where the design keeps it, omega[i]), the outputs the column inputs it drives; the
 * gain K (row-major, one row per output) and the equilibrium x_eq are tunable parameters, t_on
 * the time before which the outputs are 0 (the loop open). The outputs follow the inputs at once
 * (direct feedthrough, MODEL_INPUTS_FEED_THROUGH); tunable changes take effect at the next
 * step, as in the column FMUs. Value references and sizes come from the generated model_config.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

struct ModelRuntime {
    double gain[CTRL_OUTPUTS * CTRL_INPUTS]; /* the values in effect */
    double equilibrium[CTRL_INPUTS];
    double t_on;
    double time;
};

static void take_parameters(ModelRuntime* rt, const double* values)
{
    memcpy(rt->gain, values + VR_K, sizeof rt->gain);
    memcpy(rt->equilibrium, values + VR_EQUILIBRIUM, sizeof rt->equilibrium);
    rt->t_on = values[VR_t_on];
}

ModelRuntime* model_start(const double* values, double t0, bool model_exchange, ModelLog log, Text* why)
{
    (void)model_exchange;
    (void)log;
    ModelRuntime* rt = (ModelRuntime*)calloc(1, sizeof(ModelRuntime));
    if (rt == NULL) {
        text_printf(why, "out of memory");
        return NULL;
    }
    take_parameters(rt, values);
    rt->time = t0;
    return rt;
}

void model_free(ModelRuntime* rt) { free(rt); }

static bool switched_on(const ModelRuntime* rt) { return rt->time >= rt->t_on; }

bool model_calculate(ModelRuntime* rt, double* values, const unsigned* requested, size_t n_requested, bool* fresh,
                     Text* why)
{
    (void)requested;
    (void)n_requested;
    double u[CTRL_OUTPUTS];
    for (int j = 0; j < CTRL_OUTPUTS; j++) {
        u[j] = 0.0;
        if (!switched_on(rt)) continue;
        for (int i = 0; i < CTRL_INPUTS; i++)
            u[j] -= rt->gain[j * CTRL_INPUTS + i] * (values[VR_FIRST_INPUT + i] - rt->equilibrium[i]);
        if (!isfinite(u[j])) {
            text_printf(why, "%s = -K (x - x_eq) is not finite: the inputs are too large",
                        model_variables[VR_FIRST_OUTPUT + j].name);
            return false;
        }
    }
    for (int j = 0; j < CTRL_OUTPUTS; j++) {
        values[VR_FIRST_OUTPUT + j] = u[j];
        fresh[VR_FIRST_OUTPUT + j] = true;
    }
    return true;
}

int model_set_inputs(ModelRuntime* rt, const double* values, Text* why)
{
    (void)rt; /* the outputs read the inputs from the values when they are calculated */
    (void)values;
    (void)why;
    return NH_OK;
}

int model_set_tunables(ModelRuntime* rt, const double* values, Text* why)
{
    (void)why; /* every finite value is a valid gain, equilibrium or switch-on time */
    take_parameters(rt, values);
    return NH_OK;
}

double model_parameter(const ModelRuntime* rt, unsigned vr)
{
    /* the gains come first (VR_K is 0) */
    if (vr < VR_K + CTRL_OUTPUTS * CTRL_INPUTS) return rt->gain[vr - VR_K];
    if (vr >= VR_EQUILIBRIUM && vr < VR_EQUILIBRIUM + CTRL_INPUTS) return rt->equilibrium[vr - VR_EQUILIBRIUM];
    if (vr == VR_t_on) return rt->t_on;
    return model_variables[vr].start;
}

bool model_advance(ModelRuntime* rt, double t_end, Text* why)
{
    (void)why;
    rt->time = t_end;
    return true;
}

double model_time(const ModelRuntime* rt) { return rt->time; }

/* no continuous states (the FMU declares Co-Simulation only) */
void model_get_states(const ModelRuntime* rt, double* x)
{
    (void)rt;
    (void)x;
}

bool model_set_states(ModelRuntime* rt, const double* x, const char* function, Text* why)
{
    (void)rt;
    (void)x;
    (void)function;
    (void)why;
    return true;
}

void model_set_time(ModelRuntime* rt, double t) { rt->time = t; }

EvalStatus model_derivatives(ModelRuntime* rt, double* dx, Text* why)
{
    (void)rt;
    (void)dx;
    (void)why;
    return EVAL_OK;
}

/* d(outputs)/d(inputs) . seed = -K seed (0 before t_on; the constant growth rate: 0) */
bool model_directional_derivative(ModelRuntime* rt, const unsigned* unknowns, size_t n_unknowns,
                                  const unsigned* knowns, size_t n_knowns, const double* seed, double* result,
                                  const char* function, Text* why)
{
    for (size_t k = 0; k < n_knowns; k++) {
        if (knowns[k] < VR_FIRST_INPUT || knowns[k] >= VR_FIRST_INPUT + CTRL_INPUTS) {
            text_printf(why, "%s: %s is not an input (the knowns are the inputs)", function,
                        knowns[k] < NUMBER_OF_VARIABLES ? model_variables[knowns[k]].name : "(no variable)");
            return false;
        }
    }
    for (size_t a = 0; a < n_unknowns; a++) {
        result[a] = 0.0;
        if (unknowns[a] == VR_GROWTH_RATE) continue; /* a constant */
        if (unknowns[a] < VR_FIRST_OUTPUT || unknowns[a] >= VR_FIRST_OUTPUT + CTRL_OUTPUTS) {
            text_printf(why, "%s: %s is not an output (the unknowns are the outputs)", function,
                        unknowns[a] < NUMBER_OF_VARIABLES ? model_variables[unknowns[a]].name : "(no variable)");
            return false;
        }
        if (!switched_on(rt)) continue;
        unsigned j = unknowns[a] - VR_FIRST_OUTPUT;
        for (size_t k = 0; k < n_knowns; k++)
            result[a] -= rt->gain[j * CTRL_INPUTS + (knowns[k] - VR_FIRST_INPUT)] * seed[k];
    }
    return true;
}

/* Co-Simulation only: no events */
size_t model_event_indicators(const unsigned** vrs)
{
    *vrs = NULL;
    return 0;
}

void model_continuous_time(ModelRuntime* rt, bool continuous)
{
    (void)rt;
    (void)continuous;
}

size_t model_state_size(bool model_exchange)
{
    (void)model_exchange;
    return sizeof(ModelRuntime);
}

void model_save(const ModelRuntime* rt, unsigned char* bytes) { memcpy(bytes, rt, sizeof *rt); }

ModelRuntime* model_restore(const unsigned char* bytes, bool model_exchange, ModelLog log, Text* why)
{
    (void)model_exchange;
    (void)log;
    ModelRuntime* rt = (ModelRuntime*)malloc(sizeof(ModelRuntime));
    if (rt == NULL) text_printf(why, "out of memory");
    else memcpy(rt, bytes, sizeof *rt);
    return rt;
}
