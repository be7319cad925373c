"""The nhfmu command: analyze a case, build the FMU, export the state space, run the demo,
reproduce the paper's figures, find every equilibrium at a block position, animate a motion,
write the LQR controller as an FMU and the closed loop as an SSP."""  # plain: --help prints it

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from . import __version__
from .errors import BuildError, ControlDesignError, NhfmuError, ParameterError
from .physics.parameters import PRESETS, Parameters, default_parameters

#: a multiple of pi as an angle is written: pi, -pi/2, 3pi/4, 0.5*pi/100
_PI = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?$")


def _parse_value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    match = _PI.match(text.lower())
    if match:
        factor = {"": 1.0, "+": 1.0, "-": -1.0}.get(match.group(1))
        factor = float(match.group(1)) if factor is None else factor
        return factor * math.pi / float(match.group(2) or 1.0)
    return text


def _number(text: str) -> float:
    """A number as an option takes it: 1.5, inf, or a multiple of pi."""
    value = _parse_value(text)
    if isinstance(value, str):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")
    return float(value)


def parse_settings(settings: list[str]) -> dict:
    """{name: value} of ``NAME=VALUE`` items (ParameterError on an item without '=')."""
    overrides = {}
    for item in settings or []:
        if "=" not in item:
            raise ParameterError(item, None, "NAME=VALUE, e.g. --set ci=0 or --set 'm[1]=2'")
        name, value = item.split("=", 1)
        if name.strip() == "N":  # the defaults depend on N: --set N=3 would keep those of N = 2
            raise ParameterError("--set N", value.strip(), "set by --bars, e.g. --bars 3")
        overrides[name.strip()] = _parse_value(value.strip())
    return overrides


def case_overrides(bars: int, settings: list[str], preset: str = "paper") -> dict:
    """The overrides of the defaults of ``bars`` bars: the ``preset``'s values (PRESETS: where
    they differ from the defaults), then the ``NAME=VALUE`` items of --set."""
    defaults = default_parameters(bars).flat()
    named = PRESETS[preset](bars).flat()
    overrides = {name: v for name, v in named.items() if name != "N" and v != defaults[name]}
    overrides.update(parse_settings(settings))
    return overrides


def parameters_from_args(bars: int, settings: list[str], preset: str = "paper") -> Parameters:
    """Defaults for ``bars`` bars, the ``preset``, then ``NAME=VALUE`` overrides (ParameterError
    on a bad one)."""
    return default_parameters(bars).replace(case_overrides(bars, settings, preset))


def _add_case_arguments(parser: argparse.ArgumentParser):
    parser.add_argument(
        "--bars", type=int, default=2, metavar="N", help="number of bars (default 2)"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter, e.g. --set ci=0 --set 'm[1]=2' --set constraint=violin",
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="paper",
        help="the parameter set before --set: paper (point masses, the default) or uniform-rod "
        "(each bar a uniform rod: rotary inertia J[i] = m[i] l[i]^2 / 12)",
    )


def _cmd_analyze(args) -> int:
    from .analysis.summary import PROGRESS_N, QUIET_SECONDS, analyze, summary_text

    params = parameters_from_args(args.bars, args.set, args.preset)
    # progress on stderr (never stdout, which --json keeps for the JSON): long chains from the
    # start, others once a search has run a few seconds
    quiet = 0.0 if params.N >= PROGRESS_N else QUIET_SECONDS
    result = analyze(params, progress=True, quiet_seconds=quiet)
    print(json.dumps(result, indent=2) if args.json else summary_text(result))
    return 0


def _cmd_build(args) -> int:
    from .fmu.building.pipeline import check_fmi_version
    from .fmu.building.platforms import HOST, parse_platforms

    check_fmi_version(args.fmi)  # an invalid value is named before a missing --native
    if args.platforms != HOST:
        parse_platforms(args.platforms)
    if args.native:
        from .fmu.native.builder import build_native_fmu

        print(build_native_fmu(args.bars, args.out, fmi=args.fmi, platforms=args.platforms))
        return 0
    if args.fmi != "2" or args.platforms != "host":
        raise BuildError("--fmi and --platforms build the native FMU: add --native")
    from .fmu.python.fmus import build_driven_fmu, build_fmu

    print((build_driven_fmu if args.driven else build_fmu)(N=args.bars, out=args.out))
    return 0


def _cmd_statespace(args) -> int:
    from .linear.files import export_cli

    print(export_cli(parameters_from_args(args.bars, args.set, args.preset), args.out))
    return 0


def _cmd_demo(args) -> int:
    from .scenarios.demo import run_demo

    return run_demo(out=args.out)


def _cmd_figures(args) -> int:
    from .figures.command import figures_command

    return figures_command(args)


def _cmd_equilibria(args) -> int:
    from .figures.command import equilibria_command

    return equilibria_command(args, case_overrides(args.bars, args.set, args.preset))


def _cmd_animate(args) -> int:
    from .figures.command import animate_command

    return animate_command(args, parameters_from_args(args.bars, args.set, args.preset))


def _positive(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "a finite number > 0")


def _design_and_run_cases(args):
    """(the LQR design of the command's options, the case the loop is run at)."""
    import numpy as np

    from .analysis.equilibria import with_load
    from .analysis.stability import flutter_load
    from .linear.control import lqr_design

    overrides = case_overrides(args.bars, args.set, args.preset)
    params = default_parameters(args.bars).replace(overrides)
    load_factor = args.load_factor
    if load_factor is None and not {"F", "Delta"} & set(overrides):
        load_factor = 1.5
    _positive("--load-factor", load_factor)
    _positive("--run-load-factor", args.run_load_factor)
    if args.r is not None and not all(math.isfinite(r) and r > 0 for r in args.r):
        raise ParameterError("--r", args.r, "finite numbers > 0")
    if args.q_diag is not None and not all(math.isfinite(q) and q >= 0 for q in args.q_diag):
        raise ParameterError("--q-diag", args.q_diag, "finite numbers >= 0")
    inputs = args.input or ["torque[1]"]
    design = lqr_design(
        params,
        load_factor=load_factor,
        input=inputs,
        Q=None if args.q_diag is None else np.diag(args.q_diag),
        R=1.0 if args.r is None else np.diag(args.r) if len(args.r) > 1 else args.r[0],
        alpha=args.alpha,
    )
    run = design.params
    if args.run_load_factor is not None:
        run = with_load(design.params, args.run_load_factor * flutter_load(design.params))
    return design, run


def _report(design, run) -> int:
    """Print the design and its verdict at the run case: 0 if it stabilises the column, else 1
    (the files are written all the same)."""
    from .linear.control import design_report

    text, stable = design_report(design, run)
    print(text)
    if not stable:
        print(
            "nhfmu: warning: the closed loop is unstable at the load it is run at",
            file=sys.stderr,
        )
    return 0 if stable else 1


def _cmd_controller(args) -> int:
    from .fmu.native.builder import build_controller_fmu

    design, run = _design_and_run_cases(args)
    status = _report(design, run)
    print(build_controller_fmu(design, args.out, fmi=args.fmi, platforms=args.platforms))
    return status


def _cmd_system(args) -> int:
    import tempfile

    from .fmu.hosting.system import build_container, build_ssp
    from .fmu.native.builder import build_controller_fmu, build_native_fmu
    from .fmu.python.fmus import build_fmu

    _positive("--step", args.step)
    _positive("--stop-time", args.stop_time)
    if not (math.isfinite(args.t_on) and args.t_on >= 0):
        raise ParameterError("--t-on", args.t_on, "a finite number >= 0")
    suffix = ".fmu" if args.container else ".ssp"
    out = args.out or f"closed_loop{suffix}"
    if Path(out).suffix.lower() != suffix:
        raise ParameterError(
            "--out",
            out,
            f"a file name ending in {suffix}"
            + (" (with --container)" if args.container else " (--container: .fmu)"),
        )
    design, run = _design_and_run_cases(args)
    status = _report(design, run)
    with tempfile.TemporaryDirectory(prefix="nhfmu_system_") as tmp:
        build_column = build_fmu if args.pythonfmu else build_native_fmu
        column = build_column(N=design.params.N, out=tmp)
        controller = build_controller_fmu(design, tmp)
        options = dict(t_on=args.t_on, stop_time=args.stop_time)
        if args.container:
            path = build_container(column, controller, run, out, step=args.step, **options)
        else:
            path = build_ssp(column, controller, run, Path(out), step=args.step, **options)
    print(path)
    return status


def _add_control_arguments(parser: argparse.ArgumentParser) -> None:
    _add_case_arguments(parser)
    parser.add_argument(
        "--load-factor",
        type=float,
        default=None,
        metavar="X",
        help="design at X x the flutter load (default 1.5, unless --set gives F)",
    )
    parser.add_argument(
        "--run-load-factor",
        type=float,
        default=None,
        metavar="Y",
        help="the load the column is run at, Y x the flutter load (default: the design's); "
        "the closed-loop poles there are reported",
    )
    parser.add_argument(
        "--input",
        nargs="+",
        metavar="NAME",
        help="the column inputs the controller drives (default torque[1]; also F_in)",
    )
    parser.add_argument(
        "--q-diag",
        nargs="+",
        type=float,
        metavar="W",
        help="the state weights, one per state (default 1 each)",
    )
    parser.add_argument(
        "--r", nargs="+", type=float, metavar="W", help="the input weights (default 1)"
    )
    parser.add_argument(
        "--alpha",
        type=float,
        default=0.0,
        help="design on A + alpha I: every closed-loop pole has Re < -alpha (default 0)",
    )


def _add_control_commands(sub) -> None:
    controller = sub.add_parser(
        "controller",
        help="design the LQR at a load and write it as LqrController_N{N}.fmu (C, no Python)",
    )
    _add_control_arguments(controller)
    controller.add_argument(
        "--out", default="fmus", metavar="DIR", help="default: fmus (created if missing)"
    )
    _add_native_build_arguments(controller)
    controller.set_defaults(func=_cmd_controller)
    system = sub.add_parser(
        "system",
        help="the column + controller closed loop as an SSP archive (--container: one FMU)",
    )
    _add_control_arguments(system)
    system.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="default: closed_loop.ssp (closed_loop.fmu with --container; its folder is "
        "created if missing)",
    )
    system.add_argument(
        "--container", action="store_true", help="one container FMU (fmpy.container_fmu)"
    )
    system.add_argument(
        "--pythonfmu",
        action="store_true",
        help="the pythonfmu column FMU in place of the native one",
    )
    system.add_argument(
        "--t-on",
        type=float,
        default=0.0,
        metavar="T",
        help="the controller acts from T s on (default 0)",
    )
    system.add_argument(
        "--step",
        type=float,
        default=0.01,
        metavar="H",
        help="the communication step [s] of the container, and of OMSimulator's master in the "
        "SSP (default 0.01)",
    )
    system.add_argument(
        "--stop-time",
        type=float,
        default=60.0,
        metavar="T",
        help="the default experiment's stop time [s] (default 60)",
    )
    system.set_defaults(func=_cmd_system)


def _add_paper_commands(sub) -> None:
    figures = sub.add_parser(
        "figures", help="the paper's result figures: PNG + CSV each, a gallery, the numbers"
    )
    figures.add_argument(
        "--out", default="figures", metavar="DIR", help="default: figures (created if missing)"
    )
    figures.add_argument(
        "--only", nargs="+", metavar="NAME", help="figure numbers or names, e.g. --only 7 13"
    )
    figures.add_argument("--quick", action="store_true", help="coarser grids, shorter runs")
    figures.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running dask scheduler tcp://HOST:PORT (default: a LocalCluster on this "
        "machine's cores; 'serial': in this process)",
    )
    figures.add_argument(
        "--fmu-dir",
        default=None,
        metavar="DIR",
        help="where the FMUs are (default: fmus; the folder and the FMUs are made if missing)",
    )
    figures.set_defaults(func=_cmd_figures)
    eq = sub.add_parser(
        "equilibria", help="every equilibrium with the block at X, with its stability"
    )
    _add_case_arguments(eq)
    eq.add_argument(
        "--X", type=float, default=0.0, metavar="VALUE", help="block position [m] (default 0)"
    )
    eq.add_argument(
        "--max-reaction",
        type=_number,
        default=None,
        metavar="P",
        help="search every equilibrium with reaction |p| <= P [N] (skate default: those with "
        "|p| <= twice the load on the block, and those with every hinge within half a turn; the "
        "skate's equilibria are infinitely many, ever more wound)",
    )
    eq.add_argument(
        "--max-hinge-rotation",
        type=_number,
        default=None,
        metavar="RAD",
        help="... and every hinge rotation |theta_i - theta_i-1| <= RAD, e.g. pi (Fig. 7)",
    )
    eq.add_argument(
        "--json", action="store_true", help="print a JSON object: the range searched, the list"
    )
    eq.set_defaults(
        func=_cmd_equilibria,
        options={
            "X": "--X",
            "max_reaction": "--max-reaction",
            "max_hinge_rotation": "--max-hinge-rotation",
        },
    )
    anim = sub.add_parser("animate", help="a GIF of the column's motion")
    _add_case_arguments(anim)
    anim.add_argument(
        "--out",
        default="column.gif",
        metavar="FILE",
        help="default: column.gif (its folder is created if missing)",
    )
    anim.add_argument(
        "--duration", type=float, default=120.0, help="simulated seconds (default 120)"
    )
    anim.add_argument(
        "--step", type=float, default=0.5, help="simulated seconds per frame (default 0.5)"
    )
    anim.add_argument(
        "--fps", type=int, default=20, help="frames per second of the GIF (default 20)"
    )
    anim.set_defaults(
        func=_cmd_animate,
        options={"duration": "--duration", "frame_step": "--step", "fps": "--fps", "out": "--out"},
    )


def _add_native_build_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fmi",
        default="2",
        metavar="VERSION",
        help="2 (default: FMI 2.0, NAME.fmu) or 3 (FMI 3.0, NAME_fmi3.fmu)",
    )
    parser.add_argument(
        "--platforms",
        default="host",
        metavar="LIST",
        help="host (default), all, or a comma-separated list of x86_64-linux, aarch64-linux, "
        "x86_64-windows, x86_64-darwin, aarch64-darwin (any but the host's: "
        'pip install "nhfmu[cross]")',
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``nhfmu`` command and its subcommands."""
    parser = argparse.ArgumentParser(prog="nhfmu", description=__doc__)
    parser.add_argument("--version", action="version", version=f"nhfmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    analyze = sub.add_parser("analyze", help="stability summary of a case")
    _add_case_arguments(analyze)
    analyze.add_argument("--json", action="store_true", help="print one JSON object")
    analyze.set_defaults(func=_cmd_analyze)
    build = sub.add_parser(
        "build",
        help="build fmus/NonholonomicColumn_N{N}.fmu (--native: NonholonomicColumnNative_N{N}.fmu, "
        "--driven: NonholonomicDriven_N{N}.fmu)",
    )
    build.add_argument(
        "--bars", type=int, default=2, metavar="N", help="number of bars (default 2)"
    )
    build.add_argument(
        "--out", default="fmus", metavar="DIR", help="default: fmus (created if missing)"
    )
    kind = build.add_mutually_exclusive_group()
    kind.add_argument(
        "--native",
        action="store_true",
        help="the native FMU (C: co-simulation and model exchange, no Python at run time)",
    )
    kind.add_argument(
        "--driven",
        action="store_true",
        help="the driven column of Sec. 7 (pythonfmu: bar rotations imposed, X and the reaction "
        "out)",
    )
    _add_native_build_arguments(build)
    build.set_defaults(func=_cmd_build)
    ss = sub.add_parser("statespace", help="export the linearized state space (.npz, .mat, .json)")
    _add_case_arguments(ss)
    ss.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="the file; its suffix picks the format (its folder is created if missing)",
    )
    ss.set_defaults(func=_cmd_statespace)
    demo = sub.add_parser(
        "demo", help="build the FMU, co-simulate the headline case, print the summary"
    )
    demo.add_argument(
        "--out",
        default="cosim/output",
        metavar="DIR",
        help="default: cosim/output (created if missing)",
    )
    demo.set_defaults(func=_cmd_demo)
    _add_paper_commands(sub)
    _add_control_commands(sub)
    return parser


def main(argv=None) -> int:
    """Run the ``nhfmu`` command with ``argv`` (default: sys.argv); returns the exit status, 2 with
    one line on stderr for a refusal (any NhfmuError) or a file error."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (NhfmuError, OSError) as exc:
        print(f"nhfmu: error: {_message(exc, args)}", file=sys.stderr)
        return 2


#: the options every command that takes them names in its refusals, by the library's names
_OPTIONS = {"N": "--bars"}
#: a control design's refusals by their first words (nhfmu.linear.control.lqr_design)
_DESIGN_OPTIONS = {"Q ": "--q-diag", "R ": "--r", "alpha ": "--alpha", "input": "--input"}
#: the path options a file error may concern, by their argparse names
_PATH_OPTIONS = {"out": "--out", "fmu_dir": "--fmu-dir"}


def _message(exc: Exception, args) -> str:
    """The one line of a refusal, naming the option the user typed in place of the library's
    name for it (``frame_step`` is ``--step``), and the path option a file error concerns."""
    if isinstance(exc, ParameterError):
        option = {**_OPTIONS, **getattr(args, "options", {})}.get(exc.name)
        if option is not None:
            return str(ParameterError(option, exc.value, exc.allowed))
    if isinstance(exc, ControlDesignError):
        text = str(exc)
        option = next((o for start, o in _DESIGN_OPTIONS.items() if text.startswith(start)), None)
        return f"{option}: {text}" if option else text
    return f"{exc}{_path_hint(exc, args)}"


def _path_hint(exc: Exception, args) -> str:
    """Names the path option where a file error concerns the path it gave or one below it
    (e.g. a folder below a file)."""
    if not (isinstance(exc, OSError) and exc.filename):
        return ""
    failed = Path(exc.filename).resolve()
    for name, option in _PATH_OPTIONS.items():
        given = getattr(args, name, None)
        if given and (
            failed.is_relative_to(Path(given).resolve())
            or Path(given).resolve().is_relative_to(failed)
        ):
            return f" ({option} {given})"
    return ""


__all__ = ["build_parser", "case_overrides", "main", "parameters_from_args", "parse_settings"]


if __name__ == "__main__":
    sys.exit(main())
