"""The column's C core, which both FMUs step, and its Python side (``nhfmu.fmu.core.sources``:
its files and the files generated for N bars; ``nhfmu.fmu.core.integrator``)."""
