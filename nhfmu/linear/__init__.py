"""The linearized column at an equilibrium as a named python-control state space, its files,
and control design on it (pole paths, modal and controllability tables, LQR)."""
