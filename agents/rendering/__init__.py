"""Rendering: MP4s of a run with fin-force arrows and MuJoCo's live viewer; given the
run to draw, they know nothing of the paper or of training."""
