"""``mdopt report``: compare runs as the paper's tables and figures do (see docs/analysis.md)."""

from .records import GroupBest

__all__ = ["GroupBest"]
