"""Evaluation: rollouts and their summaries, task metrics, limits, plots and the
duck-evaluate report (tables, JSON, plots)."""
