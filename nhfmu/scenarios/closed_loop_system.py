"""The closed loop as a system: the SSP of ``nhfmu system`` run by fmpy's SSP master, closed and
open (the controller's gain set to zero in the parameter set).

1. Design the LQR of the headline case at F = 1.5 F_cr (``nhfmu.linear.control.lqr_design``), build
   the native column FMU, the controller FMU and the SSP of the two (``nhfmu.fmu.hosting.system``).
2. Run it with ``fmpy.ssp.simulate_ssp`` for 60 s closed and 150 s open (K = 0), h = 0.01 s.
3. Report the decay rate against the slowest closed-loop pole (continuous, and as the Jacobi loop
   samples it), the open-loop limit cycle, and draw both (the figure of docs/closed-loop.md).

Run:  python cosim/closed_loop_system.py [--out docs]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ..fmu.hosting.experiments import decay_rate
from ..fmu.hosting.system import build_ssp, simulate_system
from ..fmu.native.builder import build_controller_fmu, build_native_fmu
from ..linear.control import lqr_design
from . import runner
from .headline import STATES
from .lqr_flutter_suppression import limit_cycle
from .scenario import Option, Plot, Scenario

FIGURE = "closed_loop_system.png"
#: the communication step [s], how long the closed and the open loop run [s], when the controller
#: is switched on [s]
H, T_CLOSED, T_OPEN, T_ON = 0.01, 60.0, 150.0, 0.015


def master(session) -> dict:
    """The closed and the open loop of the SSP: {"design", "closed", "open": fmpy's result}."""
    design = lqr_design()
    with tempfile.TemporaryDirectory(prefix="nhfmu_closed_loop_") as tmp:
        column = build_native_fmu(2, tmp)
        controller = build_controller_fmu(design, tmp)
        ssp = build_ssp(column, controller, design.params, Path(tmp) / "closed_loop.ssp", T_ON)
        zero = {f"controller.K[1,{i}]": 0.0 for i in range(1, len(STATES) + 1)}
        return {
            "design": design,
            "closed": simulate_system(ssp, T_CLOSED, H),
            "open": simulate_system(ssp, T_OPEN, H, zero),
        }


def closed_norm(closed) -> np.ndarray:
    """|x| of the closed loop's states."""
    return np.sqrt(sum(closed[f"column.{x}"] ** 2 for x in STATES))


def measure(runs, session) -> dict:
    """The decay against the slowest pole (continuous and as the Jacobi loop samples it), the
    torque, the open-loop cycle."""
    design, closed, opened = runs["design"], runs["closed"], runs["open"]
    norm = closed_norm(closed)
    time = closed["time"] + H  # fmpy's SSP rows hold the values after the step from "time"
    x_open = np.column_stack([opened[f"column.{x}"] for x in STATES])
    return {
        "decay_rate": decay_rate(time, norm, T_CLOSED / 2, T_CLOSED),
        "slowest_pole": float(design.closed_poles.real.max()),
        "slowest_pole_sampled": float(design.sampled_poles(H, delay_steps=1).real.max()),
        "max_abs_torque": float(np.abs(closed["controller.torque[1]"]).max()),
        "norm": (float(norm[0]), float(norm[-1])),
        "cycle": limit_cycle(opened["time"] + H, x_open, t_from=T_OPEN / 2),
    }


def draw(axes, runs, numbers) -> None:
    """theta_1 open and closed, the closed loop's first 20 s, the decay of |x|."""
    design, closed, opened = runs["design"], runs["closed"], runs["open"]
    for result, color, label in (
        (opened, "tab:red", "open loop (K = 0)"),
        (closed, "tab:blue", "closed loop (LQR)"),
    ):
        axes[0].plot(
            result["time"] + H, result["column.theta[1]"], color=color, lw=0.8, label=label
        )
    axes[0].set_xlim(0, 60)
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel(r"$\theta_1$ [rad]")
    axes[0].set_title(
        f"F = 1.5 $F_{{cr}}$ = {design.params.F:.3f} N: open-loop cycle, "
        f"period {numbers['cycle']['period']:.3f} s"
    )
    axes[0].legend(loc="lower right")
    t = closed["time"] + H
    for name, style in (("theta[1]", "-"), ("theta[2]", "--")):
        axes[1].plot(t, closed[f"column.{name}"], style, color="tab:blue", label=name + " [rad]")
    axes[1].plot(
        t, closed["controller.torque[1]"] / 10, color="tab:green", label="torque[1] / 10 [N m]"
    )
    axes[1].set_xlim(0, 20)
    axes[1].set_xlabel("t [s]")
    axes[1].set_title(f"closed loop, h = {H} s (fmpy's SSP master)")
    axes[1].legend()
    norm = closed_norm(closed)
    axes[2].semilogy(t, norm, color="tab:blue", label="|x|, closed loop")
    sigma = numbers["slowest_pole"]
    axes[2].semilogy(
        t,
        norm[-1] * np.exp(sigma * (t - t[-1])),
        "k--",
        lw=0.8,
        label=f"slowest closed-loop pole: exp({sigma:.5f} t)",
    )
    axes[2].set_xlabel("t [s]")
    axes[2].set_title(f"decay rate {numbers['decay_rate']:.5f} 1/s")
    axes[2].legend()


def report(numbers: dict, session=None) -> list[str]:
    cycle = numbers["cycle"]
    return [
        f"closed loop: |x| {numbers['norm'][0]:.3g} -> {numbers['norm'][1]:.3g} in 60 s, decay "
        f"rate {numbers['decay_rate']:.6f} 1/s against the slowest pole "
        f"{numbers['slowest_pole']:.6f} (as the loop samples it: "
        f"{numbers['slowest_pole_sampled']:.6f}); largest torque "
        f"{numbers['max_abs_torque']:.4f} N m",
        f"open loop (K = 0): limit cycle, period {cycle['period']:.4f} s, "
        f"max |theta| {np.round(cycle['max_abs_state_on_cycle'][:2], 4)}",
        *numbers["figures"],
    ]


SCENARIO = Scenario(
    "closed_loop_system",
    __doc__,
    measure,
    report,
    master=master,
    plots=(Plot(FIGURE, draw, {"ncols": 3, "figsize": (15, 4.2)}),),
    options=(Option("--out", {"default": "docs", "help": "where the figure goes (default docs)"}),),
    lists_figures=False,
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = ["SCENARIO", "main", "run"]
