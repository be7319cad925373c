/* What both FMI versions share: see instance.h. */
#include "instance.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- messages -------------------------------------------------------------------------------- */
static const char* status_category(Status status)
{
    switch (status) {
    case STATUS_WARNING: return "logStatusWarning";
    case STATUS_DISCARD: return "logStatusDiscard";
    case STATUS_ERROR: return "logStatusError";
    case STATUS_FATAL: return "logStatusFatal";
    default: return "logAll";
    }
}

void instance_log(Instance* c, Status status, const char* category, const char* message)
{
    if (status == STATUS_OK && !c->logging_on) return;
    c->fmi->log(c, status, category ? category : status_category(status), message);
}

Status instance_refuse(Instance* c, Status status, const char* message)
{
    instance_log(c, status, NULL, message);
    return status;
}

static Text start_message(Instance* c)
{
    Text text;
    text_init(&text, c->message, sizeof c->message);
    return text;
}

Status instance_refuse_call(Instance* c, const char* function, const char* what)
{
    Text text = start_message(c);
    text_printf(&text, "%s: %s", function, what);
    return instance_refuse(c, STATUS_ERROR, c->message);
}

/* the FMU cannot continue (category logTerminate): the instance is terminated */
static Status stop(Instance* c, const char* message)
{
    c->terminated = true;
    instance_log(c, STATUS_DISCARD, "logTerminate", message);
    return STATUS_DISCARD;
}

static void model_log(void* instance, const char* message)
{
    instance_log((Instance*)instance, STATUS_OK, NULL, message);
}

static ModelLog logger_of(Instance* c)
{
    ModelLog log = {model_log, c};
    return log;
}

/* the current point moved (or its values changed): every calculated value is to be calculated */
static void make_stale(Instance* c)
{
    memset(c->fresh, 0, sizeof c->fresh);
}

static Status worse(Status a, Status b)
{
    return a > b ? a : b;
}

/* a time argument that is not a finite number: an error, nothing changes */
static Status refuse_time(Instance* c, const char* function, const char* argument, double value)
{
    Text text = start_message(c);
    text_printf(&text, "%s: %s = ", function, argument);
    text_repr(&text, value);
    text_printf(&text, " is invalid: allowed a finite number");
    return instance_refuse(c, STATUS_ERROR, c->message);
}

static Status wrong_mode(Instance* c, const char* function)
{
    Text text = start_message(c);
    text_printf(&text, "%s is not allowed now (see the %s state machine)", function, c->fmi->standard);
    return instance_refuse(c, STATUS_ERROR, c->message);
}

/* --- instances ------------------------------------------------------------------------------- */
static void set_start_values(Instance* c)
{
    for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++) {
        c->values[vr] = model_variables[vr].start;
        c->pending[vr] = false;
    }
    c->n_pending = 0;
    c->mode = MODE_INSTANTIATED;
    c->t0 = c->last_successful_time = 0.0;
    c->inputs_dirty = true;
    make_stale(c);
    c->terminated = false;
    c->failed[0] = '\0';
}

static bool is_calculated(const VariableInfo* v)
{
    /* a constant output is its start value */
    return (v->causality == CAUSALITY_OUTPUT && v->variability != VARIABILITY_CONSTANT) ||
           (v->causality == CAUSALITY_LOCAL && v->variability == VARIABILITY_CONTINUOUS);
}

Instance* instance_new(size_t size, const FmiVersion* fmi, const char* name, bool model_exchange, bool logging_on)
{
    Instance* c = (Instance*)calloc(1, size);
    if (c == NULL) return NULL;
    c->name = (char*)malloc(strlen(name) + 1);
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->fmi = fmi;
    c->model_exchange = model_exchange;
    c->logging_on = logging_on;
    set_start_values(c);
    return c;
}

void instance_free(Instance* c)
{
    if (c == NULL) return;
    model_free(c->rt);
    free(c->name);
    free(c);
}

/* --- the state machine ----------------------------------------------------------------------- */
Status instance_setup(Instance* c, const char* function, double start_time, bool stop_time_defined, double stop_time)
{
    if (c->mode != MODE_INSTANTIATED) return wrong_mode(c, function);
    if (!isfinite(start_time)) return refuse_time(c, function, "startTime", start_time);
    /* stopTime means nothing unless stopTimeDefined (FMI 2.0, 4.2.1; FMI 3.0, 2.3.2) */
    if (stop_time_defined && !isfinite(stop_time)) return refuse_time(c, function, "stopTime", stop_time);
    c->t0 = c->last_successful_time = start_time;
    make_stale(c);
    return STATUS_OK;
}

Status instance_enter_initialization(Instance* c, const char* function)
{
    if (c->mode != MODE_INSTANTIATED) return wrong_mode(c, function);
    c->mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance* c, const char* function)
{
    if (c->mode != MODE_INITIALIZATION) return wrong_mode(c, function);
    c->mode = c->model_exchange ? MODE_EVENT : MODE_STEP;
    Text why;
    text_init(&why, c->failed, sizeof c->failed);
    c->rt = model_start(c->values, c->t0, c->model_exchange, logger_of(c), &why);
    if (c->rt == NULL) {
        Text text = start_message(c);
        text_printf(&text, "initialization refused: %s", c->failed);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    c->failed[0] = '\0';
    c->inputs_dirty = true;
    make_stale(c);
    Text text = start_message(c);
    text_printf(&text, "initialized %s:", MODEL_IDENTIFIER_STRING);
    const char* separator = " ";
    for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++) {
        const VariableInfo* v = &model_variables[vr];
        if (v->causality != CAUSALITY_PARAMETER) continue;
        text_printf(&text, "%s%s = ", separator, v->name);
        variable_value_text(v, c->values[vr], &text);
        separator = ", ";
    }
    instance_log(c, STATUS_OK, NULL, c->message);
    return STATUS_OK;
}

void instance_terminate(Instance* c)
{
    c->mode = MODE_TERMINATED;
}

void instance_reset(Instance* c)
{
    model_free(c->rt);
    c->rt = NULL;
    set_start_values(c);
}

/* --- values ---------------------------------------------------------------------------------- */
/* FMI 3.0's independent variable (time), after the variables of the table */
#define TIME_VR NUMBER_OF_VARIABLES

static bool is_time(const Instance* c, unsigned vr)
{
    return c->fmi->has_time_variable && vr == TIME_VR;
}

static Status check_reference(Instance* c, unsigned vr, VariableType type, const char* function)
{
    if (is_time(c, vr)) {
        if (type == TYPE_REAL) return STATUS_OK;
        Text text = start_message(c);
        text_printf(&text, "%s: variable time is of type %s", function, c->fmi->type_names[TYPE_REAL]);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (vr >= NUMBER_OF_VARIABLES) {
        Text text = start_message(c);
        text_printf(&text, "%s: no variable has the value reference %u", function, vr);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    VariableType declared = model_variables[vr].type;
    if (declared == TYPE_BOOLEAN && !c->fmi->has_boolean) declared = TYPE_INTEGER; /* FMI 2.0 */
    if (declared != type) {
        Text text = start_message(c);
        text_printf(&text, "%s: variable %s is of type %s", function, model_variables[vr].name,
                    c->fmi->type_names[model_variables[vr].type]);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    return STATUS_OK;
}

/* bring the requested calculated values to the current point: from the runtime, or before
 * initialization (and after a refused one) from a provisional runtime of the current values */
static Status refresh(Instance* c, const unsigned* requested, size_t n_requested)
{
    Text why = start_message(c);
    ModelRuntime* rt = c->rt;
    bool provisional = rt == NULL;
    bool available = true;
    if (provisional) {
        ModelLog quiet = {NULL, NULL};
        rt = model_start(c->values, c->t0, c->model_exchange, quiet, &why);
        available = rt != NULL;
    } else if (c->model_exchange && c->inputs_dirty) {
        available = model_set_inputs(rt, c->values, &why) == NH_OK;
        c->inputs_dirty = !available;
    }
    if (available) available = model_calculate(rt, c->values, requested, n_requested, c->fresh, &why);
    if (provisional) model_free(rt);
    if (available) return STATUS_OK;
    make_stale(c);
    /* no values at all, never those of an earlier point: NaN, as the pythonfmu FMU gives them
     * before initialization (a warning there: values of the start values); at the current point
     * of an initialized instance the model cannot be evaluated there: fmi2Discard (FMI 2.0,
     * 2.1.3: values that cannot be computed, e.g. a function outside its domain; the instance is
     * fine and answers at the next point, as fmiXGetDerivatives answers there) */
    for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++)
        if (is_calculated(&model_variables[vr])) c->values[vr] = NAN;
    char text[NH_MESSAGE_SIZE + 32];
    snprintf(text, sizeof text, "outputs not available: %s", c->message);
    return instance_refuse(c, provisional ? STATUS_WARNING : STATUS_DISCARD, text);
}

Status instance_get(Instance* c, const unsigned vr[], size_t nvr, double* out, VariableType type, const char* function)
{
    Status status = STATUS_OK;
    unsigned requested[NUMBER_OF_VARIABLES];
    size_t n_requested = 0;
    for (size_t i = 0; i < nvr; i++) {
        Status checked = check_reference(c, vr[i], type, function);
        if (checked != STATUS_OK) return checked;
        if (is_time(c, vr[i])) continue;
        if (is_calculated(&model_variables[vr[i]]) && !c->fresh[vr[i]] && n_requested < NUMBER_OF_VARIABLES)
            requested[n_requested++] = vr[i];
    }
    if (n_requested > 0) status = refresh(c, requested, n_requested);
    for (size_t i = 0; i < nvr; i++)
        out[i] = is_time(c, vr[i]) ? (c->rt ? model_time(c->rt) : c->t0) : c->values[vr[i]];
    return status;
}

static Status apply_tunables_now(Instance* c, unsigned vr, double previous)
{
    Text why = start_message(c);
    int result = model_set_tunables(c->rt, c->values, &why);
    if (result == NH_OK) return STATUS_OK;
    c->values[vr] = previous;
    return instance_refuse(c, STATUS_ERROR, c->message);
}

static Status set_value(Instance* c, unsigned vr, double value, const char* function)
{
    Text text = start_message(c);
    if (is_time(c, vr)) {
        text_printf(&text, "%s: time is the independent variable: it cannot be set", function);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    const VariableInfo* v = &model_variables[vr];
    if (c->mode == MODE_TERMINATED) {
        text_printf(&text, "%s cannot be set: the FMU is terminated (%sTerminate)", v->name, c->fmi->prefix);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (v->causality == CAUSALITY_INPUT) {
        if (!variable_accepts(v, value)) {
            variable_refusal(v, value, &text);
            return instance_refuse(c, STATUS_ERROR, c->message);
        }
        c->values[vr] = value;
        c->inputs_dirty = true;
        /* Co-Simulation: the inputs act through the next step, unless they feed through */
        if (c->model_exchange || MODEL_INPUTS_FEED_THROUGH) make_stale(c);
        return STATUS_OK;
    }
    if (v->causality != CAUSALITY_PARAMETER) {
        static const char* causalities[] = {"parameter", "input", "output", "local"};
        text_printf(&text, "variable %s is not settable (causality %s)", v->name, causalities[v->causality]);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    bool initialized = c->mode != MODE_INSTANTIATED && c->mode != MODE_INITIALIZATION;
    if (initialized && v->variability != VARIABILITY_TUNABLE) {
        text_printf(&text, "parameter %s is fixed: it cannot change after initialization (tunable: %s)", v->name,
                    MODEL_TUNABLE_NAMES);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (!variable_accepts(v, value)) {
        variable_refusal(v, value, &text);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    double previous = c->values[vr];
    c->values[vr] = value;
    make_stale(c);
    if (!initialized || c->rt == NULL) return STATUS_OK;
    if (c->model_exchange) return apply_tunables_now(c, vr, previous);
    if (!c->pending[vr]) c->n_pending++;
    c->pending[vr] = true; /* Co-Simulation: from the next step on */
    return STATUS_OK;
}

Status instance_set(Instance* c, const unsigned vr[], size_t nvr, const double* value, VariableType type,
                    const char* function)
{
    Status status = STATUS_OK;
    for (size_t i = 0; i < nvr; i++) {
        Status checked = check_reference(c, vr[i], type, function);
        status = worse(status, checked == STATUS_OK ? set_value(c, vr[i], value[i], function) : checked);
    }
    return status;
}

Status instance_no_variables(Instance* c, size_t nvr, const char* function, const char* type_name)
{
    if (nvr == 0) return STATUS_OK;
    Text text = start_message(c);
    text_printf(&text, "%s: this FMU has no %s variables", function, type_name);
    return instance_refuse(c, STATUS_ERROR, c->message);
}

/* --- Co-Simulation --------------------------------------------------------------------------- */
Status instance_do_step(Instance* c, const char* function, double current_communication_point,
                        double communication_step_size)
{
    if (!isfinite(current_communication_point))
        return refuse_time(c, function, "currentCommunicationPoint", current_communication_point);
    Text text = start_message(c);
    if (c->terminated) {
        text_printf(&text, "%s refused: the FMU has terminated (see the earlier message); reset it or restore a state",
                    function);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (c->model_exchange || c->mode != MODE_STEP) return wrong_mode(c, function);
    if (c->rt == NULL) {
        text_printf(&text, "do_step refused: the instance is not initialized (%s)",
                    c->failed[0] ? c->failed : "no valid parameters");
        return stop(c, c->message);
    }
    double h = communication_step_size, time = model_time(c->rt);
    if (!(h > 0.0 && h < INFINITY)) {
        text_printf(&text, "do_step refused: communication step size ");
        text_repr(&text, h);
        text_printf(&text, " (allowed a finite number > 0)");
        return instance_refuse(c, STATUS_DISCARD, c->message);
    }
    if (fabs(current_communication_point - time) > 1e-9 * fmax(1.0, fabs(time))) {
        text_printf(&text, "do_step refused: current communication point ");
        text_repr(&text, current_communication_point);
        text_printf(&text, " differs from the FMU's time ");
        text_repr(&text, time);
        return instance_refuse(c, STATUS_DISCARD, c->message);
    }
    char why_buffer[NH_MESSAGE_SIZE];
    Text why;
    text_init(&why, why_buffer, sizeof why_buffer);
    int result = NH_OK;
    if (c->n_pending > 0) {
        result = model_set_tunables(c->rt, c->values, &why);
        for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++) {
            if (c->pending[vr] && result == NH_REFUSED) c->values[vr] = model_parameter(c->rt, (unsigned)vr);
            c->pending[vr] = false;
        }
        c->n_pending = 0;
        if (result == NH_REFUSED) {
            text_printf(&text, "do_step refused (%sDiscard), the previous values stay in effect: %s", c->fmi->prefix,
                        why_buffer);
            return instance_refuse(c, STATUS_DISCARD, c->message);
        }
    }
    if (result == NH_OK && c->inputs_dirty) {
        result = model_set_inputs(c->rt, c->values, &why);
        c->inputs_dirty = false;
        make_stale(c);
    }
    if (result == NH_OK) result = model_advance(c->rt, current_communication_point + h, &why) ? NH_OK : NH_FAILED;
    if (result != NH_OK) {
        text_printf(&text, "do_step failed (%sDiscard, terminated): %s", c->fmi->prefix, why_buffer);
        return stop(c, c->message);
    }
    make_stale(c);
    c->last_successful_time = current_communication_point + h;
    return STATUS_OK;
}

/* --- Model Exchange -------------------------------------------------------------------------- */
Status instance_me_ready(Instance* c, const char* function)
{
    if (!c->model_exchange || (c->mode != MODE_EVENT && c->mode != MODE_CONTINUOUS)) return wrong_mode(c, function);
    if (c->rt == NULL) {
        Text text = start_message(c);
        text_printf(&text, "%s: the instance is not initialized (%s)", function, c->failed);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    return STATUS_OK;
}

Status instance_me_in(Instance* c, const char* function, Mode mode)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK || c->mode == mode) return status;
    return instance_refuse_call(c, function,
                                mode == MODE_EVENT ? "allowed in Event Mode only" : "allowed in Continuous-Time Mode only");
}

Status instance_set_time(Instance* c, const char* function, double time)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK) return status;
    if (!isfinite(time)) return refuse_time(c, function, "time", time);
    model_set_time(c->rt, time);
    make_stale(c);
    return STATUS_OK;
}

Status instance_set_states(Instance* c, const char* function, const double x[], size_t nx)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK) return status;
    if (nx != NUMBER_OF_STATES) return instance_refuse_call(c, function, "wrong number of states");
    Text why = start_message(c);
    if (!model_set_states(c->rt, x, function, &why)) return instance_refuse(c, STATUS_ERROR, c->message);
    make_stale(c);
    return STATUS_OK;
}

Status instance_get_states(Instance* c, const char* function, double x[], size_t nx)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK) return status;
    if (nx != NUMBER_OF_STATES) return instance_refuse_call(c, function, "wrong number of states");
    model_get_states(c->rt, x);
    return STATUS_OK;
}

Status instance_nominals(Instance* c, const char* function, double x_nominal[], size_t nx)
{
    if (nx != NUMBER_OF_STATES) return instance_refuse_call(c, function, "wrong number of states");
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return STATUS_OK;
}

/* Model Exchange: the inputs set since the last evaluation take effect now */
static bool take_inputs(Instance* c, Text* why)
{
    if (!c->model_exchange || !c->inputs_dirty) return true;
    if (model_set_inputs(c->rt, c->values, why) != NH_OK) return false;
    c->inputs_dirty = false;
    return true;
}

Status instance_derivatives(Instance* c, const char* function, double derivatives[], size_t nx)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK) return status;
    if (nx != NUMBER_OF_STATES) return instance_refuse_call(c, function, "wrong number of states");
    Text why = start_message(c);
    if (!take_inputs(c, &why)) return instance_refuse(c, STATUS_ERROR, c->message);
    if (model_derivatives(c->rt, derivatives, &why) == EVAL_OK) return STATUS_OK;
    /* an overflowed state or none with a derivative (the skate across its guide): the values
     * cannot be computed there (FMI 2.0, 2.1.3), the integrator may retry a shorter step */
    return instance_refuse(c, STATUS_DISCARD, c->message);
}

Status instance_event_indicators(Instance* c, const char* function, double indicators[], size_t ni)
{
    const unsigned* vrs;
    size_t count = model_event_indicators(&vrs);
    if (ni == 0) return STATUS_OK;
    if (!c->model_exchange) return wrong_mode(c, function);
    if (ni != count) {
        Text text = start_message(c);
        text_printf(&text, "%s: %u event indicators asked for: this FMU has %u", function, (unsigned)ni,
                    (unsigned)count);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    return instance_get(c, vrs, ni, indicators, TYPE_REAL, function);
}

Status instance_enter_event_mode(Instance* c, const char* function)
{
    Status status = instance_me_ready(c, function);
    if (status != STATUS_OK) return status;
    c->mode = MODE_EVENT;
    model_continuous_time(c->rt, false);
    make_stale(c);
    return STATUS_OK;
}

Status instance_enter_continuous_time_mode(Instance* c, const char* function)
{
    Status status = instance_me_in(c, function, MODE_EVENT);
    if (status != STATUS_OK) return status;
    c->mode = MODE_CONTINUOUS;
    model_continuous_time(c->rt, true);
    make_stale(c);
    return STATUS_OK;
}

/* --- partial derivatives --------------------------------------------------------------------- */
static const char* variable_name(const Instance* c, unsigned vr)
{
    if (is_time(c, vr)) return "time";
    return vr < NUMBER_OF_VARIABLES ? model_variables[vr].name : "(no such variable)";
}

/* what both derivative functions check first: an initialized instance or one in Initialization
 * Mode, its inputs in effect, as many references as variables at most, finite seeds (seed[i]
 * belongs to seeded[i]) and no partial derivative with respect to time (the model is autonomous:
 * none is declared); then the runtime to differentiate in *rt: the instance's, or in
 * Initialization Mode a provisional one of the current values, as the outputs are calculated
 * there (FMI 2.0, 3.2.3 and 4.2.4; FMI 3.0, 3.2.3: a host solving an algebraic loop at
 * initialization asks there), which the caller frees with release_runtime */
static Status derivatives_ready(Instance* c, const char* function, size_t n_unknowns, const unsigned knowns[],
                                size_t n_knowns, const unsigned seeded[], const double seed[], size_t n_seed,
                                ModelRuntime** rt)
{
    Text text = start_message(c);
    bool initializing = c->rt == NULL && c->mode == MODE_INITIALIZATION;
    if (c->rt == NULL && !initializing) {
        text_printf(&text, "%s: the instance is not initialized%s%s", function, c->failed[0] ? ": " : "", c->failed);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (!initializing && !take_inputs(c, &text)) return instance_refuse(c, STATUS_ERROR, c->message);
    if (n_unknowns > NUMBER_OF_VARIABLES || n_knowns > NUMBER_OF_VARIABLES)
        return instance_refuse_call(c, function, "more references than variables");
    for (size_t i = 0; i < n_seed; i++) {
        if (isfinite(seed[i])) continue;
        text_printf(&text, "%s: the seed %s[%u] = ", function, c->fmi->seed_name, (unsigned)i);
        text_repr(&text, seed[i]);
        text_printf(&text, " of %s is invalid: allowed a finite number", variable_name(c, seeded[i]));
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    for (size_t i = 0; i < n_knowns; i++)
        if (is_time(c, knowns[i]))
            return instance_refuse_call(c, function, "the known time is not a dependency of any unknown");
    if (!initializing) {
        *rt = c->rt;
        return STATUS_OK;
    }
    ModelLog quiet = {NULL, NULL};
    Text why = start_message(c);
    text_printf(&why, "%s: the values set are refused: ", function);
    *rt = model_start(c->values, c->t0, c->model_exchange, quiet, &why);
    return *rt != NULL ? STATUS_OK : instance_refuse(c, STATUS_ERROR, c->message);
}

static void release_runtime(Instance* c, ModelRuntime* rt)
{
    if (rt != c->rt) model_free(rt);
}

Status instance_directional_derivative(Instance* c, const char* function, const unsigned unknowns[], size_t n_unknowns,
                                       const unsigned knowns[], size_t n_knowns, const double seed[],
                                       double sensitivity[])
{
    ModelRuntime* rt = NULL;
    Status status = derivatives_ready(c, function, n_unknowns, knowns, n_knowns, knowns, seed, n_knowns, &rt);
    if (status != STATUS_OK) return status;
    Text why = start_message(c);
    bool done = model_directional_derivative(rt, unknowns, n_unknowns, knowns, n_knowns, seed, sensitivity, function,
                                             &why);
    release_runtime(c, rt);
    return done ? STATUS_OK : instance_refuse(c, STATUS_ERROR, c->message);
}

Status instance_adjoint_derivative(Instance* c, const char* function, const unsigned unknowns[], size_t n_unknowns,
                                   const unsigned knowns[], size_t n_knowns, const double seed[], double sensitivity[])
{
    ModelRuntime* rt = NULL;
    Status status = derivatives_ready(c, function, n_unknowns, knowns, n_knowns, unknowns, seed, n_unknowns, &rt);
    if (status != STATUS_OK) return status;
    double column[NUMBER_OF_VARIABLES], one = 1.0;
    for (size_t k = 0; k < n_knowns; k++) {
        Text why = start_message(c);
        if (!model_directional_derivative(rt, unknowns, n_unknowns, &knowns[k], 1, &one, column, function, &why)) {
            release_runtime(c, rt);
            return instance_refuse(c, STATUS_ERROR, c->message);
        }
        double sum = 0.0;
        for (size_t i = 0; i < n_unknowns; i++) sum += seed[i] * column[i];
        sensitivity[k] = sum;
    }
    release_runtime(c, rt);
    return STATUS_OK;
}

/* --- FMU states: one block of bytes, the serialized form itself ------------------------------ */
#define STATE_MAGIC 0x4e484653u /* "NHFS" */
#define STATE_VERSION 2u /* 2: the CRC-32 trailer */

typedef struct {
    uint32_t magic, version, variables, has_runtime;
    int32_t type, mode, terminated, inputs_dirty;
    double t0, last_successful_time;
    double values[NUMBER_OF_VARIABLES];
    unsigned char pending[NUMBER_OF_VARIABLES];
    char failed[NH_MESSAGE_SIZE];
} SavedInstance;

/* an FMU state: the magic word and the size first, checked before anything else is read (a
 * pointer of another FMU is refused having read these 16 bytes only) */
#define BLOCK_MAGIC 0x4e484642u /* "NHFB" */

typedef struct {
    uint32_t magic, reserved;
    size_t size;
    unsigned char bytes[];
} StateBlock;

static int32_t interface_code(const Instance* c)
{
    return c->fmi->state_interface + (c->model_exchange ? 0 : 1);
}

/* the block behind an FMU state, or NULL (with a message) for anything else */
static StateBlock* state_block(Instance* c, void* state, const char* function)
{
    StateBlock* block = (StateBlock*)state;
    if (block != NULL && block->magic == BLOCK_MAGIC) return block;
    Text text = start_message(c);
    if (block == NULL) text_printf(&text, "%s: no state (NULL)", function);
    else text_printf(&text, "%s: not an FMU state of this FMU (%s makes them)", function, c->fmi->get_state);
    instance_refuse(c, STATUS_ERROR, c->message);
    return NULL;
}

/* A state's bytes end in the CRC-32 (that of zlib and PNG: reflected polynomial 0xEDB88320) of
 * all bytes before it: a flipped bit or a cut anywhere is refused, not restored as a state nobody
 * saved. Half a byte at a time through a 16-entry table. */
#define CHECKSUM_SIZE sizeof(uint32_t)

static uint32_t crc32_of(const unsigned char* bytes, size_t size)
{
    static const uint32_t table[16] = {
        0x00000000u, 0x1db71064u, 0x3b6e20c8u, 0x26d930acu, 0x76dc4190u, 0x6b6b51f4u, 0x4db26158u, 0x5005713cu,
        0xedb88320u, 0xf00f9344u, 0xd6d6a3e8u, 0xcb61b38cu, 0x9b64c2b0u, 0x86d3d2d4u, 0xa00ae278u, 0xbdbdf21cu,
    };
    uint32_t crc = 0xffffffffu;
    for (size_t i = 0; i < size; i++) {
        crc = (crc >> 4) ^ table[(crc ^ bytes[i]) & 0x0fu];
        crc = (crc >> 4) ^ table[(crc ^ ((unsigned)bytes[i] >> 4)) & 0x0fu];
    }
    return crc ^ 0xffffffffu;
}

static void seal(unsigned char* bytes, size_t size)
{
    uint32_t crc = crc32_of(bytes, size - CHECKSUM_SIZE);
    memcpy(bytes + size - CHECKSUM_SIZE, &crc, CHECKSUM_SIZE);
}

static bool sealed(const unsigned char* bytes, size_t size)
{
    uint32_t crc;
    memcpy(&crc, bytes + size - CHECKSUM_SIZE, CHECKSUM_SIZE);
    return crc == crc32_of(bytes, size - CHECKSUM_SIZE);
}

static size_t saved_size(const Instance* c, bool has_runtime)
{
    return sizeof(SavedInstance) + (has_runtime ? model_state_size(c->model_exchange) : 0) + CHECKSUM_SIZE;
}

Status instance_get_state(Instance* c, const char* function, void** state)
{
    size_t size = saved_size(c, c->rt != NULL);
    SavedInstance* saved = (SavedInstance*)calloc(1, sizeof(SavedInstance)); /* zeroed padding */
    StateBlock* block = (StateBlock*)*state;
    if (block != NULL && block->magic != BLOCK_MAGIC) {
        free(saved);
        Text text = start_message(c);
        text_printf(&text, "%s: *%s is neither NULL nor an FMU state of this FMU", function, c->fmi->state_name);
        return instance_refuse(c, STATUS_ERROR, c->message);
    }
    if (saved != NULL && (block == NULL || block->size != size)) {
        block = (StateBlock*)calloc(1, sizeof(StateBlock) + size); /* zeroed padding: all of it checksummed */
        if (block != NULL) {
            if (*state != NULL) ((StateBlock*)*state)->magic = 0;
            free(*state);
            *state = NULL;
            block->magic = BLOCK_MAGIC;
            block->reserved = 0;
            block->size = size;
        }
    }
    if (saved == NULL || block == NULL) {
        free(saved);
        return instance_refuse_call(c, function, "out of memory");
    }
    saved->magic = STATE_MAGIC;
    saved->version = STATE_VERSION;
    saved->variables = NUMBER_OF_VARIABLES;
    saved->has_runtime = c->rt != NULL;
    saved->type = interface_code(c);
    saved->mode = (int32_t)c->mode;
    saved->terminated = c->terminated;
    saved->inputs_dirty = c->inputs_dirty;
    saved->t0 = c->t0;
    saved->last_successful_time = c->last_successful_time;
    memcpy(saved->values, c->values, sizeof saved->values);
    for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++) saved->pending[vr] = c->pending[vr];
    memcpy(saved->failed, c->failed, sizeof saved->failed);
    memcpy(block->bytes, saved, sizeof *saved);
    free(saved);
    if (c->rt != NULL) model_save(c->rt, block->bytes + sizeof(SavedInstance));
    seal(block->bytes, size);
    *state = block;
    return STATUS_OK;
}

/* why `bytes` are no state of this instance's FMU and interface, or NULL: the magic word first
 * (nothing more of foreign bytes is read), then the checksum, then what the header says */
static const char* invalid_state(Instance* c, const unsigned char* bytes, size_t size)
{
    SavedInstance header;
    uint32_t magic;
    if (bytes == NULL || size < sizeof header + CHECKSUM_SIZE) return "too short";
    memcpy(&magic, bytes, sizeof magic);
    if (magic != STATE_MAGIC) return "no NHFS magic word";
    if (!sealed(bytes, size)) return "its CRC-32 does not match: corrupted or truncated";
    memcpy(&header, bytes, sizeof header);
    if (header.version != STATE_VERSION) return "another format version";
    if (header.variables != NUMBER_OF_VARIABLES) return "another number of variables";
    if (header.type != interface_code(c)) return "another FMI version or interface";
    if (size != saved_size(c, header.has_runtime != 0)) return "another size";
    return NULL;
}

static Status refuse_state(Instance* c, const char* function, const char* what, const char* why)
{
    Text text = start_message(c);
    text_printf(&text, "%s: %s of this FMU and interface (%s)", function, what, why);
    return instance_refuse(c, STATUS_ERROR, c->message);
}

Status instance_set_state(Instance* c, const char* function, void* state)
{
    const StateBlock* block = state_block(c, state, function);
    if (block == NULL) return STATUS_ERROR;
    const char* why = invalid_state(c, block->bytes, block->size);
    if (why != NULL) return refuse_state(c, function, "not a state", why);
    const SavedInstance* saved = (const SavedInstance*)block->bytes;
    ModelRuntime* rt = NULL;
    if (saved->has_runtime) {
        Text why = start_message(c);
        rt = model_restore(block->bytes + sizeof(SavedInstance), c->model_exchange, logger_of(c), &why);
        if (rt == NULL) return instance_refuse(c, STATUS_ERROR, c->message);
    }
    model_free(c->rt);
    c->rt = rt;
    c->mode = (Mode)saved->mode;
    c->terminated = saved->terminated != 0;
    c->inputs_dirty = saved->inputs_dirty != 0;
    c->t0 = saved->t0;
    c->last_successful_time = saved->last_successful_time;
    memcpy(c->values, saved->values, sizeof c->values);
    c->n_pending = 0;
    for (size_t vr = 0; vr < NUMBER_OF_VARIABLES; vr++) {
        c->pending[vr] = saved->pending[vr] != 0;
        c->n_pending += c->pending[vr];
    }
    memcpy(c->failed, saved->failed, sizeof c->failed);
    make_stale(c);
    return STATUS_OK;
}

Status instance_free_state(Instance* c, const char* function, void** state)
{
    if (state == NULL || *state == NULL) return STATUS_OK;
    StateBlock* block = state_block(c, *state, function);
    if (block == NULL) return STATUS_ERROR; /* not ours: not freed */
    block->magic = 0;
    free(block);
    *state = NULL;
    return STATUS_OK;
}

Status instance_serialized_size(Instance* c, const char* function, void* state, size_t* size)
{
    const StateBlock* block = state_block(c, state, function);
    if (block == NULL) return STATUS_ERROR;
    *size = block->size;
    return STATUS_OK;
}

Status instance_serialize(Instance* c, const char* function, void* state, unsigned char* bytes, size_t size)
{
    const StateBlock* block = state_block(c, state, function);
    if (block == NULL) return STATUS_ERROR;
    if (size < block->size) return instance_refuse_call(c, function, "buffer too small");
    memcpy(bytes, block->bytes, block->size);
    return STATUS_OK;
}

Status instance_deserialize(Instance* c, const char* function, const unsigned char* bytes, size_t size, void** state)
{
    const char* why = invalid_state(c, bytes, size);
    if (why != NULL) return refuse_state(c, function, "not a serialized state", why);
    StateBlock* block = (StateBlock*)malloc(sizeof(StateBlock) + size);
    if (block == NULL) return instance_refuse_call(c, function, "out of memory");
    block->magic = BLOCK_MAGIC;
    block->reserved = 0;
    block->size = size;
    memcpy(block->bytes, bytes, size);
    *state = block;
    return STATUS_OK;
}
