"""The pythonfmu FMU: its slave (``slave``: the FMI calls over the steppers, with its parts
``variable_access``, ``lifecycle`` and ``fmu_state``), its build (``build``) and the package data it
is made of (``resources/``: the slave scripts, the bootstrap, the C layer ``fmu_shim.c``)."""
