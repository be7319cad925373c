"""The column's time integration inside the FMUs: the compiled C core through ctypes
(``compiled_stepper``), the reference ``nhfmu.physics`` through scipy where an FMU has no core
(``reference_stepper``), the driven column's stepper (``driven_stepper``) and the words every path
logs (``restarts``). An FMU carries this room and imports only ``nhfmu.physics`` and
``nhfmu.errors`` from it."""
