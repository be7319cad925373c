"""What the scenarios measure on a run: crossings, Poincare sections and return maps, cycle
amplitudes, mean block velocities, the energy ledger."""

from __future__ import annotations

import numpy as np

#: the terms of the energy ledger, as the FMUs name them
LEDGER = ["E_kin", "E_pot", "E_diss", "W_in"]


def upward_crossings(t, x, level: float = 0.0) -> np.ndarray:
    """Times where x crosses ``level`` upwards (linear interpolation)."""
    x = np.asarray(x) - level
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def section_points(t, states: np.ndarray, trigger) -> tuple[np.ndarray, np.ndarray]:
    """Poincare section {trigger = 0, upwards}: crossing times and the states there (rows)."""
    trigger = np.asarray(trigger)
    i = np.nonzero((trigger[:-1] < 0) & (trigger[1:] >= 0))[0]
    w = -trigger[i] / (trigger[i + 1] - trigger[i])
    times = t[i] + w * (t[i + 1] - t[i])
    pts = states[i] + w[:, None] * (states[i + 1] - states[i])
    return times, pts


def return_map(t, states: np.ndarray, trigger, last: int = 5) -> dict:
    """Periodicity of the orbit from its Poincare section: residual = max over the last ``last``
    returns of |P_{k+1} - P_k| / (the size of the orbit); the periods between returns."""
    times, pts = section_points(t, states, trigger)
    if len(times) < last + 1:
        return {"residual": np.inf, "periods": np.diff(times), "points": pts, "times": times}
    size = np.max(np.ptp(states[len(states) // 2 :], axis=0))
    steps = np.abs(np.diff(pts[-(last + 1) :], axis=0)).max(axis=1)
    return {
        "residual": float(steps.max() / size),
        "periods": np.diff(times),
        "points": pts,
        "times": times,
        "period": float(np.mean(np.diff(times[-(last + 1) :]))),
    }


def mean_velocities(t, X, times) -> np.ndarray:
    """Mean block velocity over each interval between successive section times."""
    Xs = np.interp(times, t, X)
    return np.diff(Xs) / np.diff(times)


def velocity_figures(v) -> dict:
    """The mean of per-period mean velocities ``v`` and their spread relative to it."""
    return {
        "mean_velocity": float(np.mean(v)),
        "mean_velocity_spread": float(np.ptp(v) / abs(np.mean(v))),
    }


def cycle_amplitudes(t, x, trigger) -> tuple[np.ndarray, np.ndarray]:
    """Half the peak-to-peak of x over each cycle between upward crossings of ``trigger``:
    (mid times, amplitudes)."""
    times = upward_crossings(t, trigger)
    mids, amps = [], []
    for a, b in zip(times[:-1], times[1:], strict=False):
        m = (t >= a) & (t <= b)
        if m.sum() > 3:
            mids.append(0.5 * (a + b))
            amps.append(0.5 * np.ptp(x[m]))
    return np.array(mids), np.array(amps)


def ledger(res: dict, extra_work=None) -> dict:
    """The energy ledger E_kin + E_pot + E_diss - W_in (- extra work) = const: its drift relative to
    the largest term."""
    balance = res["E_kin"] + res["E_pot"] + res["E_diss"] - res["W_in"]
    if extra_work is not None:
        balance = balance - extra_work
    scale = max(np.max(np.abs(res[k])) for k in LEDGER)
    drift = balance - balance[0]
    return {
        "balance": balance,
        "drift": drift,
        "closure": float(np.max(np.abs(drift)) / scale),
        "scale": scale,
    }


__all__ = [
    "LEDGER",
    "cycle_amplitudes",
    "ledger",
    "mean_velocities",
    "return_map",
    "section_points",
    "upward_crossings",
    "velocity_figures",
]
