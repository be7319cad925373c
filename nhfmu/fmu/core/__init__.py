"""The column's C core, which both FMUs step, and its Python side (``nhfmu.fmu.core.sources``:
its files, the files generated for N bars, the core library; ``nhfmu.fmu.core.integrator``)."""
