"""Figures (matplotlib, the ``plot`` extra). Every function returns the figure it drew."""

from .path_figure import path_figure

__all__ = ["path_figure"]
