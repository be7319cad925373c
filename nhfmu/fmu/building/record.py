"""What the build pipeline knows of an FMU: the model record (what the FMU is, the same for
every build of it) and the build context (what one build is: computed once from the record, N,
the FMI version and the platforms, then handed to every step)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..variables import FmuVariable

#: (start time, stop time, step size) of a DefaultExperiment, in seconds
Experiment = tuple[float, float, float]


@dataclass(frozen=True)
class ModelRecord:
    """One FMU of the project. Its model identifier is ``{name}_N{N}``. A native FMU names its C
    model file (``model_file``), a pythonfmu FMU its slave script (``slave_script``)."""

    name: str
    #: the modelDescription's description
    description: str
    #: the FMU's variables for N bars, in value-reference order
    variables: Callable[[int], list[FmuVariable]]
    #: (context, how it is built, what it needs at run time) -> its documentation page's bytes
    page: Callable[[BuildContext, Sequence[str], str], bytes]
    #: the command that builds it, {N} for the number of bars
    command: str
    #: (start, stop, step) of its DefaultExperiment (None: it declares none)
    default_experiment: Experiment | None = None
    #: output base name -> the input base names it depends on within a communication point
    #: (direct feedthrough); an output not named depends on none
    output_dependencies: Mapping[str, tuple[str, ...]] | None = None
    #: what the modelDescription names as its generationTool
    generation_tool: str = ""
    # --- a native FMU ---------------------------------------------------------------------------
    #: the C model file over the FMI plumbing (``nhfmu/fmu/native/model.h``)
    model_file: Path | None = None
    #: the C files it compiles beside the plumbing (sources and headers) and, of them, the
    #: compilation units in the compiler's order
    c_files: Sequence[Path] = ()
    c_units: Sequence[str] = ()
    #: (N, its variables, GUID) -> {file name: text} of the C files generated for it
    generated: Callable[[int, list[FmuVariable], str], dict[str, str]] | None = None
    #: its FMI 2.0 interfaces, in the modelDescription's order
    interfaces: tuple[str, ...] = ("CoSimulation",)
    #: N -> what each state derivative and output depends on among the states and inputs
    #: (Model Exchange's ModelStructure), None for a co-simulation FMU
    dependencies: Callable[[int], dict[str, list[str]]] | None = None
    #: the dependenciesKind of every output's dependencies (None: not declared)
    dependencies_kind: str | None = None
    #: N -> what each InitialUnknown depends on in Initialization Mode
    initial_dependencies: Callable[[int], dict[str, list[str]]] = field(default=lambda N: {})
    #: the local variables that are Model Exchange's event indicators, in the order the model's
    #: ``model_event_indicators`` writes them (FMI 2.0 counts them, FMI 3.0 names them)
    event_indicators: tuple[str, ...] = ()
    # --- a pythonfmu FMU ------------------------------------------------------------------------
    #: the slave script (package data of ``nhfmu/fmu/python/resources/``)
    slave_script: Path | None = None
    #: its slave steps the column's C core compiled into its resources when the build can
    steps_compiled_core: bool = False

    @property
    def native(self) -> bool:
        return self.model_file is not None

    def identifier(self, N: int) -> str:
        return f"{self.name}_N{N}"


@dataclass(frozen=True)
class BuildContext:
    """One build of a record: computed once (``nhfmu.fmu.building.pipeline.build_context``)."""

    N: int
    fmi: int
    model_id: str
    description: str
    variables: list[FmuVariable]
    #: the GUID (FMI 3.0: the instantiationToken); a pythonfmu FMU's comes with its archive
    guid: str
    #: where the archive goes
    target: Path
    #: the ``--platforms`` of a native build and the host's compiler ("system" or "zig")
    platforms: str = "host"
    host_compiler: str = "system"
    #: a pythonfmu build compiles the column's core into its resources
    compiled_core: bool = False

    @property
    def fmi_version(self) -> str:
        return f"{self.fmi}.0"


def page_of(draw: Callable[..., bytes], **words) -> Callable[..., bytes]:
    """A record's ``page`` from a page of ``nhfmu.fmu.documentation`` that takes (N, variables,
    description, model identifier, FMI version, build words, run-time words) and ``words``."""

    def page(context: BuildContext, build: Sequence[str], runtime: str) -> bytes:
        return draw(
            context.N,
            context.variables,
            context.description,
            context.model_id,
            context.fmi_version,
            build,
            runtime,
            **words,
        )

    return page


__all__ = ["BuildContext", "Experiment", "ModelRecord", "page_of"]
