/* column_eval.inc for dual numbers: exact directional derivatives of the right-hand side and the
 * outputs (fmi2GetDirectionalDerivative). */
#include <math.h>
#include <stdlib.h>

#include "column_physics.h"
#include "scalar_dual.h"

#define SUFFIX dual
#define WORKSPACE DualWorkspace
#include "column_eval.inc"

/* sin and cos of theta (heap: N may be large); NULL out of memory */
static double* angle_values(const double* theta)
{
    double* values = (double*)malloc(sizeof(double) * 2 * NH_N);
    if (values == NULL) return NULL;
    for (int j = 0; j < NH_N; j++) {
        values[j] = sin(theta[j]);
        values[NH_N + j] = cos(theta[j]);
    }
    return values;
}

/* ws's sines and cosines as s_sincos gives them for the angles seeded with derivative `seed[j]` */
static void seeded_trigonometry(const double* values, const double* seed, DualWorkspace* ws)
{
    for (int j = 0; j < NH_N; j++) {
        double s = values[j], c = values[NH_N + j];
        ws->sn[j] = (Dual){s, c * seed[j]};
        ws->cs[j] = (Dual){c, -s * seed[j]};
    }
}

void column_constraint_jacobian_dual(const ColumnConstants* cc, const double* q, Dual* a)
{
    DualWorkspace* ws = scratch_dual();
    double* values = angle_values(q);
    double seed[NH_NQ];
    if (ws == NULL || values == NULL) {
        unavailable_dual(a, NH_NQ * NH_NQ);
    } else {
        for (int j = 0; j < NH_NQ; j++) {
            for (int i = 0; i < NH_NQ; i++) seed[i] = i == j ? 1.0 : 0.0;
            seeded_trigonometry(values, seed, ws);
            constraint_dual(cc, ws, (Dual){q[NH_N], seed[NH_N]}, a + j * NH_NQ);
        }
    }
    free(values);
    free(ws);
}

void column_damping_jacobian_dual(const ColumnConstants* cc, const double* theta, Dual* Cq)
{
    DualWorkspace* ws = scratch_dual();
    double* values = angle_values(theta);
    double still[NH_NQ] = {0.0};
    Dual qdot[NH_NQ];
    if (ws == NULL || values == NULL) {
        unavailable_dual(Cq, NH_NQ * NH_NQ);
    } else {
        for (int j = 0; j < NH_NQ; j++) {
            for (int i = 0; i < NH_NQ; i++) qdot[i] = (Dual){0.0, i == j ? 1.0 : 0.0};
            seeded_trigonometry(values, still, ws);
            damping_of_dual(cc, ws, qdot, Cq + j * NH_NQ);
        }
    }
    free(values);
    free(ws);
}
