"""What every figure of a run shares: the palette, the moment-term table, and the small helpers
that make a figure, plot a column (its line's ``gid`` is the column name) and label a panel.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through
pyplot, so the caller's pyplot backend and figure registry are left alone.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from limbsim.physics.terms import MOMENTS

#: Colours of the course program's knee charts (grey angle, green velocity, teal muscle torque,
#: orange gravity, purple passive/net, yellow fiber length, red force-length, blue
#: force-velocity, magenta activation with u blue and a cyan).
COLOURS = {"angle": "dimgrey", "velocity": "forestgreen", "muscle": "teal", "gravity": "darkorange",
           "net": "purple", "fiber": "goldenrod", "force_length": "crimson",
           "force_velocity": "royalblue", "phase": "saddlebrown", "stimulus": "magenta",
           "recruitment": "blue", "activation": "darkturquoise", "fitness": "dimgrey"}

#: Colours of the moment terms, in the registry's order (limbsim.physics.terms.MOMENTS).
_MOMENT_COLOURS = ("tab:purple", "tab:pink", "tab:red", "tab:brown", "teal", "tab:olive",
                   "tab:cyan", "tab:gray")
#: Moment terms of a joint: column suffix, legend label, colour, line width.
TORQUE_TERMS = tuple(
    (signal, label, "black" if term == "net" else "darkorange" if term == "gravity"
     else _MOMENT_COLOURS[k % len(_MOMENT_COLOURS)], 2.0 if term == "net" else 1.4)
    for k, (term, signal, label) in enumerate(MOMENTS))

TIME_LABEL = "Time (s)"
GRID_ALPHA = 0.3


def new_figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_column(ax: Axes, x: np.ndarray, cols: Mapping[str, np.ndarray], name: str, label: str,
                colour: str, width: float, *, style: str = "-", marker: str | None = None) -> None:
    """Plot column ``name`` against ``x``; the line's gid is the column name."""
    ax.plot(x, cols[name], color=colour, lw=width, ls=style, marker=marker, ms=3, label=label,
            gid=name)


def add_grid(ax: Axes) -> None:
    """Light grid lines on a panel."""
    ax.grid(True, alpha=GRID_ALPHA)


def label_axes(ax: Axes, title: str, ylabel: str, xlabel: str | None = None) -> None:
    """A panel's title and axis labels."""
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    if xlabel is not None:
        ax.set_xlabel(xlabel)


def add_legend(ax: Axes) -> None:
    """The panel's legend, if anything on it has a label."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8, framealpha=0.8)


def heading(what: str, title: str | None) -> str:
    """A figure's heading: what it shows, with the run's title below."""
    return what if not title else f"{what}\n{title}"

