#include "column_physics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "value_checks.h"

static bool refuse(const ParameterInfo* p, double value, const char* rule, Text* why)
{
    parameter_refusal(p->name, p->integer, value, rule, why);
    return false;
}

/* every rotation and the block carry inertia: the mass matrix at the straight configuration has a
 * Cholesky factorization with no vanishing pivot (Column._check_mass) */
static bool mass_is_regular(const ColumnConstants* cc, Text* why)
{
    const size_t n = NH_NQ;
    double theta[NH_N] = {0.0};
    double* M = (double*)malloc(n * n * sizeof(double));
    if (M == NULL) {
        text_printf(why, "out of memory");
        return false;
    }
    column_mass_matrix_real(cc, theta, M);
    double largest = 0.0;
    for (size_t i = 0; i < n; i++) largest = fmax(largest, fabs(M[i * n + i]));
    bool regular = true;
    for (size_t j = 0; j < n && regular; j++) {
        double pivot = M[j * n + j];
        for (size_t k = 0; k < j; k++) pivot -= M[j * n + k] * M[j * n + k];
        if (!(pivot > 1e-13 * largest)) {
            regular = false;
            break;
        }
        double root = sqrt(pivot);
        M[j * n + j] = root;
        for (size_t i = j + 1; i < n; i++) {
            double v = M[i * n + j];
            for (size_t k = 0; k < j; k++) v -= M[i * n + k] * M[j * n + k];
            M[i * n + j] = v / root;
        }
    }
    free(M);
    if (!regular) text_printf(why, "%s", NH_SINGULAR_MASS_MESSAGE);
    return regular;
}

bool column_prepare(const double* p, ColumnConstants* cc, Text* why)
{
    for (int vr = 0; vr < NH_PARAMETERS; vr++)
        if (!check_accepts(&model_parameters[vr].check, p[vr]))
            return refuse(&model_parameters[vr], p[vr], model_parameters[vr].check.allowed, why);
    for (int i = 0; i < NH_N; i++)
        if (p[VR_d + i] > p[VR_l + i]) {
            char rule[160];
            Text text;
            text_init(&text, rule, sizeof rule);
            text_printf(&text, "0 <= d[%d] <= l[%d] = ", i + 1, i + 1);
            text_g(&text, p[VR_l + i], 6);
            return refuse(&model_parameters[VR_d + i], p[VR_d + i], rule, why);
        }
    cc->spring = p[VR_loading] == LOADING_SPRING;
    cc->violin = p[VR_constraint] == CONSTRAINT_VIOLIN;
    if (cc->spring && p[VR_K] <= 0.0) return refuse(&model_parameters[VR_K], p[VR_K], "K > 0 for spring loading", why);

    const double* l = p + VR_l;
    cc->L = 0.0;
    for (int i = 0; i < NH_N; i++) {
        cc->l[i] = l[i];
        cc->k[i] = p[VR_k + i];
        cc->L += l[i];
    }
    /* inertia: the bar masses m_i at d_i with their rotary inertias J_i (a second moment about
     * the hinge: m_i d_i^2 + J_i, exact for J_i = 0), the device mass M_L at the tip and its I_rL on
     * bar N, M_X on the block */
    ChainWeights* in = &cc->inertia;
    for (int i = 0; i < NH_N; i++) {
        double m = p[VR_m + i], d = p[VR_d + i];
        in->weight[i] = m;
        in->first_moment[i] = m * d;
        in->second_moment[i] = m * d * d + p[VR_J + i];
    }
    double ML = p[VR_ML], lN = l[NH_N - 1];
    in->weight[NH_N - 1] += ML;
    in->first_moment[NH_N - 1] += ML * lN;
    in->second_moment[NH_N - 1] += ML * lN * lN + p[VR_IrL];
    in->root = p[VR_MX];
    /* translational damping: c_e per unit length along each bar (its moments are integrals over the
     * bar), c_tL at the tip; the block has none of its own */
    ChainWeights* dm = &cc->damping;
    for (int i = 0; i < NH_N; i++) {
        double ce = p[VR_ce];
        dm->weight[i] = ce * l[i];
        dm->first_moment[i] = ce * l[i] * l[i] / 2.0;
        dm->second_moment[i] = ce * l[i] * l[i] * l[i] / 3.0;
    }
    double ctL = p[VR_ctL];
    dm->weight[NH_N - 1] += ctL;
    dm->first_moment[NH_N - 1] += ctL * lN;
    dm->second_moment[NH_N - 1] += ctL * lN * lN;
    dm->root = 0.0;
    cc->ci = p[VR_ci];
    cc->crL = p[VR_crL];
    cc->F = p[VR_F];
    cc->K = p[VR_K];
    cc->Delta = p[VR_Delta];
    cc->sin_b = sin(p[VR_beta0]);
    cc->cos_b = cos(p[VR_beta0]);
    return mass_is_regular(cc, why);
}

void column_generalized_input(double F_in, const double* torque, double* Q)
{
    for (int i = 0; i < NH_N; i++) Q[i] = torque[i] - (i + 1 < NH_N ? torque[i + 1] : 0.0);
    Q[NH_N] = F_in;
}
