"""Studies of many runs: parameter sweeps, robustness, repair, the ORCA comparison (the top layer)."""
