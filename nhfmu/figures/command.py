"""The command-line glue of ``nhfmu figures``, ``nhfmu equilibria`` and ``nhfmu animate``."""

from __future__ import annotations

import json
import time
from pathlib import Path

from .._text import counted
from ..analysis.sweep import is_address
from ..errors import ParameterError


def figures_command(args) -> int:
    """``nhfmu figures``: make them, print their numbers."""
    from .gallery import numbers_text, run_figures

    scheduler = args.scheduler
    if scheduler is not None and scheduler != "serial" and not is_address(scheduler):
        raise ParameterError(
            "--scheduler", scheduler, "a scheduler address tcp://HOST:PORT, or serial"
        )
    start = time.perf_counter()
    rendered = run_figures(args.out, args.only, args.quick, scheduler, args.fmu_dir)
    for figure in rendered:
        print(numbers_text(figure), end="\n\n")
    print(f"gallery: {Path(args.out) / 'gallery.md'} ({time.perf_counter() - start:.0f} s)")
    return 0


def equilibria_command(args, overrides: dict) -> int:
    """``overrides`` are the --set values; beta0 among them goes to the static problem, which
    admits +-pi/2."""
    from ..analysis.equilibrium_set import equilibria, search_range
    from ..physics.parameters import default_parameters

    beta0 = overrides.pop("beta0", None)
    params = default_parameters(args.bars).replace(overrides)
    bounds = {}
    for option, name in (
        ("--max-reaction", "max_reaction"),
        ("--max-hinge-rotation", "max_hinge_rotation"),
    ):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise ParameterError(option, value, "a number > 0 (inf: no bound)")
        bounds[name] = value
    found = equilibria(params, X=args.X, beta0=beta0, **bounds)
    searched = search_range(params, args.X, beta0, **bounds)
    if args.json:
        result = {"searched": searched.as_dict(), "equilibria": [e.as_dict() for e in found]}
        print(json.dumps(result, indent=2))
        return 0
    b0 = params.beta0 if beta0 is None else float(beta0)
    load = f"F = {params.F:g}" if params.loading == "dead" else f"Delta = {params.Delta:g}"
    print(
        f"{counted(len(found), 'equilibrium', 'equilibria')} at X = {args.X:g} "
        f"({params.constraint}, {params.loading} loading, {load}, beta0 = {b0:.6g}); "
        f"searched: {searched.describe()}"
    )
    if not searched.unique:
        print(
            "  (the skate's equilibria are infinitely many, ever more wound: widen the range "
            "with --max-reaction or --max-hinge-rotation)"
        )
    for k, e in enumerate(found, 1):
        state = {True: "stable", False: "unstable", None: "stability undefined (a_X = 0)"}
        growth = (
            "" if e.eigenvalues is None else f", max Re(lambda) = {e.eigenvalues.real.max():.4g}"
        )
        theta = ", ".join(f"{v:.6f}" for v in e.theta)
        print(f"  #{k}: theta = [{theta}], reaction p = {e.p:.6g}: {state[e.stable]}{growth}")
    return 0


def animate_command(args, params) -> int:
    """``nhfmu animate``: write the GIF, print its path."""
    from .evolution import animate

    print(
        animate(
            params,
            args.out,
            duration=args.duration,
            frame_step=args.step,
            fps=args.fps,
            progress=True,
        )
    )
    return 0


__all__ = ["animate_command", "equilibria_command", "figures_command"]
