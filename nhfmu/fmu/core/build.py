"""The column's C core and its build: the physics over doubles and over dual numbers
(``column_physics.c``, ``column_eval.inc``), the DOP853 stepper (``dop853.c``), the core API with no
FMI in it (``column_core.c``), the variable table and its checks (``variables.c``) and the message
formatting (``pyformat.c``), with the files generated for N bars: ``model_config.h`` and
``model_variables.c`` from the FMU's variable list (``nhfmu.fmu.variables.native_variables``, itself
from ``PARAMETER_SPECS``), and ``dop853_coefficients.h`` from scipy's DOP853 tableau.

Both FMUs step this core: the native FMU compiles it with the FMI plumbing (``nhfmu.fmu.native``),
the pythonfmu FMU loads ``build_core_library``'s shared library through ctypes
(``nhfmu.fmu.stepping.compiled_stepper``), and the tests check every function of that library
against ``nhfmu.physics.model.Column``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from pathlib import Path

from ...errors import ParameterError
from ...physics.parameters import PARAMETER_SPECS, SPECS, TUNABLE, default_parameters
from ..variables import OUTPUTS, FmuVariable, native_variables, state_names
from .integrator import ATOL_RATIO, MAX_STEPS, dop853_coefficients_header

CORE_DIR = Path(__file__).resolve().parent
#: the model name of the column compiled from this core (the native FMU's)
MODEL_NAME = "NonholonomicColumnNative"
#: the C files of the core library (physics, integrator, core)
CORE_SOURCES = (
    "pyformat.c",
    "variables.c",
    "dop853.c",
    "column_physics.c",
    "column_eval_real.c",
    "column_eval_dual.c",
    "column_core.c",
    "eigen.c",
    "column_stability.c",
    "model_variables.c",
)
#: -ffp-contract=off: no a*b+c fused into one rounding (clang fuses by default where the target
#: has FMA, aarch64 among them): the same sums on every platform, bit for bit
CFLAGS = (
    "-std=c99",
    "-O2",
    "-ffp-contract=off",
    "-fPIC",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-pedantic",
)
#: the environment variable that makes every build with the host's compiler (the native FMUs, the
#: controller, the compiled core, the pythonfmu FMU's binary) an AddressSanitizer and
#: UndefinedBehaviorSanitizer build (docs/reliability.md)
SANITIZE_VARIABLE = "NHFMU_SANITIZE"
#: UBSan aborts at its first report (-fno-sanitize-recover) as ASan does; -g for the reports' lines,
#: -O1 (after CFLAGS' -O2) as ASan's documentation advises: the builds compile several times faster
SANITIZE_FLAGS = (
    "-fsanitize=address,undefined",
    "-fno-omit-frame-pointer",
    "-fno-sanitize-recover=all",
    "-g",
    "-O1",
)


def sanitizing() -> bool:
    """Whether NHFMU_SANITIZE asks for sanitizer builds (set, and neither empty nor 0)."""
    return os.environ.get(SANITIZE_VARIABLE, "") not in ("", "0")


def sanitize_flags() -> tuple[str, ...]:
    """The sanitizer flags of a build with the host's compiler: SANITIZE_FLAGS or none."""
    return SANITIZE_FLAGS if sanitizing() else ()


#: the environment variable whose flags every build with the host's compiler appends last (after
#: CFLAGS and the sanitizers': they win), e.g. "-mfma -ffp-contract=fast" for CI's second
#: floating-point path (docs/reliability.md); a cross-compiler's builds never take them
EXTRA_CFLAGS_VARIABLE = "NHFMU_EXTRA_CFLAGS"


def extra_cflags() -> tuple[str, ...]:
    """The flags NHFMU_EXTRA_CFLAGS holds (split as a shell would), or none."""
    return tuple(shlex.split(os.environ.get(EXTRA_CFLAGS_VARIABLE, "")))


def host_flags() -> tuple[str, ...]:
    """What a build with the host's compiler adds after its own flags: ``sanitize_flags()``, then
    ``extra_cflags()``."""
    return sanitize_flags() + extra_cflags()


def identifier(N: int) -> str:
    """The model identifier of the column of N bars compiled from the core."""
    return f"{MODEL_NAME}_N{N}"


def _singular_mass_message() -> str:
    """The refusal of Column's mass check, taken from Column itself."""
    from ...physics.model import Column

    try:
        Column(default_parameters(1, m=[0.0], ML=0.0, IrL=0.0))
    except ParameterError as exc:
        return str(exc)
    raise AssertionError("a massless column passed Column's mass check")


def c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(x: float) -> str:
    return repr(float(x))


def _macro_name(name: str) -> str:
    return name.replace("(", "_").replace(")", "").replace("[", "_").replace("]", "")


def _first_indices(variables) -> dict[str, int]:
    """value reference of each base name (of index 1 for a per-bar variable)"""
    first: dict[str, int] = {}
    for vr, v in enumerate(variables):
        first.setdefault(v.base or v.name, vr)
    return first


def model_config_header(N: int, guid: str) -> str:
    variables = native_variables(N)
    index = {v.name: vr for vr, v in enumerate(variables)}
    physical = [s for s in PARAMETER_SPECS if s.name != "N"]
    n_physical = sum(N if s.per_bar else 1 for s in physical)
    assert all(variables[vr].spec is SPECS.get(variables[vr].base) for vr in range(n_physical))
    column_outputs = {base for base, _, _, _ in OUTPUTS}
    outputs = [
        vr for vr, v in enumerate(variables) if v.causality == "output" and v.base in column_outputs
    ]
    derivatives = [index[f"der({s})"] for s in state_names(N)]
    assert outputs == list(
        range(outputs[0], outputs[0] + len(outputs))
    )  # contiguous, in OUTPUTS order
    assert derivatives == list(range(derivatives[0], derivatives[0] + len(derivatives)))
    lines = [
        f"/* Generated by nhfmu.fmu.core.build for N = {N} from",
        " * nhfmu.fmu.variables.fmu_variables and nhfmu.physics.parameters.PARAMETER_SPECS:",
        " * do not edit. */",
        "#ifndef NH_MODEL_CONFIG_H",
        "#define NH_MODEL_CONFIG_H",
        "",
        f"#define MODEL_IDENTIFIER {identifier(N)}",
        f"#define MODEL_IDENTIFIER_STRING {c_string(identifier(N))}",
        f"#define MODEL_GUID {c_string(guid)}",
        f"#define NH_N {N}",
        f"#define NUMBER_OF_VARIABLES {len(variables)}",
        f"#define NUMBER_OF_STATES {len(state_names(N))}",
        "/* the physical parameters (Parameters.flat() without N) are value references",
        f" * 0 .. {n_physical - 1} */",
        f"#define NH_PARAMETERS {n_physical}",
        f"#define NH_FIRST_OUTPUT {outputs[0]}",
        f"#define NH_OUTPUTS {len(outputs)}",
        f"#define NH_FIRST_DERIVATIVE {derivatives[0]}",
        f"#define NH_ATOL_RATIO {_c_double(ATOL_RATIO)}",
        f"#define NH_MAX_STEPS {MAX_STEPS}UL",
        f"#define MODEL_TUNABLE_NAMES {c_string(', '.join(TUNABLE))}",
        "#define NH_TUNABLE_NAMES MODEL_TUNABLE_NAMES",
        f"#define NH_SINGULAR_MASS_MESSAGE {c_string(_singular_mass_message())}",
        "",
        "/* the codes of the choice parameters */",
    ]
    for spec in physical:
        for code, choice in enumerate(spec.choices, start=1):
            lines.append(f"#define {spec.name.upper()}_{choice.upper()} {code}")
    lines += ["", "/* value references; a per-bar variable's is that of bar 1 (bar i: + i - 1) */"]
    lines += [
        f"#define VR_{_macro_name(base)} {vr}" for base, vr in _first_indices(variables).items()
    ]
    lines += ["", "/* positions in the output vector (the output variables' order) */"]
    position = 0
    for base, _, _, per_bar in OUTPUTS:
        lines.append(f"#define OUT_{base} {position}")
        position += N if per_bar else 1
    lines += [
        "",
        "/* the continuous states (z = [theta, X, omega, E_diss, W_in]) and their derivatives */",
        f"#define NH_STATE_VRS {{{', '.join(str(index[s]) for s in state_names(N))}}}",
        f"#define NH_DERIVATIVE_VRS {{{', '.join(map(str, derivatives))}}}",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


_CAUSALITY = {
    "parameter": "CAUSALITY_PARAMETER",
    "input": "CAUSALITY_INPUT",
    "output": "CAUSALITY_OUTPUT",
    "local": "CAUSALITY_LOCAL",
}
_VARIABILITY = {
    "constant": "VARIABILITY_CONSTANT",
    "fixed": "VARIABILITY_FIXED",
    "tunable": "VARIABILITY_TUNABLE",
    "continuous": "VARIABILITY_CONTINUOUS",
    "discrete": "VARIABILITY_DISCRETE",
}


_C_TYPES = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "Boolean": "TYPE_BOOLEAN"}


def _c_bool(flag: bool) -> str:
    return "true" if flag else "false"


def _table_row(v: FmuVariable) -> str:
    spec = v.spec
    check, has_min, has_max, min_open, max_open, lo, hi, allowed = (
        "CHECK_NONE",
        0,
        0,
        0,
        0,
        0.0,
        0.0,
        "",
    )
    if v.causality == "input":
        check, allowed = "CHECK_FINITE", "a finite number"
    elif spec is not None and spec.kind == "choice":
        check, has_min, has_max, lo, hi, allowed = (
            "CHECK_CHOICE",
            1,
            1,
            1.0,
            float(len(spec.choices)),
            spec.allowed,
        )
    elif spec is not None:
        check, allowed = "CHECK_REAL", spec.allowed
        has_min, has_max = spec.minimum is not None, spec.maximum is not None
        min_open, max_open = spec.min_open, spec.max_open
        lo = 0.0 if spec.minimum is None else float(spec.minimum)
        hi = 0.0 if spec.maximum is None else float(spec.maximum)
    start = 0.0 if v.start is None else float(v.start)
    return (
        f"    {{{c_string(v.name)}, {_C_TYPES[v.type]}, "
        f"{_CAUSALITY[v.causality]}, {_VARIABILITY[v.variability]}, {_c_double(start)}, {check}, "
        f"{_c_bool(has_min)}, {_c_bool(has_max)}, {_c_bool(min_open)}, {_c_bool(max_open)}, "
        f"{_c_double(lo)}, {_c_double(hi)}, {c_string(allowed)}}},"
    )


def model_variables_source(N: int) -> str:
    return variable_table_source(native_variables(N), f"nhfmu.fmu.native.build for N = {N}")


def variable_table_source(variables, generator: str) -> str:
    """``model_variables.c`` of a native FMU: the plumbing's table of ``variables`` (FmuVariable,
    in value-reference order; ``generator`` names who wrote it)."""
    rows = [_table_row(v) for v in variables]
    return "\n".join(
        [
            f"/* Generated by {generator}: every variable of the FMU in",
            " * value-reference order, with the start value and the range of its ParameterSpec",
            " * (bounds as the parameter has them, open or closed; the modelDescription declares",
            " * the nearest floats inside): do not edit. */",
            "#include <stdbool.h>",
            "",
            '#include "model_config.h"',
            '#include "variables.h"',
            "",
            "const VariableInfo model_variables[NUMBER_OF_VARIABLES] = {",
            *rows,
            "};",
            "",
        ]
    )


def core_files() -> list[Path]:
    """The core's C files (sources and headers) in the package."""
    return sorted(p for p in CORE_DIR.iterdir() if p.suffix in (".c", ".h", ".inc"))


def generated_sources(N: int, guid: str) -> dict[str, str]:
    return {
        "model_config.h": model_config_header(N, guid),
        "model_variables.c": model_variables_source(N),
        "dop853_coefficients.h": dop853_coefficients_header(),
    }


def write_core_sources(N: int, folder: Path, guid: str = "") -> None:
    """The core's C files and its generated files for N bars into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for path in core_files():
        shutil.copy2(path, folder / path.name)
    for name, text in generated_sources(N, guid).items():
        (folder / name).write_text(text)


def compiler() -> str:
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise OSError("the native FMU needs a C compiler (gcc or cc on the PATH)")
    return gcc


def compile_library(
    sources_dir: Path,
    units,
    target: Path,
    extra_flags=(),
    command=None,
    link_flags=("-Wl,--no-undefined",),
    env=None,
) -> Path:
    """Compile ``units`` of ``sources_dir`` into the shared library ``target`` (warnings are errors:
    the sources compile clean with -Wall -Wextra -pedantic). ``command``: the compiler's command
    line (default the system's ``compiler()``; a cross-compiler's: nhfmu.fmu.native.platforms),
    ``link_flags`` the target's, ``env`` the compiler's environment. The host's compiler builds
    with the sanitizers when NHFMU_SANITIZE is set and appends NHFMU_EXTRA_CFLAGS last
    (``host_flags``); a cross-compiler never."""
    cmd = [
        *(command or [compiler()]),
        *CFLAGS,
        "-Werror",
        "-shared",
        *extra_flags,
        f"-I{sources_dir}",
        *(str(sources_dir / unit) for unit in units),
        *(() if command else host_flags()),
        "-o",
        str(target),
        *link_flags,
        "-lm",
    ]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if result.returncode != 0:
        raise OSError(f"compiling {target.name} failed:\n{' '.join(cmd)}\n{result.stderr}")
    return target


def build_core_library(N: int, out: str | Path) -> Path:
    """``{out}/libnhfmu_core_N{N}.so``: the physics and the core with their symbols exported."""
    N = SPECS["N"].check(N)
    out = Path(out)
    sources = out / f"core_sources_N{N}"
    write_core_sources(N, sources)
    return compile_library(
        sources, CORE_SOURCES, out / f"libnhfmu_core_N{N}.so", ["-DNH_EXPORT_CORE"]
    )


# --- the modelDescription -------------------------------------------------------------------------


__all__ = [
    "CFLAGS",
    "CORE_DIR",
    "CORE_SOURCES",
    "EXTRA_CFLAGS_VARIABLE",
    "SANITIZE_FLAGS",
    "SANITIZE_VARIABLE",
    "build_core_library",
    "c_string",
    "compile_library",
    "compiler",
    "core_files",
    "extra_cflags",
    "generated_sources",
    "host_flags",
    "identifier",
    "variable_table_source",
    "sanitize_flags",
    "sanitizing",
    "write_core_sources",
]
