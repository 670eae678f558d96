"""Simulation: one step path per plant (MuJoCo, the ideal arm), faults, the episode loop, metrics, sweeps."""
