"""The FMUs, in rooms:

* ``variables``, ``descriptions``, ``model_description`` — the FMUs' variables (from the parameter
  description), each column model's description and default experiment, and the modelDescription
  parts every build shares;
* ``building`` — the one build pipeline: a model record and a build context through generate,
  describe, compile, document, archive; the C compiler and the platforms; what a pythonfmu
  FMU's steps do;
* ``core``      — the column in C (physics, dual numbers, DOP853, the core API), which both FMUs
  step, with its files and the files generated for N bars (``core.sources``);
* ``stepping``  — the steppers the pythonfmu FMUs run (the compiled core through ctypes; without
  it the reference ``nhfmu.physics`` through scipy);
* ``python``    — the pythonfmu FMUs: their records (``python.fmus``), the slave (its parts
  ``variable_access``, ``lifecycle``, ``fmu_state``) and its resources;
* ``native``    — the native FMUs in C: the FMI plumbing, the column's and the controller's model
  files, and their records (``native.builder``);
* ``hosting``   — running FMUs: the fmpy host, the experiments, ensembles, the SSP system.

The only part of nhfmu, with ``nhfmu.scenarios``, that imports fmpy or pythonfmu; the runtime part
an FMU carries (``variables``, ``descriptions``, ``core.integrator``, ``stepping``, ``python.slave``
and its parts) imports only ``nhfmu.physics`` and ``nhfmu.errors``."""
