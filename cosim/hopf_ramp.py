"""Scenario 4: the Hopf onset, by ramping the tunable dead load F slowly through F_cr.

The scenario lives in the package (``nhfmu.scenarios.hopf_ramp``): this script is its command line,
``python cosim/hopf_ramp.py --help``.
"""

from nhfmu.scenarios.hopf_ramp import main

if __name__ == "__main__":
    main()
