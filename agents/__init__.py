"""Policies for DuckSwim-v0: the paper's sinusoidal baseline (and, later, trained models)."""

from agents.sinusoidal import SinusoidalPolicy

__all__ = ["SinusoidalPolicy"]
