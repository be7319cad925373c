"""Scenario 1 (paper Fig. 12): limit cycles of the double pendulum under a dead load.

The scenario lives in the package (``nhfmu.scenarios.limit_cycles``): this script is its command
line, ``python cosim/limit_cycles.py --help``.
"""

from nhfmu.scenarios.limit_cycles import main

if __name__ == "__main__":
    main()
