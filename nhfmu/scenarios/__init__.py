"""The paper's scenarios as fmpy co-simulations of the FMUs (each writes CSV and PNG files and
returns its figures of merit), and the demo. ``cosim/*.py`` are thin scripts over these."""
