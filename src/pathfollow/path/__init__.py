"""Path geometry: the spline, its frames, the closest point and the chart (paper Sec. 3-4)."""

from .chart import layout
from .path import Chart, Path

__all__ = ["Chart", "Path", "layout"]
