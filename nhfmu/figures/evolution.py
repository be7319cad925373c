"""Fig. 3: the double pendulum with a skate under a dead load in the flutter region (the headline
case, F = 1.1 F_cr): snapshots of the column along its limit cycle and the trajectory of the tip
with its sharp corners. Also the animation of a case's motion (``nhfmu animate``).

The motion is integrated by the library (``physics.dynamics.integrate``, DOP853 at rtol 1e-10),
independently of the FMU run of Fig. 12 (same case), whose period it must reproduce.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ParameterError, SimulationError
from ..physics.dynamics import integrate
from ..physics.parameters import Parameters
from ..scenarios import limit_cycles
from ..scenarios.measurements import mean_velocities, return_map
from ..scenarios.progress import terminal_bar
from . import base, draw

SNAPSHOTS = "abcdef"


def motion(params: Parameters, t_end: float, dt: float = 0.02) -> dict:
    """The run from theta = 0, thetadot = 0.01 sampled every ``dt``, with the tip, and its cycle:
    period and residual of the return map on thetadot_1 = 0, mean block velocity, and the tip's
    min / max speed on the cycle (~0 at the sharp corners)."""
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    try:
        run = integrate(params, t[-1], t_eval=t)
    except RuntimeError as exc:  # solve_ivp gave up (step size underflow, ...)
        raise SimulationError(str(exc)) from None
    l = np.asarray(params.l)
    xL = run.X + np.cos(run.theta) @ l
    yL = np.sin(run.theta) @ l
    states = np.column_stack([run.theta, run.omega])
    cycle = return_map(run.t, states, run.omega[:, 0], last=5)
    if "period" not in cycle:
        raise SimulationError(
            f"no limit cycle within {t_end:g} s: the motion does not return on thetadot_1 = 0"
        )
    on_cycle = run.t >= cycle["times"][-2]
    velocity = mean_velocities(run.t, run.X, cycle["times"])[-5:]
    speed = np.hypot(np.gradient(xL, run.t), np.gradient(yL, run.t))[on_cycle]
    return {
        "params": params,
        "t": run.t,
        "theta": run.theta,
        "X": run.X,
        "omega": run.omega,
        "xL": xL,
        "yL": yL,
        "section_times": cycle["times"],
        "period": cycle["period"],
        "return_residual": cycle["residual"],
        "mean_velocity": float(np.mean(velocity)),
        "tip_speed_ratio": float(speed.min() / speed.max()),
    }


def tasks(settings: base.Settings) -> list[base.Task]:
    """One run of the case of Fig. 12 (150 s when quick, else 300 s)."""
    t_end = 150.0 if settings.quick else 300.0
    case = limit_cycles.headline("skate")[0]  # the case of Fig. 12: F = 1.1 F_cr
    return [base.Task("fig3:motion", motion, (case, t_end), cost=t_end / 100)]


def render(results: dict, settings: base.Settings, out: Path) -> base.Rendered:
    """Six snapshots along the last period, the tip's path over the run."""
    m = results["fig3:motion"]
    params, t = m["params"], m["t"]
    T, t_end = m["period"], m["section_times"][-1]
    fig = base.blank(figsize=(15, 5.4))
    grid = fig.add_gridspec(2, 6, height_ratios=[1.0, 1.2])
    last = (t >= t_end - T) & (t <= t_end)
    span = max(np.abs(m["yL"][last]).max(), 0.3) + 0.1
    for k, letter in enumerate(SNAPSHOTS):
        ax = fig.add_subplot(grid[0, k])
        tk = t_end - T + k * T / len(SNAPSHOTS)
        i = int(np.argmin(np.abs(t - tk)))
        q = np.append(m["theta"][i], m["X"][i])
        ax.plot(m["xL"][last], m["yL"][last], color="navy", lw=0.8, alpha=0.5)
        draw.draw_column(ax, params, q)
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
        ax.set_xlim(m["X"][i] - 0.25, m["X"][i] + 1.15)
        ax.set_ylim(-span, span)
        ax.set_aspect("equal")
        ax.set_title(f"({letter}) t = {t[i]:.2f} s", fontsize=9)
        ax.tick_params(labelsize=7, labelleft=k == 0)  # one y scale for the row, printed once
        if k == 0:
            ax.set_ylabel("y [m]")
        ax.set_xlabel("x [m]", fontsize=8)
    ax = fig.add_subplot(grid[1, :])
    cycle = t >= m["section_times"][-6]
    ax.plot(m["xL"][~cycle], m["yL"][~cycle], color="0.7", lw=0.7, label="tip, transient")
    ax.plot(m["xL"][cycle], m["yL"][cycle], color="navy", lw=1.2, label="tip on the limit cycle")
    ax.plot(m["X"], np.zeros_like(t), color="tab:red", lw=1.0, label=r"block $X(t)$")
    ax.set_xlabel(r"$x$ [m]")
    ax.set_ylabel(r"$y$ [m]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(
        f"trajectory of the tip (skate), 0 to {t[-1]:.0f} s: sharp corners where it stops "
        f"(min/max speed on the cycle {m['tip_speed_ratio']:.1e})",
        fontsize=10,
    )
    fig.suptitle(
        f"Fig. 3 — skate, dead load F = 1.1 F_cr = {params.F:.4f} N, "
        f"$\\theta(0) = 0$, $\\dot\\theta(0) = 0.01$: snapshots (a)-(f) along one period "
        f"({T:.4f} s) of the limit cycle",
        fontsize=11,
    )
    stem = out / "fig03_limit_cycle_snapshots_and_tip_path"
    png = base.save(fig, stem.with_suffix(".png"))
    every = max(1, int(round(0.1 / (t[1] - t[0]))))
    rows = np.column_stack([t, m["theta"], m["X"], m["omega"], m["xL"], m["yL"]])[::every]
    csv = base.write_table(
        stem.with_suffix(".csv"),
        ["t", "theta1", "theta2", "X", "omega1", "omega2", "xL", "yL"],
        rows.tolist(),
    )
    numbers = [
        base.Number("period of the limit cycle [s]", m["period"], decimals=4),
        base.Number("mean velocity of the block on the cycle [m/s]", m["mean_velocity"]),
        base.Number("return-map residual (last 5 returns)", f"{m['return_residual']:.1e}"),
        base.Number(
            "tip speed ratio min/max on the cycle (corners)", m["tip_speed_ratio"], decimals=4
        ),
    ]
    caption = (
        "The double pendulum of the headline case (skate, xi^ = [1/2, 15, 15, 50], c~_i = 1.5) "
        "under the dead load F = 1.1 F_cr, started straight with thetadot_i = 0.01: after the "
        "transient the column settles on the limit cycle (snapshots (a)-(f) along one period) "
        "and creeps forward at a constant mean velocity; the tip's trajectory has sharp "
        "corners, where the skate stops. Integrated by the library (DOP853, rtol 1e-10), "
        "independently of the FMU run of Fig. 12."
    )
    return base.Rendered(
        3, "limit cycle: snapshots and the tip's path", caption, [png], [csv], numbers
    )


FIGURE = base.Figure(3, "evolution", "the column's motion on its limit cycle", tasks, render)


# --- the animation (nhfmu animate) -------------------------------------------------------------
def animate(
    params: Parameters,
    out,
    duration: float = 120.0,
    frame_step: float = 0.5,
    fps: int = 20,
    trail: float = 20.0,
    progress: bool = False,
) -> Path:
    """A GIF of the column's motion from theta = 0, thetadot = 0.01: one frame every
    ``frame_step`` simulated seconds, shown at ``fps``, with the tip's path over the last
    ``trail`` seconds (``progress``: a progress bar of the frames drawn); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.animation import FuncAnimation, PillowWriter

    for name, value in (("duration", duration), ("frame_step", frame_step), ("fps", fps)):
        if not value > 0:
            raise ParameterError(name, value, "a number > 0")
    if Path(out).suffix.lower() != ".gif":  # before the minute of work, not after
        raise ParameterError("out", str(out), "a file name ending in .gif")
    dt = frame_step / 5
    from ..fmu.hosting.host import check_output_grid

    # the integration's samples (t, theta, omega, X) and the tip's path
    check_output_grid(
        duration,
        dt,
        2 * params.N + 4,
        what="the animation's samples",
        names=("duration", "frame_step / 5"),
    )
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    try:
        run = integrate(params, t[-1], t_eval=t)
    except RuntimeError as exc:
        raise SimulationError(str(exc)) from None
    l = np.asarray(params.l)
    xL, yL = run.X + np.cos(run.theta) @ l, np.sin(run.theta) @ l
    L = params.length
    x0, x1 = min(run.X.min(), xL.min()) - 0.35 * L, max(run.X.max(), xL.max()) + 0.45 * L
    span = max(np.abs(yL).max(), 0.1 * L) + 0.15 * L
    fig, ax = base.figure(figsize=(min(14.0, 2.0 + 4.0 * (x1 - x0) / (2 * span)), 4.5))
    frames = range(0, len(t), 5)

    def frame(i):
        ax.clear()
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
        recent = (t >= t[i] - trail) & (t <= t[i])
        ax.plot(xL[recent], yL[recent], color="navy", lw=0.8, alpha=0.6)
        draw.draw_column(ax, params, np.append(run.theta[i], run.X[i]))
        ax.set_xlim(x0, x1)
        ax.set_ylim(-span, span)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(
            f"{params.constraint}, {params.loading} load, t = {t[i]:6.1f} s", family="monospace"
        )
        return []

    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    with terminal_bar(len(frames), "frames", "frame", progress) as bar:
        FuncAnimation(fig, frame, frames=frames, blit=False).save(
            path, writer=PillowWriter(fps=fps), progress_callback=lambda i, n: bar.update()
        )
    base.close(fig)
    return path


__all__ = ["FIGURE", "animate", "motion"]
