"""Matplotlib figures from result objects; no numerics here."""

from .diagram import bifurcation_diagram

__all__ = ["bifurcation_diagram"]
