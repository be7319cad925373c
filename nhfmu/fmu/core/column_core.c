#include "column_core.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "value_checks.h"

struct NhColumn {
    double parameters[NH_PARAMETERS];
    ColumnConstants constants;
    double F_in, torque[NH_N];
    bool has_inputs; /* some input is nonzero: Q enters the equations (else exactly no input power) */
    double Q[NH_NQ];
    RealWorkspace real_workspace;
    DualWorkspace dual_workspace;
    char message[NH_MESSAGE_SIZE];
};

struct NhSimulation {
    NhColumn* column;
    Dop853 stepper;
    double time; /* the communication time (the integrator may be ahead of it) */
    unsigned long n_restarts;
    NhLogger log;
    void* environment;
    char message[NH_MESSAGE_SIZE];
};

static void copy_message(const char* text, char* message, size_t size)
{
    if (message != NULL && size > 0) snprintf(message, size, "%s", text);
}

/* --- the column ------------------------------------------------------------------------------ */
NhColumn* nh_column_create(const double* parameters, char* message, size_t size)
{
    NhColumn* column = (NhColumn*)calloc(1, sizeof(NhColumn));
    if (column == NULL) {
        copy_message("out of memory", message, size);
        return NULL;
    }
    Text why;
    text_init(&why, column->message, sizeof column->message);
    if (!column_prepare(parameters, &column->constants, &why)) {
        copy_message(column->message, message, size);
        free(column);
        return NULL;
    }
    memcpy(column->parameters, parameters, sizeof column->parameters);
    return column;
}

void nh_column_free(NhColumn* column)
{
    free(column);
}

int nh_column_set_parameters(NhColumn* column, const double* parameters)
{
    ColumnConstants* fresh = (ColumnConstants*)malloc(sizeof(ColumnConstants));
    Text why;
    text_init(&why, column->message, sizeof column->message);
    if (fresh == NULL) {
        text_printf(&why, "out of memory");
        return NH_FAILED;
    }
    bool valid = column_prepare(parameters, fresh, &why);
    if (valid) {
        column->constants = *fresh;
        memcpy(column->parameters, parameters, sizeof column->parameters);
    }
    free(fresh);
    return valid ? NH_OK : NH_REFUSED;
}

const double* nh_column_parameters(const NhColumn* column)
{
    return column->parameters;
}

int nh_column_set_inputs(NhColumn* column, double F_in, const double* torque)
{
    column->F_in = F_in;
    column->has_inputs = F_in != 0.0;
    for (int i = 0; i < NH_N; i++) {
        column->torque[i] = torque[i];
        if (torque[i] != 0.0) column->has_inputs = true;
    }
    column_generalized_input(F_in, torque, column->Q);
    return NH_OK;
}

static EvalStatus evaluate(NhColumn* column, const double* z, double* dz, double* out, Text* why)
{
    return column_evaluate_real(&column->constants, z, column->has_inputs ? column->Q : NULL, dz, out,
                                &column->real_workspace, why);
}

EvalStatus nh_column_evaluate(NhColumn* column, const double* z, double* dz, double* out)
{
    Text why;
    text_init(&why, column->message, sizeof column->message);
    return evaluate(column, z, dz, out, &why);
}

int nh_column_directional_derivative(NhColumn* column, const double* z, const double* z_seed, double F_in_seed,
                                     const double* torque_seed, double* ddz, double* dout)
{
    Dual zd[NH_NZ], Qd[NH_NQ], dzd[NH_NZ], outd[NH_OUTPUTS];
    double dQ[NH_NQ];
    bool seeded_inputs = F_in_seed != 0.0;
    for (int i = 0; i < NH_N; i++) seeded_inputs = seeded_inputs || torque_seed[i] != 0.0;
    column_generalized_input(F_in_seed, torque_seed, dQ);
    for (int i = 0; i < NH_NZ; i++) zd[i] = (Dual){z[i], z_seed[i]};
    for (int i = 0; i < NH_NQ; i++) Qd[i] = (Dual){column->has_inputs ? column->Q[i] : 0.0, dQ[i]};
    Text why;
    text_init(&why, column->message, sizeof column->message);
    const Dual* Q = (column->has_inputs || seeded_inputs) ? Qd : NULL;
    if (column_evaluate_dual(&column->constants, zd, Q, dzd, outd, &column->dual_workspace, &why) != EVAL_OK)
        return NH_FAILED;
    for (int i = 0; i < NH_NZ; i++)
        if (ddz) ddz[i] = dzd[i].d;
    for (int i = 0; i < NH_OUTPUTS; i++)
        if (dout) dout[i] = outd[i].d;
    return NH_OK;
}

const char* nh_column_message(const NhColumn* column)
{
    return column->message;
}

const ColumnConstants* nh_column_constants(const NhColumn* column)
{
    return &column->constants;
}

/* --- the simulation -------------------------------------------------------------------------- */
static EvalStatus simulation_rhs(void* context, const double* z, double* dz, Text* why)
{
    return evaluate((NhColumn*)context, z, dz, NULL, why);
}

NhSimulation* nh_simulation_create(const double* parameters, const double* theta0, const double* omega0, double X0,
                                   double rtol, double t0, NhLogger log, void* environment, char* message,
                                   size_t size)
{
    NhSimulation* sim = (NhSimulation*)calloc(1, sizeof(NhSimulation));
    if (sim == NULL) {
        copy_message("out of memory", message, size);
        return NULL;
    }
    sim->column = nh_column_create(parameters, message, size);
    if (sim->column == NULL) {
        free(sim);
        return NULL;
    }
    if (!dop853_create(&sim->stepper, NH_NZ, rtol, NH_ATOL_RATIO * rtol)) {
        copy_message("out of memory", message, size);
        nh_simulation_free(sim);
        return NULL;
    }
    sim->log = log;
    sim->environment = environment;
    Dop853* st = &sim->stepper;
    bool finite = true;
    for (int i = 0; i < NH_N; i++) {
        st->z[i] = theta0[i];
        st->z[NH_NQ + i] = omega0[i];
    }
    st->z[NH_N] = X0;
    for (int i = 0; i < NH_NZ; i++) finite = finite && isfinite(st->z[i]);
    st->t = sim->time = t0;
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    if (!finite) {
        text_printf(&why, "non-finite initial state ");
        text_list(&why, st->z, NH_NZ);
    }
    if (!finite || !dop853_start(st, simulation_rhs, sim->column, true, &why)) {
        copy_message(sim->message, message, size);
        nh_simulation_free(sim);
        return NULL;
    }
    return sim;
}

void nh_simulation_free(NhSimulation* sim)
{
    if (sim == NULL) return;
    dop853_destroy(&sim->stepper);
    nh_column_free(sim->column);
    free(sim);
}

NhColumn* nh_simulation_column(NhSimulation* sim)
{
    return sim->column;
}

/* bring the integrator back to the communication time and restart it there */
static int restart(NhSimulation* sim, const char* reason)
{
    Dop853* st = &sim->stepper;
    if (st->t != sim->time) {
        double z[NH_NZ];
        dop853_dense(st, sim->time, z);
        memcpy(st->z, z, sizeof z);
        st->t = sim->time;
    }
    sim->n_restarts++;
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    if (!dop853_start(st, simulation_rhs, sim->column, false, &why)) return NH_FAILED;
    if (sim->log != NULL) {
        char line[NH_MESSAGE_SIZE];
        Text text;
        text_init(&text, line, sizeof line);
        text_printf(&text, "integrator restarted at t = ");
        text_g(&text, sim->time, 9);
        text_printf(&text, " s (%s)", reason);
        sim->log(sim->environment, line);
    }
    return NH_OK;
}

int nh_simulation_set_inputs(NhSimulation* sim, double F_in, const double* torque)
{
    NhColumn* column = sim->column;
    bool same = F_in == column->F_in, finite = isfinite(F_in);
    for (int i = 0; i < NH_N; i++) {
        same = same && torque[i] == column->torque[i];
        finite = finite && isfinite(torque[i]);
    }
    if (same) return NH_OK;
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    if (!finite) {
        text_printf(&why, "parameter F_in/torque = (");
        text_repr(&why, F_in);
        text_printf(&why, ", (");
        for (int i = 0; i < NH_N; i++) {
            if (i) text_printf(&why, ", ");
            text_repr(&why, torque[i]);
        }
        text_printf(&why, "%s)) is invalid: allowed finite input values", NH_N == 1 ? "," : "");
        return NH_REFUSED;
    }
    char reason[NH_MESSAGE_SIZE];
    Text text;
    text_init(&text, reason, sizeof reason);
    text_printf(&text, "inputs changed from F_in = ");
    text_g(&text, column->F_in, 6);
    text_printf(&text, ", torque = ");
    text_list(&text, column->torque, NH_N);
    text_printf(&text, " to F_in = ");
    text_g(&text, F_in, 6);
    text_printf(&text, ", torque = ");
    text_list(&text, torque, NH_N);
    nh_column_set_inputs(column, F_in, torque);
    return restart(sim, reason);
}

int nh_simulation_set_parameters(NhSimulation* sim, const double* parameters)
{
    NhColumn* column = sim->column;
    double old[NH_PARAMETERS];
    memcpy(old, column->parameters, sizeof old);
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    bool changed = false;
    for (int vr = 0; vr < NH_PARAMETERS; vr++) {
        if (parameters[vr] == old[vr]) continue;
        const ParameterInfo* p = &model_parameters[vr];
        if (!p->tunable) {
            text_printf(&why, "parameter %s = ", p->name);
            value_text(p->integer, parameters[vr], &why);
            text_printf(&why, " is invalid: allowed a tunable parameter (%s); %s is fixed", NH_TUNABLE_NAMES, p->name);
            return NH_REFUSED;
        }
        changed = true;
    }
    if (!changed) return NH_OK;
    if (nh_column_set_parameters(column, parameters) != NH_OK) {
        copy_message(column->message, sim->message, sizeof sim->message);
        return NH_REFUSED;
    }
    char reason[NH_MESSAGE_SIZE];
    Text text;
    text_init(&text, reason, sizeof reason);
    text_printf(&text, "tunable parameters changed: ");
    bool first = true;
    for (int vr = 0; vr < NH_PARAMETERS; vr++) {
        if (parameters[vr] == old[vr]) continue;
        text_printf(&text, "%s%s = ", first ? "" : ", ", model_parameters[vr].name);
        text_g(&text, old[vr], 6);
        text_printf(&text, " -> ");
        text_g(&text, parameters[vr], 6);
        first = false;
    }
    return restart(sim, reason);
}

int nh_simulation_advance(NhSimulation* sim, double t_end)
{
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    if (!(t_end >= sim->time)) {
        text_printf(&why, "cannot go back in time from ");
        text_repr(&why, sim->time);
        text_printf(&why, " to ");
        text_repr(&why, t_end);
        return NH_FAILED;
    }
    for (unsigned long steps = 0; sim->stepper.t < t_end; steps++) {
        if (steps == NH_MAX_STEPS) {
            text_printf(&why, "more than %lu integrator steps from t = ", (unsigned long)NH_MAX_STEPS);
            text_g(&why, sim->time, 9);
            text_printf(&why, " s to ");
            text_g(&why, t_end, 9);
            text_printf(&why, " s: stopped at t = ");
            text_g(&why, sim->stepper.t, 9);
            text_printf(&why, " s");
            return NH_FAILED;
        }
        if (!dop853_step(&sim->stepper, simulation_rhs, sim->column, t_end, &why)) return NH_FAILED;
    }
    sim->time = t_end;
    return NH_OK;
}

double nh_simulation_time(const NhSimulation* sim)
{
    return sim->time;
}

void nh_simulation_state_vector(const NhSimulation* sim, double* z)
{
    dop853_dense(&sim->stepper, sim->time, z);
}

int nh_simulation_outputs(NhSimulation* sim, double* out, double* dz)
{
    double z[NH_NZ];
    nh_simulation_state_vector(sim, z);
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    return evaluate(sim->column, z, dz, out, &why) == EVAL_OK ? NH_OK : NH_FAILED;
}

void nh_simulation_counters(const NhSimulation* sim, unsigned long* counts)
{
    counts[0] = sim->stepper.n_steps;
    counts[1] = sim->stepper.n_rejected;
    counts[2] = sim->n_restarts;
}

const char* nh_simulation_message(const NhSimulation* sim)
{
    return sim->message;
}

/* the saved scalars, then the integrator's bytes: fixed-width fields (the same bytes on every
 * platform, see dop853.c) */
typedef struct {
    double parameters[NH_PARAMETERS];
    double F_in, torque[NH_N];
    double time;
    uint64_t n_restarts;
} SavedSimulation;

size_t nh_simulation_state_size(void)
{
    return sizeof(SavedSimulation) + dop853_state_size(NH_NZ);
}

void nh_simulation_get_state(const NhSimulation* sim, unsigned char* bytes)
{
    SavedSimulation saved;
    memset(&saved, 0, sizeof saved);
    memcpy(saved.parameters, sim->column->parameters, sizeof saved.parameters);
    saved.F_in = sim->column->F_in;
    memcpy(saved.torque, sim->column->torque, sizeof saved.torque);
    saved.time = sim->time;
    saved.n_restarts = sim->n_restarts;
    memcpy(bytes, &saved, sizeof saved);
    dop853_save(&sim->stepper, bytes + sizeof saved);
}

int nh_simulation_set_state(NhSimulation* sim, const unsigned char* bytes, size_t size)
{
    Text why;
    text_init(&why, sim->message, sizeof sim->message);
    if (size != nh_simulation_state_size()) {
        text_printf(&why, "an FMU state of %zu bytes, not the %zu of this FMU", size, nh_simulation_state_size());
        return NH_REFUSED;
    }
    SavedSimulation saved;
    memcpy(&saved, bytes, sizeof saved);
    if (memcmp(saved.parameters, sim->column->parameters, sizeof saved.parameters) != 0 &&
        nh_column_set_parameters(sim->column, saved.parameters) != NH_OK) {
        copy_message(sim->column->message, sim->message, sizeof sim->message);
        return NH_REFUSED;
    }
    nh_column_set_inputs(sim->column, saved.F_in, saved.torque);
    sim->time = saved.time;
    sim->n_restarts = (unsigned long)saved.n_restarts;
    dop853_load(&sim->stepper, bytes + sizeof saved);
    return NH_OK;
}

NhSimulation* nh_simulation_from_state(const unsigned char* bytes, size_t size, NhLogger log, void* environment,
                                       char* message, size_t message_size)
{
    if (size != nh_simulation_state_size()) {
        copy_message("not a state of this FMU (wrong size)", message, message_size);
        return NULL;
    }
    SavedSimulation saved;
    memcpy(&saved, bytes, sizeof saved);
    NhSimulation* sim = (NhSimulation*)calloc(1, sizeof(NhSimulation));
    if (sim == NULL) {
        copy_message("out of memory", message, message_size);
        return NULL;
    }
    sim->column = nh_column_create(saved.parameters, message, message_size);
    if (sim->column == NULL || !dop853_create(&sim->stepper, NH_NZ, 0.0, 0.0)) {
        if (sim->column != NULL) copy_message("out of memory", message, message_size);
        nh_simulation_free(sim);
        return NULL;
    }
    sim->log = log;
    sim->environment = environment;
    nh_simulation_set_state(sim, bytes, size);
    return sim;
}
