"""Scenario 5 (paper Sec. 7, Eq. (96)): locomotion by imposed rotations, two kinds of FMU coupled.

The scenario lives in the package (``nhfmu.scenarios.locomotion``): this script is its command line,
``python cosim/locomotion.py --help``.
"""

from nhfmu.scenarios.locomotion import main

if __name__ == "__main__":
    main()
