"""The pythonfmu FMUs: their records for the build pipeline (``fmus``), their slave (``slave``:
the FMI calls over the steppers, with its parts ``variable_access``, ``lifecycle`` and
``fmu_state``) and the package data they are made of (``resources/``: the
slave scripts, the bootstrap, the C layer ``fmu_shim.c``)."""
