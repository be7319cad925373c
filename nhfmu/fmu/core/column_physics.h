/* The physics of the column of NH_N bars (NH_N fixed at compile time by model_config.h): a port of
 * nhfmu.physics.model.Column, tested function by function against it (tests/fmu/test_native_fmu.py).
 *
 * q = [theta_1..theta_N, X], qdot = [omega, Xdot]; the integration state is
 * z = [theta, X, omega, E_diss, W_in] (as nhfmu.physics.dynamics.ledger_derivative). The
 * constants of a parameter set (column_prepare) are the chain-form inertia and damping of Column,
 * bar by bar; the state-dependent part (column_eval.inc: the recursions of the chain, O(N) per evaluation) is
 * written once over a scalar type and compiled twice: for doubles (_real) and for dual numbers
 * (_dual, exact directional derivatives). */
#ifndef NH_COLUMN_PHYSICS_H
#define NH_COLUMN_PHYSICS_H

#include <stdbool.h>

#include "dual.h"
#include "model_config.h"
#include "nh_common.h"
#include "pyformat.h"

#define NH_NQ (NH_N + 1)     /* q = [theta, X] */
#define NH_NZ (2 * NH_N + 3) /* z = [theta, X, omega, E_diss, W_in] */

/* A quadratic form 1/2 qdot^T Q(theta) qdot of point weights on the chain: the kinetic energy of
 * the masses, the Rayleigh function of the translational dampers. Bar j carries its own points'
 * total weight and their first and second moments about its hinge; the block carries `root`. The
 * dense matrix follows (nhfmu.physics.model.chain_form): with W_j the weight on bars j..N,
 * Q_theta theta[j][k] = mu_jk cos(theta_j - theta_k), mu_jj = second_j + l_j^2 W_{j+1},
 * mu_jk = l_j s_k for j < k, Q_theta X[j] = -s_j sin theta_j, s_j = first_j + l_j W_{j+1},
 * Q_XX = W_1 + root. */
typedef struct {
    double weight[NH_N], first_moment[NH_N], second_moment[NH_N], root;
} ChainWeights;

typedef struct {
    /* the masses m_i at d_i with their rotary inertias J_i, M_L at the tip and I_rL on bar N (J_i
     * and I_rL: second moments), M_X on the block */
    ChainWeights inertia;
    /* c_e along each bar and c_tL at the tip; plus the rotational c_i at every hinge, c_rL on theta_N */
    ChainWeights damping;
    double ci, crL;
    double k[NH_N], l[NH_N], L;
    bool spring, violin;
    double F, K, Delta, sin_b, cos_b;
} ColumnConstants;

/* the scratch of one evaluation, all of it O(N) and off the stack (N may be large, and a host may
 * call from a thread with a small stack): sin and cos of theta, the hinges' velocities or
 * accelerations of a chain product, the articulated-body factors (inverse pivot, lever) and the
 * reduced right-hand sides of its two solves, and the vectors of the equations of motion */
#define NH_DECLARE_WORKSPACE(S, NAME)                                                                   \
    typedef struct {                                                                                \
        S sn[NH_N], cs[NH_N], hinge_x[NH_N], hinge_y[NH_N];                                         \
        S inverse_pivot[NH_N], lever_x[NH_N], lever_y[NH_N], reduced[2][NH_N];                     \
        S a[NH_NQ], qdot[NH_NQ], Cq[NH_NQ], R[NH_NQ], unconstrained[NH_NQ], response[NH_NQ];        \
    } NAME;
NH_DECLARE_WORKSPACE(double, RealWorkspace)
NH_DECLARE_WORKSPACE(Dual, DualWorkspace)

/* The constants of the physical parameters p[0 .. NH_PARAMETERS-1] (value-reference order) after
 * the checks of nhfmu.physics.parameters.Parameters and Column: every value in its range, 0 <= d[i] <= l[i],
 * K > 0 for spring loading, a mass matrix with some inertia for every rotation. False with the
 * message of the ParameterError otherwise. */
NH_API bool column_prepare(const double* p, ColumnConstants* cc, Text* why);
/* Q_in of a force F_in on the block and torques at the hinges (torque[i] turns bar i against bar
 * i-1, the block for i = 1) */
NH_API void column_generalized_input(double F_in, const double* torque, double* Q);

/* The functions of one term (M, a, qdot^T G qdot, C qdot, R, Xdot) serve the tests and the mass
 * check; they take their scratch from the heap (NaN values, or EVAL_FAILED, without it). */
#define NH_DECLARE_EVALUATION(S, SUFFIX, WORKSPACE)                                                     \
    /* M(theta) ((N+1) x (N+1), row-major) */                                                           \
    NH_API void column_mass_matrix_##SUFFIX(const ColumnConstants* cc, const S* theta, S* M);          \
    /* a(q) of a(q) . qdot = 0 */                                                                       \
    NH_API void column_constraint_vector_##SUFFIX(const ColumnConstants* cc, const S* q, S* a);        \
    /* qdot^T G(q) qdot, G = da/dq: the time derivative of a(q) along the motion, dotted with qdot */   \
    NH_API S column_constraint_rate_##SUFFIX(const ColumnConstants* cc, const S* q, const S* qdot);     \
    /* C(theta) qdot */                                                                                 \
    NH_API void column_damping_force_##SUFFIX(const ColumnConstants* cc, const S* theta, const S* qdot, \
                                              S* Cq);                                                   \
    /* R = Q_in - h(q, qdot) - C qdot - grad V of M qddot + p a = R (Q NULL: no inputs) */             \
    NH_API void column_lagrange_rhs_##SUFFIX(const ColumnConstants* cc, const S* q, const S* qdot,     \
                                             const S* Q, S* R);                                         \
    /* -grad V: R at rest (qdot = 0, no inputs; h and C qdot vanish), no scratch */                   \
    NH_API void column_static_force_##SUFFIX(const ColumnConstants* cc, const S* q, S* R);             \
    /* Xdot from the constraint given the bar rates omega */                                           \
    NH_API EvalStatus column_block_velocity_##SUFFIX(const ColumnConstants* cc, const S* q,             \
                                                    const S* omega, S* Xdot, Text* why);                \
    /* qddot and the reaction p of M qddot + p a = R, a . qddot = -qdot^T G qdot */                 \
    NH_API EvalStatus column_accelerations_##SUFFIX(const ColumnConstants* cc, const S* q, const S* qdot, \
                                                   const S* Q, S* qddot, S* p, WORKSPACE* ws, Text* why); \
    /* dz/dt = [omega, Xdot, omega dot, dissipated power, input power] (dz may be NULL) and the     \
     * outputs in the order of the FMU's output variables (out may be NULL) at the state z */          \
    NH_API EvalStatus column_evaluate_##SUFFIX(const ColumnConstants* cc, const S* z, const S* Q, S* dz, \
                                              S* out, WORKSPACE* ws, Text* why);

NH_DECLARE_EVALUATION(double, real, RealWorkspace)
NH_DECLARE_EVALUATION(Dual, dual, DualWorkspace)
/* The Jacobians by dual numbers at a rest q (doubles), every unit direction with the sines and
 * cosines taken once: the same values, bit for bit, as column_constraint_vector_dual seeded along
 * each q_j and column_damping_force_dual along each qdot_j. Row j (NH_NQ x NH_NQ, row-major): a
 * along q_j; C qdot at qdot = 0 along qdot_j (derivatives: row j of C^T). */
NH_API void column_constraint_jacobian_dual(const ColumnConstants* cc, const double* q, Dual* a);
NH_API void column_damping_jacobian_dual(const ColumnConstants* cc, const double* theta, Dual* Cq);

#endif
