"""The physics of a substep: the water loads (NumPy reference) and their element tables,
the servo, the per-vehicle records, and the compiled kernel (its C ABI, its build).
Imports only :mod:`duck_env.vehicle`."""
