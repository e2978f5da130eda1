"""Optuna's samplers and pycma's CMA-ES as mdopt optimiser backends (docstring only: keep loading cheap)."""
