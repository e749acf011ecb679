"""Policies and their loading: the paper's sinusoidal drive, the heading controller,
trained SB3 policies (load_policy, the safe format), the clock wrapper."""
