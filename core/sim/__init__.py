"""The stepping loop: a controller stepped under ZOH or RK4, recorded and checked as it goes."""
