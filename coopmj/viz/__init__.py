"""Consumers of the simulation loop: the off-screen video renderer and the viser viewer."""
