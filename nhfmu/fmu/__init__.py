"""The FMUs, in rooms:

* ``variables``, ``model_description`` — the FMUs' variables (from the parameter description) and
  the modelDescription parts every build shares;
* ``core``      — the column in C (physics, dual numbers, DOP853, the core API) and its build: the
  core both FMUs step;
* ``stepping``  — the steppers the pythonfmu FMUs run (the compiled core through ctypes; without
  it the reference ``nhfmu.physics`` through scipy);
* ``python``    — the pythonfmu FMU: its slave, its build and resources;
* ``native``    — the native FMUs in C: the FMI plumbing, the column's and the controller's model
  files, their builds;
* ``hosting``   — running FMUs: the fmpy host, the experiments, ensembles, the SSP system.

The only part of nhfmu, with ``nhfmu.scenarios``, that imports fmpy or pythonfmu; the runtime part
an FMU carries (``variables``, ``stepping``, ``python.slave`` and its parts) imports only
``nhfmu.physics`` and ``nhfmu.errors``."""
