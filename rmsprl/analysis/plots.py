"""Plots: each function draws on the Axes it is given (a new one when ``ax`` is None) and
returns it, so a figure is made of panels drawn one by one; :func:`save_figure` writes it.

Nothing here reads runs or computes statistics: the functions take what they draw.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

# Markers and dashes as well as colours, so that lines that coincide (every method at 0 %
# success early on) stay told apart.
MARKERS = "osv^Dx*P"
DASHES = ("-", "--", "-.", ":", "-", "--", "-", ":")


@dataclass(frozen=True)
class LineStyle:
    """How one method's line looks, and its name in the legend."""

    label: str
    color: Any
    linestyle: str = "-"
    marker: str | None = None


def method_styles(labels: Mapping[str, str]) -> dict[str, LineStyle]:
    """A style per method of ``labels`` (method → legend name), in order: tab10's colours."""
    colors = plt.get_cmap("tab10").colors
    return {
        method: LineStyle(label, color, dash, marker)
        for method, label, color, marker, dash in zip(
            labels, labels.values(), colors, MARKERS, DASHES, strict=False
        )
    }


def _axes(ax: Axes | None) -> Axes:
    return plt.subplots()[1] if ax is None else ax


def plot_band(
    x: ArrayLike,
    middle: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    style: LineStyle,
    ax: Axes | None = None,
) -> Axes:
    """A line (a marker every tenth point or so) and the band from ``low`` to ``high`` shaded."""
    ax = _axes(ax)
    ax.plot(
        x,
        middle,
        color=style.color,
        linestyle=style.linestyle,
        marker=style.marker,
        markevery=max(1, len(np.asarray(x)) // 10),
        markersize=5,
        label=style.label,
    )
    ax.fill_between(x, low, high, color=style.color, alpha=0.18, linewidth=0)
    return ax


def plot_seed_bands(
    quantiles: pd.DataFrame,
    x: str,
    methods: Sequence[str],
    styles: Mapping[str, LineStyle],
    *,
    xlabel: str,
    ylabel: str,
    ylim: tuple[float, float] | None = None,
    target: float | None = None,
    log_y: bool = False,
    ax: Axes | None = None,
) -> Axes:
    """One panel: per method of ``methods`` with rows in ``quantiles`` (teacher, ``x``, median,
    q25, q75), its median and interquartile range; ``target`` as a dashed line."""
    ax = _axes(ax)
    for method in methods:
        line = quantiles[quantiles.teacher == method]
        if not line.empty:
            plot_band(line[x], line["median"], line.q25, line.q75, styles[method], ax=ax)
    if target is not None:
        ax.axhline(target, color="black", linestyle="--", linewidth=1, label="target")
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if ylim is not None:
        ax.set_ylim(*ylim)
    return ax


def figure_grid(rows: int, cols: int, panel_size: tuple[float, float]) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` × ``cols`` panels of ``panel_size`` inches; the Axes as a 2-D array."""
    width, height = panel_size
    return plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)


def save_figure(fig: Figure, path: Path, title: str, legend_from: Axes) -> Path:
    """Title ``fig``, put ``legend_from``'s legend under the panels, write ``path`` (nothing
    clipped) and close the figure."""
    handles, labels = legend_from.get_legend_handles_labels()
    fig.suptitle(title)
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3, frameon=False
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
