"""The column's equations from its energies, written directly from the positions (Sec. 3) and
differentiated by sympy: a derivation independent of nhfmu.physics.model's chain form, shared by
the tests of the free column (tests/physics/test_model.py) and of the driven one
(tests/fmu/test_driven.py)."""

import sympy as sp


def symbolic_lagrangian(params):
    """fn(q, qdot, torque, F_in) -> [M, rest, a, adot_qd, Q_in]: the Lagrange equations read
    M qddot + rest + p a = Q_in with the constraint a . qdot = 0, a . qddot + adot_qd = 0.
    Q_in is the generalized force of the inputs, from their power: torque[i] turns bar i against
    bar i-1 (the block for i = 1), so it does work torque[i] (omega_i - omega_{i-1}); F_in
    pushes the block at X."""
    N = params.N
    th = sp.symbols(f"th1:{N + 1}")
    tau = sp.symbols(f"tau1:{N + 1}")
    F_in = sp.Symbol("F_in")
    w = sp.symbols(f"w1:{N + 1}")
    X, Xd, s = sp.symbols("X Xd s")
    q, qd = list(th) + [X], list(w) + [Xd]
    l, m, d, k = (list(map(sp.nsimplify, v)) for v in (params.l, params.m, params.d, params.k))
    J = list(params.J)
    L = sum(l)

    def vel(expr):
        return sum(sp.diff(expr, qi) * qdi for qi, qdi in zip(q, qd, strict=False))

    T = sp.Rational(1, 2) * params.MX * Xd**2
    Fd = 0
    for i in range(N):
        xi = X + sum(l[j] * sp.cos(th[j]) for j in range(i)) + d[i] * sp.cos(th[i])
        yi = sum(l[j] * sp.sin(th[j]) for j in range(i)) + d[i] * sp.sin(th[i])
        # the bar's mass at d_i, and its rotary inertia about that point (a rigid body)
        T += sp.Rational(1, 2) * m[i] * (vel(xi) ** 2 + vel(yi) ** 2)
        T += sp.Rational(1, 2) * J[i] * w[i] ** 2
        Xs = X + sum(l[j] * sp.cos(th[j]) for j in range(i)) + s * sp.cos(th[i])
        Ys = sum(l[j] * sp.sin(th[j]) for j in range(i)) + s * sp.sin(th[i])
        Fd += (
            sp.Rational(1, 2)
            * params.ce
            * sp.integrate(sp.expand(vel(Xs) ** 2 + vel(Ys) ** 2), (s, 0, l[i]))
        )
    xL = X + sum(l[j] * sp.cos(th[j]) for j in range(N))
    yL = sum(l[j] * sp.sin(th[j]) for j in range(N))
    T += (
        sp.Rational(1, 2) * params.ML * (vel(xL) ** 2 + vel(yL) ** 2)
        + sp.Rational(1, 2) * params.IrL * w[-1] ** 2
    )
    Fd += (
        sp.Rational(1, 2) * params.ctL * (vel(xL) ** 2 + vel(yL) ** 2)
        + sp.Rational(1, 2) * params.crL * w[-1] ** 2
    )
    Fd += (
        sp.Rational(1, 2)
        * params.ci
        * (w[0] ** 2 + sum((w[i] - w[i - 1]) ** 2 for i in range(1, N)))
    )
    V = sp.Rational(1, 2) * k[0] * th[0] ** 2 + sum(
        sp.Rational(1, 2) * k[i] * (th[i] - th[i - 1]) ** 2 for i in range(1, N)
    )
    V += (
        sp.Rational(1, 2) * params.K * (X - params.Delta) ** 2
        if params.loading == "spring"
        else -params.F * X
    )
    b0 = params.beta0
    if (
        params.constraint == "skate"
    ):  # velocity of the tip along the skate's edge vanishes... across it
        constraint = vel(xL) * sp.cos(th[-1] + b0) + vel(yL) * sp.sin(th[-1] + b0)
    else:  # contact point C on the cylinder through (L, 0) at angle beta0 (Eqs. (11), (12), (13))
        zeta = (yL + (L - xL) * sp.tan(b0)) / (1 + sp.tan(b0) * sp.tan(th[-1]))
        constraint = (vel(xL) + w[-1] * zeta) * sp.cos(b0) + (
            vel(yL) + w[-1] * zeta * sp.tan(th[-1])
        ) * sp.sin(b0)
    a = [sp.diff(constraint, v) for v in qd]
    Mm = sp.Matrix([[sp.diff(T, vi, vj) for vj in qd] for vi in qd])
    rest = sp.Matrix(
        [
            sum(sp.diff(sp.diff(T, vi), qj) * qdj for qj, qdj in zip(q, qd, strict=False))
            - sp.diff(T, qi)
            + sp.diff(V, qi)
            + sp.diff(Fd, vi)
            for qi, vi in zip(q, qd, strict=False)
        ]
    )
    adot_qd = sum(
        sp.diff(a[i], qj) * qdj * qd[i]
        for i in range(N + 1)
        for qj, qdj in zip(q, qd, strict=False)
    )
    power_in = sum(tau[i] * (w[i] - (w[i - 1] if i else 0)) for i in range(N)) + F_in * vel(X)
    Q_in = sp.Matrix([sp.diff(power_in, v) for v in qd])
    return sp.lambdify([q, qd, tau, F_in], [Mm, rest, sp.Matrix(a), adot_qd, Q_in], "numpy")
