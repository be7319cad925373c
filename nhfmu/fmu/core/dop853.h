/* DOP853 with scipy's coefficients (generated into dop853_coefficients.h from
 * scipy.integrate._ivp.dop853_coefficients at build time) and the step-size control of
 * nhfmu.fmu.core.integrator (its constants generated into the same header), for a state of any
 * dimension n. The integrator runs freely in time; values between its steps come from the
 * 7th-order dense output of the step that reached the caller's end time (the others compute
 * none). */
#ifndef NH_DOP853_H
#define NH_DOP853_H

#include <stdbool.h>
#include <stddef.h>

#include "nh_common.h"
#include "pyformat.h"

/* the right-hand side: EVAL_NONFINITE rejects a too-long step (it is retried shorter) */
typedef EvalStatus (*Dop853Rhs)(void* context, const double* z, double* dz, Text* why);

typedef struct {
    size_t n;
    double rtol, atol;
    double t;      /* where the integrator is (ahead of the communication time) */
    double h_abs;  /* the next step size */
    double err_old; /* the last accepted step's error (the PI control's memory) */
    double t_old;  /* start of the last step: the dense output covers [t_old, t] */
    bool has_dense; /* [t_old, t] has a dense output: the last step reached the caller's t_end */
    unsigned long n_steps, n_rejected;
    double* z;     /* the state at t, then */
    double* f;     /* its derivative, */
    double* z_old; /* the state at t_old and */
    double* F;     /* the INTERPOLATOR_POWER rows of the dense output: the saved state; then scratch: */
    double* K;     /* the stages */
    double* y;     /* a stage's argument */
    double* block; /* the allocation holding all of them */
} Dop853;

/* false when out of memory */
NH_INTERNAL bool dop853_create(Dop853* st, size_t n, double rtol, double atol);
NH_INTERNAL void dop853_destroy(Dop853* st);
/* (Re)start at (st->t, st->z): a new derivative, no dense output, an initial step size when
 * `initial` (or when none is known). False with a message when the model refuses the state. */
NH_INTERNAL bool dop853_start(Dop853* st, Dop853Rhs rhs, void* context, bool initial, Text* message);
/* One accepted step (rejected trials are retried shorter); false with a message on failure, among
 * them a step size below 10 ulp of max(|t|, |t_end|) (t_end: where the caller's advance ends; a
 * shorter step could not be told apart in time values of that size, and from t = 0 it would take
 * more than 2^52 / 10 such steps to get there). */
NH_INTERNAL bool dop853_step(Dop853* st, Dop853Rhs rhs, void* context, double t_end, Text* message);
/* The state at time t in [t_old, t] (the current state where t == st->t). */
NH_INTERNAL void dop853_dense(const Dop853* st, double t, double* out);
/* The integrator's whole future as bytes (the stages are scratch and not saved). */
NH_INTERNAL size_t dop853_state_size(size_t n);
NH_INTERNAL void dop853_save(const Dop853* st, unsigned char* bytes);
NH_INTERNAL void dop853_load(Dop853* st, const unsigned char* bytes);

#endif
