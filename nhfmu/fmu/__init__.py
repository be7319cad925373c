"""The FMUs: their variables, the steppers they run, the pythonfmu FMI plumbing, the builds, and
the one fmpy host (with the experiments and ensembles run through it). The only part of nhfmu,
with ``nhfmu.scenarios``, that imports fmpy or pythonfmu; the runtime part an FMU carries imports
only ``nhfmu.physics`` and ``nhfmu.errors``."""
