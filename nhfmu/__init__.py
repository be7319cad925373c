"""nhfmu: the non-holonomic visco-elastic column (Cazzolli, Dal Corso & Bigoni) for general N,
its linear stability and Hopf analysis, an FMI 2.0 co-simulation FMU and a state-space export."""
from .analysis import analyze
from .parameters import PARAMETER_SPECS, ParameterError, Parameters, default_parameters, from_dimensionless

__version__ = "0.1.0"


def linearize(params, *args, **kwargs):
    """The linearized state space at the case's equilibrium (see nhfmu.statespace.linearize)."""
    from .statespace import linearize as _linearize

    return _linearize(params, *args, **kwargs)


__all__ = ["PARAMETER_SPECS", "ParameterError", "Parameters", "analyze", "default_parameters",
           "from_dimensionless", "linearize", "__version__"]
