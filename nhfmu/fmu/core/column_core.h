/* The column's core: a small C API over the physics, with no FMI in it (the FMU's model file
 * column_fmu.c drives it; it is also usable from ctypes through the core library of
 * nhfmu.fmu.building.compiler.build_core_library).
 *
 * NhColumn: a parameter set (validated as nhfmu.physics.parameters.Parameters and Column validate it), its
 * constants and the inputs in effect; it evaluates the state derivative, the outputs and their
 * exact directional derivatives at any state z = [theta, X, omega, E_diss, W_in].
 *
 * NhSimulation: a column and a DOP853 integrator whose state persists across communication
 * steps; advance() moves the communication time, the values there come from the dense output; a
 * change of the inputs or of a tunable parameter restarts the integrator at the communication
 * time.
 *
 * Functions returning int give NH_OK, NH_REFUSED (invalid values: nothing changed; a
 * ParameterError in Python) or NH_FAILED (the simulation cannot continue: a SimulationError);
 * the message functions say why. */
#ifndef NH_COLUMN_CORE_H
#define NH_COLUMN_CORE_H

#include <stddef.h>

#include "column_physics.h"
#include "dop853.h"
#include "nh_common.h"

/* info messages (the integrator's restarts) */
typedef void (*NhLogger)(void* environment, const char* message);

typedef struct NhColumn NhColumn;
typedef struct NhSimulation NhSimulation;

/* --- the column: parameters p[0 .. NH_PARAMETERS-1] in value-reference order ---------------- */
/* NULL with the refusal in message when a value or a combination is invalid (or out of memory) */
NH_API NhColumn* nh_column_create(const double* parameters, char* message, size_t size);
NH_API void nh_column_free(NhColumn* column);
NH_API int nh_column_set_parameters(NhColumn* column, const double* parameters);
NH_API const double* nh_column_parameters(const NhColumn* column);
NH_API int nh_column_set_inputs(NhColumn* column, double F_in, const double* torque);
/* dz/dt (NH_NZ values, dz may be NULL) and the outputs (NH_OUTPUTS values, out may be NULL); an
 * EvalStatus (EVAL_NONFINITE: the state is too large, EVAL_FAILED: the constraint is singular) */
NH_API EvalStatus nh_column_evaluate(NhColumn* column, const double* z, double* dz, double* out);
/* their derivatives along the direction (dz_seed of the state; F_in_seed, torque_seed of the inputs) */
NH_API int nh_column_directional_derivative(NhColumn* column, const double* z, const double* z_seed,
                                            double F_in_seed, const double* torque_seed, double* ddz,
                                            double* dout);
NH_API const char* nh_column_message(const NhColumn* column);
/* the constants the physics functions of column_physics.h take */
NH_API const ColumnConstants* nh_column_constants(const NhColumn* column);

/* --- the simulation ------------------------------------------------------------------------- */
NH_API NhSimulation* nh_simulation_create(const double* parameters, const double* theta0, const double* omega0,
                                          double X0, double rtol, double t0, NhLogger log, void* environment,
                                          char* message, size_t size);
NH_API void nh_simulation_free(NhSimulation* sim);
NH_API NhColumn* nh_simulation_column(NhSimulation* sim);
NH_API int nh_simulation_set_inputs(NhSimulation* sim, double F_in, const double* torque);
NH_API int nh_simulation_set_parameters(NhSimulation* sim, const double* parameters);
NH_API int nh_simulation_advance(NhSimulation* sim, double t_end);
NH_API double nh_simulation_time(const NhSimulation* sim);
/* z at the communication time */
NH_API void nh_simulation_state_vector(const NhSimulation* sim, double* z);
/* the outputs (and the state derivative, dz may be NULL) at the communication time */
NH_API int nh_simulation_outputs(NhSimulation* sim, double* out, double* dz);
/* steps, rejected steps, restarts */
NH_API void nh_simulation_counters(const NhSimulation* sim, unsigned long* counts);
NH_API const char* nh_simulation_message(const NhSimulation* sim);
/* everything the simulation's future depends on, as bytes (inputs, parameters and integrator) */
NH_API size_t nh_simulation_state_size(void);
NH_API void nh_simulation_get_state(const NhSimulation* sim, unsigned char* bytes);
NH_API int nh_simulation_set_state(NhSimulation* sim, const unsigned char* bytes, size_t size);
/* a new simulation in a saved state (NULL with a message for bytes of another FMU) */
NH_API NhSimulation* nh_simulation_from_state(const unsigned char* bytes, size_t size, NhLogger log,
                                              void* environment, char* message, size_t message_size);

#endif
