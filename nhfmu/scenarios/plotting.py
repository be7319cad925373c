"""The one way nhfmu draws: a figure (off-screen, constrained layout), its saving (one dpi), the
scenarios' colours, axis decoration and the energy-ledger panel. ``nhfmu.figures`` draws with
these too."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .measurements import ledger
from .scenario import Plot

#: the scenarios' colours of the constraints and columns
COLORS = {
    "skate": "tab:blue",
    "violin": "tab:red",
    "free": "k",
    "driven": "tab:orange",
    "other": "tab:green",
}
#: the resolution of every PNG nhfmu writes
DPI = 100


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure(nrows=1, ncols=1, **kw):
    """(fig, axes) of a grid of subplots (off-screen, constrained layout)."""
    return _pyplot().subplots(nrows, ncols, **{"layout": "constrained", **kw})


def blank(**kw):
    """An empty figure (off-screen, constrained layout), to lay out with gridspecs or
    subfigures."""
    return _pyplot().figure(**{"layout": "constrained", **kw})


def close(fig) -> None:
    """Release a figure without writing it."""
    _pyplot().close(fig)


def save(fig, path: Path) -> Path:
    """Write a figure (tight bounding box, ``DPI``) and release it."""
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    close(fig)
    return path


def decorate(ax, xlabel=None, ylabel=None, title=None, legend=None):
    """Axis labels, title and a legend (``legend``: the keyword arguments of ``ax.legend``; None: no
    legend)."""
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    if legend is not None:
        ax.legend(**legend)


def twin_legend(ax, twin, **kw):
    """One legend on ``ax`` for the lines of ``ax`` and of its twin axis."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, **kw)


def plot_ledger(ax, t, res: dict, title: str, extra_work=None, extra_label: str | None = None):
    """The energy ledger on one axis: E_kin, E_pot, E_diss, W_in (and ``extra_work``) on a
    symmetric log scale, linear below the decade under a tenth of the smallest term that is not
    zero throughout,
    so that a small term (E_kin beside a growing E_diss) is not drawn flat on zero; the balance's
    drift on a second axis of its own scale."""
    led = ledger(res, extra_work)
    terms = [
        (res["E_kin"], "kinetic $E_{kin}$"),
        (res["E_pot"], "potential $E_{pot}$ (springs + load)"),
        (res["E_diss"], "dissipated $E_{diss}$"),
        (res["W_in"], "input work $W_{in}$"),
    ]
    if extra_work is not None:
        terms.append((extra_work, extra_label or "extra work"))
    sizes = [float(np.max(np.abs(v))) for v, _ in terms]
    for (values, label), size in zip(terms, sizes, strict=True):
        ax.plot(t, values, label=label if size > 0 else f"{label} = 0 throughout", lw=1)
    smallest = max(min((s for s in sizes if s > 0), default=1.0), 1e-12 * max(sizes))
    ax.set_yscale("symlog", linthresh=10.0 ** np.floor(np.log10(0.1 * smallest)))
    twin = ax.twinx()
    twin.plot(
        t,
        led["drift"],
        color="0.6",
        lw=0.5,
        label=f"balance drift, right (max {led['closure']:.1e} of the largest term)",
    )
    ax.set_zorder(twin.get_zorder() + 1)  # the energies over the drift
    ax.patch.set_visible(False)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("energy [J] (symmetric log scale)")
    twin.set_ylabel("balance drift [J]")
    ax.set_title(title)
    twin_legend(ax, twin, fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return led


def ledger_plot(file: str, panels, figsize) -> Plot:
    """A figure of a row of energy ledgers, one per panel (t, res, title) of ``panels(summary)``
    (``figsize``: a size or a function of the summary)."""

    def draw(axes, runs, summary):
        for ax, (t, res, title) in zip(axes.flat, panels(summary), strict=False):
            plot_ledger(ax, t, res, title)

    def layout(data):
        size = figsize(data) if callable(figsize) else figsize
        return {"ncols": len(panels(data)), "figsize": size, "squeeze": False}

    return Plot(file, draw, layout)


__all__ = [
    "COLORS",
    "DPI",
    "blank",
    "close",
    "decorate",
    "figure",
    "ledger_plot",
    "plot_ledger",
    "save",
    "twin_legend",
]
