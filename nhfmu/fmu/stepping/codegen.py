"""The right-hand side of the FMU's stepper as generated code.

``generate_core_source`` writes the equations of ``nhfmu.physics.model.Column`` unrolled for one N
in plain Python floats, with the constants of one parameter set (``FastColumn``) inlined and Xdot
and Xddot eliminated through the constraint (null-space form: an N x N system instead of the
bordered (N+2) x (N+2) one); ``compile_core`` turns it into a function. The tests check it against
``Column.state_derivative`` / ``Column.observe``.

It stays a dense formulation (O(N^2) source lines, an O(N^3) solve) on purpose: the C core
evaluates the same equations by O(N) recursions, and this is the independent computation the
tests hold it against (the pythonfmu FMU without a C compiler steps it too: practical up to
N ~ 20, 50 ms per evaluation at N = 100).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import NonFiniteStateError, SingularConstraintError
from ...physics.model import SINGULAR_CONSTRAINT_RTOL, Column


class FastColumn:
    """The constants of one parameter set that the generated right-hand side inlines (plain floats
    and nested lists, from ``Column``'s inertia and damping chains); ``compile_core`` turns them
    into the function core(z, Q, want_p)."""

    def __init__(self, column: Column):
        p = column.params
        self.N = p.N
        tl = lambda a: np.asarray(a, dtype=float).tolist()  # noqa: E731
        self.mu, self.s, self.Mxx = (
            tl(column.inertia.mu),
            tl(column.inertia.s),
            float(column.inertia.total),
        )
        #: the constant theta diagonal: the bars' rotary inertias J_i, plus I_rL on bar N
        self.rotary = [float(v) for v in np.diag(column.inertia.rotational)]
        self.mu_c, self.s_c, self.Cxx = (
            tl(column.damping.mu),
            tl(column.damping.s),
            float(column.damping.total),
        )
        self.rot_c = tl(column.damping.rotational)
        self.k = [float(v) for v in p.k]
        self.l = [float(v) for v in p.l]
        self.L = float(sum(self.l))
        self.spring = column.spring
        self.violin = column.violin
        self.K, self.Delta, self.F = float(p.K), float(p.Delta), float(p.F)
        self.sinb, self.cosb = math.sin(float(p.beta0)), math.cos(float(p.beta0))


def _solve_spd(A, b):
    """Solve the small symmetric positive definite system A x = b (Cholesky, in place on copies)."""
    n = len(b)
    if n == 1:
        return [b[0] / A[0][0]]
    if n == 2:
        a00, a01, a11 = A[0][0], A[0][1], A[1][1]
        det = a00 * a11 - a01 * a01
        return [(a11 * b[0] - a01 * b[1]) / det, (a00 * b[1] - a01 * b[0]) / det]
    Lm = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            v = A[i][j] - sum(Lm[i][k] * Lm[j][k] for k in range(j))
            Lm[i][j] = math.sqrt(v) if i == j else v / Lm[j][j]
    y = [0.0] * n
    for i in range(n):
        y[i] = (b[i] - sum(Lm[i][k] * y[k] for k in range(i))) / Lm[i][i]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(Lm[k][i] * x[k] for k in range(i + 1, n))) / Lm[i][i]
    return x


def _lit(x: float) -> str:
    return repr(float(x))


#: a sum of more terms is written as sum([...]): a chain a + b + ... nests as deep as it is long,
#: and Python's compiler refuses one of a few thousand terms (the kinetic energy's N (N + 1) / 2 at
#: N = 100); sum() adds in the same order, from 0
_FLAT_SUM = 64


def _sum(terms) -> str:
    terms = [t for t in terms if t]
    if not terms:
        return "0.0"
    if len(terms) > _FLAT_SUM:
        return "sum([" + ", ".join(terms) + "])"
    return "(" + " + ".join(terms) + ")"


def _coef(c: float, expr: str) -> str:
    """c * expr as source, '' when c == 0."""
    if c == 0.0:
        return ""
    if c == 1.0:
        return expr
    return f"{_lit(c)} * {expr}"


def generate_core_source(fc: FastColumn) -> str:
    """The Python source of ``core(z, Q, want_p)`` for the constants ``fc`` (see
    ``compile_core``)."""
    N = fc.N
    r = range(N)
    L = []
    e = L.append
    e("def core(z, Q, want_p):")
    e(
        "    "
        + ", ".join([f"th{j}" for j in r] + ["X"] + [f"w{j}" for j in r])
        + f" = z[:{2 * N + 1}]"
    )
    for j in r:
        e(f"    s{j} = sin(th{j}); c{j} = cos(th{j})")
    l = fc.l
    if fc.violin:
        sb, cb = fc.sinb, fc.cosb
        for j in range(N - 1):
            e(f"    cbt{j} = {_lit(cb)} * c{j} + {_lit(sb)} * s{j}")
            e(f"    a{j} = {_lit(l[j])} * ({_lit(sb)} * c{j} - {_lit(cb)} * s{j})")
        e(
            f"    a{N - 1} = ({_lit(fc.L)} - X) * {_lit(sb)} - "
            f"{_sum([f'a{j}' for j in range(N - 1)])}"
        )
        e(f"    aX = {_lit(cb)}")
    else:
        e(f"    sphi = s{N - 1} * {_lit(fc.cosb)} + c{N - 1} * {_lit(fc.sinb)}")
        e(f"    cphi = c{N - 1} * {_lit(fc.cosb)} - s{N - 1} * {_lit(fc.sinb)}")
        for j in r:
            e(f"    a{j} = {_lit(l[j])} * (sphi * c{j} - cphi * s{j})")
            e(f"    cpt{j} = cphi * c{j} + sphi * s{j}")
        e("    aX = cphi")
    e("    if not isfinite(aX):")
    e("        raise _overflow()")
    e(
        f"    if not abs(aX) >= {SINGULAR_CONSTRAINT_RTOL!r} * "
        f"max(abs(aX), {', '.join(f'abs(a{j})' for j in r)}):"
    )
    e(f"        raise _singular(aX, th{N - 1})")
    e(f"    Xd = -{_sum([f'a{j} * w{j}' for j in r])} / aX")
    e("    if not isfinite(Xd):")
    e("        raise _overflow()")
    if fc.violin:
        for j in range(N - 1):
            e(f"    ad{j} = -{_lit(l[j])} * cbt{j} * w{j}")
        e(
            f"    adq = {_sum([f'ad{j} * w{j}' for j in range(N - 1)])} + (-Xd * {_lit(fc.sinb)} - "
            f"{_sum([f'ad{j}' for j in range(N - 1)])}) * w{N - 1}"
        )
    else:
        e(
            f"    adq = {_sum([f'{_lit(l[j])} * cpt{j} * (w{N - 1} - w{j}) * w{j}' for j in r])}"
            f" - sphi * w{N - 1} * Xd"
        )
    for j in r:
        for k in range(j + 1, N):
            e(f"    cd{j}_{k} = c{j} * c{k} + s{j} * s{k}; sd{j}_{k} = s{j} * c{k} - c{j} * s{k}")
    cd = lambda j, k: "1.0" if j == k else (f"cd{j}_{k}" if j < k else f"cd{k}_{j}")  # noqa: E731
    sd = lambda j, k: None if j == k else (f"sd{j}_{k}" if j < k else f"(-sd{k}_{j})")  # noqa: E731
    for j in r:
        e(f"    q{j} = w{j} * w{j}")
    mu, s, mu_c, s_c, rot_c = fc.mu, fc.s, fc.mu_c, fc.s_c, fc.rot_c
    for j in r:
        terms = []
        for k in r:
            if j == k:
                cst = mu_c[j][k] + rot_c[j][k]
                terms.append(_coef(cst, f"w{k}"))
            else:
                if mu_c[j][k] != 0.0:
                    terms.append(f"({_lit(mu_c[j][k])} * {cd(j, k)} + {_lit(rot_c[j][k])}) * w{k}")
                else:
                    terms.append(_coef(rot_c[j][k], f"w{k}"))
        terms.append(_coef(-s_c[j], f"s{j} * Xd"))
        e(f"    Cq{j} = {_sum(terms)}")
    e(f"    CqX = {_sum([_coef(-s_c[j], f's{j} * w{j}') for j in r] + [_coef(fc.Cxx, 'Xd')])}")
    e(f"    diss = {_sum([f'Cq{j} * w{j}' for j in r])} + CqX * Xd")
    k = fc.k
    for i in r:
        g = f"{_lit(k[i])} * (th{i} - th{i - 1})" if i else f"{_lit(k[i])} * th0"
        if i + 1 < N:
            g += f" - {_lit(k[i + 1])} * (th{i + 1} - th{i})"
        h = _sum([_coef(mu[i][j], f"{sd(i, j)} * q{j}") for j in r if j != i])
        e(f"    R{i} = -{h} - Cq{i} - ({g})")
    gX = f"{_lit(fc.K)} * (X - {_lit(fc.Delta)})" if fc.spring else f"(-{_lit(fc.F)})"
    e(f"    RX = {_sum([_coef(s[j], f'c{j} * q{j}') for j in r])} - CqX - {gX}")
    e("    if Q is not None:")
    for i in r:
        e(f"        R{i} += Q[{i}]")
    e(f"        RX += Q[{N}]")
    e(f"        power = {_sum([f'Q[{j}] * w{j}' for j in r])} + Q[{N}] * Xd")
    e("    else:")
    e("        power = 0.0")
    for j in r:
        e(f"    k{j} = a{j} / aX; m{j} = {_lit(-s[j])} * s{j}")
    e("    b = -adq / aX")
    Mxx = _lit(fc.Mxx)
    for j in r:
        for kk in range(j, N):
            base = (
                f"{_lit(mu[j][kk])} * {cd(j, kk)}"
                if j != kk
                else _lit(mu[j][kk] + fc.rotary[j])
            )
            e(f"    M{j}_{kk} = {base} - m{j} * k{kk} - k{j} * m{kk} + {Mxx} * k{j} * k{kk}")
        e(f"    r{j} = R{j} - m{j} * b - k{j} * RX + {Mxx} * k{j} * b")
    M = lambda j, kk: f"M{min(j, kk)}_{max(j, kk)}"  # noqa: E731
    if N == 1:
        e("    d0 = r0 / M0_0")
    elif N == 2:
        e("    det = M0_0 * M1_1 - M0_1 * M0_1")
        e("    d0 = (M1_1 * r0 - M0_1 * r1) / det; d1 = (M0_0 * r1 - M0_1 * r0) / det")
    else:
        e(
            "    d = _solve_spd(["
            + ", ".join("[" + ", ".join(M(j, kk) for kk in r) + "]" for j in r)
            + "], ["
            + ", ".join(f"r{j}" for j in r)
            + "])"
        )
        e("    " + ", ".join(f"d{j}" for j in r) + " = d")
    e("    if not want_p:")
    e(
        f"        return [{', '.join(f'w{j}' for j in r)}, Xd, "
        f"{', '.join(f'd{j}' for j in r)}, diss, power]"
    )
    e(f"    Xdd = b - {_sum([f'k{j} * d{j}' for j in r])}")
    e(f"    p = (RX - {_sum([f'm{j} * d{j}' for j in r])} - {Mxx} * Xdd) / aX")
    e(f"    res = abs({_sum([f'a{j} * w{j}' for j in r])} + aX * Xd)")
    ek = [
        f"{_lit(mu[j][kk] * (1 if j == kk else 2))} * {cd(j, kk)} * w{j} * w{kk}"
        for j in r
        for kk in range(j, N)
    ]
    # the rotary inertias: the bars' where they have one, bar N's (J_N + I_rL) always
    ek += [
        f"{_lit(fc.rotary[j])} * w{j} * w{j}" for j in range(N - 1) if fc.rotary[j] != 0.0
    ]
    ek.append(f"{_lit(fc.rotary[N - 1])} * w{N - 1} * w{N - 1}")
    ek.append(f"2.0 * Xd * {_sum([f'm{j} * w{j}' for j in r])}")
    ek.append(f"{Mxx} * Xd * Xd")
    e(f"    ek = 0.5 * {_sum(ek)}")
    ep = [
        f"{_lit(0.5 * k[i])} * (th{i} - th{i - 1}) ** 2" if i else f"{_lit(0.5 * k[0])} * th0 ** 2"
        for i in r
    ]
    e(
        f"    ep = {_sum(ep)} + "
        + (
            f"{_lit(0.5 * fc.K)} * (X - {_lit(fc.Delta)}) ** 2"
            if fc.spring
            else f"(-{_lit(fc.F)}) * X"
        )
    )
    e("    if want_p == 2:")
    e(
        f"        return [{', '.join(f'th{j}' for j in r)}, "
        f"{', '.join(f'w{j}' for j in r)}, X, Xd, p, "
        f"X + {_sum([f'{_lit(l[j])} * c{j}' for j in r])}, "
        f"{_sum([f'{_lit(l[j])} * s{j}' for j in r])}, "
        f"ek, ep, z[{2 * N + 1}], z[{2 * N + 2}], res]"
    )
    e(
        f"    return {{'theta': [{', '.join(f'th{j}' for j in r)}], "
        f"'omega': [{', '.join(f'w{j}' for j in r)}], "
        f"'X': X, 'Xdot': Xd, 'p': p, 'xL': X + {_sum([f'{_lit(l[j])} * c{j}' for j in r])}, "
        f"'yL': {_sum([f'{_lit(l[j])} * s{j}' for j in r])}, 'E_kin': ek, 'E_pot': ep, "
        f"'E_diss': z[{2 * N + 1}], 'W_in': z[{2 * N + 2}], "
        f"'dissipation': diss, 'power_in': power, "
        f"'constraint_residual': res}}"
    )
    return "\n".join(L) + "\n"


def _singular(aX, thN):
    return SingularConstraintError(
        f"the constraint cannot be solved for Xdot: a_X = {aX:.3g} "
        f"(theta_N + beta0 at +-pi/2; theta_N = {thN:.6g})"
    )


def overflow_error() -> NonFiniteStateError:
    """The error the generated core raises for a non-finite (overflowed) state."""
    return NonFiniteStateError("non-finite state (overflow)")


def compile_core(fc: FastColumn):
    """The generated core of ``fc`` as a function core(z, Q, want_p): dz/dt (want_p false), the
    output dict (true) or the flat output list in the order of OUTPUTS (2). Raises
    SingularConstraintError where a_X vanishes, NonFiniteStateError for a non-finite state."""
    namespace = {
        "sin": math.sin,
        "cos": math.cos,
        "isfinite": math.isfinite,
        "_solve_spd": _solve_spd,
        "_singular": _singular,
        "_overflow": overflow_error,
    }
    exec(compile(generate_core_source(fc), f"<nhfmu generated core N={fc.N}>", "exec"), namespace)
    # out of its own globals: no reference cycle, so it is freed with its stepper
    return namespace.pop("core")


__all__ = ["FastColumn", "compile_core", "generate_core_source", "overflow_error"]
