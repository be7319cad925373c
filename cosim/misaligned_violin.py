"""Scenario 3 (paper Fig. 14): the misaligned violin bow, beta0 = pi/100, F = 80 N.

The scenario lives in the package (``nhfmu.scenarios.misaligned_violin``): this script is its
command line, ``python cosim/misaligned_violin.py --help``.
"""

from nhfmu.scenarios.misaligned_violin import main

if __name__ == "__main__":
    main()
