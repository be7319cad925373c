"""Drawing the column: the block on its guide, the load (a spring or a dead-load arrow), the bars
with their hinges, and the device at the tip (the skate's blade, or the violin bow's fixed
cylinder with the T-shaped end touching it)."""

from __future__ import annotations

import math

import numpy as np

from ..physics.parameters import Parameters


def hinge_points(params: Parameters, q) -> np.ndarray:
    """(N + 1) x 2: the block's hinge, then the end of every bar (the tip last)."""
    theta, X = np.asarray(q[: params.N], float), float(q[params.N])
    l = np.asarray(params.l)
    x = X + np.concatenate([[0.0], np.cumsum(l * np.cos(theta))])
    y = np.concatenate([[0.0], np.cumsum(l * np.sin(theta))])
    return np.column_stack([x, y])


def skate_blade(params: Parameters, q, beta0: float | None = None) -> np.ndarray:
    """2 x 2: the skate's blade at the tip, along the one direction the tip may move
    (perpendicular to e = (cos, sin)(theta_N + beta0))."""
    beta0 = params.beta0 if beta0 is None else beta0
    tip = hinge_points(params, q)[-1]
    phi = float(q[params.N - 1]) + beta0
    half = 0.06 * params.length * np.array([-math.sin(phi), math.cos(phi)])
    return np.array([tip - half, tip + half])


def violin_contact(params: Parameters, q, beta0: float | None = None) -> np.ndarray | None:
    """The contact point C of the violin bow's T-shaped end with the fixed cylinder through
    (L, 0) (paper, Eq. (12)); None where the T is parallel to the cylinder."""
    beta0 = params.beta0 if beta0 is None else beta0
    xL, yL = hinge_points(params, q)[-1]
    thN = float(q[params.N - 1])
    denominator = 1.0 + math.tan(beta0) * math.tan(thN)
    if abs(denominator) < 1e-9 or abs(math.cos(thN)) < 1e-9:
        return None
    zeta = (yL + (params.length - xL) * math.tan(beta0)) / denominator
    return np.array([xL + zeta * math.tan(thN), yL - zeta])


def draw_column(
    ax,
    params: Parameters,
    q,
    beta0: float | None = None,
    color: str = "tab:blue",
    lw: float = 2.5,
    load: bool = True,
    alpha: float = 1.0,
):
    """The column at q = [theta, X] on ``ax`` (equal aspect is the caller's choice)."""
    from matplotlib.patches import Rectangle

    beta0 = params.beta0 if beta0 is None else beta0
    L = params.length
    pts = hinge_points(params, q)
    X = pts[0, 0]
    w, h = 0.07 * L, 0.05 * L
    if load:
        ax.add_patch(
            Rectangle((X - w / 2, -h / 2), w, h, fc="0.75", ec="k", lw=0.8, alpha=alpha, zorder=3)
        )
        if params.loading == "spring":
            xs = np.linspace(X - w / 2 - 0.3 * L, X - w / 2, 41)
            zig = 0.02 * L * np.sign(np.sin(np.linspace(0, 8 * math.pi, 41)))
            zig[:3] = zig[-3:] = 0.0
            ax.plot(xs, zig, color="0.35", lw=0.9, alpha=alpha)
        else:
            ax.annotate(
                "",
                xy=(X - w / 2, 0.0),
                xytext=(X - w / 2 - 0.22 * L, 0.0),
                arrowprops=dict(arrowstyle="-|>", color="tab:red", lw=1.2, alpha=alpha),
            )
    ax.plot(pts[:, 0], pts[:, 1], "-", color=color, lw=lw, alpha=alpha, zorder=4)
    ax.plot(pts[:-1, 0], pts[:-1, 1], "o", color="k", ms=2.5, alpha=alpha, zorder=5)
    if params.constraint == "skate":
        blade = skate_blade(params, q, beta0)
        ax.plot(blade[:, 0], blade[:, 1], "-", color="k", lw=3.0, alpha=alpha, zorder=6)
    else:
        axis = np.array([math.cos(beta0), math.sin(beta0)])
        line = np.array([[L, 0.0] - 0.35 * L * axis, [L, 0.0] + 0.35 * L * axis])
        ax.plot(line[:, 0], line[:, 1], "-", color="0.55", lw=4, alpha=0.6 * alpha, zorder=2)
        contact = violin_contact(params, q, beta0)
        if contact is not None:
            ax.plot(
                [pts[-1, 0], contact[0]],
                [pts[-1, 1], contact[1]],
                "-",
                color="k",
                lw=1.5,
                alpha=alpha,
                zorder=6,
            )
    return pts


__all__ = ["draw_column", "hinge_points", "skate_blade", "violin_contact"]
