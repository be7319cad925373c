"""What the paper computes from the physics: equilibria, linear stability and critical loads,
the N = 2 closed forms, the Hopf bifurcation, the one-call summary and parameter sweeps."""
