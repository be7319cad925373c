"""Flutter suppression of the non-holonomic column by LQR, verified on the nonlinear FMU with fmpy.

The scenario lives in the package (``nhfmu.scenarios.lqr_flutter_suppression``): this script is its
command line, ``python cosim/lqr_flutter_suppression.py --help``.
"""

from nhfmu.scenarios.lqr_flutter_suppression import main

if __name__ == "__main__":
    main()
