"""Simulation: SAPIEN physics scenes (isolation, clutter) and two-view sensing by ray casting."""
