"""Uncertainty bands on the headline numbers: ``duck-uncertainty`` (study.py, report.py)."""
