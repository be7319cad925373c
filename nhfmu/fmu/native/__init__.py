"""The native FMUs, no Python at run time: the model contract ``model.h``, the FMI plumbing both
versions share (``instance.c``) behind one file per FMI version (``fmi2Functions.c``,
``fmi3Functions.c``), the column's model file (``column_fmu.c``, over the core in
``nhfmu/fmu/core/``) and the LQR controller's (``lqr_controller.c``), with their records for the
build pipeline (``builder``)."""
