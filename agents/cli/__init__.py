"""The commands (duck-train, duck-evaluate, duck-view): argument parsing only.

Nothing imports a module of this package; each hands its arguments to the library
below it.
"""
