"""Figures made without pyplot: a :class:`matplotlib.figure.Figure` is not registered with
pyplot's figure manager, so making one selects no backend and leaves nothing open (it is freed
with its last reference), and ``savefig`` renders it with Agg for a raster file."""

from __future__ import annotations

import matplotlib
from matplotlib.figure import Figure

__all__ = ["figure", "get_cmap", "subplots"]


def figure(*, figsize: tuple[float, float], layout: str | None = None) -> Figure:
    """An empty figure of ``figsize`` inches (``layout``: ``"constrained"``, ``"tight"`` or None)."""
    return Figure(figsize=figsize, layout=layout)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], layout: str | None = None, **kwargs):
    """``(figure, axes)`` as ``matplotlib.pyplot.subplots`` gives them (``kwargs``: its
    ``squeeze``, ``sharex``, ``sharey``, ``gridspec_kw``, ...), on a figure pyplot does not hold."""
    fig = figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def get_cmap(name: str):
    """The registered colormap ``name``."""
    return matplotlib.colormaps[name]
