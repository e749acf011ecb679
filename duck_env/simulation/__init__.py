"""Simulation drivers and tools: the steppers (C or NumPy), DuckSim and BatchDuckSim,
the per-substep recorder and readers, the paper's motion rig, the CPUs to use. Imports
:mod:`duck_env.physics` and :mod:`duck_env.vehicle`."""
