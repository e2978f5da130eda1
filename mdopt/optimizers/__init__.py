"""Optimisers: the ask/tell seam and its backends (Nevergrad's, built in)."""

from .base import Optimizer, OptimizerSpec, Proposal

__all__ = ["Optimizer", "OptimizerSpec", "Proposal"]
