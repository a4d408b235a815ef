"""What every figure of the scenario layer shares: an off-screen matplotlib figure and its
writing to a file.  May import matplotlib (Agg canvas only, no GUI backend)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["new_figure", "save"]


def new_figure(size_in: tuple[float, float] = (8.0, 4.5)) -> Figure:
    """A figure of ``size_in`` inches (constrained layout) on an Agg canvas."""
    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) and return the path."""
    p = Path(path)
    fig.savefig(p, dpi=dpi)
    return p
