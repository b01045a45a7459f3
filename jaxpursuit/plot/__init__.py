"""Matplotlib figures from result objects; no numerics here."""

from .cycles import cycle_diagram
from .diagram import bifurcation_diagram

__all__ = ["bifurcation_diagram", "cycle_diagram"]
