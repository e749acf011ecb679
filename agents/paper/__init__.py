"""The paper's reproduction: runs, metrics and claims, figures, report, the
convergence study and the video of its drive."""
