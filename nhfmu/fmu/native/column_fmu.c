/* The model file of the native NonholonomicColumn FMU: the column's core (column_core.h) behind
 * the FMI plumbing of both versions (model.h). Co-Simulation steps an NhSimulation; Model Exchange
 * evaluates its column at the host's states z = [theta, X, omega, E_diss, W_in] (the same
 * simulation is created at initialization so that both interfaces refuse the same values with the
 * same messages). Value references and output positions come from the generated model_config.h. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "column_core.h"
#include "column_stability.h"
#include "model.h"

struct ModelRuntime {
    bool model_exchange;
    NhSimulation* sim;
    NhColumn* column; /* the simulation's */
    double x[NH_NZ];  /* Model Exchange: the continuous states and */
    double time;      /* the time */
    /* the stability outputs, computed when read after a parameter change (or, where they depend
     * on X, at another X): a step costs the same whether or not they are read */
    NhStability stability;
    bool stability_fresh;
    double stability_X;
    NhCriticalLoads critical; /* of the parameters alone: a moved X keeps them */
    bool critical_fresh;
    /* Model Exchange in Continuous-Time Mode (`frozen`): stable and stability_trusted, discrete
     * outputs, keep the values of the last event, at its block position event_X (latched when
     * first read); the flags of the critical loads depend on the parameters alone, which change
     * at events */
    bool frozen, latched, latched_stable, latched_trusted;
    double event_X;
};

/* value references of the continuous states and of their derivatives, in state order */
static const unsigned model_state_vrs[NUMBER_OF_STATES] = NH_STATE_VRS;
static const unsigned model_derivative_vrs[NUMBER_OF_STATES] = NH_DERIVATIVE_VRS;

static ModelRuntime* runtime_of(NhSimulation* sim, bool model_exchange)
{
    ModelRuntime* rt = (ModelRuntime*)calloc(1, sizeof(ModelRuntime));
    if (rt == NULL) {
        nh_simulation_free(sim);
        return NULL;
    }
    rt->model_exchange = model_exchange;
    rt->sim = sim;
    rt->column = nh_simulation_column(sim);
    nh_simulation_state_vector(sim, rt->x);
    rt->time = nh_simulation_time(sim);
    return rt;
}

ModelRuntime* model_start(const double* values, double t0, bool model_exchange, ModelLog log, Text* why)
{
    char message[NH_MESSAGE_SIZE];
    NhSimulation* sim = nh_simulation_create(values, values + VR_theta_start, values + VR_omega_start,
                                             values[VR_X_start], values[VR_rtol], t0, log.log, log.instance, message,
                                             sizeof message);
    if (sim == NULL) {
        text_printf(why, "%s", message);
        return NULL;
    }
    ModelRuntime* rt = runtime_of(sim, model_exchange);
    if (rt == NULL) {
        text_printf(why, "out of memory");
        return NULL;
    }
    if (model_set_inputs(rt, values, why) != NH_OK) {
        model_free(rt);
        return NULL;
    }
    return rt;
}

void model_free(ModelRuntime* rt)
{
    if (rt == NULL) return;
    nh_simulation_free(rt->sim);
    free(rt);
}

static bool all_finite(const double* v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

/* a state too large for finite results: refused, never a NaN or infinite value to the host */
static void too_large(const double* z, Text* why)
{
    text_printf(why, "non-finite values at the state ");
    text_list(why, z, NH_NZ);
}

/* the position of vr in a list of value references, or -1 */
static int position(const unsigned* list, int n, unsigned vr)
{
    for (int i = 0; i < n; i++)
        if (list[i] == vr) return i;
    return -1;
}

/* the state at the current point: the host's (Model Exchange) or the dense output's */
static void current_state(const ModelRuntime* rt, double* z)
{
    if (rt->model_exchange) memcpy(z, rt->x, sizeof rt->x);
    else nh_simulation_state_vector(rt->sim, z);
}

/* Outputs that are states come from the state alone; any other value takes one evaluation of the
 * model, which brings every output and derivative to the current point. */
static const unsigned stability_vrs[] = {
    VR_growth_rate,         VR_growth_frequency,        VR_stable,          VR_stability_trusted,
    VR_stable_indicator,    VR_trusted_indicator,       VR_critical_loads_computed,
    VR_flutter_load,        VR_has_flutter_load,        VR_divergence_load, VR_has_divergence_load,
    VR_critical_loads_searched_to, VR_load_margin};
#define STABILITY_OUTPUTS ((int)(sizeof stability_vrs / sizeof stability_vrs[0]))
#define FIRST_CRITICAL_OUTPUT 6 /* stability_vrs from here on: the critical loads */
static const unsigned event_indicator_vrs[] = {VR_stable_indicator, VR_trusted_indicator};

size_t model_event_indicators(const unsigned** vrs)
{
    *vrs = event_indicator_vrs;
    return sizeof event_indicator_vrs / sizeof event_indicator_vrs[0];
}

void model_continuous_time(ModelRuntime* rt, bool continuous)
{
    if (!rt->model_exchange) return;
    rt->frozen = continuous;
    rt->latched = false;
    rt->event_X = rt->x[NH_N];
}

/* stability_trusted's event indicator: ln(NH_STABILITY_TRUST_RTOL / (condition eps)), >= 0 where
 * trusted, within +-100 (an infinite condition number: -100) */
static double trusted_indicator(double condition)
{
    double indicator = log(NH_STABILITY_TRUST_RTOL / (condition * DBL_EPSILON));
    return isnan(indicator) ? -100.0 : fmax(-100.0, fmin(100.0, indicator));
}

/* the stability at block position X, from the cache where it holds */
static bool stability_at(ModelRuntime* rt, double X, Text* why)
{
    bool same_X = !nh_stability_depends_on_X(rt->column) || X == rt->stability_X;
    if (rt->stability_fresh && same_X) return true;
    if (nh_column_stability(rt->column, X, &rt->stability) != NH_OK) {
        text_printf(why, "out of memory");
        return false;
    }
    rt->stability_fresh = true;
    rt->stability_X = X;
    return true;
}

/* the stability outputs (`critical`: the critical loads and the margin too, a search of the
 * load; else the eigenvalue's alone) */
static bool calculate_stability(ModelRuntime* rt, const double* z, bool critical, double* values, bool* fresh,
                                Text* why)
{
    const NhStability* s = &rt->stability;
    if (rt->frozen && !rt->latched) { /* the flags of the last event */
        if (!stability_at(rt, rt->event_X, why)) return false;
        rt->latched_stable = s->has_equilibrium && s->stable;
        rt->latched_trusted = s->has_equilibrium && s->trusted;
        rt->latched = true;
    }
    if (!stability_at(rt, z[NH_N], why)) return false;
    values[VR_growth_rate] = s->has_equilibrium ? s->growth_rate : 0.0;
    values[VR_growth_frequency] = s->has_equilibrium ? s->growth_frequency : 0.0;
    values[VR_stable] = rt->frozen ? rt->latched_stable : s->has_equilibrium && s->stable;
    values[VR_stability_trusted] = rt->frozen ? rt->latched_trusted : s->has_equilibrium && s->trusted;
    /* >= 0 exactly where the flag is 1 at the current point: a sign change is the flag's event */
    values[VR_stable_indicator] = s->has_equilibrium ? s->noise - s->growth_rate : -1.0;
    values[VR_trusted_indicator] = s->has_equilibrium ? trusted_indicator(s->condition) : -1.0;
    for (int i = 0; i < FIRST_CRITICAL_OUTPUT; i++) fresh[stability_vrs[i]] = true;
    if (!critical) return true;
    if (!rt->critical_fresh) {
        if (nh_column_critical_loads(rt->column, &rt->critical) != NH_OK) {
            text_printf(why, "out of memory");
            return false;
        }
        rt->critical_fresh = true;
    }
    const NhCriticalLoads* c = &rt->critical;
    values[VR_critical_loads_computed] = c->computed;
    values[VR_flutter_load] = c->has_flutter ? c->flutter : 0.0;
    values[VR_has_flutter_load] = c->has_flutter;
    values[VR_divergence_load] = c->has_divergence ? c->divergence : 0.0;
    values[VR_has_divergence_load] = c->has_divergence;
    values[VR_critical_loads_searched_to] = c->searched_to;
    values[VR_load_margin] = nh_load_margin(s, c);
    for (int i = FIRST_CRITICAL_OUTPUT; i < STABILITY_OUTPUTS; i++) fresh[stability_vrs[i]] = true;
    return true;
}

bool model_calculate(ModelRuntime* rt, double* values, const unsigned* requested, size_t n_requested, bool* fresh,
                     Text* why)
{
    double out[NH_OUTPUTS], dz[NH_NZ], z[NH_NZ];
    bool states_only = true, stability = false, critical = false, others = false;
    for (size_t i = 0; i < n_requested; i++) {
        bool state = position(model_state_vrs, NUMBER_OF_STATES, requested[i]) >= 0;
        int stability_output = position(stability_vrs, STABILITY_OUTPUTS, requested[i]);
        states_only = states_only && state;
        stability = stability || stability_output >= 0;
        critical = critical || stability_output >= FIRST_CRITICAL_OUTPUT;
        others = others || (!state && stability_output < 0);
    }
    current_state(rt, z);
    if (stability) {
        if (!all_finite(z, NH_NZ)) {
            too_large(z, why);
            return false;
        }
        if (!calculate_stability(rt, z, critical, values, fresh, why)) return false;
        if (!others) states_only = true; /* the states come with it, for free */
    }
    if (states_only) {
        if (!all_finite(z, NH_NZ)) {
            too_large(z, why);
            return false;
        }
        for (int k = 0; k < NUMBER_OF_STATES; k++) {
            values[model_state_vrs[k]] = z[k];
            fresh[model_state_vrs[k]] = true;
        }
        return true;
    }
    if (nh_column_evaluate(rt->column, z, dz, out) != EVAL_OK) {
        text_printf(why, "%s", nh_column_message(rt->column));
        return false;
    }
    if (!all_finite(out, NH_OUTPUTS) || !all_finite(dz, NH_NZ)) {
        too_large(z, why);
        return false;
    }
    memcpy(values + NH_FIRST_OUTPUT, out, sizeof out);
    memcpy(values + NH_FIRST_DERIVATIVE, dz, sizeof dz);
    for (int i = 0; i < NH_OUTPUTS; i++) fresh[NH_FIRST_OUTPUT + i] = true;
    for (int i = 0; i < NH_NZ; i++) fresh[NH_FIRST_DERIVATIVE + i] = true;
    return true;
}

int model_set_inputs(ModelRuntime* rt, const double* values, Text* why)
{
    if (rt->model_exchange) return nh_column_set_inputs(rt->column, values[VR_F_in], values + VR_torque);
    int result = nh_simulation_set_inputs(rt->sim, values[VR_F_in], values + VR_torque);
    if (result != NH_OK) text_printf(why, "%s", nh_simulation_message(rt->sim));
    return result;
}

int model_set_tunables(ModelRuntime* rt, const double* values, Text* why)
{
    int result = rt->model_exchange ? nh_column_set_parameters(rt->column, values)
                                    : nh_simulation_set_parameters(rt->sim, values);
    if (result == NH_OK) rt->stability_fresh = rt->critical_fresh = false;
    if (result != NH_OK)
        text_printf(why, "%s", rt->model_exchange ? nh_column_message(rt->column) : nh_simulation_message(rt->sim));
    return result;
}

double model_parameter(const ModelRuntime* rt, unsigned vr)
{
    return nh_column_parameters(rt->column)[vr];
}

bool model_advance(ModelRuntime* rt, double t_end, Text* why)
{
    if (nh_simulation_advance(rt->sim, t_end) == NH_OK) return true;
    text_printf(why, "%s", nh_simulation_message(rt->sim));
    return false;
}

double model_time(const ModelRuntime* rt)
{
    return rt->model_exchange ? rt->time : nh_simulation_time(rt->sim);
}

void model_get_states(const ModelRuntime* rt, double* x)
{
    memcpy(x, rt->x, sizeof rt->x);
}

bool model_set_states(ModelRuntime* rt, const double* x, const char* function, Text* why)
{
    for (int k = 0; k < NUMBER_OF_STATES; k++) {
        if (isfinite(x[k])) continue;
        text_printf(why, "%s: state %s = ", function, model_variables[model_state_vrs[k]].name);
        text_repr(why, x[k]);
        text_printf(why, " is invalid: allowed a finite number");
        return false;
    }
    memcpy(rt->x, x, sizeof rt->x);
    return true;
}

void model_set_time(ModelRuntime* rt, double t)
{
    rt->time = t;
}

EvalStatus model_derivatives(ModelRuntime* rt, double* dx, Text* why)
{
    double dz[NH_NZ]; /* the host's array is written only with finite values */
    EvalStatus status = nh_column_evaluate(rt->column, rt->x, dz, NULL);
    if (status != EVAL_OK) {
        text_printf(why, "%s", nh_column_message(rt->column));
        return status;
    }
    if (!all_finite(dz, NH_NZ)) {
        too_large(rt->x, why);
        return EVAL_NONFINITE;
    }
    memcpy(dx, dz, sizeof dz);
    return EVAL_OK;
}

/* The stability outputs depend on the knowns through X alone, and only where the equilibrium
 * depends on X: their derivatives along X from one central difference of two analyses (the
 * eigenvalue's second-order terms are not in the core), zero where X is cyclic. The margin p / p_cr
 * moves with X under a spring loading only: exactly -K / p_cr on the straight column
 * (p = K (Delta - X)), the difference of the equilibria's p for beta0 != 0; the dead load's
 * p = F / cos(beta0) (violin bow) or F (skate) does not move. */
static bool stability_derivatives(ModelRuntime* rt, const double* z, double X_seed, double* d_rate,
                                  double* d_frequency, double* d_margin, Text* why)
{
    *d_rate = *d_frequency = *d_margin = 0.0;
    if (X_seed == 0.0 || !nh_stability_depends_on_X(rt->column)) return true;
    const ColumnConstants* cc = nh_column_constants(rt->column);
    double nearer = 0.0;
    if (cc->spring) {
        double values[NUMBER_OF_VARIABLES];
        bool fresh[NUMBER_OF_VARIABLES];
        if (!calculate_stability(rt, z, true, values, fresh, why)) return false;
        if (rt->stability.has_equilibrium) nearer = nh_nearer_critical_load(&rt->critical);
    }
    NhStability ahead, behind;
    double X = z[NH_N], h = 1e-6 * fmax(1.0, fabs(X));
    if (nh_column_stability(rt->column, X + h, &ahead) != NH_OK ||
        nh_column_stability(rt->column, X - h, &behind) != NH_OK) {
        text_printf(why, "out of memory");
        return false;
    }
    if (nearer > 0.0 && cc->sin_b == 0.0) *d_margin = -X_seed * cc->K / nearer;
    if (!ahead.has_equilibrium || !behind.has_equilibrium) return true; /* no equilibrium: 0 there */
    *d_rate = X_seed * (ahead.growth_rate - behind.growth_rate) / (2.0 * h);
    *d_frequency = X_seed * (ahead.growth_frequency - behind.growth_frequency) / (2.0 * h);
    if (nearer > 0.0 && cc->sin_b != 0.0) *d_margin = X_seed * (ahead.reaction - behind.reaction) / (2.0 * h) / nearer;
    return true;
}

bool model_directional_derivative(ModelRuntime* rt, const unsigned* unknowns, size_t n_unknowns,
                                  const unsigned* knowns, size_t n_knowns, const double* seed, double* result,
                                  const char* function, Text* why)
{
    double z[NH_NZ], z_seed[NH_NZ] = {0.0}, torque_seed[NH_N] = {0.0}, F_in_seed = 0.0;
    double ddz[NH_NZ], dout[NH_OUTPUTS];
    for (size_t i = 0; i < n_knowns; i++) {
        unsigned vr = knowns[i];
        int state = position(model_state_vrs, NUMBER_OF_STATES, vr);
        if (state >= 0) z_seed[state] += seed[i];
        else if (vr == VR_F_in) F_in_seed += seed[i];
        else if (vr >= VR_torque && vr < VR_torque + NH_N) torque_seed[vr - VR_torque] += seed[i];
        else {
            text_printf(why, "%s: the known %s is neither a continuous state nor an input", function,
                        vr < NUMBER_OF_VARIABLES ? model_variables[vr].name : "(no such variable)");
            return false;
        }
    }
    bool stability = false;
    for (size_t i = 0; i < n_unknowns; i++) {
        unsigned vr = unknowns[i];
        bool output = vr >= NH_FIRST_OUTPUT && vr < NH_FIRST_OUTPUT + NH_OUTPUTS;
        if (vr == VR_growth_rate || vr == VR_growth_frequency || vr == VR_load_margin) {
            stability = true;
            continue;
        }
        if (vr == VR_flutter_load || vr == VR_divergence_load || vr == VR_critical_loads_searched_to)
            continue; /* of the parameters alone: 0 */
        if (!output && position(model_derivative_vrs, NUMBER_OF_STATES, vr) < 0) {
            text_printf(why, "%s: the unknown %s is neither a state derivative nor an output", function,
                        vr < NUMBER_OF_VARIABLES ? model_variables[vr].name : "(no such variable)");
            return false;
        }
    }
    current_state(rt, z);
    if (nh_column_directional_derivative(rt->column, z, z_seed, F_in_seed, torque_seed, ddz, dout) != NH_OK) {
        text_printf(why, "%s", nh_column_message(rt->column));
        return false;
    }
    double d_growth_rate = 0.0, d_growth_frequency = 0.0, d_load_margin = 0.0;
    if (stability &&
        !stability_derivatives(rt, z, z_seed[NH_N], &d_growth_rate, &d_growth_frequency, &d_load_margin, why))
        return false;
    for (size_t i = 0; i < n_unknowns; i++) {
        unsigned vr = unknowns[i];
        int derivative = position(model_derivative_vrs, NUMBER_OF_STATES, vr);
        if (vr == VR_growth_rate) result[i] = d_growth_rate;
        else if (vr == VR_growth_frequency) result[i] = d_growth_frequency;
        else if (vr == VR_load_margin) result[i] = d_load_margin;
        else if (vr == VR_flutter_load || vr == VR_divergence_load || vr == VR_critical_loads_searched_to)
            result[i] = 0.0;
        else result[i] = derivative >= 0 ? ddz[derivative] : dout[vr - NH_FIRST_OUTPUT];
    }
    if (all_finite(result, n_unknowns)) return true;
    too_large(z, why);
    return false;
}

/* Model Exchange adds the host's states and time, and the last event's block position with the
 * mode (as a double 0 or 1: Continuous-Time Mode), to the simulation's bytes */
#define ME_STATE_DOUBLES (NH_NZ + 3)
size_t model_state_size(bool model_exchange)
{
    return nh_simulation_state_size() + (model_exchange ? sizeof(double) * ME_STATE_DOUBLES : 0);
}

void model_save(const ModelRuntime* rt, unsigned char* bytes)
{
    size_t size = nh_simulation_state_size();
    nh_simulation_get_state(rt->sim, bytes);
    if (rt->model_exchange) {
        double events[2] = {rt->event_X, rt->frozen ? 1.0 : 0.0};
        memcpy(bytes + size, rt->x, sizeof rt->x);
        memcpy(bytes + size + sizeof rt->x, &rt->time, sizeof rt->time);
        memcpy(bytes + size + sizeof rt->x + sizeof rt->time, events, sizeof events);
    }
}

ModelRuntime* model_restore(const unsigned char* bytes, bool model_exchange, ModelLog log, Text* why)
{
    char message[NH_MESSAGE_SIZE];
    size_t size = nh_simulation_state_size();
    NhSimulation* sim = nh_simulation_from_state(bytes, size, log.log, log.instance, message, sizeof message);
    if (sim == NULL) {
        text_printf(why, "%s", message);
        return NULL;
    }
    ModelRuntime* rt = runtime_of(sim, model_exchange);
    if (rt == NULL) {
        text_printf(why, "out of memory");
        return NULL;
    }
    if (model_exchange) {
        double events[2];
        memcpy(rt->x, bytes + size, sizeof rt->x);
        memcpy(&rt->time, bytes + size + sizeof rt->x, sizeof rt->time);
        memcpy(events, bytes + size + sizeof rt->x + sizeof rt->time, sizeof events);
        rt->event_X = events[0];
        rt->frozen = events[1] != 0.0; /* latched again when read: the same values */
    }
    return rt;
}
