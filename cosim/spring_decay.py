"""Scenario 2 (paper Fig. 11): spring loading makes the flutter oscillation decay.

The scenario lives in the package (``nhfmu.scenarios.spring_decay``): this script is its command
line, ``python cosim/spring_decay.py --help``.
"""

from nhfmu.scenarios.spring_decay import main

if __name__ == "__main__":
    main()
