"""The closed loop as a system: the SSP of ``nhfmu system`` under fmpy, closed and open.

The scenario lives in the package (``nhfmu.scenarios.closed_loop_system``): this script is its
command line, ``python cosim/closed_loop_system.py --help``.
"""

from nhfmu.scenarios.closed_loop_system import main

if __name__ == "__main__":
    main()
