"""The ``nhfmu`` command: analyze a case, build the FMU, export the state space, run the demo."""
from __future__ import annotations

import argparse
import json
import sys

from .model import SingularConstraintError
from .parameters import ParameterError, Parameters, default_parameters
from .stability import EquilibriumError


def _parse_value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parameters_from_args(bars: int, settings: list[str]) -> Parameters:
    """Defaults for ``bars`` bars with ``NAME=VALUE`` overrides (ParameterError on a bad one)."""
    overrides = {}
    for item in settings or []:
        if "=" not in item:
            raise ParameterError(item, None, "NAME=VALUE, e.g. --set ci=0 or --set 'm[1]=2'")
        name, value = item.split("=", 1)
        overrides[name.strip()] = _parse_value(value.strip())
    return default_parameters(bars).replace(overrides)


def _add_case_arguments(parser: argparse.ArgumentParser):
    parser.add_argument("--bars", type=int, default=2, metavar="N", help="number of bars (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter, e.g. --set ci=0 --set 'm[1]=2' --set constraint=violin")


def _cmd_analyze(args) -> int:
    from .analysis import analyze, summary_text

    result = analyze(parameters_from_args(args.bars, args.set))
    print(json.dumps(result, indent=2) if args.json else summary_text(result))
    return 0


def _cmd_build(args) -> int:
    if args.native:
        from .fmu.native_build import build_native_fmu

        print(build_native_fmu(N=args.bars, out=args.out))
        return 0
    from .fmu_build import build_fmu

    print(build_fmu(N=args.bars, out=args.out))
    return 0


def _cmd_statespace(args) -> int:
    from .statespace import export_cli

    print(export_cli(parameters_from_args(args.bars, args.set), args.out))
    return 0


def _cmd_demo(args) -> int:
    from .demo import run_demo

    return run_demo(out=args.out)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nhfmu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    analyze = sub.add_parser("analyze", help="stability summary of a case")
    _add_case_arguments(analyze)
    analyze.add_argument("--json", action="store_true", help="print one JSON object")
    analyze.set_defaults(func=_cmd_analyze)
    build = sub.add_parser("build", help="build fmus/NonholonomicColumn_N{N}.fmu (--native: the C FMU "
                                          "NonholonomicColumnNative_N{N}.fmu)")
    build.add_argument("--bars", type=int, default=2, metavar="N")
    build.add_argument("--out", default="fmus", metavar="DIR")
    build.add_argument("--native", action="store_true",
                       help="build the native FMU (C, co-simulation and model exchange, no Python at run time)")
    build.set_defaults(func=_cmd_build)
    ss = sub.add_parser("statespace", help="export the linearized state space (.npz, .mat, .json)")
    _add_case_arguments(ss)
    ss.add_argument("--out", required=True, metavar="FILE")
    ss.set_defaults(func=_cmd_statespace)
    demo = sub.add_parser("demo", help="build the FMU, co-simulate the headline case, print the summary")
    demo.add_argument("--out", default="cosim/output", metavar="DIR")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ParameterError, EquilibriumError, SingularConstraintError, OSError) as exc:
        print(f"nhfmu: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
