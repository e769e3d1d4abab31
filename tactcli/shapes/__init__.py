"""Object outlines: 2-D shapes the fingertip taps and follows."""

from tactcli.shapes.outline import Circle, Outline, Polygon

__all__ = ["Circle", "Outline", "Polygon"]
