/* The state-dependent physics of the column, written once over the scalar type S and compiled twice
 * (column_eval_real.c: doubles; column_eval_dual.c: dual numbers). The including file defines S and
 * its s_* operations (scalar_real.h, scalar_dual.h), SUFFIX (real or dual) and WORKSPACE.
 *
 * The equations are those of nhfmu.physics.model.Column, evaluated in O(N) by recursions along the
 * chain (docs/large-n-simulation.md derives them): Xdot follows from the constraint,
 * Xdot = -(a_theta . omega) / a_X, so a(q) . qdot = 0 holds to rounding; the Lagrange equations
 * M qddot + p a = R, a . qddot = -qdot^T G qdot are solved with the reaction p as the one
 * multiplier: two solves of M by the articulated-body recursion, one for the accelerations without
 * the constraint and one for its response (accelerations_of). R itself needs C qdot and the
 * velocity terms h, both chain products.
 * Checks mirror the exceptions of the pythonfmu FMU's generated right-hand side: an infinite angle,
 * a non-finite a_X or Xdot and a vanishing pivot are overflow (EVAL_NONFINITE), a vanishing a_X is
 * the singular constraint (EVAL_FAILED). */

#define CONCAT_(a, b) a##_##b
#define CONCAT(a, b) CONCAT_(a, b)
#define FN(name) CONCAT(name, SUFFIX)

static EvalStatus FN(overflow)(Text* why)
{
    text_printf(why, "non-finite state (overflow)");
    return EVAL_NONFINITE;
}

/* sin and cos of every angle into ws (Python's math.sin refuses an infinite one: overflow) */
static EvalStatus FN(trigonometry)(const S* theta, WORKSPACE* ws, Text* why)
{
    bool infinite = false;
    for (int j = 0; j < NH_N; j++) {
        infinite = infinite || isinf(s_val(theta[j]));
        s_sincos(theta[j], &ws->sn[j], &ws->cs[j]);
    }
    if (!infinite) return EVAL_OK;
    return why ? FN(overflow)(why) : EVAL_NONFINITE;
}

/* cos(theta_j - theta_k) */
static inline S FN(cos_diff)(const WORKSPACE* ws, int j, int k)
{
    return s_add(s_mul(ws->cs[j], ws->cs[k]), s_mul(ws->sn[j], ws->sn[k]));
}

/* e'_j . (x, y) with e'_j = (-sin theta_j, cos theta_j), the direction in which bar j's points move
 * when theta_j turns */
static inline S FN(across)(const WORKSPACE* ws, int j, S x, S y)
{
    return s_sub(s_mul(ws->cs[j], y), s_mul(ws->sn[j], x));
}

/* phi = theta_N + beta0 of the skate: sin phi, cos phi */
static void FN(skate_angle)(const ColumnConstants* cc, const WORKSPACE* ws, S* sphi, S* cphi)
{
    *sphi = s_add(s_scale(cc->cos_b, ws->sn[NH_N - 1]), s_scale(cc->sin_b, ws->cs[NH_N - 1]));
    *cphi = s_sub(s_scale(cc->cos_b, ws->cs[NH_N - 1]), s_scale(cc->sin_b, ws->sn[NH_N - 1]));
}

/* skate: a_j = l_j sin(phi - theta_j), a_X = cos phi; violin bow: a_j = l_j sin(beta0 - theta_j)
 * for j < N, a_N = (L - X) sin beta0 - sum_{j<N} a_j, a_X = cos beta0 */
static void FN(constraint)(const ColumnConstants* cc, const WORKSPACE* ws, S X, S* a)
{
    if (cc->violin) {
        S inner = s_const(0.0);
        for (int j = 0; j < NH_N - 1; j++) {
            a[j] = s_scale(cc->l[j], s_sub(s_scale(cc->sin_b, ws->cs[j]), s_scale(cc->cos_b, ws->sn[j])));
            inner = s_add(inner, a[j]);
        }
        a[NH_N - 1] = s_sub(s_scale(cc->sin_b, s_sub(s_const(cc->L), X)), inner);
        a[NH_N] = s_const(cc->cos_b);
    } else {
        S sphi, cphi;
        FN(skate_angle)(cc, ws, &sphi, &cphi);
        for (int j = 0; j < NH_N; j++)
            a[j] = s_scale(cc->l[j], s_sub(s_mul(sphi, ws->cs[j]), s_mul(cphi, ws->sn[j])));
        a[NH_N] = cphi;
    }
}

/* d/dt a(q) . qdot = qdot^T G qdot */
static S FN(constraint_rate_of)(const ColumnConstants* cc, const WORKSPACE* ws, const S* qdot)
{
    const S* w = qdot;
    S Xd = qdot[NH_N], rate = s_const(0.0);
    if (cc->violin) {
        /* da_j/dt = -l_j cos(beta0 - theta_j) omega_j; da_N/dt = -Xdot sin beta0 - sum_{j<N} da_j/dt */
        S inner = s_const(0.0);
        for (int j = 0; j < NH_N - 1; j++) {
            S cbt = s_add(s_scale(cc->cos_b, ws->cs[j]), s_scale(cc->sin_b, ws->sn[j]));
            S da = s_neg(s_scale(cc->l[j], s_mul(cbt, w[j])));
            rate = s_add(rate, s_mul(da, w[j]));
            inner = s_add(inner, da);
        }
        S da_N = s_sub(s_neg(s_scale(cc->sin_b, Xd)), inner);
        return s_add(rate, s_mul(da_N, w[NH_N - 1]));
    }
    /* da_j/dt = l_j cos(phi - theta_j) (omega_N - omega_j); da_X/dt = -sin phi omega_N */
    S sphi, cphi;
    FN(skate_angle)(cc, ws, &sphi, &cphi);
    for (int j = 0; j < NH_N; j++) {
        S cpt = s_add(s_mul(cphi, ws->cs[j]), s_mul(sphi, ws->sn[j]));
        rate = s_add(rate, s_mul(s_scale(cc->l[j], s_mul(cpt, s_sub(w[NH_N - 1], w[j]))), w[j]));
    }
    return s_sub(rate, s_mul(s_mul(sphi, w[NH_N - 1]), Xd));
}

/* rate_j e'_j - spin_j^2 e_j: how the points of bar j move against its hinge, per unit distance from
 * it (rate or spin NULL: 0) */
static inline void FN(bar_motion)(const WORKSPACE* ws, int j, const S* rate, const S* spin, S* dx, S* dy)
{
    *dx = *dy = s_const(0.0);
    if (rate) {
        *dx = s_neg(s_mul(rate[j], ws->sn[j]));
        *dy = s_mul(rate[j], ws->cs[j]);
    }
    if (spin) {
        S spin2 = s_mul(spin[j], spin[j]);
        *dx = s_sub(*dx, s_mul(spin2, ws->cs[j]));
        *dy = s_sub(*dy, s_mul(spin2, ws->sn[j]));
    }
}

/* The generalized force sum_r w_r (dx_r/dq)^T a_r of a chain of point weights whose point at rho on
 * bar j moves with a_r = A_{j-1} + rho (rate_j e'_j - spin_j^2 e_j), the hinges with
 * A_j = A_{j-1} + l_j (rate_j e'_j - spin_j^2 e_j), A_0 = (root, 0) (e_j = (cos, sin) theta_j). With
 * the velocities (rate omega, no spin, root Xdot) it is Q(theta) qdot; with the accelerations (rate
 * theta ddot, spin omega, root Xddot) M qddot + h, so h is the force of (no rate, spin omega, root 0).
 * Component j is the moment of bar j's own points about its hinge, first_j e'_j . A_{j-1} +
 * second_j rate_j, plus l_j e'_j . F_{j+1}, F_j = sum of w a over bars j..N: a forward pass for the
 * hinges, a backward one for the forces. */
static void FN(chain_force)(const ColumnConstants* cc, const ChainWeights* cw, WORKSPACE* ws, const S* rate,
                            const S* spin, S root, S* force)
{
    S ax = root, ay = s_const(0.0), dx, dy;
    for (int j = 0; j < NH_N; j++) {
        ws->hinge_x[j] = ax;
        ws->hinge_y[j] = ay;
        FN(bar_motion)(ws, j, rate, spin, &dx, &dy);
        ax = s_add(ax, s_scale(cc->l[j], dx));
        ay = s_add(ay, s_scale(cc->l[j], dy));
    }
    S fx = s_const(0.0), fy = s_const(0.0);
    for (int j = NH_N - 1; j >= 0; j--) {
        S own = s_scale(cw->first_moment[j], FN(across)(ws, j, ws->hinge_x[j], ws->hinge_y[j]));
        if (rate) own = s_add(own, s_scale(cw->second_moment[j], rate[j]));
        force[j] = s_add(own, s_scale(cc->l[j], FN(across)(ws, j, fx, fy)));
        /* bar j's own points: weight_j A_{j-1} + first_j (rate_j e'_j - spin_j^2 e_j) */
        FN(bar_motion)(ws, j, rate, spin, &dx, &dy);
        fx = s_add(fx, s_add(s_scale(cw->weight[j], ws->hinge_x[j]), s_scale(cw->first_moment[j], dx)));
        fy = s_add(fy, s_add(s_scale(cw->weight[j], ws->hinge_y[j]), s_scale(cw->first_moment[j], dy)));
    }
    force[NH_N] = s_add(fx, s_scale(cw->root, root));
}

/* C(theta) qdot of the Rayleigh function: the translational dampers' chain product and the
 * rotational c_i (the hinges' relative rates, omega_0 = 0) and c_rL */
static void FN(damping_of)(const ColumnConstants* cc, WORKSPACE* ws, const S* qdot, S* Cq)
{
    FN(chain_force)(cc, &cc->damping, ws, qdot, NULL, qdot[NH_N], Cq);
    for (int j = 0; j < NH_N; j++) {
        S torque = s_scale(cc->ci, j > 0 ? s_sub(qdot[j], qdot[j - 1]) : qdot[0]);
        Cq[j] = s_add(Cq[j], torque);
        if (j > 0) Cq[j - 1] = s_sub(Cq[j - 1], torque);
    }
    Cq[NH_N - 1] = s_add(Cq[NH_N - 1], s_scale(cc->crL, qdot[NH_N - 1]));
}

/* dV/dq_i: the springs' dV/dtheta_i = k_i (theta_i - theta_{i-1}) - k_{i+1} (theta_{i+1} - theta_i),
 * theta_0 = 0; the load's dV/dX (K (X - Delta), or -F) */
static inline S FN(potential_gradient)(const ColumnConstants* cc, const S* q, int i)
{
    if (i == NH_N) return cc->spring ? s_scale(cc->K, s_sub(q[NH_N], s_const(cc->Delta))) : s_const(-cc->F);
    S spring = s_scale(cc->k[i], i > 0 ? s_sub(q[i], q[i - 1]) : q[0]);
    if (i + 1 < NH_N) spring = s_sub(spring, s_scale(cc->k[i + 1], s_sub(q[i + 1], q[i])));
    return spring;
}

/* R = Q - h - C qdot - grad V */
static void FN(lagrange_rhs_of)(const ColumnConstants* cc, WORKSPACE* ws, const S* q, const S* qdot, const S* Cq,
                                const S* Q, S* R)
{
    FN(chain_force)(cc, &cc->inertia, ws, NULL, qdot, s_const(0.0), R); /* h */
    for (int i = 0; i <= NH_N; i++) R[i] = s_sub(s_sub(s_neg(R[i]), Cq[i]), FN(potential_gradient)(cc, q, i));
    if (Q != NULL)
        for (int i = 0; i <= NH_N; i++) R[i] = s_add(R[i], Q[i]);
}

static EvalStatus FN(singular)(S aX, S theta_N, Text* why)
{
    if (why) {
        text_printf(why, "the constraint cannot be solved for Xdot: a_X = ");
        text_g(why, s_val(aX), 3);
        text_printf(why, " (theta_N + beta0 at +-pi/2; theta_N = ");
        text_g(why, s_val(theta_N), 6);
        text_printf(why, ")");
    }
    return EVAL_FAILED;
}

/* Xdot = -(a_theta . omega) / a_X, refused where a_X vanishes (the skate across the guide) */
static EvalStatus FN(block_velocity_of)(const S* a, const S* q, const S* omega, S* Xd, Text* why)
{
    S aX = a[NH_N];
    if (!isfinite(s_val(aX))) return why ? FN(overflow)(why) : EVAL_NONFINITE;
    double largest = fabs(s_val(aX));
    for (int j = 0; j < NH_N; j++) largest = fmax(largest, fabs(s_val(a[j])));
    if (!(fabs(s_val(aX)) >= 1e-9 * largest)) return FN(singular)(aX, q[NH_N - 1], why);
    if (s_val(aX) == 0.0) return why ? FN(overflow)(why) : EVAL_NONFINITE;
    S dot = s_const(0.0);
    for (int j = 0; j < NH_N; j++) dot = s_add(dot, s_mul(a[j], omega[j]));
    *Xd = s_div(s_neg(dot), aX);
    if (!isfinite(s_val(*Xd))) return why ? FN(overflow)(why) : EVAL_NONFINITE;
    return EVAL_OK;
}

/* M(theta) of the kinetic energy, dense, row-major (N+1) x (N+1): the chain form of ChainWeights */
static void FN(mass_of)(const ColumnConstants* cc, const WORKSPACE* ws, S* M)
{
    enum { n = NH_NQ };
    const ChainWeights* in = &cc->inertia;
    double beyond = 0.0; /* W_{k+1}, the weight on the bars after bar k */
    for (int k = NH_N - 1; k >= 0; k--) {
        double s = in->first_moment[k] + cc->l[k] * beyond;
        for (int j = 0; j < k; j++) M[j * n + k] = M[k * n + j] = s_scale(cc->l[j] * s, FN(cos_diff)(ws, j, k));
        M[k * n + k] = s_const(in->second_moment[k] + cc->l[k] * cc->l[k] * beyond);
        M[k * n + NH_N] = M[NH_N * n + k] = s_scale(-s, ws->sn[k]);
        beyond += in->weight[k];
    }
    M[NH_N * n + NH_N] = s_const(beyond + in->root);
}

/* M factored by the articulated-body recursion, from the tip to the block. The bars beyond hinge j-1
 * push on it with F_j = I_j A_{j-1} + b_j, linear in the hinge's acceleration A_{j-1}, with the
 * articulated inertia I_j (2 x 2, symmetric; I_{N+1} = 0). Bar j's equation
 *   first_j e'_j . A_{j-1} + second_j thetaddot_j + l_j e'_j . F_{j+1} = r_j,
 * with A_j = A_{j-1} + l_j thetaddot_j e'_j, gives thetaddot_j = (g_j - u_j . A_{j-1}) / D_j with the
 * pivot D_j = second_j + l_j^2 e'_j . I_{j+1} e'_j, the lever u_j = first_j e'_j + l_j I_{j+1} e'_j
 * and g_j = r_j - l_j e'_j . b_{j+1}; then I_j = weight_j 1 + I_{j+1} - u_j u_j^T / D_j and
 * b_j = b_{j+1} + u_j g_j / D_j. The block's equation e_x . F_1 + root Xddot = r_X closes it with
 * the pivot root + (I_1)_xx. These are the pivots of a symmetric elimination of M from theta_N to X:
 * all positive where M is positive definite (a vanishing or negative one is the overflow of a
 * non-finite state, as the Cholesky pivots of the pythonfmu FMU's solve). The factors (1 / D_j,
 * u_j) go to ws, the root pivot to *root_pivot. */
static EvalStatus FN(factor_inertia)(const ColumnConstants* cc, WORKSPACE* ws, S* root_pivot)
{
    const ChainWeights* in = &cc->inertia;
    S ixx = s_const(0.0), ixy = s_const(0.0), iyy = s_const(0.0);
    for (int j = NH_N - 1; j >= 0; j--) {
        S px = s_neg(ws->sn[j]), py = ws->cs[j]; /* e'_j */
        S ipx = s_add(s_mul(ixx, px), s_mul(ixy, py)), ipy = s_add(s_mul(ixy, px), s_mul(iyy, py));
        S pivot = s_add(s_const(in->second_moment[j]),
                        s_scale(cc->l[j] * cc->l[j], s_add(s_mul(px, ipx), s_mul(py, ipy))));
        if (!(s_val(pivot) > 0.0) && !isnan(s_val(pivot))) return EVAL_NONFINITE;
        S inverse = s_div(s_const(1.0), pivot);
        S ux = s_add(s_scale(in->first_moment[j], px), s_scale(cc->l[j], ipx));
        S uy = s_add(s_scale(in->first_moment[j], py), s_scale(cc->l[j], ipy));
        ws->inverse_pivot[j] = inverse;
        ws->lever_x[j] = ux;
        ws->lever_y[j] = uy;
        S vx = s_mul(ux, inverse), vy = s_mul(uy, inverse);
        ixx = s_sub(s_add(ixx, s_const(in->weight[j])), s_mul(ux, vx));
        ixy = s_sub(ixy, s_mul(ux, vy));
        iyy = s_sub(s_add(iyy, s_const(in->weight[j])), s_mul(uy, vy));
    }
    *root_pivot = s_add(s_const(in->root), ixx);
    if (!(s_val(*root_pivot) > 0.0) && !isnan(s_val(*root_pivot))) return EVAL_NONFINITE;
    return EVAL_OK;
}

/* x = M^-1 r and y = M^-1 s with the factors of factor_inertia: the biases b_j from the tip, then
 * the accelerations from the block; both right-hand sides in one pass (x may be r, y may be s) */
static void FN(solve_inertia)(const ColumnConstants* cc, WORKSPACE* ws, S root_pivot, const S* r, S* x, const S* s,
                              S* y)
{
    S bx = s_const(0.0), by = s_const(0.0), cx = s_const(0.0), cy = s_const(0.0);
    for (int j = NH_N - 1; j >= 0; j--) {
        S g = s_sub(r[j], s_scale(cc->l[j], FN(across)(ws, j, bx, by)));
        S h = s_sub(s[j], s_scale(cc->l[j], FN(across)(ws, j, cx, cy)));
        ws->reduced[0][j] = g;
        ws->reduced[1][j] = h;
        S gi = s_mul(g, ws->inverse_pivot[j]), hi = s_mul(h, ws->inverse_pivot[j]);
        bx = s_add(bx, s_mul(ws->lever_x[j], gi));
        by = s_add(by, s_mul(ws->lever_y[j], gi));
        cx = s_add(cx, s_mul(ws->lever_x[j], hi));
        cy = s_add(cy, s_mul(ws->lever_y[j], hi));
    }
    x[NH_N] = s_div(s_sub(r[NH_N], bx), root_pivot);
    y[NH_N] = s_div(s_sub(s[NH_N], cx), root_pivot);
    S ax = x[NH_N], ay = s_const(0.0), dx = y[NH_N], dy = s_const(0.0);
    for (int j = 0; j < NH_N; j++) {
        S ux = ws->lever_x[j], uy = ws->lever_y[j];
        x[j] = s_mul(s_sub(ws->reduced[0][j], s_add(s_mul(ux, ax), s_mul(uy, ay))), ws->inverse_pivot[j]);
        y[j] = s_mul(s_sub(ws->reduced[1][j], s_add(s_mul(ux, dx), s_mul(uy, dy))), ws->inverse_pivot[j]);
        S lx = s_scale(-cc->l[j], ws->sn[j]), ly = s_scale(cc->l[j], ws->cs[j]); /* l_j e'_j */
        ax = s_add(ax, s_mul(lx, x[j]));
        ay = s_add(ay, s_mul(ly, x[j]));
        dx = s_add(dx, s_mul(lx, y[j]));
        dy = s_add(dy, s_mul(ly, y[j]));
    }
}

/* qddot and the reaction p of M qddot + p a = R, a . qddot = -adq (adq = qdot^T G qdot). The
 * reaction first takes the part sigma a of R along a, sigma = (R . a) / (a . a), whatever the masses;
 * the rest G = R - sigma a drives the accelerations x = M^-1 G, and the response y = M^-1 a to the
 * remaining reaction p - sigma = (a . x + adq) / (a . y) makes them keep the constraint:
 * qddot = x - (p - sigma) y, two solves of one factorization. G_X is formed without the
 * cancellation of R_X - sigma a_X, as (R_X |a_theta|^2 - a_X (R_theta . a_theta)) / (a . a): a load on
 * the block that the constraint holds (a straight chain: a_theta = 0) never enters the
 * accelerations, however large. No step divides by a_X. (qddot may be ws->unconstrained.) */
static EvalStatus FN(accelerations_of)(const ColumnConstants* cc, WORKSPACE* ws, const S* a, S adq, const S* R,
                                       S* qddot, S* p)
{
    S root_pivot, along = s_const(0.0), norm = s_const(0.0); /* R_theta . a_theta, |a_theta|^2 */
    if (FN(factor_inertia)(cc, ws, &root_pivot) != EVAL_OK) return EVAL_NONFINITE;
    for (int j = 0; j < NH_N; j++) {
        along = s_add(along, s_mul(R[j], a[j]));
        norm = s_add(norm, s_mul(a[j], a[j]));
    }
    S aX = a[NH_N], whole = s_add(norm, s_mul(aX, aX));
    S sigma = s_div(s_add(along, s_mul(R[NH_N], aX)), whole);
    for (int j = 0; j < NH_N; j++) ws->unconstrained[j] = s_sub(R[j], s_mul(sigma, a[j]));
    ws->unconstrained[NH_N] = s_div(s_sub(s_mul(R[NH_N], norm), s_mul(aX, along)), whole);
    FN(solve_inertia)(cc, ws, root_pivot, ws->unconstrained, ws->unconstrained, a, ws->response);
    S load = adq, stiffness = s_const(0.0);
    for (int j = 0; j <= NH_N; j++) {
        load = s_add(load, s_mul(a[j], ws->unconstrained[j]));
        stiffness = s_add(stiffness, s_mul(a[j], ws->response[j]));
    }
    S remaining = s_div(load, stiffness);
    *p = s_add(sigma, remaining);
    for (int j = 0; j <= NH_N; j++) qddot[j] = s_sub(ws->unconstrained[j], s_mul(remaining, ws->response[j]));
    return EVAL_OK;
}

/* x^2 where Python's x ** 2 raises OverflowError: a finite x whose square overflows */
static EvalStatus FN(square)(S x, S* out)
{
    *out = s_mul(x, x);
    return (isfinite(s_val(x)) && isinf(s_val(*out))) ? EVAL_NONFINITE : EVAL_OK;
}

/* the outputs after theta, omega, X, Xdot and p: the tip, the energies, the residual (ws->R is free
 * again: it takes the momentum M qdot) */
static EvalStatus FN(outputs_of)(const ColumnConstants* cc, WORKSPACE* ws, const S* z, const S* qdot, S* out)
{
    S X = z[NH_N];
    S xL = X, yL = s_const(0.0);
    for (int j = 0; j < NH_N; j++) {
        xL = s_add(xL, s_scale(cc->l[j], ws->cs[j]));
        yL = s_add(yL, s_scale(cc->l[j], ws->sn[j]));
    }
    /* E_kin = 1/2 qdot . (M qdot) */
    S* momentum = ws->R;
    FN(chain_force)(cc, &cc->inertia, ws, qdot, NULL, qdot[NH_N], momentum);
    S kinetic = s_const(0.0);
    for (int j = 0; j <= NH_N; j++) kinetic = s_add(kinetic, s_mul(momentum[j], qdot[j]));
    kinetic = s_scale(0.5, kinetic);
    /* E_pot = 1/2 sum_i k_i (theta_i - theta_{i-1})^2 + the load's */
    S potential = s_const(0.0), sq;
    for (int i = 0; i < NH_N; i++) {
        if (FN(square)(i > 0 ? s_sub(z[i], z[i - 1]) : z[0], &sq) != EVAL_OK) return EVAL_NONFINITE;
        potential = s_add(potential, s_scale(0.5 * cc->k[i], sq));
    }
    if (cc->spring) {
        if (FN(square)(s_sub(X, s_const(cc->Delta)), &sq) != EVAL_OK) return EVAL_NONFINITE;
        potential = s_add(potential, s_scale(0.5 * cc->K, sq));
    } else {
        potential = s_add(potential, s_scale(-cc->F, X));
    }
    S residual = s_const(0.0);
    for (int j = 0; j <= NH_N; j++) residual = s_add(residual, s_mul(ws->a[j], qdot[j]));
    out[OUT_xL] = xL;
    out[OUT_yL] = yL;
    out[OUT_E_kin] = kinetic;
    out[OUT_E_pot] = potential;
    out[OUT_E_diss] = z[2 * NH_N + 1];
    out[OUT_W_in] = z[2 * NH_N + 2];
    out[OUT_constraint_residual] = s_residual(residual);
    return EVAL_OK;
}

/* --- the functions of column_physics.h ------------------------------------------------------- */
/* the heap scratch of the functions of one term */
static WORKSPACE* FN(scratch)(void)
{
    return (WORKSPACE*)malloc(sizeof(WORKSPACE));
}

static void FN(unavailable)(S* values, int n)
{
    for (int i = 0; i < n; i++) values[i] = s_const(NAN);
}

void FN(column_mass_matrix)(const ColumnConstants* cc, const S* theta, S* M)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) {
        FN(unavailable)(M, NH_NQ * NH_NQ);
        return;
    }
    FN(trigonometry)(theta, ws, NULL);
    FN(mass_of)(cc, ws, M);
    free(ws);
}

void FN(column_constraint_vector)(const ColumnConstants* cc, const S* q, S* a)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) {
        FN(unavailable)(a, NH_NQ);
        return;
    }
    FN(trigonometry)(q, ws, NULL);
    FN(constraint)(cc, ws, q[NH_N], a);
    free(ws);
}

S FN(column_constraint_rate)(const ColumnConstants* cc, const S* q, const S* qdot)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) return s_const(NAN);
    FN(trigonometry)(q, ws, NULL);
    S rate = FN(constraint_rate_of)(cc, ws, qdot);
    free(ws);
    return rate;
}

void FN(column_damping_force)(const ColumnConstants* cc, const S* theta, const S* qdot, S* Cq)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) {
        FN(unavailable)(Cq, NH_NQ);
        return;
    }
    FN(trigonometry)(theta, ws, NULL);
    FN(damping_of)(cc, ws, qdot, Cq);
    free(ws);
}

void FN(column_static_force)(const ColumnConstants* cc, const S* q, S* R)
{
    for (int i = 0; i <= NH_N; i++) R[i] = s_neg(FN(potential_gradient)(cc, q, i));
}

void FN(column_lagrange_rhs)(const ColumnConstants* cc, const S* q, const S* qdot, const S* Q, S* R)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) {
        FN(unavailable)(R, NH_NQ);
        return;
    }
    FN(trigonometry)(q, ws, NULL);
    FN(damping_of)(cc, ws, qdot, ws->Cq);
    FN(lagrange_rhs_of)(cc, ws, q, qdot, ws->Cq, Q, R);
    free(ws);
}

EvalStatus FN(column_block_velocity)(const ColumnConstants* cc, const S* q, const S* omega, S* Xd, Text* why)
{
    WORKSPACE* ws = FN(scratch)();
    if (ws == NULL) {
        if (why) text_printf(why, "out of memory");
        return EVAL_FAILED;
    }
    EvalStatus status = FN(trigonometry)(q, ws, why);
    if (status == EVAL_OK) {
        FN(constraint)(cc, ws, q[NH_N], ws->a);
        status = FN(block_velocity_of)(ws->a, q, omega, Xd, why);
    }
    free(ws);
    return status;
}

EvalStatus FN(column_accelerations)(const ColumnConstants* cc, const S* q, const S* qdot, const S* Q, S* qddot,
                                    S* p, WORKSPACE* ws, Text* why)
{
    EvalStatus status = FN(trigonometry)(q, ws, why);
    if (status != EVAL_OK) return status;
    FN(constraint)(cc, ws, q[NH_N], ws->a);
    FN(damping_of)(cc, ws, qdot, ws->Cq);
    FN(lagrange_rhs_of)(cc, ws, q, qdot, ws->Cq, Q, ws->R);
    S adq = FN(constraint_rate_of)(cc, ws, qdot);
    if (FN(accelerations_of)(cc, ws, ws->a, adq, ws->R, qddot, p) != EVAL_OK)
        return why ? FN(overflow)(why) : EVAL_NONFINITE;
    return EVAL_OK;
}

EvalStatus FN(column_evaluate)(const ColumnConstants* cc, const S* z, const S* Q, S* dz, S* out, WORKSPACE* ws,
                               Text* why)
{
    const S* q = z;
    const S* omega = z + NH_NQ;
    S *qdot = ws->qdot, *qddot = ws->unconstrained, p;
    EvalStatus status = FN(trigonometry)(q, ws, why);
    if (status != EVAL_OK) return status;
    FN(constraint)(cc, ws, q[NH_N], ws->a);
    status = FN(block_velocity_of)(ws->a, q, omega, &qdot[NH_N], why);
    if (status != EVAL_OK) return status;
    for (int j = 0; j < NH_N; j++) qdot[j] = omega[j];
    FN(damping_of)(cc, ws, qdot, ws->Cq);
    FN(lagrange_rhs_of)(cc, ws, q, qdot, ws->Cq, Q, ws->R);
    S adq = FN(constraint_rate_of)(cc, ws, qdot);
    if (FN(accelerations_of)(cc, ws, ws->a, adq, ws->R, qddot, &p) != EVAL_OK)
        return why ? FN(overflow)(why) : EVAL_NONFINITE;
    if (dz != NULL) {
        S dissipation = s_const(0.0), power = s_const(0.0);
        for (int j = 0; j <= NH_N; j++) {
            dissipation = s_add(dissipation, s_mul(ws->Cq[j], qdot[j]));
            if (Q != NULL) power = s_add(power, s_mul(Q[j], qdot[j]));
        }
        for (int j = 0; j < NH_N; j++) {
            dz[j] = omega[j];
            dz[NH_NQ + j] = qddot[j];
        }
        dz[NH_N] = qdot[NH_N];
        dz[2 * NH_N + 1] = dissipation;
        dz[2 * NH_N + 2] = power;
    }
    if (out != NULL) {
        for (int j = 0; j < NH_N; j++) {
            out[OUT_theta + j] = q[j];
            out[OUT_omega + j] = omega[j];
        }
        out[OUT_X] = q[NH_N];
        out[OUT_Xdot] = qdot[NH_N];
        out[OUT_p] = p;
        if (FN(outputs_of)(cc, ws, z, qdot, out) != EVAL_OK) return why ? FN(overflow)(why) : EVAL_NONFINITE;
    }
    return EVAL_OK;
}

#undef FN
#undef CONCAT
#undef CONCAT_
