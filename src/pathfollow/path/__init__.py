"""Path geometry: the spline, its frames, the closest point and the chart (paper Sec. 3-4)."""

from .chart import CHART_FIELDS, ChartData
from .path import Chart, Path

__all__ = ["CHART_FIELDS", "Chart", "ChartData", "Path"]
